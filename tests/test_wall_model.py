"""Whole walls (projscore.wall_model) on constructed rooms: one wall per side, gaps bridged or kept, stability."""

from __future__ import annotations

import numpy as np
import pytest
from rooms import Box, box_room, plane_lattice

from projscore.config import Config
from projscore.methods import get_method
from projscore.ndt import build_voxel_map
from projscore.types import NYU40_FLOOR, NYU40_WALL, LabelledPoints
from projscore.wall_model import whole_walls

ALPHA = 0.3
CABINET = 3


def _map(points: LabelledPoints):
    return build_voxel_map(points, Config().ndt)


def _without(points: LabelledPoints, drop: np.ndarray) -> LabelledPoints:
    keep = ~drop
    return LabelledPoints(
        xyz=points.xyz[keep],
        semantic=points.semantic[keep],
        instance=points.instance[keep],
        scene_id="room",
        source="test",
    )


def _with(points: LabelledPoints, xyz: np.ndarray, label: int, instance: int) -> LabelledPoints:
    return LabelledPoints(
        xyz=np.concatenate([points.xyz, xyz.astype(np.float32)]),
        semantic=np.concatenate([points.semantic, np.full(len(xyz), label, dtype=points.semantic.dtype)]),
        instance=np.concatenate([points.instance, np.full(len(xyz), instance, dtype=points.instance.dtype)]),
        scene_id="room",
        source="test",
    )


def _south_wall_gap(points: LabelledPoints, x0: float, x1: float) -> np.ndarray:
    """Points of the wall y = 0 (instance 3) between x0 and x1, at every height."""
    xyz = points.xyz
    return (points.instance == 3) & (xyz[:, 0] > x0) & (xyz[:, 0] < x1)


def _wall_along(walls, axis: int, value: float):
    """The walls whose both ends have coordinate ``axis`` near ``value``."""
    return [w for w in walls.walls if abs(w.p0[axis] - value) < 0.15 and abs(w.p1[axis] - value) < 0.15]


def test_box_room_one_wall_per_side_with_inward_normals():
    vmap = _map(box_room(size=(5.0, 4.0, 2.6)))
    walls = whole_walls(vmap, ALPHA).walls
    assert len(walls.walls) == 4
    centre = np.array([2.5, 2.0])
    for w in walls.walls:
        mid = 0.5 * (w.p0 + w.p1)
        assert float(w.normal @ (centre - mid)) > 0  # into the room
        cross = (w.p1 - w.p0)[0] * w.normal[1] - (w.p1 - w.p0)[1] * w.normal[0]
        assert cross > 0  # the normal on the left of p0 -> p1
    lengths = sorted(w.length_m for w in walls.walls)
    assert lengths == pytest.approx([4.0, 4.0, 5.0, 5.0], abs=0.11)  # a corner cell goes to one of its walls
    assert all(len(w.thin_ijk) <= len(w.thick_ijk) for w in walls.walls)


def test_unscanned_stretch_is_bridged_and_a_passage_is_kept():
    room = box_room(size=(5.0, 4.0, 2.6))
    unscanned = _without(room, _south_wall_gap(room, 2.0, 2.8))
    result = whole_walls(_map(unscanned), ALPHA)
    south = _wall_along(result.walls, 1, 0.0)
    assert len(south) == 1 and south[0].length_m == pytest.approx(5.0, abs=0.11)
    i = next(k for k, w in enumerate(result.walls.walls) if w is south[0])
    assert len(result.pieces[i]) == 2
    gaps = [g for g in result.gaps if g.wall == i]
    assert [(g.bridged, g.reason) for g in gaps] == [(True, "unscanned")]
    assert abs(gaps[0].b[0] - gaps[0].a[0]) == pytest.approx(0.8, abs=0.15)

    # The same gap with floor beyond it (the floor of the next room): a passage, two walls.
    u, v = plane_lattice(2.0, 2.8, -1.5, -0.05, 0.02)
    passage = _with(unscanned, np.stack([u, v, np.zeros_like(u)], 1), NYU40_FLOOR, 7)
    result = whole_walls(_map(passage), ALPHA)
    south = _wall_along(result.walls, 1, 0.0)
    assert sorted(w.length_m for w in south) == pytest.approx([2.0, 2.2], abs=0.11)
    assert [(g.bridged, g.reason) for g in result.gaps] == [(False, "passage")]


