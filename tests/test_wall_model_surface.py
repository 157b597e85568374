"""Whole walls' surface cells on constructed rooms: a stepped wall keeps both faces, the surface ends where
the wall's points do, a wall too small for any image is an obstacle, and the ``whole_walls`` config
section drives the model and the walls stage's hash."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from rooms import Box, box_room, plane_lattice

from projscore.config import Config, WholeWallsConfig, load_config
from projscore.errors import ConfigError
from projscore.methods import get_method
from projscore.ndt import build_voxel_map
from projscore.pipeline.stages.walls import walls_hash
from projscore.types import NYU40_WALL, LabelledPoints
from projscore.wall_model import whole_walls

ALPHA = 0.3


def _map(points: LabelledPoints):
    return build_voxel_map(points, Config().ndt)


def _south(walls):
    """The one wall along y = 0 (both ends within 0.15 m of it)."""
    found = [w for w in walls.walls if abs(w.p0[1]) < 0.15 and abs(w.p1[1]) < 0.15]
    assert len(found) == 1
    return found[0]


def _columns(vmap, wall, z_m: float) -> np.ndarray:
    """Sorted x of the centres of the wall's thin cells in the voxel layer holding ``z_m``."""
    k = int(np.floor((z_m - vmap.origin[2]) / vmap.voxel_size))
    ijk = wall.thin_ijk[wall.thin_ijk[:, 2] == k]
    return np.sort(vmap.origin[0] + (ijk[:, 0] + 0.5) * vmap.voxel_size)


def test_a_stepped_wall_keeps_both_faces_as_surface():
    # The south wall (y = 0) is 9 cm thicker from x = 1.5 to 3.5 m (a chimney breast, a thicker stretch):
    # its face there stands at y = 0.09.  One wall, and every column along it is surface.
    room = box_room(size=(5.0, 4.0, 2.6))
    xyz = room.xyz.copy()
    step = (room.instance == 3) & (xyz[:, 0] > 1.5) & (xyz[:, 0] < 3.5)
    xyz[step, 1] = 0.09
    vmap = _map(dataclasses.replace(room, xyz=xyz))
    south = _south(whole_walls(vmap, ALPHA).walls)
    assert south.length_m == pytest.approx(5.0, abs=0.11)
    for z in (0.45, 1.25, 2.05):
        x = _columns(vmap, south, z)
        assert x[0] < 0.2 and x[-1] > 4.8  # a corner cell goes to one of its two walls
        assert np.all(np.diff(x) < 0.11), f"a hole in the surface at z = {z}: {x}"


@pytest.mark.parametrize(("top_m", "surface_top_m"), [(2.43, 2.4), (2.47, 2.5)])
def test_the_surface_ends_where_the_wall_points_do(top_m: float, surface_top_m: float):
    # Walls up to top_m and no ceiling: a top cell whose points fill less than its lower half is no
    # surface (the image would hang over the wall's edge); one filled beyond it is.
    vmap = _map(box_room(size=(5.0, 4.0, top_m), ceiling=False))
    for w in whole_walls(vmap, ALPHA).walls.walls:
        top = vmap.origin[2] + (w.thin_ijk[:, 2].max() + 1) * vmap.voxel_size
        assert top == pytest.approx(surface_top_m, abs=1e-6)


def test_a_wall_too_small_for_an_image_is_an_obstacle():
    # A low wall-labelled panel 0.3 m long and 0.5 m high stands in the room: 15 cells, fewer than
    # whole_walls.min_surface_cells (20), so no wall, but its cells still block rays (B_other).
    room = box_room(size=(5.0, 4.0, 2.6))
    u, v = plane_lattice(2.0, 2.3, 0.0, 0.5, 0.02)
    panel = np.stack([u, np.full_like(u, 2.0), v], 1).astype(np.float32)
    points = LabelledPoints(
        xyz=np.concatenate([room.xyz, panel]),
        semantic=np.concatenate([room.semantic, np.full(len(panel), NYU40_WALL, room.semantic.dtype)]),
        instance=np.concatenate([room.instance, np.full(len(panel), 9, room.instance.dtype)]),
        scene_id="room",
        source="test",
    )
    vmap = _map(points)
    walls = whole_walls(vmap, ALPHA).walls
    assert len(walls.walls) == 4
    panel_cells = vmap.ijk[vmap.instance == 9]
    other = {tuple(c) for c in walls.other_ijk.tolist()}
    assert all(tuple(c) in other for c in panel_cells.tolist())
    # With a smaller minimum the panel's face is a wall of its own.
    small = whole_walls(vmap, ALPHA, options=WholeWallsConfig(min_surface_cells=6)).walls
    assert len(small.walls) == 5


