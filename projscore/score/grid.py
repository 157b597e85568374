"""The score grid: every pose of the position grid over the reachable box, and its surfaces table."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from ..config import ScoreConfig
from ..types import ReachMap, ScoreGrid
from .kernels import YawBest
from .scorer import PoseScorer


def reachable_positions(grid: ScoreGrid, reach: ReachMap) -> np.ndarray:
    """(H, W) bool: the grid positions that lie in a reachable reach cell (the poses that cost scoring work)."""
    return reach.reachable_at(*grid.positions())


def grid_spec(reach: ReachMap, step_m: float) -> tuple[np.ndarray, tuple[int, int]]:
    """Origin (2,) and shape (H, W) of the position grid: multiples of ``step_m`` over the reachable box.

    With no reachable cell: a single point at the start (or the origin), aligned to the step.
    """
    step = float(step_m)
    reach_cells = np.argwhere(reach.reachable())
    g = reach.grid
    if reach_cells.size == 0:
        start = np.nan_to_num(np.asarray(reach.start_xy, dtype=np.float64))
        return np.round(start / step) * step, (1, 1)
    lo = g.origin_xy + reach_cells.min(0)[::-1] * g.resolution
    hi = g.origin_xy + (reach_cells.max(0)[::-1] + 1) * g.resolution
    i_lo = np.floor(lo / step + 1e-9).astype(np.int64)
    i_hi = np.ceil(hi / step - 1e-9).astype(np.int64)
    origin = i_lo * step
    shape = (int(i_hi[1] - i_lo[1] + 1), int(i_hi[0] - i_lo[0] + 1))
    return origin.astype(np.float64), shape


def score_grid(
    scorer: PoseScorer,
    score_cfg: ScoreConfig,
    progress: Callable[[int], None] | None = None,
    rows: slice | None = None,
) -> tuple[ScoreGrid, pd.DataFrame]:
    """Score every pose of the position grid (``score_cfg.step_m``, ``score_cfg.angles`` yaws from 0).

    Returns the :class:`ScoreGrid` and the surfaces table (one row per pose
    with score > 0, columns per docs/artifacts.md, ordered by iy, ix, k).
    With ``rows`` only those grid rows are scored (the others stay 0 / -1), so
    chunks combine by ``np.maximum`` and concatenation.  ``progress(n)`` is
    called with the number of positions finished since the last call.
    """
    grid, table, _ = score_grids([scorer], score_cfg, progress, rows)[0]
    return grid, table


def score_grids(
    scorers: Sequence[PoseScorer],
    score_cfg: ScoreConfig,
    progress: Callable[[int], None] | None = None,
    rows: slice | None = None,
) -> list[tuple[ScoreGrid, pd.DataFrame, float]]:
    """:func:`score_grid` of several scorers of one reach map in one pass over the positions.

    Per scorer: its grid, its surfaces table and the seconds spent in it.  Scorers on one
    :class:`~projscore.score.scorer.SharedWalls` cast each ray once per position; each result is the one
    :func:`score_grid` gives that scorer alone.  Every scorer's position grid and yaws must be
    ``score_cfg``'s.
    """
    sc = score_cfg
    for scorer in scorers:
        if scorer.reach is not scorers[0].reach:
            raise ValueError("score_grids: the scorers score different reach maps")
        if (float(scorer.score_cfg.step_m), int(scorer.score_cfg.angles)) != (
            float(sc.step_m),
            int(sc.angles),
        ):
            raise ValueError("score_grids: a scorer's position grid or yaws differ from score_cfg's")
    origin, (h, w) = grid_spec(scorers[0].reach, sc.step_m)
    k = int(sc.angles)
    yaws = 2.0 * np.pi * np.arange(k) / k
    n = len(scorers)
    score = [np.zeros((h, w, k), dtype=np.float32) for _ in range(n)]
    wall_id = [np.full((h, w, k), -1, dtype=np.int16) for _ in range(n)]
    hits: list[list[tuple[int, int, float, float, YawBest]]] = [[] for _ in range(n)]
    seconds = [0.0] * n
    xs = origin[0] + np.arange(w) * sc.step_m
    ys = origin[1] + np.arange(h) * sc.step_m
    reachable = scorers[0].reach.reachable_at(*np.meshgrid(xs, ys))
    row_range = range(h)[rows] if rows is not None else range(h)
    for iy in row_range:
        y = float(ys[iy])
        for ix in np.flatnonzero(reachable[iy]).tolist():
            x = float(xs[ix])
            for j, scorer in enumerate(scorers):
                t0 = time.perf_counter()
                best = scorer.best_per_yaw_reachable(x, y, yaws)
                if (best.wall >= 0).any():
                    score[j][iy, ix] = best.score
                    wall_id[j][iy, ix] = best.wall
                    hits[j].append((ix, iy, x, y, best))
                seconds[j] += time.perf_counter() - t0
        if progress is not None:
            progress(w)
    out = []
    for j in range(n):
        t0 = time.perf_counter()
        table = surfaces_table(scorers[j], hits[j], yaws)
        seconds[j] += time.perf_counter() - t0
        grid = ScoreGrid(
            origin_xy=origin, step_m=float(sc.step_m), yaw_rad=yaws, score=score[j], wall_id=wall_id[j]
        )
        out.append((grid, table, seconds[j]))
    return out


def surfaces_table(
    scorer: PoseScorer, hits: Sequence[tuple[int, int, float, float, YawBest]], yaws: np.ndarray
) -> pd.DataFrame:
    """The surfaces table of the positions ``hits`` (ix, iy, x, y and the position's :class:`YawBest`, in
    table order): :func:`surfaces_frame` of their :func:`surface_record` rows, computed in one call."""
    if not hits:
        return surfaces_frame([])
    k = yaws.size
    best = YawBest(*(np.concatenate(parts) for parts in zip(*(h[4] for h in hits))))
    grid_ix = np.repeat([h[0] for h in hits], k)
    grid_iy = np.repeat([h[1] for h in hits], k)
    xy = np.repeat(np.array([(h[2], h[3]) for h in hits], dtype=np.float64), k, axis=0)
    surf = scorer.surfaces_at(xy, best)
    sel = np.flatnonzero(best.wall >= 0)
    record = {
        "ix": grid_ix[sel],
        "iy": grid_iy[sel],
        "k": sel % k,
        "x": xy[sel, 0],
        "y": xy[sel, 1],
        "yaw_rad": np.tile(yaws, len(hits))[sel],
        "wall_id": best.wall[sel],
        "corners": surf["corners"][sel].reshape(sel.size, 12),
        **{name: surf[name][sel] for name in ("area_m2", "diagonal_m", "distance_m", "incidence_rad")},
        "score": best.score[sel],
    }
    return surfaces_frame([record])


def surface_record(
    scorer: PoseScorer, ix: int, iy: int, x: float, y: float, yaws: np.ndarray, best: YawBest
) -> dict[str, np.ndarray]:
    """The surfaces-table columns of grid position (ix, iy) at (x, y): one entry per yaw with a wall."""
    surf = scorer.surfaces(x, y, best)
    sel = np.flatnonzero(best.wall >= 0)
    return {
        "ix": np.full(sel.size, ix),
        "iy": np.full(sel.size, iy),
        "k": sel,
        "x": np.full(sel.size, x),
        "y": np.full(sel.size, y),
        "yaw_rad": yaws[sel],
        "wall_id": best.wall[sel],
        "corners": surf["corners"][sel].reshape(sel.size, 12),
        **{name: surf[name][sel] for name in ("area_m2", "diagonal_m", "distance_m", "incidence_rad")},
        "score": best.score[sel],
    }


def surfaces_frame(records: list[dict[str, np.ndarray]]) -> pd.DataFrame:
    """The surfaces table of :func:`surface_record` rows, in order (columns: ``projscore.io.scores.SURFACE_COLUMNS``)."""

    def cat(name: str, width: int = 0) -> np.ndarray:
        if not records:
            return np.zeros((0, width)) if width else np.zeros(0)
        return np.concatenate([r[name] for r in records])

    corners = cat("corners", 12)
    data: dict[str, np.ndarray] = {
        "ix": cat("ix").astype(np.int32),
        "iy": cat("iy").astype(np.int32),
        "k": cat("k").astype(np.int32),
        "x": cat("x").astype(np.float64),
        "y": cat("y").astype(np.float64),
        "yaw_rad": cat("yaw_rad").astype(np.float64),
        "wall_id": cat("wall_id").astype(np.int16),
    }
    names = [f"c{i}{a}" for i in range(4) for a in "xyz"]
    for j, name in enumerate(names):
        data[name] = corners[:, j].astype(np.float64)
    for name in ("area_m2", "diagonal_m", "distance_m", "incidence_rad"):
        data[name] = cat(name).astype(np.float64)
    data["score"] = cat("score").astype(np.float64)
    return pd.DataFrame(data)
