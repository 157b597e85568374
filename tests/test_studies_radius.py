"""Search-radius and driven-distance studies on tiny hand-built grids with hand-worked answers."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from projscore.config import StudyConfig
from projscore.studies.distance import distance_table, first_radius_reaching
from projscore.studies.search_radius import (
    RadiusScene,
    dataset_selections,
    radii_m,
    radius_scene,
    sample_starts,
    select_poses,
    success_table,
)
from projscore.types import Grid2D, ReachMap, ScoreGrid

RES = 0.2


def make_reach(traversable: np.ndarray, reachable: np.ndarray | None = None) -> ReachMap:
    """Reach grid whose cell centres are (0, 0) + index * RES (origin = -RES/2)."""
    trav = np.asarray(traversable, bool)
    reachable = trav if reachable is None else np.asarray(reachable, bool)
    cost = np.where(reachable, 0.0, np.inf).astype(np.float32)
    return ReachMap(
        grid=Grid2D(origin_xy=np.array([-RES / 2, -RES / 2]), resolution=RES, shape=trav.shape),
        occupancy=np.where(trav, 0, 100).astype(np.int8),
        traversable=trav,
        cost_m=cost,
        start_xy=np.zeros(2),
        floor_z=0.0,
        robot_radius_m=0.25,
    )


def make_scene(shape: tuple[int, int], poses: dict[tuple[int, int, int], tuple[float, float]], reach, k=2):
    """Score grid of points (0, 0) + index * RES with the given {(iy, ix, k): (score, diagonal_m)}."""
    score = np.zeros((*shape, k), np.float32)
    rows = []
    for (iy, ix, kk), (s, d) in poses.items():
        score[iy, ix, kk] = s
        rows.append({"ix": ix, "iy": iy, "k": kk, "score": s, "diagonal_m": d})
    grid = ScoreGrid(
        origin_xy=np.zeros(2),
        step_m=RES,
        yaw_rad=np.linspace(0, 2 * np.pi, k, endpoint=False),
        score=score,
        wall_id=np.where(score > 0, 0, -1).astype(np.int16),
    )
    return radius_scene("s", grid, pd.DataFrame(rows), reach)


def corridor_scene(n: int = 11) -> RadiusScene:
    # Good pose at x = 1.6 (score 5, diagonal 1.0 m); a weak one at x = 0.2 (score 1, diagonal 0.5 m).
    reach = make_reach(np.ones((1, n), bool))
    return make_scene((1, n), {(0, 8, 1): (5.0, 1.0), (0, 1, 0): (1.0, 0.5), (0, 8, 0): (2.0, 0.3)}, reach)


def test_radii_are_inclusive_and_exact():
    r = radii_m(StudyConfig())
    assert r.size == 50 and r[0] == 0.2 and r[-1] == 10.0 and r[7] == 1.6


def test_corridor_success_switches_at_the_good_pose_distance():
    scene = corridor_scene()
    starts = np.array([[0, 0, 0]])  # at x = 0
    radii = np.round(np.arange(1, 16) * 0.2, 9)
    sel = select_poses([scene], starts, radii, 0.767)
    sel.insert(0, "dataset", "d")
    succ = success_table(sel)
    for metric in ("euclidean", "geodesic"):
        s = succ[succ.metric == metric].set_index("radius_m")["success_pct"]
        assert (s[s.index < 1.6 - 1e-9] == 0.0).all()
        assert (s[s.index >= 1.6 - 1e-9] == 100.0).all()
        d = distance_table(sel)
        d = d[d.metric == metric].set_index("radius_m")["mean_distance_m"]
        # Below 1.6 m the weak pose at 0.2 m is the best within reach; from 1.6 m the good one.
        np.testing.assert_allclose(d[d.index < 1.6 - 1e-9], 0.2, atol=1e-9)
        np.testing.assert_allclose(d[d.index >= 1.6 - 1e-9], 1.6, atol=1e-9)
    row = sel[(sel.metric == "euclidean") & np.isclose(sel.radius_m, 2.0)].iloc[0]
    assert row.k == 1 and row.score == 5.0 and row.x == pytest.approx(1.6)


def test_random_starts_follow_the_hand_formula():
    # Corridor x = 0..2.0, every cell reachable; the only scoring pose is at x = 1.0 with diagonal 1 m.
    reach = make_reach(np.ones((1, 11), bool))
    scene = make_scene((1, 11), {(0, 5, 0): (3.0, 1.0)}, reach)
    study = StudyConfig(radius_min_m=0.2, radius_max_m=1.2, radius_step_m=0.2, samples_per_radius=40)
    sel = dataset_selections("d", [scene], study, seed=7)
    assert len(sel) == 2 * 6 * 40
    euc = sel[sel.metric == "euclidean"]
    dist_start = np.abs(euc.start_x.to_numpy() - 1.0)
    expect_success = dist_start <= euc.radius_m.to_numpy() + 1e-9
    np.testing.assert_array_equal(euc.success.to_numpy(), expect_success)
    # From r = 1.0 m on every start reaches the pose: 100 %, and the mean distance is the mean |x_s - 1|.
    succ = success_table(sel)
    assert (succ[succ.radius_m >= 1.0].success_pct == 100.0).all()
    d = distance_table(sel)
    starts = euc[np.isclose(euc.radius_m, 1.2)].start_x.to_numpy()
    for metric in ("euclidean", "geodesic"):
        got = d[(d.metric == metric) & np.isclose(d.radius_m, 1.2)].mean_distance_m.iloc[0]
        assert got == pytest.approx(np.mean(np.abs(starts - 1.0)))
    # Starts are reachable cell centres on the corridor and depend only on the seed.
    assert set(np.round(starts, 6)) <= set(np.round(np.arange(11) * 0.2, 6))
    again = dataset_selections("d", [scene], study, seed=7)
    pd.testing.assert_frame_equal(sel, again)
    other = dataset_selections("d", [scene], study, seed=8)
    assert not np.array_equal(other.start_x.to_numpy(), sel.start_x.to_numpy())


def test_geodesic_radius_goes_round_the_wall():
    # U-shaped corridor: row 1 is blocked except its last cell, so the good pose at (x 0, y 0.4)
    # is 0.4 m away in a straight line but 3 * 0.2 + 2 * 0.2 * sqrt(2) + 3 * 0.2 m by path.
    trav = np.ones((3, 5), bool)
    trav[1, :4] = False
    reach = make_reach(trav)
    scene = make_scene((3, 5), {(2, 0, 0): (4.0, 0.9)}, reach, k=1)
    radii = np.round(np.arange(1, 11) * 0.2, 9)
    sel = select_poses([scene], np.array([[0, 0, 0]]), radii, 0.767)
    geo_len = 1.2 + 0.4 * math.sqrt(2)
    euc = sel[sel.metric == "euclidean"].set_index("radius_m")
    geo = sel[sel.metric == "geodesic"].set_index("radius_m")
    np.testing.assert_array_equal(euc.success.to_numpy(), radii >= 0.4 - 1e-9)
    np.testing.assert_array_equal(geo.success.to_numpy(), radii >= geo_len)
    found = geo[geo.found]
    np.testing.assert_allclose(found.distance_geodesic_m, geo_len, atol=1e-9)
    np.testing.assert_allclose(found.distance_euclidean_m, 0.4, atol=1e-9)
    sel.insert(0, "dataset", "u")
    first = first_radius_reaching(success_table(sel), "success_pct", 100.0).set_index("metric")["radius_m"]
    assert first["euclidean"] == pytest.approx(0.4) and first["geodesic"] == pytest.approx(1.8)


def test_ties_go_to_the_nearer_pose_and_unreached_fails():
    reach = make_reach(np.ones((1, 6), bool))
    scene = make_scene((1, 6), {(0, 2, 0): (2.0, 0.5), (0, 4, 0): (2.0, 1.0)}, reach, k=1)
    sel = select_poses([scene], np.array([[0, 0, 0]]), np.array([0.2, 1.0]), 0.767, metrics=("euclidean",))
    assert list(sel.found) == [False, True]
    assert np.isnan(sel.distance_m.iloc[0]) and not sel.success.iloc[0]
    assert sel.x.iloc[1] == pytest.approx(0.4) and not sel.success.iloc[1]  # the nearer of two equal scores


def test_scene_weighting_spreads_starts_over_scenes():
    small = make_scene((1, 1), {}, make_reach(np.ones((1, 1), bool)))
    big = make_scene((10, 10), {}, make_reach(np.ones((10, 10), bool)))
    rng = np.random.default_rng(0)
    by_scene = sample_starts([small, big], 2000, rng, "scene")
    assert 0.45 < np.mean(by_scene[:, 0] == 0) < 0.55
    by_area = sample_starts([small, big], 2000, np.random.default_rng(0), "area")
    assert np.mean(by_area[:, 0] == 0) < 0.02
    unreachable = make_scene((2, 2), {}, make_reach(np.ones((2, 2), bool), np.zeros((2, 2), bool)))
    assert (sample_starts([unreachable, big], 50, rng)[:, 0] == 1).all()
