"""Occupancy, start pose and geodesic reachability; the map_server export; the reach stage."""

from __future__ import annotations

import dataclasses
import heapq

import numpy as np
import pytest
import yaml
from rooms import Box, box_room

from projscore.config import Config, ReachConfig
from projscore.errors import SceneError
from projscore.io.maps import save_voxel_map
from projscore.io.reach import (
    PGM_FREE,
    PGM_OCCUPIED,
    PGM_UNKNOWN,
    load_reach,
    read_pgm,
    save_reach,
    write_map_server,
)
from projscore.ndt import build_voxel_map
from projscore.pipeline.graph import run_pipeline
from projscore.pipeline.stages import find_scene_tasks
from projscore.pipeline.stages import reach as reach_stage
from projscore.reach import build_reach
from projscore.score import reachable_positions
from projscore.types import (
    FREE,
    NYU40_FLOOR,
    NYU40_WALL,
    OCCUPIED,
    UNKNOWN,
    Grid2D,
    LabelledPoints,
    ReachMap,
    ScoreGrid,
)

CFG = ReachConfig()  # 0.1 m cells, robot radius 0.25 m


def two_rooms(door_lo: float, door_hi: float):
    """Room A [0, 6] x [0, 4] and room B [6.2, 9.2] x [0, 4]; a 0.2 m wall at x = 6 with a door in y."""
    divider = [
        Box((6.0, 0.0, 0.0, 6.2, door_lo, 2.6), NYU40_WALL, 7),
        Box((6.0, door_hi, 0.0, 6.2, 4.0, 2.6), NYU40_WALL, 8),
        Box((6.0, door_lo, 2.1, 6.2, door_hi, 2.6), NYU40_WALL, 9),
    ]
    return build_voxel_map(box_room(size=(9.2, 4.0, 2.6), objects=divider, scene_id="two_rooms"))


