"""Queries: grid lookup on hand-built score grids, the user rule, PSO, and the query/warp commands."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from helpers.scored_room import CFG, write_run

from projscore.cli import cli
from projscore.errors import ProjscoreError
from projscore.projector import intersect_plane, pixel_rays
from projscore.query import best_pose_grid, best_pose_pso, line_of_sight, user_rule
from projscore.types import FREE, OCCUPIED, Grid2D, ReachMap, ScoreGrid


def flat_reach(
    shape=(40, 40), res=0.25, blocked_cols: slice | None = None, wall_rows: slice | None = None
) -> ReachMap:
    """A 10 x 10 m free map; ``blocked_cols`` unreachable, ``wall_rows`` occupied (and unreachable)."""
    occ = np.full(shape, FREE, np.int8)
    cost = np.ones(shape, np.float32)
    if blocked_cols is not None:
        cost[:, blocked_cols] = np.inf
    if wall_rows is not None:
        occ[wall_rows, :] = OCCUPIED
        cost[wall_rows, :] = np.inf
    return ReachMap(
        grid=Grid2D(np.zeros(2), res, shape),
        occupancy=occ,
        traversable=np.isfinite(cost),
        cost_m=cost,
        start_xy=np.array([1.0, 1.0]),
        floor_z=0.0,
        robot_radius_m=0.2,
    )


def hand_grid(points: dict[tuple[int, int, int], float], shape=(50, 50, 8), step=0.2) -> ScoreGrid:
    score = np.zeros(shape, np.float32)
    wall = np.full(shape, -1, np.int16)
    for (iy, ix, k), s in points.items():
        score[iy, ix, k] = s
        wall[iy, ix, k] = 3
    return ScoreGrid(np.zeros(2), step, 2 * np.pi * np.arange(shape[2]) / shape[2], score, wall)


def surfaces_for(grid: ScoreGrid) -> pd.DataFrame:
    rows = []
    for iy, ix, k in np.argwhere(grid.score > 0):
        x, y = ix * grid.step_m, iy * grid.step_m
        row = {"ix": ix, "iy": iy, "k": k, "x": x, "y": y, "yaw_rad": grid.yaw_rad[k], "wall_id": 3}
        for i in range(4):
            row.update({f"c{i}x": x + i, f"c{i}y": y, f"c{i}z": 1.0})
        row.update(
            area_m2=2.0, diagonal_m=2.3, distance_m=3.1, incidence_rad=0.0, score=grid.score[iy, ix, k]
        )
        rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------------ grid


def test_grid_picks_the_best_pose_inside_the_disc() -> None:
    # (iy, ix, k): point (ix * 0.2, iy * 0.2). Query at (2, 2), radius 1 m.
    grid = hand_grid({(10, 10, 0): 1.0, (10, 14, 3): 2.5, (10, 16, 1): 9.0, (14, 10, 5): 2.0})
    res = best_pose_grid(
        grid, surfaces_for(grid), (2.0, 2.0), 1.0, query_cfg=CFG.query, projector_cfg=CFG.projector
    )
    assert res.found and res.method == "grid"
    assert (res.x, res.y) == pytest.approx((2.8, 2.0)) and res.yaw_rad == pytest.approx(3 * np.pi / 4)
    assert res.score == pytest.approx(2.5) and res.wall_id == 3
    assert res.corners.shape == (4, 3) and res.corners[1, 0] == pytest.approx(3.8)
    assert res.diagonal_m == pytest.approx(2.3) and res.diagonal_in == pytest.approx(2.3 / 0.0254)
    # The 9.0 at 1.2 m is outside; a radius of 1.3 m takes it.
    assert best_pose_grid(
        grid, None, (2.0, 2.0), 1.3, query_cfg=CFG.query, projector_cfg=CFG.projector
    ).score == pytest.approx(9.0)
    assert (
        best_pose_grid(grid, None, (2.0, 2.0), 1.3, query_cfg=CFG.query, projector_cfg=CFG.projector).corners
        is None
    )


def test_grid_skips_unreachable_positions_and_reports_nothing_found() -> None:
    grid = hand_grid({(10, 10, 0): 1.0, (10, 14, 3): 2.5})
    reach = flat_reach(blocked_cols=slice(11, 40))  # x >= 2.75 m unreachable
    res = best_pose_grid(
        grid, None, (2.0, 2.0), 1.0, reach=reach, query_cfg=CFG.query, projector_cfg=CFG.projector
    )
    assert res.score == pytest.approx(1.0) and res.x == pytest.approx(2.0)
    none = best_pose_grid(grid, None, (8.0, 8.0), 1.0, query_cfg=CFG.query, projector_cfg=CFG.projector)
    assert not none.found and none.score == 0 and "no pose with a score > 0 within 1 m" in none.message
    with pytest.raises(ProjscoreError, match="radius"):
        best_pose_grid(grid, None, (2.0, 2.0), -1.0, query_cfg=CFG.query, projector_cfg=CFG.projector)


# ------------------------------------------------------------------ user rule


def test_user_rule_by_hand() -> None:
    # Robot at the origin projecting along +x (yaw 0); user at (0, 3): bearing 90 deg.
    ok, heading = user_rule(np.array(0.0), np.array(0.0), np.array(0.0), (0.0, 3.0), CFG.query, CFG.projector)
    assert bool(ok) and float(heading) == pytest.approx(math.pi / 2)  # free pan: face the user
    limited = dataclasses.replace(
        CFG, projector=dataclasses.replace(CFG.projector, pan_min_deg=-30, pan_max_deg=30)
    )
    ok, heading = user_rule(
        np.array(0.0), np.array(0.0), np.array(0.0), (0.0, 3.0), limited.query, limited.projector
    )
    assert not bool(ok) and float(heading) == pytest.approx(math.radians(30))  # 60 deg off > 45 half-FOV
    wide = dataclasses.replace(limited, query=dataclasses.replace(CFG.query, user_fov_deg=130))
    ok, _ = user_rule(np.array(0.0), np.array(0.0), np.array(0.0), (0.0, 3.0), wide.query, wide.projector)
    assert bool(ok)  # 60 deg <= 65 deg
    far, _ = user_rule(np.array(0.0), np.array(0.0), np.array(0.0), (0.0, 5.5), CFG.query, CFG.projector)
    near, _ = user_rule(np.array(0.0), np.array(0.0), np.array(0.0), (0.0, 0.3), CFG.query, CFG.projector)
    assert not bool(far) and not bool(near)


def test_line_of_sight_is_blocked_by_occupied_cells() -> None:
    reach = flat_reach(wall_rows=slice(20, 21))  # an occupied row at y in [5, 5.25)
    sight = line_of_sight(reach, np.array([2.0, 2.0, 2.0]), np.array([2.0, 6.0, 4.0]), (2.0, 8.0))
    assert list(sight) == [False, True, False]


def test_grid_with_user_takes_the_best_pose_that_keeps_the_user_in_view() -> None:
    # Best pose (9.0) at (2, 3); second (4.0) at (2, 6); user at (2, 8); an occupied row at y = 5.
    grid = hand_grid({(15, 10, 0): 9.0, (30, 10, 2): 4.0})
    reach = flat_reach(wall_rows=slice(20, 21))
    res = best_pose_grid(
        grid,
        None,
        (2.0, 4.5),
        2.0,
        reach=reach,
        user_xy=(2.0, 8.0),
        query_cfg=CFG.query,
        projector_cfg=CFG.projector,
    )
    assert res.score == pytest.approx(4.0) and res.y == pytest.approx(6.0)
    assert res.robot_heading_rad == pytest.approx(math.pi / 2) and res.user_distance_m == pytest.approx(2.0)
    assert best_pose_grid(
        grid, None, (2.0, 4.5), 2.0, reach=reach, query_cfg=CFG.query, projector_cfg=CFG.projector
    ).score == pytest.approx(9.0)


# ------------------------------------------------------------------ PSO


class BumpScorer:
    """Analytic score: a bump in position (peak at p_star) times a bump in yaw (peak at yaw_star)."""

    def __init__(self, p_star, yaw_star, reach: ReachMap | None = None) -> None:
        self.p_star, self.yaw_star, self.reach = np.asarray(p_star), yaw_star, reach
        self.calls: list[tuple[float, float, float]] = []

    def peak(self) -> float:
        return 5.0

    def score_pose(self, x: float, y: float, yaw: float):
        self.calls.append((x, y, yaw))
        d2 = float(np.sum((np.array([x, y]) - self.p_star) ** 2))
        dyaw = abs((yaw - self.yaw_star + math.pi) % (2 * math.pi) - math.pi)
        s = 5.0 * max(0.0, 1 - d2 / 4.0) * max(0.0, math.cos(dyaw)) ** 2
        return type("S", (), {"score": s, "corners": None, "wall_id": 0})()


def test_pso_finds_the_optimum_within_the_budget_and_is_deterministic() -> None:
    scorer = BumpScorer((3.0, 4.0), 2.0)
    res = best_pose_pso(scorer, (2.5, 3.0), 2.0, CFG.query, CFG.projector, seed=7, max_evaluations=1000)
    assert res.found and res.evaluations <= 1000 and len(scorer.calls) == res.evaluations
    assert res.score >= 0.99 * scorer.peak()
    assert all(math.hypot(x - 2.5, y - 3.0) <= 2.0 + 1e-9 for x, y, _ in scorer.calls)
    again = best_pose_pso(
        BumpScorer((3.0, 4.0), 2.0), (2.5, 3.0), 2.0, CFG.query, CFG.projector, seed=7, max_evaluations=1000
    )
    assert (again.x, again.y, again.yaw_rad, again.score) == (res.x, res.y, res.yaw_rad, res.score)
    small = best_pose_pso(
        BumpScorer((3.0, 4.0), 2.0), (2.5, 3.0), 2.0, CFG.query, CFG.projector, seed=7, max_evaluations=60
    )
    assert small.evaluations <= 60


def test_pso_never_scores_unreachable_positions() -> None:
    reach = flat_reach(blocked_cols=slice(12, 40))  # x >= 3.0 m unreachable; the peak lies beyond
    scorer = BumpScorer((3.5, 4.0), 0.0, reach=reach)
    res = best_pose_pso(scorer, (3.0, 4.0), 2.0, CFG.query, CFG.projector, seed=1, max_evaluations=400)
    assert res.found and all(x < 3.0 for x, _, _ in scorer.calls)
    # Best reachable: x just below 3.0, where the bump is 5 * (1 - 0.25 / 4) = 4.69.
    assert res.score >= 0.95 * 4.6875 and res.x < 3.0


def test_pso_with_user_only_scores_admissible_poses() -> None:
    reach = flat_reach(wall_rows=slice(20, 21))  # occupied row at y = 5
    scorer = BumpScorer((2.0, 3.5), 0.0, reach=reach)
    res = best_pose_pso(
        scorer, (2.0, 4.0), 3.0, CFG.query, CFG.projector, seed=3, user_xy=(2.0, 8.0), max_evaluations=500
    )
    # Positions below the occupied row cannot see the user: every call is above it.
    assert res.found and all(y >= 5.25 for _, y, _ in scorer.calls)
    assert res.robot_heading_rad == pytest.approx(math.atan2(8.0 - res.y, 2.0 - res.x))


# ------------------------------------------------------------------ on a scored room


def test_pso_reaches_the_grid_optimum_on_a_scored_room(scored_room) -> None:
    """The benchmark's criterion in small: >= 95 % of the grid optimum in (almost) every run."""
    _, reach, scorer, grid, surfaces = scored_room
    ratios = []
    for near, radius in (((2.5, 2.0), 1.5), ((1.2, 1.0), 3.0)):
        g = best_pose_grid(
            grid, surfaces, near, radius, reach=reach, query_cfg=CFG.query, projector_cfg=CFG.projector
        )
        assert g.found
        for seed in range(3):
            p = best_pose_pso(scorer, near, radius, CFG.query, CFG.projector, seed=seed, max_evaluations=1000)
            assert p.found and p.evaluations <= 1000
            ratios.append(p.score / g.score)
            # The PSO pose really scores what it says, and lies in the disc.
            assert scorer.score_pose(p.x, p.y, p.yaw_rad).score == pytest.approx(p.score)
            assert math.hypot(p.x - near[0], p.y - near[1]) <= radius + 1e-9
    ratios = np.array(ratios)
    assert np.sum(ratios >= 0.95) >= 5 and ratios.min() >= 0.85, ratios


