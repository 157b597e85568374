"""Best projection pose near a point: lookup in the precomputed grid, or a live particle swarm.

Paper section 3.2: with a static map every pose of a grid is scored in
advance and a user command only selects among them (:func:`best_pose_grid`);
with a map that keeps changing the score is evaluated live, and a particle
swarm optimisation (PSO) samples poses around the command
(:func:`best_pose_pso`).  Both return a :class:`QueryResult`.

Candidate poses are those within ``radius_m`` of the query point whose
position is reachable (finite geodesic cost in the reach map; the brute-force
grid already scores unreachable poses 0).

Keeping a user in view (``user_xy``)
------------------------------------
The robot's camera is fixed to the body and looks along the robot heading;
the PTU pans the projector independently.  For a pose ``(x, y, yaw)`` (yaw =
projector heading) the body turns toward the user as far as the PTU pan
limits allow: the robot heading ``h`` must satisfy ``yaw - h`` in
``[pan_min, pan_max]``, and ``h`` is the heading in that range closest to the
bearing of the user.  The pose is admissible only if

* the user lies inside the camera's horizontal field of view,
  ``|bearing - h| <= user_fov_deg / 2``,
* the user is between ``user_min_distance_m`` and ``user_max_distance_m`` away, and
* (when the reach map is given) no occupied cell of the occupancy grid lies on
  the straight line from the robot to the user.

Poses that break the rule are excluded (never chosen, whatever their score).
With free pan (the default limits of -180..180 degrees) the body can always
face the user, so only the distance and the line of sight matter.  The
result's ``robot_heading_rad`` is ``h`` (``yaw`` when no user is given); pass
it to :func:`projscore.projector.plan_projection` as ``robot_heading_rad``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from .config import ProjectorConfig, QueryConfig
from .errors import ProjscoreError
from .types import OCCUPIED, ReachMap, ScoreGrid

if TYPE_CHECKING:  # a grid lookup imports neither pandas nor scipy: a command line answers in a blink
    import pandas as pd

INCH_M = 0.0254


class _PoseScore(Protocol):
    score: float


class PoseScorerLike(Protocol):
    """What :func:`best_pose_pso` needs of a live scorer (:class:`projscore.score.PoseScorer`)."""

    def score_pose(self, x: float, y: float, yaw: float) -> Any: ...


@dataclass(frozen=True)
class QueryResult:
    """The best pose found by a query (``found`` is False when nothing within the radius scores)."""

    found: bool
    x: float
    """Position, metres (map frame)."""
    y: float
    yaw_rad: float
    """Projector heading in the map, radians."""
    robot_heading_rad: float
    """Heading of the robot body: ``yaw_rad`` unless a user is kept in view, radians."""
    score: float
    """Pose score, m^2."""
    wall_id: int
    """Index of the wall lit, -1 if none."""
    corners: np.ndarray | None
    """(4, 3) rectangle corners (bottom-left, bottom-right, top-right, top-left facing the wall) or None."""
    area_m2: float
    diagonal_m: float
    distance_m: float
    """Projector optical centre to rectangle centre, metres (NaN if unknown)."""
    method: str
    """``grid`` or ``pso``."""
    evaluations: int
    """Score evaluations (pso) or grid poses considered (grid)."""
    seconds: float
    near_xy: tuple[float, float]
    radius_m: float
    user_xy: tuple[float, float] | None = None
    user_distance_m: float = math.nan
    message: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def diagonal_in(self) -> float:
        return self.diagonal_m / INCH_M

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "found": self.found,
            "x_m": self.x,
            "y_m": self.y,
            "yaw_rad": self.yaw_rad,
            "yaw_deg": math.degrees(self.yaw_rad),
            "robot_heading_rad": self.robot_heading_rad,
            "score": self.score,
            "wall_id": self.wall_id,
            "corners_m": None if self.corners is None else np.asarray(self.corners).tolist(),
            "area_m2": self.area_m2,
            "diagonal_m": self.diagonal_m,
            "diagonal_in": self.diagonal_in,
            "distance_m": self.distance_m,
            "method": self.method,
            "evaluations": self.evaluations,
            "seconds": self.seconds,
            "near_xy": list(self.near_xy),
            "radius_m": self.radius_m,
            "user_xy": None if self.user_xy is None else list(self.user_xy),
            "user_distance_m": self.user_distance_m,
            "message": self.message,
        }


# ------------------------------------------------------------------ shared rules


def _check_query(near_xy: tuple[float, float], radius_m: float) -> tuple[float, float]:
    nx, ny = (float(v) for v in near_xy)
    if not (math.isfinite(nx) and math.isfinite(ny)):
        raise ProjscoreError(f"query point must be finite, got {near_xy}")
    if not (math.isfinite(radius_m) and radius_m > 0):
        raise ProjscoreError(f"query radius must be a positive number of metres, got {radius_m}")
    return nx, ny


def line_of_sight(
    reach: ReachMap, x: np.ndarray, y: np.ndarray, target_xy: tuple[float, float]
) -> np.ndarray:
    """(N,) bool: no OCCUPIED cell on the segment from each (x, y) to ``target_xy``.

    The segment is sampled every half cell; the cells of the two end points are
    not tested (the robot and the user stand there).
    """
    x = np.asarray(x, float).ravel()
    y = np.asarray(y, float).ravel()
    tx, ty = target_xy
    length = np.hypot(tx - x, ty - y)
    n = int(np.ceil(length.max(initial=0.0) / (0.5 * reach.grid.resolution))) + 1
    t = np.linspace(0.0, 1.0, max(n, 2))
    px = x[:, None] + (tx - x)[:, None] * t
    py = y[:, None] + (ty - y)[:, None] * t
    row, col = reach.grid.to_cell(np.stack([px, py], axis=-1))
    start_r, start_c = row[:, :1], col[:, :1]
    end_r, end_c = reach.grid.to_cell(np.array([tx, ty]))
    inside = reach.grid.contains(row, col)
    occ = np.zeros(row.shape, dtype=bool)
    occ[inside] = reach.occupancy[row[inside], col[inside]] == OCCUPIED
    at_end = ((row == start_r) & (col == start_c)) | ((row == end_r) & (col == end_c))
    return ~np.any(occ & ~at_end, axis=1)


def user_rule(
    x: np.ndarray,
    y: np.ndarray,
    yaw_rad: np.ndarray,
    user_xy: tuple[float, float],
    query_cfg: QueryConfig,
    projector_cfg: ProjectorConfig,
    reach: ReachMap | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Admissible mask and robot heading (both broadcast over x, y, yaw) for keeping a user in view.

    See the module doc for the rule (the user limits of ``query_cfg``, the pan limits of ``projector_cfg``).
    """
    q, p = query_cfg, projector_cfg
    x, y, yaw_rad = np.broadcast_arrays(
        np.asarray(x, float), np.asarray(y, float), np.asarray(yaw_rad, float)
    )
    ux, uy = user_xy
    bearing = np.arctan2(uy - y, ux - x)
    dist = np.hypot(ux - x, uy - y)
    if p.pan_max_deg - p.pan_min_deg >= 360.0 - 1e-9:
        heading = bearing.copy()
    else:
        # h in [yaw - pan_max, yaw - pan_min]: the arc's centre and half-width.
        lo, hi = math.radians(p.pan_min_deg), math.radians(p.pan_max_deg)
        mid = yaw_rad - 0.5 * (lo + hi)
        half = 0.5 * (hi - lo)
        off = (bearing - mid + math.pi) % (2 * math.pi) - math.pi
        heading = mid + np.clip(off, -half, half)
    heading = (heading + math.pi) % (2 * math.pi) - math.pi
    miss = np.abs((bearing - heading + math.pi) % (2 * math.pi) - math.pi)
    ok = (miss <= math.radians(q.user_fov_deg) / 2 + 1e-12) & (dist >= q.user_min_distance_m)
    ok &= dist <= q.user_max_distance_m
    if reach is not None:
        # Line of sight depends on the position only: test each distinct position once.
        flat_xy = np.stack([x.ravel(), y.ravel()], 1)
        uniq, inverse = np.unique(flat_xy, axis=0, return_inverse=True)
        sight = line_of_sight(reach, uniq[:, 0], uniq[:, 1], (ux, uy))
        ok &= sight[inverse.ravel()].reshape(x.shape)
    return ok, heading


