"""Segment visibility against obstacle boxes: Open3D scenes against direct slab tests."""

from __future__ import annotations

import dataclasses

import numpy as np
from helpers.hand_room import hand_reach, hand_walls
from rooms import Box

from projscore.config import Config
from projscore.score import PoseScorer, wall_grid
from projscore.score.reference import segments_hit_boxes
from projscore.types import Wall, WallSet
from projscore.visibility import (
    END_GAP_M,
    SURE_MARGIN_M,
    build_obstacle_scene,
    cast_visible,
    inner_parts_to_cast,
    occluded_rays,
    segment_rays,
    sure_visibility,
    visible_cells,
    voxel_boundary_mesh,
)


def test_boundary_mesh_drops_shared_faces():
    verts, tris = voxel_boundary_mesh(np.array([[0, 0, 0], [1, 0, 0]]), np.zeros(3), 0.5)
    assert tris.shape == (20, 3)  # 10 exposed faces of a 2 x 1 x 1 bar
    assert np.allclose(verts.min(0), 0) and np.allclose(verts.max(0), [1.0, 0.5, 0.5])
    verts, tris = voxel_boundary_mesh(np.zeros((0, 3), int), np.zeros(3), 0.1)
    assert tris.shape == (0, 3)


def test_single_box_and_own_wall():
    # A wall at x = 0 with thick cells two voxels deep, and one box of B_other at x = 1.
    thick = np.array([[i, j, k] for i in (-1, 0) for j in range(10) for k in range(10)], np.int32)
    thin = thick[thick[:, 0] == 0]
    wall = Wall(
        np.zeros(2), np.array([0.0, 1.0]), np.array([1.0, 0.0]), 0.0, 1.0, thin, thick, 0.0, len(thin)
    )
    other = np.array([[10, 4, 4]], np.int32)  # x in [1.0, 1.1], y, z in [0.4, 0.5]
    ws = WallSet((wall,), other, 0.1, np.zeros(3), 0.0)
    scene = build_obstacle_scene(ws)
    origin = np.array([2.0, 0.45, 0.45])
    targets = np.array([[0.0, 0.45, 0.45], [0.0, 0.85, 0.45], [0.0, 0.15, 0.15]])
    vis = visible_cells(origin, targets, scene, np.zeros(3, np.int64))
    assert vis.tolist() == [False, True, True]
    # Without the own-wall exclusion every target is inside a thick cell: blocked.
    assert not visible_cells(origin, targets[1:], scene).any()


def test_visible_cells_equals_slab_tests_in_a_furnished_room():
    objs = [
        Box((2.0, 0.0, 0.6, 3.0, 0.02, 1.6), label=11, instance=20),
        Box((1.0, 2.5, 0.0, 1.8, 3.1, 0.9), label=3, instance=21),
        Box((3.5, 1.0, 0.0, 4.2, 1.4, 1.9), label=10, instance=22),
    ]
    walls = hand_walls(objects=objs)
    scene = build_obstacle_scene(walls)
    origin_w = np.asarray(walls.origin)
    lo_all, hi_all, own_all = [], [], []
    for owner, cells in [(-1, walls.other_ijk)] + [(i, w.thick_ijk) for i, w in enumerate(walls.walls)]:
        lo_all.append(origin_w + cells * 0.1)
        hi_all.append(origin_w + (cells + 1) * 0.1)
        own_all.append(np.full(len(cells), owner))
    lo, hi, own = np.concatenate(lo_all), np.concatenate(hi_all), np.concatenate(own_all)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(6):
        o = np.array([rng.uniform(0.3, 4.7), rng.uniform(0.3, 3.7), rng.uniform(0.5, 2.0)])
        for i, w in enumerate(walls.walls):
            g = wall_grid(w, origin_w, 0.1)
            rr, cc = np.nonzero(g.thin)
            pick = rng.choice(len(rr), size=min(150, len(rr)), replace=False)
            rr, cc = rr[pick], cc[pick]
            xy = g.p0 + g.tangent * g.col_u[cc][:, None]
            targets = np.column_stack([xy, g.row_z[rr]])
            fast = visible_cells(o, targets, scene, np.full(len(targets), i))
            keep = own != i
            slow = ~segments_hit_boxes(o, targets, lo[keep], hi[keep]).any(axis=1)
            assert np.array_equal(fast, slow)
            checked += len(targets)
    assert checked > 3000


def test_scorer_usable_cells_visible_subset():
    walls = hand_walls(objects=[Box((2.0, 1.0, 0.0, 3.0, 1.5, 1.0), label=3, instance=21)])
    scorer = PoseScorer(walls, hand_reach(), Config().score, Config().projector)
    usable = scorer.usable_cells(2.5, 3.0, np.array([0, 1, 2, 3]))
    assert usable.sum() > 0
    assert not (usable & ~scorer.cells.thin).any()
    # All four walls face into the room: each has lit cells from its centre.
    per_wall = [usable[scorer.cells.grid_off[i] : scorer.cells.grid_off[i + 1]].sum() for i in range(4)]
    assert all(n > 0 for n in per_wall)