def test_query_command_prints_the_grid_optimum(tmp_path: Path, scored_room) -> None:
    run = write_run(tmp_path, scored_room)
    _, reach, _, grid, surfaces = scored_room
    want = best_pose_grid(
        grid, surfaces, (2.5, 2.0), 2.0, reach=reach, query_cfg=CFG.query, projector_cfg=CFG.projector
    )
    out = CliRunner().invoke(
        cli,
        ["query", "--run", str(run), "--scene", "test/room", "--near", "2.5,2", "--radius", "2", "--json"],
    )
    assert out.exit_code == 0, out.output
    doc = json.loads(out.stdout)
    assert doc["score"] == pytest.approx(want.score) and doc["x_m"] == pytest.approx(want.x)
    assert doc["diagonal_in"] == pytest.approx(want.diagonal_m / 0.0254)
    text = CliRunner().invoke(
        cli, ["query", "--run", str(run), "--scene", "test/room", "--near", "2.5,2", "--radius", "2"]
    )
    assert text.exit_code == 0 and "bottom-left" in text.output and '"' in text.output
    bad = CliRunner().invoke(cli, ["query", "--run", str(run), "--scene", "test/nope", "--near", "2.5,2"])
    assert bad.exit_code == 1 and "scene folder not found" in bad.output