# ------------------------------------------------------------------ grid lookup


SurfaceRows = Callable[[int, int, int], "dict[str, Any] | None"]
"""A reader of the surfaces row at grid cell (ix, iy) and yaw k (:func:`projscore.io.scores.load_surface_row`)."""


def _surface_row(
    surfaces: pd.DataFrame | SurfaceRows | None, ix: int, iy: int, k: int
) -> dict[str, Any] | None:
    if surfaces is None:
        return None
    if callable(surfaces):
        return surfaces(ix, iy, k)
    if len(surfaces) == 0:
        return None
    sel = surfaces[(surfaces["ix"] == ix) & (surfaces["iy"] == iy) & (surfaces["k"] == k)]
    if len(sel) == 0:
        return None
    return sel.iloc[0].to_dict()


def _corners_of(row: dict[str, Any]) -> np.ndarray:
    return np.array([[row[f"c{i}{a}"] for a in "xyz"] for i in range(4)], dtype=np.float64)


def best_pose_grid(
    score_grid: ScoreGrid,
    surfaces: pd.DataFrame | SurfaceRows | None,
    near_xy: tuple[float, float],
    radius_m: float,
    reach: ReachMap | None = None,
    user_xy: tuple[float, float] | None = None,
    query_cfg: QueryConfig | None = None,
    projector_cfg: ProjectorConfig | None = None,
) -> QueryResult:
    """The highest precomputed score among grid poses within ``radius_m`` of ``near_xy``.

    Ties go to the first pose in (iy, ix, k) order.  ``surfaces`` (the
    ``surfaces.parquet`` table, or a reader of its rows) supplies the rectangle; without it the corners
    are None and the sizes NaN.  The configs (defaults when None) matter only
    with ``user_xy`` (:func:`user_rule`).
    """
    query_cfg = query_cfg or QueryConfig()
    projector_cfg = projector_cfg or ProjectorConfig()
    t0 = time.perf_counter()
    nx, ny = _check_query(near_xy, radius_m)
    xs, ys = score_grid.positions()
    in_disc = np.hypot(xs - nx, ys - ny) <= radius_m + 1e-9
    if reach is not None:
        in_disc &= reach.reachable_at(xs, ys)
    iy, ix = np.nonzero(in_disc)
    scores = score_grid.score[iy, ix, :].astype(np.float64)  # (n, K)
    yaws = np.asarray(score_grid.yaw_rad, dtype=np.float64)
    headings = np.broadcast_to(yaws, scores.shape).copy()
    if user_xy is not None and len(iy):
        ok, headings = user_rule(
            xs[iy, ix][:, None], ys[iy, ix][:, None], yaws[None, :], user_xy, query_cfg, projector_cfg, reach
        )
        scores = np.where(ok, scores, -1.0)
    considered = int(scores.size)
    common = dict(
        method="grid",
        evaluations=considered,
        near_xy=(nx, ny),
        radius_m=float(radius_m),
        user_xy=None if user_xy is None else (float(user_xy[0]), float(user_xy[1])),
    )
    if considered == 0 or scores.max() <= 0:
        why = "no reachable grid pose" if considered == 0 else "no pose with a score > 0"
        if user_xy is not None and considered:
            why += " that keeps the user in view"
        return _not_found(f"{why} within {radius_m:g} m of ({nx:.2f}, {ny:.2f})", t0, **common)
    flat = int(np.argmax(scores))
    j, k = divmod(flat, scores.shape[1])
    gy, gx = int(iy[j]), int(ix[j])
    x, y, yaw = float(xs[gy, gx]), float(ys[gy, gx]), float(yaws[k])
    wall = int(score_grid.wall_id[gy, gx, k]) if score_grid.wall_id.shape == score_grid.score.shape else -1
    row = _surface_row(surfaces, gx, gy, k)
    corners, area, diag, dist = None, math.nan, math.nan, math.nan
    if row is not None:
        corners = _corners_of(row)
        area, diag, dist = float(row["area_m2"]), float(row["diagonal_m"]), float(row["distance_m"])
        wall = int(row["wall_id"])
    user_d = math.nan if user_xy is None else math.hypot(user_xy[0] - x, user_xy[1] - y)
    return QueryResult(
        found=True,
        x=x,
        y=y,
        yaw_rad=yaw,
        robot_heading_rad=float(headings[j, k]),
        score=float(scores[j, k]),
        wall_id=wall,
        corners=corners,
        area_m2=area,
        diagonal_m=diag,
        distance_m=dist,
        seconds=time.perf_counter() - t0,
        user_distance_m=user_d,
        extra={"ix": gx, "iy": gy, "k": k},
        **common,
    )