def test_inner_parts_left_uncast_change_no_outcome():
    # A cabinet against a wall and one beside it: the near scenes hold boxes, but most inner segment parts
    # stay clear of them.  Leaving those uncast gives the outcome of casting every one.
    objs = [
        Box((2.0, 0.0, 0.0, 2.6, 0.4, 1.2), label=3, instance=20),
        Box((0.0, 1.5, 0.0, 0.3, 2.2, 1.8), label=10, instance=21),
    ]
    walls = hand_walls(objects=objs)
    scene = build_obstacle_scene(walls)
    every = dataclasses.replace(scene, footprints=None)
    origin_w = np.asarray(walls.origin)
    rng = np.random.default_rng(8)
    cast = cast_all = hidden = 0
    for _ in range(8):
        o = np.array([rng.uniform(0.3, 4.7), rng.uniform(0.3, 3.7), rng.uniform(0.5, 2.0)])
        for i, w in enumerate(walls.walls):
            g = wall_grid(w, origin_w, 0.1)
            rr, cc = np.nonzero(g.thin)
            xy = g.p0 + g.tangent * g.col_u[cc][:, None]
            targets = np.column_stack([xy, g.row_z[rr]])
            owner = np.full(len(targets), i)
            got = cast_visible(o, targets, scene, owner)
            assert np.array_equal(got, cast_visible(o, targets, every, owner))
            hidden += int((~got).sum())
            _ro, _no, rays_in, need_in = segment_rays(o, targets, owner, scene.slabs, END_GAP_M)
            blocked = np.zeros(len(targets), bool)
            cast += inner_parts_to_cast(rays_in, need_in, blocked, owner, scene.footprints)[0].size
            cast_all += inner_parts_to_cast(rays_in, need_in, blocked, owner, None)[0].size
    assert hidden > 0 and cast_all > 0
    assert cast < cast_all


def _wall_targets(walls, i):
    """Every thin cell centre of wall ``i`` (column by column, rows up: the order the scorer asks in)."""
    g = wall_grid(walls.walls[i], np.asarray(walls.origin), float(walls.voxel_size))
    cc, rr = np.nonzero(g.thin.T)
    return np.column_stack([g.p0 + g.tangent * g.col_u[cc][:, None], g.row_z[rr]])


def test_sure_answers_are_the_ray_casts_answers():
    # Furniture against walls (inside their slabs), free-standing, and in a corner; origins on the
    # 0.2 m grid (segments then run along voxel faces and through edges) and at random.
    objs = [
        Box((2.0, 0.0, 0.0, 2.6, 0.4, 1.2), label=3, instance=20),
        Box((0.0, 1.5, 0.0, 0.3, 2.2, 1.8), label=10, instance=21),
        Box((1.2, 1.6, 0.0, 2.0, 2.4, 0.8), label=7, instance=22),
        Box((4.5, 3.5, 0.0, 5.0, 4.0, 2.2), label=10, instance=23),
    ]
    walls = hand_walls(objects=objs)
    scene = build_obstacle_scene(walls)
    rng = np.random.default_rng(11)
    origins = [np.array([x, y, 1.2]) for x in (0.6, 1.0, 2.4, 3.6, 4.2) for y in (0.6, 1.4, 3.0)]
    origins += [
        np.array([rng.uniform(0.3, 4.7), rng.uniform(0.3, 3.7), rng.uniform(0.5, 2.0)]) for _ in range(10)
    ]
    counts = {1: 0, 0: 0, -1: 0}
    inner_only = 0
    for o in origins:
        for i in range(len(walls.walls)):
            targets = _wall_targets(walls, i)
            owner = np.full(len(targets), i, dtype=np.int64)
            sure = sure_visibility(o, targets, owner, scene.columns, scene.slabs, END_GAP_M, SURE_MARGIN_M)
            cast = cast_visible(o, targets, scene, owner)
            decided = sure >= 0
            assert np.array_equal(sure[decided] == 1, cast[decided]), (o, i)
            assert np.array_equal(visible_cells(o, targets, scene, owner), cast)
            for v in counts:
                counts[v] += int((sure == v).sum())
            # Blocked in the inner part only (the cabinets against the walls): the outer parts are clear.
            rays_out, need_out, rays_in, need_in = segment_rays(o, targets, owner, scene.slabs, END_GAP_M)
            outer = occluded_rays(scene, rays_out, need_out, rays_in, np.zeros_like(need_in), owner)
            inner_only += int(((sure == 0) & ~outer).sum())
        # Targets of no wall (owner -1: every box counts).
        pts = np.column_stack(
            [rng.uniform(-0.2, 5.2, 200), rng.uniform(-0.2, 4.2, 200), rng.uniform(0, 2.6, 200)]
        )
        none = np.full(200, -1, dtype=np.int64)
        sure = sure_visibility(o, pts, none, scene.columns, scene.slabs, END_GAP_M, SURE_MARGIN_M)
        cast = cast_visible(o, pts, scene, none)
        assert np.array_equal(sure[sure >= 0] == 1, cast[sure >= 0])
    assert counts[1] > 1000 and counts[0] > 1000 and inner_only > 100
    assert counts[-1] < 0.1 * sum(counts.values())  # 4 % here, 0.1 % on the synthetic homes


def test_sure_answers_need_the_optical_centre_outside_every_box():
    walls = hand_walls(objects=[Box((2.0, 1.5, 0.0, 3.0, 2.5, 1.5), label=7, instance=20)])
    scene = build_obstacle_scene(walls)
    targets = _wall_targets(walls, 0)
    owner = np.zeros(len(targets), dtype=np.int64)
    top = walls.other_ijk[np.argmax(walls.other_ijk[:, 2])]  # a voxel of the table's top
    for o in (
        np.asarray(walls.origin) + (top + 0.5) * walls.voxel_size,
        np.asarray(walls.origin) + top * walls.voxel_size,
    ):
        sure = sure_visibility(o, targets, owner, scene.columns, scene.slabs, END_GAP_M, SURE_MARGIN_M)
        assert (sure == -1).all()
        assert np.array_equal(visible_cells(o, targets, scene, owner), cast_visible(o, targets, scene, owner))
