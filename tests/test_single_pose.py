"""The single-pose scorer (PSO, live queries) gives the grid scorer's result bit for bit, and PSO on it
takes the same path to the same pose."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rooms import Box, box_room, check_reference_module

from projscore.config import Config, ScoreConfig
from projscore.ndt import build_voxel_map
from projscore.query import best_pose_pso
from projscore.reach import build_reach
from projscore.score import PoseScorer
from projscore.score.single_pose import SinglePoseScorer
from projscore.walls import extract_walls

FIELDS = ("wall", "size", "r0", "c0", "factor", "score")


def _same(a, b) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in FIELDS)


def _positions(reach, rng, n):
    lo = reach.grid.origin_xy
    hi = lo + np.array(reach.cost_m.shape[::-1]) * reach.grid.resolution
    out = []
    while len(out) < n:
        x, y = rng.uniform(lo, hi)
        if reach.reachable_point(x, y):
            out.append((float(x), float(y)))
    return out


def _assert_equal_on_random_poses(scorer: PoseScorer, n_positions: int, seed: int) -> SinglePoseScorer:
    """One yaw at a time (twice at each position: the second reuses the memo), eight at once, and with a
    floor; every result against ``scorer.best_per_yaw``."""
    rng = np.random.default_rng(seed)
    fast = SinglePoseScorer(scorer)
    scored = 0
    for x, y in _positions(scorer.reach, rng, n_positions):
        for yaw in rng.uniform(-math.pi, math.pi, 2):
            want = scorer.best_per_yaw(x, y, np.array([yaw]))
            got = fast.best_per_yaw(x, y, np.array([yaw]))
            assert _same(want, got), (x, y, yaw, want, got)
            scored += int(want.wall[0] >= 0)
            # With a floor: the same result above it, nothing at or below it.
            for floor in (0.5 * want.score[0], want.score[0]):
                above = fast.best_per_yaw(x, y, np.array([yaw]), floor=floor)
                if want.score[0] > floor:
                    assert _same(want, above)
                else:
                    assert above.wall[0] == -1 and above.score[0] == 0.0
        yaws = rng.uniform(-math.pi, math.pi, 8)
        assert _same(scorer.best_per_yaw(x, y, yaws), fast.best_per_yaw(x, y, yaws))
    assert scored > n_positions // 4
    return fast


def test_equal_to_the_grid_scorer_on_a_furnished_synthetic_home() -> None:
    mod = check_reference_module()
    cfg = Config(score=ScoreConfig(raycast_threads=1))
    walls, reach = mod.prepare(mod.synthetic_points("morphia", 0, 11), cfg, "morphia")
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    fast = _assert_equal_on_random_poses(scorer, 120, 3)
    # The furniture hides cells of the images first found: the search ran again without them.
    assert fast.stats[0] > 0 and fast.rays_cast > 0


def test_keep_scores_the_best_yaws_exactly_and_the_others_below_them() -> None:
    """``keep=2`` (the swarm's seeding reads the two best of eight yaws): those two, with their indices
    under ties, are the exact ones; every other yaw scores at most its exact score and less than both."""
    mod = check_reference_module()
    cfg = Config(score=ScoreConfig(raycast_threads=1))
    walls, reach = mod.prepare(mod.synthetic_points("morphia", 0, 11), cfg, "morphia")
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    fast = SinglePoseScorer(scorer)
    rng = np.random.default_rng(9)
    pruned = 0
    for x, y in _positions(reach, rng, 40):
        yaws = rng.uniform(0, 2 * math.pi / 8) + 2 * math.pi * np.arange(8) / 8
        exact = scorer.best_per_yaw(x, y, yaws).score
        got = fast.best_per_yaw(x, y, yaws, keep=2).score
        top = np.argsort(-exact, kind="stable")[:2]
        assert np.array_equal(np.argsort(-got, kind="stable")[:2], top)
        assert np.array_equal(got[top], exact[top])
        assert (got <= exact).all()
        rest = np.setdiff1d(np.arange(8), top)
        assert (got[rest] <= exact[top].min()).all()
        pruned += int((got < exact).sum())
    assert pruned > 0  # the floor did skip work that the two best did not need


def test_equal_to_the_grid_scorer_on_a_real_scan(realdata_scannet) -> None:
    mod = check_reference_module()
    cfg = Config(score=ScoreConfig(raycast_threads=1))
    walls, reach = mod.prepare(mod.real_points(realdata_scannet, "scene0000_00"), cfg, "scannet")
    _assert_equal_on_random_poses(PoseScorer(walls, reach, cfg.score, cfg.projector), 60, 4)


def test_a_cabinet_in_front_of_the_wall_moves_the_image_as_the_grid_scorer_does() -> None:
    """A 1.6 m tall cabinet 0.5 m in front of the far wall, seen head-on: the largest image on the bare wall
    would cover its shadow, so the first image found has hidden cells and the search runs again."""
    size = (5.0, 4.0, 2.6)
    cabinet = Box((2.0, 3.1, 0.0, 3.0, 3.5, 1.6), 3, 10)
    cfg = Config(score=ScoreConfig(raycast_threads=1))
    vmap = build_voxel_map(box_room(size=size, spacing=0.03, objects=[cabinet]), cfg.ndt)
    walls = extract_walls(vmap, cfg.walls, 0.3, cfg.seed)
    reach = build_reach(vmap, cfg.reach)
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    fast = SinglePoseScorer(scorer)
    x, y, yaw = 2.5, 0.9, math.pi / 2  # facing +y, the cabinet between the robot and the wall
    want = scorer.best_per_yaw(x, y, np.array([yaw]))
    got = fast.best_per_yaw(x, y, np.array([yaw]))
    assert want.wall[0] >= 0 and _same(want, got)
    assert fast.stats[0] > 0
    # The image lies beside or above the shadow: no cell of it is hidden.
    corners = fast.score_pose(x, y, yaw).corners
    assert corners[:, 2].min() > 1.6 or corners[:, 0].max() < 2.5 or corners[:, 0].min() > 2.5


def test_pso_takes_the_same_path_on_either_scorer() -> None:
    mod = check_reference_module()
    cfg = Config(score=ScoreConfig(raycast_threads=1))
    walls, reach = mod.prepare(mod.synthetic_points("scannet", 1, 11), cfg, "scannet")
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    x, y = _positions(reach, np.random.default_rng(8), 1)[0]

    class Plain:
        """The grid scorer's own score_pose / score_position (best_pose_pso wraps a PoseScorer itself)."""

        reach = scorer.reach
        score_pose = scorer.score_pose
        score_position = scorer.score_position

    runs = [
        best_pose_pso(s, (x, y), 1.5, cfg.query, cfg.projector, seed=2, max_evaluations=400)
        for s in (Plain(), scorer)
    ]
    a, b = runs
    assert a.found and b.found
    assert (a.x, a.y, a.yaw_rad, a.score, a.wall_id, a.evaluations) == (
        b.x,
        b.y,
        b.yaw_rad,
        b.score,
        b.wall_id,
        b.evaluations,
    )
    assert np.array_equal(a.corners, b.corners) and a.distance_m == b.distance_m


@pytest.mark.parametrize("occlusion", [False, True])
def test_a_floor_above_every_score_leaves_nothing(occlusion: bool) -> None:
    cfg = Config(score=ScoreConfig(raycast_threads=1, occlusion=occlusion))
    vmap = build_voxel_map(box_room(size=(4.0, 3.5, 2.5), spacing=0.03), cfg.ndt)
    walls = extract_walls(vmap, cfg.walls, 0.3, cfg.seed)
    reach = build_reach(vmap, cfg.reach)
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    fast = SinglePoseScorer(scorer)
    want = scorer.best_per_yaw(2.0, 1.0, np.array([math.pi / 2]))
    assert want.score[0] > 0
    assert _same(want, fast.best_per_yaw(2.0, 1.0, np.array([math.pi / 2])))
    high = fast.score_pose_above(2.0, 1.0, math.pi / 2, floor=float(want.score[0]) * 1.01)
    assert high.score == 0.0 and high.wall_id == -1


def test_reachability_is_the_reach_maps_at_cell_edges_and_outside() -> None:
    # Points on the edges of reach cells (either side of the reachable border), outside the grid and not
    # finite: a point scores exactly where the reach map calls it reachable, as on the grid scorer.
    cfg = Config(score=ScoreConfig(raycast_threads=1))
    vmap = build_voxel_map(box_room(size=(4.0, 3.5, 2.5), spacing=0.03), cfg.ndt)
    walls = extract_walls(vmap, cfg.walls, 0.3, cfg.seed)
    reach = build_reach(vmap, cfg.reach)
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    fast = SinglePoseScorer(scorer)
    g = reach.grid
    rows, cols = np.nonzero(reach.reachable())
    edge = [(int(cols.min()), int(rows.min())), (int(cols.max()) + 1, int(rows.max()) + 1)]
    points = [(g.origin_xy[0] + c * g.resolution, g.origin_xy[1] + r * g.resolution) for c, r in edge]
    points += [(x + d, y) for x, y in points for d in (-1e-12, 1e-12)]
    points += [(-1e6, 1.0), (1e300, 1.0), (math.nan, 1.0), (1.0, math.inf)]
    n_reachable = 0
    for x, y in points:
        got = fast.best_per_yaw(x, y, np.array([math.pi / 2, 0.0]))
        if not reach.reachable_point(x, y):
            assert (got.wall == -1).all() and (got.score == 0.0).all(), (x, y)
            continue
        n_reachable += 1
        assert _same(scorer.best_per_yaw(x, y, np.array([math.pi / 2, 0.0])), got), (x, y)
    assert 0 < n_reachable < len(points)


def _morphia_scorer() -> PoseScorer:
    mod = check_reference_module()
    cfg = Config(score=ScoreConfig(raycast_threads=1))
    walls, reach = mod.prepare(mod.synthetic_points("morphia", 0, 11), cfg, "morphia")
    return PoseScorer(walls, reach, cfg.score, cfg.projector)


def test_many_evaluations_at_once_equal_each_alone() -> None:
    """``best_per_yaw_many``: evaluations of 0, 1 and 8 yaws, with floors, at repeated and unreachable
    positions, batch after batch on one scorer (its workspaces keep their memos): each result is the one
    the evaluation gives alone on a fresh scorer, and at floor 0 the grid scorer's."""
    scorer = _morphia_scorer()
    fast = SinglePoseScorer(scorer)
    rng = np.random.default_rng(21)
    positions = _positions(scorer.reach, rng, 30) + [(-50.0, -50.0), (math.nan, 1.0)]
    scored = 0
    for round_ in range(6):
        n = int(rng.integers(5, 14))
        picks = rng.integers(len(positions), size=n)
        xs = np.array([positions[p][0] for p in picks])
        ys = np.array([positions[p][1] for p in picks])
        counts = rng.choice([0, 1, 1, 8], size=n)
        off = np.concatenate([[0], np.cumsum(counts)])
        yaws = rng.uniform(-math.pi, math.pi, int(off[-1]))
        floors = np.where(rng.uniform(size=n) < 0.5, 0.0, rng.uniform(0.0, 3.0, n))
        keep = 2 if round_ % 3 == 2 else 0
        slots = rng.permutation(16)[:n] if round_ % 2 else None
        got = fast.best_per_yaw_many(xs, ys, yaws, off, floors, keep=keep, slots=slots)
        for j in range(n):
            part = slice(off[j], off[j + 1])
            alone = SinglePoseScorer(scorer).best_per_yaw(xs[j], ys[j], yaws[part], floors[j], keep=keep)
            assert all(np.array_equal(getattr(got, f)[part], getattr(alone, f)) for f in FIELDS), (round_, j)
            if floors[j] == 0.0 and keep == 0 and counts[j]:
                assert _same(scorer.best_per_yaw(xs[j], ys[j], yaws[part]), alone)
            scored += int((alone.wall >= 0).sum())
    assert scored > 20


def test_pso_answers_as_one_evaluation_at_a_time() -> None:
    """The swarm, the seeding and the pattern search evaluated together give the pose, score, rectangle
    and count of the same scorer asked one pose at a time, with and without a user to keep in view."""
    scorer = _morphia_scorer()
    cfg = Config()

    class OneAtATime:
        """The single-pose scorer without its many-at-once calls."""

        def __init__(self) -> None:
            self.fast = SinglePoseScorer(scorer)
            self.reach = scorer.reach
            self.scores_top_yaws = True
            self.score_pose = self.fast.score_pose
            self.score_pose_above = self.fast.score_pose_above
            self.score_position = self.fast.score_position

    # Start positions until both drivers have found a pose twice with and twice without a user in view
    # (from some starts no pose keeps the user in view: both drivers must say so alike).
    found = {False: 0, True: 0}
    for x, y in _positions(scorer.reach, np.random.default_rng(4), 12):
        for user in (None, (x + 0.5, y - 0.3)):
            for seed in (0, 5):
                a, b = (
                    best_pose_pso(
                        s, (x, y), 2.0, cfg.query, cfg.projector, seed=seed, user_xy=user, reach=scorer.reach
                    )
                    for s in (OneAtATime(), SinglePoseScorer(scorer))
                )
                assert (a.found, a.evaluations, a.message) == (b.found, b.evaluations, b.message)
                if not a.found:
                    continue
                found[user is not None] += 1
                assert (a.x, a.y, a.yaw_rad, a.robot_heading_rad, a.score, a.wall_id) == (
                    b.x, b.y, b.yaw_rad, b.robot_heading_rad, b.score, b.wall_id,
                )  # fmt: skip
                assert np.array_equal(a.corners, b.corners) and a.distance_m == b.distance_m
        if min(found.values()) >= 2:
            break
    assert min(found.values()) >= 2, found