def _not_found(message: str, t0: float, **common: Any) -> QueryResult:
    return QueryResult(
        found=False,
        x=math.nan,
        y=math.nan,
        yaw_rad=math.nan,
        robot_heading_rad=math.nan,
        score=0.0,
        wall_id=-1,
        corners=None,
        area_m2=math.nan,
        diagonal_m=math.nan,
        distance_m=math.nan,
        seconds=time.perf_counter() - t0,
        message=message,
        **common,
    )


# ------------------------------------------------------------------ particle swarm


# Inertia falls linearly from W_START to W_END over the swarm phase (exploration first);
# C_COGNITIVE / C_SOCIAL are the usual 1.5 pulls toward the particle's and its neighbourhood's best.
W_START, W_END = 0.9, 0.4
C_COGNITIVE, C_SOCIAL = 1.5, 1.5
SEED_FRACTION = 0.3
"""Share of the budget for seeding: stratified positions, each scored at SEED_YAWS yaws."""
SEED_YAWS = 8
"""Yaws per seed position, 45 degrees apart (about the horizontal field of view)."""
REFINE_FRACTION = 0.2
"""Share of the budget kept for a pattern search around the best poses."""
RING = 2
"""Each particle follows the best of its ring neighbours within this index distance (keeps modes apart)."""