def test_gap_hidden_by_furniture_is_bridged_and_named():
    # A wardrobe against the south wall hides it from 2.0 to 2.8 m at every height.
    room = box_room(size=(5.0, 4.0, 2.6), objects=[Box((2.0, 0.0, 0.0, 2.8, 0.6, 2.6), CABINET, 40)])
    result = whole_walls(_map(room), ALPHA)
    south = _wall_along(result.walls, 1, 0.0)
    assert len(south) == 1
    assert [(g.bridged, g.reason) for g in result.gaps] == [(True, "furniture")]


def test_short_return_is_kept():
    # A pillar 0.4 m x 0.4 m against the north wall: its front face (0.4 m wide) is a wall of its own.
    room = box_room(size=(5.0, 4.0, 2.6), objects=[Box((2.0, 3.6, 0.0, 2.4, 4.0, 2.6), NYU40_WALL, 30)])
    walls = whole_walls(_map(room), ALPHA).walls
    front = _wall_along(walls, 1, 3.6)
    assert len(front) == 1 and front[0].length_m == pytest.approx(0.4, abs=0.11)
    assert front[0].normal[1] == pytest.approx(-1.0, abs=1e-3)


def _same_wall(a, b) -> bool:
    return (
        np.array_equal(a.thin_ijk, b.thin_ijk)
        and np.array_equal(a.thick_ijk, b.thick_ijk)
        and np.array_equal(a.p0, b.p0)
        and np.array_equal(a.p1, b.p1)
        and np.array_equal(a.normal, b.normal)
        and (a.z_min, a.z_max, a.rms_m, a.inliers) == (b.z_min, b.z_max, b.rms_m, b.inliers)
    )


def test_walls_stay_put_when_furniture_is_placed():
    size = (5.0, 4.0, 2.6)
    base = whole_walls(_map(box_room(size=size)), ALPHA).walls
    # A cabinet in the middle of the room, far from every wall: no wall changes, the ids stay.
    middle = box_room(size=size, objects=[Box((1.8, 1.5, 0.0, 3.0, 2.4, 0.9), CABINET, 40)])
    moved = whole_walls(_map(middle), ALPHA).walls
    assert len(moved.walls) == len(base.walls)
    assert all(_same_wall(a, b) for a, b in zip(base.walls, moved.walls, strict=True))
    assert len(moved.other_ijk) > len(base.other_ijk)
    # The same cabinet against the west wall (x = 0): only that wall changes, the others keep their ids.
    west = box_room(size=size, objects=[Box((0.0, 1.5, 0.0, 0.5, 2.4, 0.9), CABINET, 40)])
    touched = whole_walls(_map(west), ALPHA).walls
    assert len(touched.walls) == len(base.walls)
    changed = [
        i for i, (a, b) in enumerate(zip(base.walls, touched.walls, strict=True)) if not _same_wall(a, b)
    ]
    assert len(changed) == 1
    w = touched.walls[changed[0]]
    assert abs(w.p0[0]) < 0.15 and abs(w.p1[0]) < 0.15  # the west wall
    assert len(w.thin_ijk) < len(
        base.walls[changed[0]].thin_ijk
    )  # its cells behind the cabinet are no surface


def test_registered_method_gives_the_model_walls():
    vmap = _map(box_room(size=(5.0, 4.0, 2.6)))
    method = get_method("whole-walls")
    config = method.configure(Config())
    walls = method.extract(vmap, config, ALPHA)
    direct = whole_walls(vmap, ALPHA).walls
    assert all(_same_wall(a, b) for a, b in zip(walls.walls, direct.walls, strict=True))
    assert np.array_equal(walls.other_ijk, direct.other_ijk)
