"""Live scene: after any sequence of map updates the scores equal a full recompute on the final map, bit for bit.

The room is small and the grid coarse (0.3 m, 12 yaws) so that each example scores in well under a second.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rooms import Box, box_room

from projscore.config import Config
from projscore.live.changes import CellChanges, apply_changes, box_shell, diff_maps
from projscore.live.raycast import rays_through_boxes, updated_scene, visible_many
from projscore.live.scene import LiveScene, recompute
from projscore.ndt import build_voxel_map
from projscore.reach import build_reach
from projscore.score import PoseScorer
from projscore.types import NYU40_WALL
from projscore.visibility import build_obstacle_scene, visible_cells
from projscore.walls import extract_walls

ALPHA = 0.3
ROOM = (4.5, 3.6, 2.4)


def small_config() -> Config:
    cfg = Config()
    return dataclasses.replace(cfg, score=dataclasses.replace(cfg.score, step_m=0.3, angles=12))


_BASE: dict = {}


def base_map():
    """A furnished 4.5 x 3.6 m room (a cabinet against a wall, a shelf), at 0.1 m voxels."""
    if "map" not in _BASE:
        objects = [Box((1.5, 3.1, 0.0, 2.7, 3.6, 0.9), 3, 10), Box((0.0, 0.4, 0.0, 0.35, 1.4, 1.9), 10, 11)]
        _BASE["map"] = build_voxel_map(box_room(size=ROOM, spacing=0.03, objects=objects), Config().ndt)
    return _BASE["map"]


EXACT_METHODS = ("paper", "whole-walls")
"""Scoring methods every exactness test runs for (Algorithm 1, and a wall model extracted at every update)."""


def assert_same_as_recompute(live: LiveScene) -> None:
    cfg = live.config
    grid, table = recompute(live.vmap, cfg, ALPHA, live.method)
    got = live.score_grid()
    assert np.array_equal(got.origin_xy, grid.origin_xy) and got.score.shape == grid.score.shape
    assert np.array_equal(got.score, grid.score), int((got.score != grid.score).sum())
    assert np.array_equal(got.wall_id, grid.wall_id)
    assert live.surfaces().equals(table)
    walls = live.method.extract(live.vmap, cfg, ALPHA)
    assert len(walls.walls) == len(live.walls.walls)
    assert np.array_equal(walls.other_ijk, live.walls.other_ijk)
    reach = build_reach(live.vmap, cfg.reach)
    assert np.array_equal(reach.cost_m, live.reach.cost_m)


def moved(change: CellChanges, d_ijk: tuple[int, int, int]) -> CellChanges:
    """The cells of ``change`` moved by ``d_ijk`` voxels (the old cells removed)."""
    shift = np.asarray(d_ijk, dtype=np.int32)
    return CellChanges(
        change.set_ijk + shift, change.set_mean + shift * 0.1, change.set_cov, change.set_count,
        change.set_semantic, change.set_instance, removed_ijk=change.set_ijk,
    )  # fmt: skip


# ---------------------------------------------------------------- the cell-change record


def test_diff_then_apply_gives_the_new_map() -> None:
    a = base_map()
    b = apply_changes(a, box_shell(a.origin, a.voxel_size, (2.0, 1.0, 0.0), (2.6, 1.6, 0.8), 5, 40))
    drop = np.zeros(len(b), dtype=bool)
    drop[::97] = True
    b = dataclasses.replace(
        b, **{f: getattr(b, f)[~drop] for f in ("ijk", "mean", "cov", "count", "semantic", "instance")}
    )
    change = diff_maps(a, b)
    c = apply_changes(a, change)
    for name in ("ijk", "mean", "cov", "count", "semantic", "instance"):
        assert np.array_equal(getattr(c, name), getattr(b, name)), name
    assert c.floor_z == b.floor_z
    assert change.n_cells == len(change.set_ijk) + len(change.removed_ijk) > 0
    assert diff_maps(b, b).n_cells == 0


def test_box_shell_cells() -> None:
    ch = box_shell(np.zeros(3), 0.1, (1.0, 1.0, 0.0), (2.0, 1.5, 1.0), 3)
    # 10 x 5 x 10 voxels; the shell leaves out the 8 x 3 x 9 inside (the bottom layer is open).
    assert len(ch.set_ijk) == 10 * 5 * 10 - 8 * 3 * 9
    assert ch.set_ijk[:, 2].max() == 9 and ch.set_ijk[:, 0].min() == 10


# ---------------------------------------------------------------- the geometry of the dependency


def test_rays_through_boxes_holds_every_segment_through_a_box() -> None:
    cfg = small_config()
    vmap = base_map()
    walls = extract_walls(vmap, cfg.walls, ALPHA, cfg.seed)
    reach = build_reach(vmap, cfg.reach)
    sc = PoseScorer(walls, reach, cfg.score, cfg.projector)
    boxes = box_shell(vmap.origin, 0.1, (2.0, 1.2, 0.1), (2.8, 2.0, 1.0), 3).set_ijk
    rng = np.random.default_rng(3)
    xy = np.column_stack([rng.uniform(0.3, 4.2, 15), rng.uniform(0.3, 3.3, 15)])
    p, j, w = rays_through_boxes(xy, sc.optical_z, sc.cells, sc.cell_reach_m, boxes, vmap.origin, 0.1)
    got = set(zip(p.tolist(), j.tolist()))
    lo = vmap.origin + boxes * 0.1 - 1e-4
    hi = vmap.origin + (boxes + 1) * 0.1 + 1e-4
    cells, want = sc.cells, set()
    for q, (x, y) in enumerate(xy):
        o = np.array([x, y, sc.optical_z])
        for i in range(len(sc.grids)):
            p0x, p0y, _, _, nx, ny = cells.line[i]
            if (x - p0x) * nx + (y - p0y) * ny <= -1e-9:
                continue
            jj = np.arange(cells.grid_off[i], cells.grid_off[i + 1])
            jj = jj[cells.thin[jj]]
            t = np.column_stack([cells.cell_xy[jj], cells.cell_z[jj]])
            near = ((t - o) ** 2).sum(1) <= (sc.cell_reach_m[i] + 1e-6) ** 2
            jj, d = jj[near], t[near] - o
            with np.errstate(divide="ignore", invalid="ignore"):
                ta, tb = (lo[None] - o) / d[:, None], (hi[None] - o) / d[:, None]
            t_in = np.nanmax(np.minimum(ta, tb), axis=2)
            t_out = np.nanmin(np.maximum(ta, tb), axis=2)
            hit = (np.maximum(t_in, 0.0) <= np.minimum(t_out, 1.0)).any(axis=1)
            want |= {(q, int(v)) for v in jj[hit]}
    assert len(want) > 100
    assert want <= got  # every segment through a changed voxel is listed ...
    assert len(got) <= 1.2 * len(want)  # ... and few others (block boxes of a box's shell are nearly full)


def test_updated_scene_rays_equal_a_fresh_scene() -> None:
    cfg = small_config()
    vmap = base_map()
    walls = extract_walls(vmap, cfg.walls, ALPHA, cfg.seed)
    change = box_shell(vmap.origin, 0.1, (0.0, 2.0, 0.5), (0.5, 2.6, 1.6), 10)  # against wall x = 0
    new_map = apply_changes(vmap, change)
    new_walls = extract_walls(new_map, cfg.walls, ALPHA, cfg.seed)
    reach_m = 10.0
    old = build_obstacle_scene(walls, reach_m=reach_m)
    fresh = build_obstacle_scene(new_walls, reach_m=reach_m)
    live, rebuilt = updated_scene(old, new_walls, change.set_ijk, reach_m)
    assert rebuilt.size >= 1
    sc = PoseScorer(new_walls, build_reach(new_map, cfg.reach), cfg.score, cfg.projector)
    rng = np.random.default_rng(5)
    origins = np.column_stack(
        [rng.uniform(0.6, 4.0, 30), rng.uniform(0.6, 3.0, 30), np.full(30, sc.optical_z)]
    )
    blocked_somewhere = 0
    for o in origins:
        cand = sc.candidate_walls(o[0], o[1])
        idx, targets, owner = sc.candidate_cells(o[0], o[1], cand)
        a = visible_cells(o, targets, fresh, owner)
        b = visible_many(o[None], np.zeros(len(targets), np.int64), targets, owner, live)
        assert np.array_equal(a, b)
        blocked_somewhere += int((~a).sum())
    assert blocked_somewhere > 0


# ---------------------------------------------------------------- exactness


@pytest.mark.parametrize("method", EXACT_METHODS)
def test_add_move_remove_a_box_equals_recompute(method) -> None:
    vmap = base_map()
    live = LiveScene(vmap, small_config(), ALPHA, method=method)
    box = box_shell(vmap.origin, 0.1, (1.9, 1.2, 0.0), (2.9, 2.2, 1.0), 3, 50)
    report = live.update(box)
    assert not report.full_rescore and report.rays_tested > 0 and report.obstacle_cells == len(box.set_ijk)
    assert report.walls_changed == ()  # a box in the middle of the room changes no wall
    # Algorithm 1: its bottom cells replace floor cells, but no wall's orientation can flip
    assert report.walls_extracted == (method != "paper")
    assert 0 < report.positions_changed < report.positions
    assert_same_as_recompute(live)
    live.update(moved(box, (-6, 3, 0)))
    assert_same_as_recompute(live)
    live.update(CellChanges.removal(moved(box, (-6, 3, 0)).set_ijk))
    assert_same_as_recompute(live)


@pytest.mark.parametrize("method", EXACT_METHODS)
def test_relabel_and_a_wall_piece_equal_recompute(method) -> None:
    vmap = base_map()
    live = LiveScene(vmap, small_config(), ALPHA, method=method)
    shelf = np.flatnonzero(vmap.instance == 11)
    relabel = CellChanges(
        vmap.ijk[shelf], vmap.mean[shelf], vmap.cov[shelf], vmap.count[shelf],
        np.full(len(shelf), 6, np.uint16), vmap.instance[shelf], np.zeros((0, 3), np.int32),
    )  # fmt: skip
    report = live.update(relabel)  # shelf -> sofa: not a cell Algorithm 1 reads, no obstacle changes
    assert report.walls_extracted == (method != "paper") and report.obstacle_cells == 0
    assert report.walls_changed == () and not report.full_rescore
    assert_same_as_recompute(live)
    piece = box_shell(vmap.origin, 0.1, (3.0, 0.0, 0.0), (3.1, 1.2, 2.4), NYU40_WALL, 60)
    report = live.update(piece)
    assert report.walls_extracted
    assert_same_as_recompute(live)


def _edit(draw, vmap, placed: list[CellChanges]) -> CellChanges:
    kind = draw(st.sampled_from(["add", "add", "move", "remove", "wall", "relabel"]))
    if kind in ("move", "remove") and not placed:
        kind = "add"
    if kind == "add":
        x = draw(st.floats(0.0, ROOM[0] - 0.3))
        y = draw(st.floats(0.0, ROOM[1] - 0.3))
        sx, sy = draw(st.floats(0.2, 1.2)), draw(st.floats(0.2, 1.2))
        h = draw(st.floats(0.3, 1.8))
        label = draw(st.sampled_from([3, 5, 7, 39]))
        ch = box_shell(
            vmap.origin, 0.1, (x, y, 0.0), (min(x + sx, ROOM[0]), min(y + sy, ROOM[1]), h), label, 70
        )
        placed.append(ch)
        return ch
    if kind == "move":
        ch = placed.pop(draw(st.integers(0, len(placed) - 1)))
        out = moved(ch, (draw(st.integers(-5, 5)), draw(st.integers(-5, 5)), 0))
        placed.append(CellChanges.cells(out.set_ijk, out.set_mean, out.set_semantic, 70, count=10))
        return out
    if kind == "remove":
        return CellChanges.removal(placed.pop(draw(st.integers(0, len(placed) - 1))).set_ijk)
    if kind == "wall":
        x = draw(st.floats(0.5, ROOM[0] - 0.5))
        length = draw(st.floats(0.6, 1.6))
        return box_shell(vmap.origin, 0.1, (x, 0.0, 0.0), (x + 0.1, length, ROOM[2]), NYU40_WALL, 80)
    # relabel: some cells of the map (furniture, floor or wall) get another label
    rows = np.flatnonzero(vmap.semantic == draw(st.sampled_from([3, 10, 2, 1])))
    pick = rows[draw(st.integers(0, max(0, len(rows) - 40))) :][:40]
    return CellChanges(
        vmap.ijk[pick], vmap.mean[pick], vmap.cov[pick], vmap.count[pick],
        np.full(len(pick), draw(st.sampled_from([5, 39, 1])), np.uint16), vmap.instance[pick],
        np.zeros((0, 3), np.int32),
    )  # fmt: skip


@st.composite
def edit_sequences(draw):
    vmap = base_map()
    placed: list[CellChanges] = []
    n = draw(st.integers(1, 3))
    return [_edit(draw, vmap, placed) for _ in range(n)]


@settings(
    max_examples=int(os.environ.get("PROJSCORE_LIVE_EXAMPLES", "6")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(edit_sequences(), st.sampled_from(EXACT_METHODS))
def test_random_edit_sequences_equal_recompute(edits, method) -> None:
    live = LiveScene(base_map(), small_config(), ALPHA, method=method)
    for change in edits:  # (a relabel drawn on the base map writes its cells back if an edit removed them)
        live.update(change)
    assert_same_as_recompute(live)


def test_query_grid_answers_from_the_live_grid() -> None:
    vmap = base_map()
    live = LiveScene(vmap, small_config(), ALPHA)
    res = live.query((2.2, 1.8), 1.5)
    grid = live.score_grid()
    xs, ys = grid.positions()
    inside = np.hypot(xs - 2.2, ys - 1.8) <= 1.5 + 1e-9
    assert res.found and res.score == pytest.approx(float(grid.score[inside].max()))
    assert res.corners is not None and res.wall_id >= 0


def test_plan_kept_only_when_a_fresh_build_is_the_same() -> None:
    from projscore.live.raycast import plan_may_change
    from projscore.visibility import build_plan_occluders

    cfg = small_config()
    vmap = base_map()
    walls = extract_walls(vmap, cfg.walls, ALPHA, cfg.seed)
    z = float(vmap.floor_z) + cfg.projector.height_m
    plan = build_plan_occluders(walls, z)
    for top, expect_change in ((0.9, False), (1.6, True)):
        change = box_shell(vmap.origin, 0.1, (2.0, 1.2, 0.0), (2.6, 1.8, top), 3)
        new_map = apply_changes(vmap, change)
        new_walls = dataclasses.replace(
            walls, other_ijk=extract_walls(new_map, cfg.walls, ALPHA, cfg.seed).other_ijk
        )
        fresh = build_plan_occluders(new_walls, z)
        may = plan_may_change(plan, new_walls, change.set_ijk)
        assert may == expect_change
        same = np.array_equal(fresh.lo_z, plan.lo_z) and np.array_equal(fresh.hi_z, plan.hi_z)
        assert same != may


@pytest.mark.parametrize("method", EXACT_METHODS)
def test_a_barrier_shrinks_the_grid_then_grows_it_back(method) -> None:
    """A low barrier across the room cuts off its end: the reachable box and the grid shrink, then grow back."""
    vmap = base_map()
    live = LiveScene(vmap, small_config(), ALPHA, method=method)
    before = live.shape
    barrier = box_shell(vmap.origin, 0.1, (1.0, 0.0, 0.0), (1.2, ROOM[1], 1.0), 39, 90)
    report = live.update(barrier)
    assert live.shape != before and report.positions == live.shape[0] * live.shape[1]
    assert_same_as_recompute(live)
    live.update(CellChanges.removal(barrier.set_ijk))
    assert live.shape == before
    assert_same_as_recompute(live)


def test_walls_that_only_move_in_the_order_keep_their_results() -> None:
    """A new wall piece sorts before a kept wall: the kept wall's id shifts, yet the update stays incremental."""
    vmap = base_map()
    live = LiveScene(vmap, small_config(), ALPHA, method="whole-walls")
    before = [w.thin_ijk.tobytes() for w in live.walls.walls]
    piece = box_shell(vmap.origin, 0.1, (3.0, 0.0, 0.0), (3.1, 1.2, 2.4), NYU40_WALL, 60)
    report = live.update(piece)
    after = [w.thin_ijk.tobytes() for w in live.walls.walls]
    shifted = [i for i, b in enumerate(before) if b in after and after.index(b) != i]
    assert shifted, "the test needs a kept wall whose id shifts"
    assert len(after) == len(before) + 1 and not report.full_rescore
    assert all(after.index(before[i]) not in report.walls_changed for i in shifted)
    assert report.positions_changed < report.positions
    assert_same_as_recompute(live)