def _sample_disc(
    rng: np.random.Generator, n: int, centre: tuple[float, float], radius: float, reach: ReachMap | None
) -> np.ndarray:
    """(n, 2) positions spread over the reachable part of the disc (farthest-point spread over cells)."""
    cx, cy = centre
    if reach is not None:
        xs, ys = reach.grid.cell_centers()
        res = reach.grid.resolution
        ok = reach.reachable() & (np.hypot(xs - cx, ys - cy) <= radius)
        cand = np.stack([xs[ok], ys[ok]], 1)
        if len(cand) == 0:
            return np.zeros((0, 2))
        jitter = rng.uniform(-0.5 * res, 0.5 * res, cand.shape)
        cand = _into_disc(cand + jitter, centre, radius)
    else:
        m = max(64, 16 * n)
        r = radius * np.sqrt(rng.uniform(0, 1, m))
        a = rng.uniform(0, 2 * math.pi, m)
        cand = np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])
    # Farthest-point sampling: an even spread over the (possibly irregular) reachable area.
    pick = [int(rng.integers(len(cand)))]
    d = np.hypot(cand[:, 0] - cand[pick[0], 0], cand[:, 1] - cand[pick[0], 1])
    for _ in range(1, min(n, len(cand))):
        j = int(np.argmax(d))
        pick.append(j)
        d = np.minimum(d, np.hypot(cand[:, 0] - cand[j, 0], cand[:, 1] - cand[j, 1]))
    out = cand[pick]
    if len(out) < n:  # fewer reachable cells than seeds: repeat them
        out = out[np.arange(n) % len(out)]
    return out


def _into_disc(xy: np.ndarray, centre: tuple[float, float], radius: float) -> np.ndarray:
    d = xy - np.asarray(centre)
    n = np.hypot(d[:, 0], d[:, 1])
    scale = np.where(n > radius, radius / np.maximum(n, 1e-12), 1.0)
    return np.asarray(centre) + d * scale[:, None]


def _reachable_snapper(reach: ReachMap, centre: tuple[float, float], radius: float):
    """A function moving positions (n, 2) in unreachable cells to the nearest reachable cell centre in the disc.

    Particles that fly off the reachable set land on its edge instead of being
    lost, which matters because the best poses often lie on that edge (as far
    from the wall as the room allows).
    """
    xs, ys = reach.grid.cell_centers()
    ok = reach.reachable() & (np.hypot(xs - centre[0], ys - centre[1]) <= radius)
    if not ok.any():
        return None
    from scipy.ndimage import distance_transform_edt

    _, (near_r, near_c) = distance_transform_edt(~ok, return_indices=True)

    def snap(xy: np.ndarray) -> np.ndarray:
        row, col = reach.grid.to_cell(xy)
        h, w = reach.grid.shape
        row, col = np.clip(row, 0, h - 1), np.clip(col, 0, w - 1)
        out = xy.copy()
        bad = ~ok[row, col] | ~reach.grid.contains(*reach.grid.to_cell(xy))
        r, c = near_r[row[bad], col[bad]], near_c[row[bad], col[bad]]
        out[bad, 0], out[bad, 1] = xs[r, c], ys[r, c]
        return out

    return snap


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + math.pi) % (2 * math.pi) - math.pi