def test_the_config_section_drives_the_model_and_its_hash():
    cfg = Config()
    assert cfg.whole_walls == WholeWallsConfig()
    method = get_method("whole-walls")
    assert method.config_sections == ("whole_walls",)
    vmap = _map(box_room(size=(5.0, 4.0, 2.6)))
    strict = dataclasses.replace(cfg, whole_walls=WholeWallsConfig(min_surface_cells=10_000))
    assert len(method.extract(vmap, method.configure(cfg), ALPHA).walls) == 4
    assert len(method.extract(vmap, method.configure(strict), ALPHA).walls) == 0
    # The walls stage's tag covers the section for whole-walls, and paper's does not move with it.
    assert walls_hash(method.configure(cfg), ALPHA) != walls_hash(method.configure(strict), ALPHA)
    paper = get_method("paper")
    assert walls_hash(paper.configure(cfg), ALPHA) == walls_hash(paper.configure(strict), ALPHA)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("whole_walls.thin_distance_m", -0.1),
        ("whole_walls.min_surface_cells", 0),
        ("whole_walls.max_tilt_deg", 95.0),
    ],
)
def test_bad_whole_walls_values_are_refused_by_name(key: str, value: float):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(overrides={key: value})


def _between(x: np.ndarray, lo: float, hi: float) -> int:
    return int(np.count_nonzero((x > lo) & (x < hi)))


@pytest.mark.parametrize("edge_m", [1.16, 1.24])
def test_the_cells_beside_a_fixture_edge_are_no_surface(edge_m: float):
    # A picture (NYU40 11) flush on the south wall from x = 2 to 3 m, 2 cm deep, from edge_m up to 1.8 m
    # (the wall's points behind it unseen).  At 1.16 m its bottom edge lies in the layer 1.1-1.2 m, whose
    # cells hold more wall points than picture points and are labelled wall although the picture reaches
    # into them; at 1.24 m the layer 1.2-1.3 m holds more picture points and is the picture's.  Either way
    # the wall cells just below the picture's lowest cells and above its highest may hold its edge and are
    # no surface; the wall further off is.
    picture = Box((2.0, 0.0, edge_m, 3.0, 0.02, 1.8), 11, 7)
    vmap = _map(box_room(size=(5.0, 4.0, 2.6), objects=[picture]))
    assert vmap.origin[2] == pytest.approx(0.0, abs=1e-6)
    south = _south(whole_walls(vmap, ALPHA).walls)
    k = vmap.ijk[vmap.semantic == 11, 2]
    lowest, highest = 0.1 * k.min(), 0.1 * (k.max() + 1)
    assert lowest == pytest.approx(1.2 if edge_m > 1.2 else 1.1, abs=1e-6)
    assert _between(_columns(vmap, south, lowest - 0.05), 2.0, 3.0) == 0
    assert _between(_columns(vmap, south, highest + 0.05), 2.0, 3.0) == 0
    assert _between(_columns(vmap, south, 1.45), 2.0, 3.0) == 0  # the picture itself
    assert _between(_columns(vmap, south, lowest - 0.15), 2.0, 3.0) == 10
    assert _between(_columns(vmap, south, highest + 0.15), 2.0, 3.0) == 10
    # A clean stretch of the same wall keeps every layer.
    assert _between(_columns(vmap, south, lowest - 0.05), 3.5, 4.5) == 10


@pytest.mark.parametrize(("front_m", "hidden"), [(0.5, True), (0.8, False)])
def test_furniture_up_to_the_hidden_depth_before_a_wall_takes_its_surface(front_m: float, hidden: bool):
    # A cabinet 0.1 m deep whose front stands front_m before the south wall, up to 0.9 m: within
    # hidden_depth_m (0.65 m) of the wall it hides the wall cells behind it at its height.
    cabinet = Box((2.0, front_m - 0.1, 0.0, 3.0, front_m, 0.9), 3, 8)
    vmap = _map(box_room(size=(5.0, 4.0, 2.6), objects=[cabinet]))
    south = _south(whole_walls(vmap, ALPHA).walls)
    assert (_between(_columns(vmap, south, 0.45), 2.0, 3.0) == 0) == hidden
    assert _between(_columns(vmap, south, 1.45), 2.0, 3.0) == 10
