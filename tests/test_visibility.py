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
    build_obstacle_scene,
    inner_parts_to_cast,
    segment_rays,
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
            got = visible_cells(o, targets, scene, owner)
            assert np.array_equal(got, visible_cells(o, targets, every, owner))
            hidden += int((~got).sum())
            _ro, _no, rays_in, need_in = segment_rays(o, targets, owner, scene.slabs, END_GAP_M)
            blocked = np.zeros(len(targets), bool)
            cast += inner_parts_to_cast(rays_in, need_in, blocked, owner, scene.footprints)[0].size
            cast_all += inner_parts_to_cast(rays_in, need_in, blocked, owner, None)[0].size
    assert hidden > 0 and cast_all > 0
    assert cast < cast_all