class _Evaluator:
    """Live score evaluations under a budget, with the admissibility rule and the best pose so far."""

    def __init__(self, scorer, reach, user, query_cfg, projector_cfg, max_evaluations: int) -> None:
        self.scorer, self.reach, self.user = scorer, reach, user
        self.query_cfg, self.projector_cfg = query_cfg, projector_cfg
        self.max_evaluations = max_evaluations
        self.evals = 0
        self.score, self.pose, self.result, self.heading = 0.0, None, None, math.nan

    def admissible(self, x: float, y: float, yaws: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ok, robot heading) per yaw: reachable position and (with a user) the user rule."""
        yaws = np.atleast_1d(np.asarray(yaws, dtype=np.float64))
        if self.reach is not None and not self.reach.reachable_point(x, y):
            return np.zeros(yaws.shape, bool), yaws
        if self.user is None:
            return np.ones(yaws.shape, bool), yaws
        return user_rule(
            np.full(yaws.shape, x), np.full(yaws.shape, y), yaws, self.user, self.query_cfg, self.projector_cfg,
            self.reach,
        )  # fmt: skip

    def _record(self, x: float, y: float, yaw: float, res: Any, heading: float) -> float:
        s = float(getattr(res, "score", res))
        if s > self.score:
            self.score, self.pose, self.result, self.heading = s, (x, y, yaw), res, heading
        return s

    def _admit(self, x: float, y: float, yaw: float) -> float | None:
        """The robot heading at an admissible pose (reachable, and the user rule), None elsewhere."""
        if self.user is None:  # admissible() without the arrays: reachable, heading = yaw
            if self.reach is not None and not self.reach.reachable_point(x, y):
                return None
            return yaw
        ok, heading = self.admissible(x, y, np.array([yaw]))
        return float(heading[0]) if ok[0] else None

    def pose_score(self, pose: np.ndarray, floor: float = 0.0) -> float:
        """Score of one pose, or 0 without a call where it is inadmissible or over budget.

        The caller only asks whether the pose beats ``floor`` (a score already recorded, so never above
        the best so far): a scorer with ``score_pose_above(x, y, yaw, floor)`` may answer any score at or
        below ``floor`` for a pose that does not beat it, and prune its search with it.
        """
        x, y, yaw = float(pose[0]), float(pose[1]), float(_wrap(pose[2]))
        if self.evals >= self.max_evaluations:
            return 0.0
        heading = self._admit(x, y, yaw)
        if heading is None:
            return 0.0
        self.evals += 1
        above = getattr(self.scorer, "score_pose_above", None)
        res = (
            above(x, y, yaw, floor)
            if above is not None and floor > 0.0
            else self.scorer.score_pose(x, y, yaw)
        )
        return self._record(x, y, yaw, res, heading)

    def pose_scores(self, poses: np.ndarray, floors: np.ndarray, limit: int) -> np.ndarray:
        """:meth:`pose_score` of each pose (floor ``floors[i]``) in order, until ``limit`` evaluations are
        spent; the rest score 0.

        A scorer with ``score_poses_above(xs, ys, yaws, floors, slots=...)`` evaluates the admissible poses
        together (``slots``: the pose's index, so that each keeps its workspace); no evaluation depends on
        another's, so the scores, the count and the best pose recorded are those of one at a time.
        """
        out = np.zeros(len(poses))
        many = getattr(self.scorer, "score_poses_above", None)
        if many is None:
            for i in range(len(poses)):
                if self.evals >= limit:
                    break
                out[i] = self.pose_score(poses[i], floor=float(floors[i]))
            return out
        limit = min(limit, self.max_evaluations)
        jobs: list[tuple[int, float, float, float, float]] = []
        for i in range(len(poses)):
            if self.evals >= limit:
                break
            x, y, yaw = float(poses[i, 0]), float(poses[i, 1]), float(_wrap(poses[i, 2]))
            heading = self._admit(x, y, yaw)
            if heading is not None:
                self.evals += 1
                jobs.append((i, x, y, yaw, heading))
        if not jobs:
            return out
        idx, xs, ys, yaws, _headings = (np.array(col) for col in zip(*jobs))
        results = many(xs, ys, yaws, np.maximum(np.asarray(floors, dtype=np.float64)[idx], 0.0), slots=idx)
        for (i, x, y, yaw, heading), res in zip(jobs, results):
            out[i] = self._record(x, y, yaw, res, heading)
        return out

    def first_better(self, poses: np.ndarray, floor: float) -> tuple[int, float]:
        """The index and score of the first pose that scores more than ``floor`` ((-1, 0.0) if none):
        :meth:`pose_score` of each in order until one does.

        A scorer with ``score_poses_above`` evaluates them all together beforehand; only those that one at
        a time would have reached are counted and recorded.
        """
        many = getattr(self.scorer, "score_poses_above", None)
        if many is None:
            for i in range(len(poses)):
                f = self.pose_score(poses[i], floor=floor)
                if f > floor:
                    return i, f
            return -1, 0.0
        jobs: list[tuple[int, float, float, float, float]] = []
        for i in range(len(poses)):
            if len(jobs) >= self.max_evaluations - self.evals:
                break
            x, y, yaw = float(poses[i, 0]), float(poses[i, 1]), float(_wrap(poses[i, 2]))
            heading = self._admit(x, y, yaw)
            if heading is not None:
                jobs.append((i, x, y, yaw, heading))
        if not jobs:
            return -1, 0.0
        _idx, xs, ys, yaws, _headings = (np.array(col) for col in zip(*jobs))
        results = many(xs, ys, yaws, np.full(len(jobs), max(0.0, float(floor))))
        for (i, x, y, yaw, heading), res in zip(jobs, results):
            self.evals += 1
            f = self._record(x, y, yaw, res, heading)
            if f > floor:
                return i, f
        return -1, 0.0

    def yaw_scores(self, xy: np.ndarray, yaws: np.ndarray, keep: int = 0) -> np.ndarray:
        """(m, len(yaws)) scores of several yaws at each position ``xy[j]``, in order (one visibility pass per
        position when the scorer allows).

        ``keep > 0``: the caller reads only the ``keep`` highest scores of a position (ties: lowest index); a
        ``score_position(x, y, yaws, keep=...)`` that takes it may score the other yaws lower than exact.
        A scorer with ``score_positions(xs, ys, yaws_each, keep=...)`` evaluates the positions together
        (the same scores, count and best pose as one at a time).
        """
        out = np.zeros((len(xy), len(yaws)))
        keep = keep if getattr(self.scorer, "scores_top_yaws", False) else 0
        many = getattr(self.scorer, "score_positions", None)
        batch = getattr(self.scorer, "score_position", None)
        jobs = []
        for j in range(len(xy)):
            x, y = float(xy[j][0]), float(xy[j][1])
            ok, heading = self.admissible(x, y, yaws)
            idx = np.flatnonzero(ok)[: max(0, self.max_evaluations - self.evals)]
            if idx.size == 0:
                continue
            if many is None:
                if batch is None:
                    results = [self.scorer.score_pose(x, y, yaws[i]) for i in idx]
                else:
                    results = batch(x, y, yaws[idx], keep=keep) if keep > 0 else batch(x, y, yaws[idx])
                self._record_yaws(out[j], x, y, yaws, idx, heading, results)
            jobs.append((j, x, y, idx, heading))
            self.evals += idx.size
        if many is not None and jobs:
            xs = np.array([job[1] for job in jobs])
            ys = np.array([job[2] for job in jobs])
            each = many(xs, ys, [yaws[job[3]] for job in jobs], keep=keep)
            for (j, x, y, idx, heading), results in zip(jobs, each):
                self._record_yaws(out[j], x, y, yaws, idx, heading, results)
        return out

    def _record_yaws(self, out, x: float, y: float, yaws, idx, heading, results) -> None:
        for i, res in zip(idx, results):
            out[i] = self._record(x, y, float(yaws[i]), res, float(heading[i]))


def _seed_poses(ev: _Evaluator, rng, centre, radius_m: float, reach) -> tuple[np.ndarray, np.ndarray] | None:
    """Phase 1: (poses (n, 3), scores (n,)) of the two best yaws of each seed position; None: no position."""
    n_seed_pos = max(1, int(SEED_FRACTION * ev.max_evaluations) // SEED_YAWS)
    seeds_xy = _sample_disc(rng, n_seed_pos, centre, radius_m, reach)
    if len(seeds_xy) == 0:
        return None
    yaw_offset = rng.uniform(0, 2 * math.pi / SEED_YAWS)
    seed_yaws = _wrap(yaw_offset + 2 * math.pi * np.arange(SEED_YAWS) / SEED_YAWS)
    seed_pose, seed_fit = [], []
    for (sx, sy), fits in zip(seeds_xy, ev.yaw_scores(seeds_xy, seed_yaws, keep=2)):
        for j in np.argsort(-fits, kind="stable")[:2]:  # the two best directions of each position
            seed_pose.append((sx, sy, seed_yaws[j]))
            seed_fit.append(fits[j])
    return np.array(seed_pose), np.array(seed_fit)


def _swarm(ev: _Evaluator, rng, seed_pose, seed_fit, centre, radius_m: float, reach):
    """Phase 2: the particle swarm from the best seeds; returns the particles' bests (n, 3) and scores (n,)."""
    snap = None if reach is None else _reachable_snapper(reach, centre, radius_m)
    n = max(1, min(ev.query_cfg.pso_particles, len(seed_pose)))
    # The best seeds, placed on the ring in random order so that neighbours are not all one mode.
    order = rng.permutation(np.argsort(-seed_fit, kind="stable")[:n])
    pos, fit = seed_pose[order].copy(), seed_fit[order].copy()
    vmax = np.array([0.25 * radius_m, 0.25 * radius_m, 0.25 * math.pi])
    vel = rng.uniform(-1, 1, (n, 3)) * vmax * 0.3
    pbest, pbest_fit = pos.copy(), fit.copy()
    swarm_end = int(round((1.0 - REFINE_FRACTION) * ev.max_evaluations))
    iterations = max(1, ev.query_cfg.pso_iterations)
    ring = np.array([(np.arange(n) + o) % n for o in range(-RING, RING + 1)])  # (2R+1, n)
    it, stall = 0, 0
    while ev.evals < swarm_end and stall < 20:
        w = W_START + (W_END - W_START) * min(1.0, it / max(1, iterations - 1))
        local = pbest[ring[np.argmax(pbest_fit[ring], axis=0), np.arange(n)]]
        r1, r2 = rng.uniform(0, 1, (n, 3)), rng.uniform(0, 1, (n, 3))
        to_p, to_l = pbest - pos, local - pos
        to_p[:, 2], to_l[:, 2] = _wrap(to_p[:, 2]), _wrap(to_l[:, 2])
        vel = np.clip(w * vel + C_COGNITIVE * r1 * to_p + C_SOCIAL * r2 * to_l, -vmax, vmax)
        pos = pos + vel
        pos[:, :2] = _into_disc(pos[:, :2], centre, radius_m)
        if snap is not None:
            pos[:, :2] = snap(pos[:, :2])
        pos[:, 2] = _wrap(pos[:, 2])
        before = ev.evals
        fits = ev.pose_scores(pos, pbest_fit, swarm_end)
        for i in range(n):
            if fits[i] > pbest_fit[i]:
                pbest[i], pbest_fit[i] = pos[i].copy(), fits[i]
        stall = stall + 1 if ev.evals == before else 0
        it += 1
    return pbest, pbest_fit


def _pattern_search(ev: _Evaluator, pbest, pbest_fit, centre, radius_m: float) -> None:
    """Phase 3: pattern search from the best distinct poses until the budget is spent."""
    starts: list[np.ndarray] = []
    if ev.pose is not None:
        starts.append(np.array(ev.pose, dtype=np.float64))
    for i in np.argsort(-pbest_fit, kind="stable"):
        if pbest_fit[i] <= 0:
            break
        cand = pbest[i]
        if all(
            math.hypot(*(cand[:2] - s[:2])) > 0.5 or abs(float(_wrap(cand[2] - s[2]))) > math.radians(20)
            for s in starts
        ):
            starts.append(cand.copy())
    for start in starts:
        if ev.evals >= ev.max_evaluations:
            break
        cur = start.copy()
        ok, _ = ev.admissible(float(cur[0]), float(cur[1]), np.array([cur[2]]))
        if not ok[0]:
            continue
        cur_fit = ev.pose_score(cur) if ev.pose is None or not np.allclose(cur, ev.pose) else ev.score
        step = np.array([0.2, 0.2, math.radians(10.0)])
        min_step = np.array([0.01, 0.01, math.radians(0.5)])
        while ev.evals < ev.max_evaluations and np.any(step >= min_step):
            # One pass: each axis in turn, + then -, keeping the first move that improves; the moves left
            # in the pass are tried together from the current pose (ev.first_better).
            improved, axis = False, 0
            while True:
                moves = [(a, sign) for a in range(axis, 3) if step[a] >= min_step[a] for sign in (1.0, -1.0)]
                if not moves:
                    break
                cands = np.repeat(cur[None, :], len(moves), axis=0)
                for q, (a, sign) in enumerate(moves):
                    cands[q, a] += sign * step[a]
                cands[:, :2] = _into_disc(cands[:, :2], centre, radius_m)
                q, f = ev.first_better(cands, cur_fit)
                if q < 0:
                    break
                cur, cur_fit, improved = cands[q].copy(), f, True
                axis = moves[q][0] + 1
            if not improved:
                step = step * 0.5


def best_pose_pso(
    scorer: PoseScorerLike,
    near_xy: tuple[float, float],
    radius_m: float,
    query_cfg: QueryConfig | None = None,
    projector_cfg: ProjectorConfig | None = None,
    seed: int = 0,
    user_xy: tuple[float, float] | None = None,
    max_evaluations: int = 1000,
    reach: ReachMap | None = None,
) -> QueryResult:
    """Particle swarm over (x, y, yaw) inside the reachable part of the disc, scoring poses live.

    Three phases share the budget of ``max_evaluations`` score evaluations:

    1. seeding (30 %): positions spread evenly over the reachable part of the
       disc (farthest-point sampling), each scored at 8 yaws 45 degrees apart,
       so that every wall direction is within half a field of view of a sample;
    2. swarm (50 %): ``query_cfg.pso_particles`` particles start at the best
       seeds (at most two per position); inertia 0.9 -> 0.4, pulls 1.5 / 1.5
       toward the particle's best and the best of its ring neighbours (which
       keeps several walls in play), yaw differences taken on the circle,
       positions clamped into the disc and moved from unreachable cells to the
       nearest reachable cell;
    3. refinement (the rest): a pattern search (steps 0.2 m and 10 degrees,
       halved on failure) from the best pose, then from the next distinct ones.

    ``seed`` seeds every random choice (pass the run's ``Config.seed``).
    Only calls of the scorer count as evaluations; positions outside the
    reachable set, or breaking the user rule, score 0 without a call.  The
    reach map defaults to ``scorer.reach`` when the scorer has one.  A scorer
    with ``score_position(x, y, yaws)`` (all yaws of one position at once)
    is used for the seeding; each yaw still counts as one evaluation.  A
    scorer with ``score_positions`` and ``score_poses_above`` (many
    evaluations at once) gets the seeding, each swarm iteration and each
    pattern-search pass in one call: no evaluation depends on another of the
    same call, so the answer is the one of one evaluation at a time.  A
    :class:`~projscore.score.PoseScorer` is wrapped in a
    :class:`~projscore.score.single_pose.SinglePoseScorer` (a new one per query, so
    its visibility memo never outlives a change of the scorer's scenes).
    """
    query_cfg = query_cfg or QueryConfig()
    projector_cfg = projector_cfg or ProjectorConfig()
    t0 = time.perf_counter()
    nx, ny = _check_query(near_xy, radius_m)
    if max_evaluations < 1:
        raise ProjscoreError(f"max_evaluations must be >= 1, got {max_evaluations}")
    from .score import PoseScorer, SinglePoseScorer  # numba kernels: loaded only for live scoring

    if isinstance(scorer, PoseScorer):
        # Same scores bit for bit, a fraction of the work per evaluation (:mod:`projscore.score.single_pose`).
        scorer = SinglePoseScorer(scorer)
    reach = reach if reach is not None else getattr(scorer, "reach", None)
    rng = np.random.default_rng(seed)
    centre = (nx, ny)
    user = None if user_xy is None else (float(user_xy[0]), float(user_xy[1]))
    ev = _Evaluator(scorer, reach, user, query_cfg, projector_cfg, max_evaluations)
    common = dict(method="pso", near_xy=(nx, ny), radius_m=float(radius_m), user_xy=user)
    seeds = _seed_poses(ev, rng, centre, radius_m, reach)
    if seeds is None:
        why = f"no reachable position within {radius_m:g} m of ({nx:.2f}, {ny:.2f})"
        return _not_found(why, t0, evaluations=0, **common)
    pbest, pbest_fit = _swarm(ev, rng, *seeds, centre, radius_m, reach)
    _pattern_search(ev, pbest, pbest_fit, centre, radius_m)
    if ev.pose is None or ev.score <= 0:
        why = "no pose with a score > 0" + (" that keeps the user in view" if user is not None else "")
        why += f" found within {radius_m:g} m of ({nx:.2f}, {ny:.2f}) in {ev.evals} evaluations"
        return _not_found(why, t0, evaluations=ev.evals, **common)
    return _pso_result(ev, t0, common)


def _pso_result(ev: _Evaluator, t0: float, common: dict[str, Any]) -> QueryResult:
    """The :class:`QueryResult` of the best pose found (sizes from the corners where the result has none)."""
    x, y, yaw = ev.pose
    res, user = ev.result, common["user_xy"]
    corners = getattr(res, "corners", None)
    corners = None if corners is None else np.asarray(corners, dtype=np.float64)
    area = float(getattr(res, "area_m2", math.nan))
    diag = float(getattr(res, "diagonal_m", math.nan))
    if corners is not None and not math.isfinite(diag):
        diag = float(np.linalg.norm(corners[2] - corners[0]))
    if corners is not None and not math.isfinite(area):
        area = float(np.linalg.norm(corners[1] - corners[0]) * np.linalg.norm(corners[3] - corners[0]))
    return QueryResult(
        found=True,
        x=x,
        y=y,
        yaw_rad=yaw,
        robot_heading_rad=float(ev.heading),
        score=float(ev.score),
        wall_id=int(getattr(res, "wall_id", -1)),
        corners=corners,
        area_m2=area,
        diagonal_m=diag,
        distance_m=float(getattr(res, "distance_m", math.nan)),
        evaluations=ev.evals,
        seconds=time.perf_counter() - t0,
        user_distance_m=math.nan if user is None else math.hypot(user[0] - x, user[1] - y),
        **common,
    )