def test_warp_command_writes_a_warp_that_lands_on_the_rectangle(tmp_path: Path, scored_room) -> None:
    run = write_run(tmp_path, scored_room)
    out_dir = tmp_path / "warp"
    res = CliRunner().invoke(
        cli,
        [
            "warp",
            "--run",
            str(run),
            "--scene",
            "test/room",
            "--near",
            "2.5,2",
            "--radius",
            "2",
            "--out",
            str(out_dir),
        ],
    )
    assert res.exit_code == 0, res.output
    for name in ("warp.json", "warped.png", "preview.png", "robot.json", "robot.yaml"):
        assert (out_dir / name).is_file()
    doc = json.loads((out_dir / "warp.json").read_text())
    warped = cv2.imread(str(out_dir / "warped.png"), cv2.IMREAD_COLOR)
    assert warped.shape == (1080, 1920, 3)
    # Cast the rays of the lit projector pixels onto the wall plane: they fill the rectangle to 1 cm.
    lit = np.argwhere(warped.max(axis=2) > 0)[:, ::-1].astype(float)
    origin, dirs = pixel_rays(lit, np.array(doc["projector_to_map"]), np.array(doc["k_matrix"]))
    corners = np.array(doc["rect_corners_m"])
    normal = np.cross(corners[1] - corners[0], corners[3] - corners[0])
    pts, hit = intersect_plane(origin, dirs, corners[0], normal / np.linalg.norm(normal))
    assert hit.all()
    for c in corners:
        assert np.min(np.linalg.norm(pts - c, axis=1)) < 0.01
    robot = json.loads((out_dir / "robot.json").read_text())
    assert robot["goal"]["pose"]["x"] == pytest.approx(doc["base_pose"]["x_m"])
    assert robot["homography"] == doc["homography"]
    # A live-scored pose: the plan is made for the scorer's rectangle of that pose.
    pose_dir = tmp_path / "pose"
    ok = CliRunner().invoke(
        cli,
        ["warp", "--run", str(run), "--scene", "test/room", "--pose", "3.5,2,180", "--out", str(pose_dir)],
    )
    assert ok.exit_code == 0, ok.output
    doc = json.loads((pose_dir / "warp.json").read_text())
    want = scored_room[2].score_pose(3.5, 2.0, math.pi)
    np.testing.assert_allclose(doc["surface_corners_m"], want.corners, atol=1e-5)  # walls.json: 1 um
    assert doc["rect_scale"] >= 0.9 and doc["score"] == pytest.approx(want.score)
    # Outside the room: score 0, a one-line error, no traceback.
    bad = CliRunner().invoke(
        cli, ["warp", "--run", str(run), "--scene", "test/room", "--pose", "20,20,0", "--out", str(out_dir)]
    )
    assert bad.exit_code == 1 and "lights no surface" in bad.output and "Traceback" not in bad.output