def slow_dijkstra(trav: np.ndarray, start: tuple[int, int], res: float) -> np.ndarray:
    """Reference: textbook heap Dijkstra on the 8-connected grid, no corner cutting."""
    h, w = trav.shape
    dist = np.full((h, w), np.inf)
    dist[start] = 0.0
    heap = [(0.0, start)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if d > dist[r, c]:
            continue
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                rr, cc = r + dr, c + dc
                if (dr, dc) == (0, 0) or not (0 <= rr < h and 0 <= cc < w) or not trav[rr, cc]:
                    continue
                if dr and dc and not (trav[r + dr, c] and trav[r, c + dc]):
                    continue
                nd = d + res * (np.sqrt(2.0) if dr and dc else 1.0)
                if nd < dist[rr, cc]:
                    dist[rr, cc] = nd
                    heapq.heappush(heap, (nd, (rr, cc)))
    return dist


def cost_at(reach, x: float, y: float) -> float:
    r, c = reach.grid.to_cell(np.array([x, y]))
    return float(reach.cost_m[r, c])


def test_wide_door_geodesic_matches_hand_computed_length():
    reach = build_reach(two_rooms(1.4, 2.6), CFG)
    sx, sy = reach.start_xy
    # Floor centroid: (24 m^2 * 3 + 12 m^2 * 7.7 + door) / 36 m^2 ~ 4.57, 2.0: inside room A.
    assert abs(sx - 4.57) < 0.1 and abs(sy - 2.0) < 0.1
    # Straight along the start row through the door (traversable door rows: y 1.65 .. 2.35).
    tx = 8.05
    assert cost_at(reach, tx, sy) == pytest.approx(tx - sx, abs=CFG.resolution_m)
    assert cost_at(reach, tx, sy) == pytest.approx(tx - sx, abs=1e-4)  # exact on a straight row
    # Bent: through the door, then diagonally down to y = 0.65: the octile length (dx - dy) + sqrt(2) dy.
    dx, dy = 8.05 - sx, sy - 0.65
    octile = (dx - dy) + np.sqrt(2.0) * dy
    assert cost_at(reach, 8.05, 0.65) == pytest.approx(octile, abs=1e-4)
    # Everything agrees with a slow textbook Dijkstra.
    start = tuple(int(v) for v in reach.grid.to_cell(reach.start_xy))
    ref = slow_dijkstra(reach.traversable, start, CFG.resolution_m)
    np.testing.assert_allclose(reach.cost_m, ref, rtol=1e-6, atol=1e-5)


def test_narrow_door_leaves_second_room_unreachable():
    reach = build_reach(two_rooms(1.8, 2.2), CFG)  # 0.4 m door < 0.5 m robot diameter
    assert reach.start_xy[0] < 6.0
    xs, _ = reach.grid.cell_centers()
    room_b = (xs > 6.3) & reach.traversable
    assert room_b.sum() > 100  # room B is free and traversable ...
    assert not np.isfinite(reach.cost_m[room_b]).any()  # ... but not reachable
    assert np.isfinite(reach.cost_m[(xs < 5.5) & reach.traversable]).all()


def test_occupancy_slice_inflation_and_start():
    table = Box((1.0, 1.0, 0.7, 2.0, 2.0, 0.75), 7, 10)  # table top in the slice
    lamp = Box((3.5, 3.0, 1.7, 3.7, 3.2, 2.0), 35, 11)  # above the slice
    rug = Box((3.0, 0.5, 0.0, 4.0, 1.5, 0.04), 20, 12)  # below the slice
    vmap = build_voxel_map(box_room(objects=[table, lamp, rug]))
    reach = build_reach(vmap, CFG)
    occ = reach.occupancy

    def at(x, y):
        r, c = reach.grid.to_cell(np.array([x, y]))
        return occ[r, c]

    assert at(1.5, 1.5) == OCCUPIED and at(3.6, 3.1) == FREE
    assert at(3.5, 1.0) == FREE  # the rug is below the slice: observed ground, not an obstacle
    assert at(-0.05, 2.0) == UNKNOWN and at(0.05, 2.0) == OCCUPIED  # outside the room / the wall
    assert np.allclose(
        reach.grid.origin_xy / CFG.resolution_m, np.round(reach.grid.origin_xy / CFG.resolution_m)
    )
    # Traversable cells keep the robot radius from every non-free cell (centre to cell edge).
    xs, ys = reach.grid.cell_centers()
    blocked = occ != FREE
    bx, by = xs[blocked], ys[blocked]
    for x, y in zip(xs[reach.traversable][::37], ys[reach.traversable][::37]):
        assert np.min(np.hypot(bx - x, by - y)) - 0.05 >= CFG.robot_radius_m - 1e-9
    # Start: the traversable cell nearest to the floor centroid (brute force).
    fxy = vmap.mean[vmap.semantic == NYU40_FLOOR, :2].mean(axis=0)
    tx, ty = xs[reach.traversable], ys[reach.traversable]
    k = np.argmin(np.hypot(tx - fxy[0], ty - fxy[1]))
    assert np.hypot(tx[k] - fxy[0], ty[k] - fxy[1]) == pytest.approx(
        np.hypot(*(reach.start_xy - fxy)), abs=1e-9
    )
    assert cost_at(reach, *reach.start_xy) == 0.0


def test_map_server_pair(tmp_path):
    reach = build_reach(two_rooms(1.4, 2.6), CFG)
    pgm, yml = write_map_server(tmp_path / "occupancy", reach)
    img = read_pgm(pgm)
    h, w = reach.occupancy.shape
    assert img.shape == (h, w)
    meta = yaml.safe_load(yml.read_text())
    assert meta["image"] == "occupancy.pgm" and meta["negate"] == 0
    assert meta["resolution"] == pytest.approx(0.1)
    assert meta["occupied_thresh"] == 0.65 and meta["free_thresh"] == 0.196
    # map_server: pixel (row i from the top, col j) is world cell x = x0 + j*res, y = y0 + (h-1-i)*res.
    x0, y0, yaw = meta["origin"]
    assert (x0, y0, yaw) == pytest.approx((*reach.grid.origin_xy, 0.0))
    for (x, y), want in (
        ((6.1, 0.5), PGM_OCCUPIED),
        ((3.0, 2.0), PGM_FREE),
        ((x0 + 0.05, y0 + 0.05), PGM_UNKNOWN),
    ):
        j, i = int((x - x0) / 0.1), h - 1 - int((y - y0) / 0.1)
        assert img[i, j] == want
    # map_server's trinary interpretation gives back the occupancy grid.
    p = (255 - img.astype(float)) / 255.0
    back = np.where(p > 0.65, OCCUPIED, np.where(p < 0.196, FREE, UNKNOWN))[::-1]
    np.testing.assert_array_equal(back, reach.occupancy)


def test_reach_npz_round_trip(tmp_path):
    reach = build_reach(two_rooms(1.8, 2.2), CFG)
    save_reach(tmp_path / "reach.npz", reach, "abc")
    back = load_reach(tmp_path / "reach.npz")
    np.testing.assert_array_equal(back.cost_m, reach.cost_m)
    np.testing.assert_array_equal(back.occupancy, reach.occupancy)
    np.testing.assert_array_equal(back.traversable, reach.traversable)
    assert back.grid.shape == reach.grid.shape and np.allclose(back.start_xy, reach.start_xy)
    save_reach(tmp_path / "again.npz", reach, "abc")
    assert (tmp_path / "reach.npz").read_bytes() == (tmp_path / "again.npz").read_bytes()


def test_no_floor_and_no_free_cell_are_scene_errors():
    room = box_room(scene_id="nofloor")
    keep = room.semantic != NYU40_FLOOR
    bare = LabelledPoints(room.xyz[keep], room.semantic[keep], room.instance[keep], "nofloor", "test")
    with pytest.raises(SceneError, match="nofloor: no floor"):
        build_reach(build_voxel_map(bare), CFG)
    slot = build_voxel_map(box_room(size=(3.0, 0.4, 2.6), scene_id="slot"))  # narrower than the robot
    with pytest.raises(SceneError, match="slot: no free cell with 0.25 m clearance"):
        build_reach(slot, CFG)
    clutter = box_room(size=(2.0, 2.0, 2.6), objects=[Box((0, 0, 0.05, 2, 2, 1.0), 39, 9)], scene_id="full")
    with pytest.raises(SceneError, match="full: no free floor cell"):
        build_reach(build_voxel_map(clutter), CFG)


def test_reach_stage_batch_goes_on(tmp_path):
    run = tmp_path / "run"
    room = box_room()
    keep = room.semantic != NYU40_FLOOR
    bare = LabelledPoints(room.xyz[keep], room.semantic[keep], room.instance[keep], "bare", "test")
    save_voxel_map(run / "scannet" / "bare" / "map.npz", build_voxel_map(bare))
    save_voxel_map(run / "scannet" / "room" / "map.npz", build_voxel_map(room))
    report = run_pipeline(["reach"], find_scene_tasks(run), Config(), progress=False)[-1]
    assert list(report.failed) == ["scannet/bare"] and "no floor" in report.failed["scannet/bare"]
    assert report.done["scannet/room"]["reachable_m2"] > 10
    for f in reach_stage.STAGE.output_files():
        assert (run / "scannet" / "room" / f).is_file()


def test_start_avoids_a_closed_pocket_at_the_floor_centroid():
    # A closed ring of cabinets around the room centre: the paper's literal rule starts inside it.
    ring = [
        Box((2.0, 1.5, 0.0, 3.0, 1.6, 1.0), 3, 20),
        Box((2.0, 2.4, 0.0, 3.0, 2.5, 1.0), 3, 21),
        Box((2.0, 1.5, 0.0, 2.1, 2.5, 1.0), 3, 22),
        Box((2.9, 1.5, 0.0, 3.0, 2.5, 1.0), 3, 23),
    ]
    pocket = dataclasses.replace(CFG, robot_radius_m=0.1)
    vmap = build_voxel_map(box_room(objects=ring))
    literal = build_reach(vmap, dataclasses.replace(pocket, start_in_largest_region=False))
    default = build_reach(vmap, pocket)
    assert 2.1 < literal.start_xy[0] < 2.9 and 1.6 < literal.start_xy[1] < 2.4
    assert np.isfinite(literal.cost_m).sum() <= 64  # at most the 0.8 x 0.8 m inside of the ring
    assert not (2.0 < default.start_xy[0] < 3.0 and 1.5 < default.start_xy[1] < 2.5)
    assert np.isfinite(default.cost_m).sum() > 1000


def test_reachable_at_is_the_one_reachability_test() -> None:
    """Cells [row 1, cols 1-2] of a 3 x 4 grid (0.5 m cells from (-1, 2)) are reachable; a point belongs
    to the cell whose lower-left corner is at or below it, outside the grid nothing is reachable."""
    grid = Grid2D(np.array([-1.0, 2.0]), 0.5, (3, 4))
    cost = np.full((3, 4), np.inf, np.float32)
    cost[1, 1:3] = [0.0, 0.5]
    reach = ReachMap(
        grid, np.zeros((3, 4), np.int8), np.isfinite(cost), cost, np.array([-0.25, 2.75]), 0.0, 0.2
    )
    x = np.array([-0.5, -0.25, 0.49, 0.5, -0.51, 0.0, -0.3, -5.0, 1.2])
    y = np.array([2.5, 2.75, 2.99, 2.75, 2.75, 2.49, 3.0, 2.75, 2.75])
    want = np.array([True, True, True, False, False, False, False, False, False])
    np.testing.assert_array_equal(reach.reachable_at(x, y), want)
    np.testing.assert_array_equal(reach.reachable_at(x.reshape(3, 3), y.reshape(3, 3)), want.reshape(3, 3))
    assert [reach.reachable_point(a, b) for a, b in zip(x, y)] == want.tolist()
    grid_positions = ScoreGrid(np.array([-0.5, 2.5]), 0.5, np.zeros(1), np.zeros((2, 3, 1), np.float32))
    np.testing.assert_array_equal(
        reachable_positions(grid_positions, reach), [[True, True, False], [False] * 3]
    )
