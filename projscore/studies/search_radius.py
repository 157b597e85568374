"""The search-radius study (paper 4.2, Figure 3a) and the pose selection it shares with 4.3.

A robot at a random reachable start is told to project somewhere within a
search radius ``r``.  It takes the best-scoring precomputed grid pose (the
maximum over positions within ``r`` and over yaws); the attempt succeeds when
that pose's rectangle has a diagonal of at least ``study.success_diagonal_m``
(2 x 15.1 inches).  The radius is measured two ways: as the straight-line
distance (the paper) and as the geodesic, driven-path distance over the
reachability map's traversable cells (8-connected Dijkstra from the start).

Choices the paper leaves open, made here:

* Starts are reachable cells of ``reach.npz`` (finite ``cost_m`` and
  traversable), placed at the cell centre.  A dataset's starts are drawn by
  picking a scene uniformly, then a reachable cell uniformly within it, so
  every scene weighs the same whatever its size (``weighting="area"`` draws
  cells uniformly over all scenes instead).
* By default the same ``samples_per_radius`` starts serve every radius
  (common random numbers): curves then differ between radii only by the
  radius, not by sampling noise, and one Dijkstra per start serves all radii.
  ``resample_per_radius=True`` draws fresh starts for each radius.
* Ties in the best score are broken by the smaller distance to the start
  (the robot drives less), then by grid order.  A start with no scoring pose
  within the radius fails and has no selected pose.
* The geodesic distance of a grid point is the minimum, over the 2 x 2 reach
  cells around it, of the cell's Dijkstra cost plus the straight step from
  the cell centre to the point (exact when the point is a cell centre).
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ..config import StudyConfig
from ..types import ReachMap, ScoreGrid

METRICS: tuple[str, ...] = ("euclidean", "geodesic")
"""How the search radius (and the driven distance) is measured."""
_EPS_M = 1e-9


@dataclass(frozen=True)
class RadiusScene:
    """One scene reduced to what the radius and distance studies need."""

    scene_id: str
    points_xy: np.ndarray
    """(P, 2) float64 grid positions, metres (row-major over the score grid)."""
    best_score: np.ndarray
    """(P,) float64 best score over yaws per position (0 = nothing)."""
    best_diagonal_m: np.ndarray
    """(P,) float64 diagonal of the best yaw's rectangle, metres (0 = nothing)."""
    best_yaw_index: np.ndarray
    """(P,) int64 index k of the best yaw."""
    reach: ReachMap


def radii_m(study: StudyConfig) -> np.ndarray:
    """The study radii: radius_min_m to radius_max_m by radius_step_m, inclusive, metres."""
    n = int(np.floor((study.radius_max_m - study.radius_min_m) / study.radius_step_m + 1e-6)) + 1
    return np.round(study.radius_min_m + np.arange(n) * study.radius_step_m, 9)


def radius_scene(scene_id: str, scores: ScoreGrid, surfaces: pd.DataFrame, reach: ReachMap) -> RadiusScene:
    """Reduce a scene's score grid and surfaces to best-over-yaw score and diagonal per position."""
    h, w, _ = scores.score.shape
    score = np.asarray(scores.score, dtype=np.float64)
    k_best = np.argmax(score, axis=2)  # first yaw on ties
    best = np.take_along_axis(score, k_best[..., None], axis=2)[..., 0]
    diag = np.zeros(score.shape, dtype=np.float64)
    if len(surfaces):
        iy = surfaces["iy"].to_numpy(np.int64)
        ix = surfaces["ix"].to_numpy(np.int64)
        k = surfaces["k"].to_numpy(np.int64)
        ok = (iy >= 0) & (iy < h) & (ix >= 0) & (ix < w) & (k >= 0) & (k < score.shape[2])
        diag[iy[ok], ix[ok], k[ok]] = surfaces["diagonal_m"].to_numpy(np.float64)[ok]
    best_diag = np.take_along_axis(diag, k_best[..., None], axis=2)[..., 0]
    best_diag = np.where(best > 0, best_diag, 0.0)
    xs, ys = scores.positions()
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    return RadiusScene(scene_id, pts, best.ravel(), best_diag.ravel(), k_best.ravel().astype(np.int64), reach)


# ----------------------------------------------------------------- starts


def start_cells(reach: ReachMap) -> np.ndarray:
    """(n, 2) int64 (row, col) of the reach cells a start may be drawn from, row-major order."""
    ok = np.isfinite(reach.cost_m) & reach.traversable
    return np.argwhere(ok).astype(np.int64)


def sample_starts(
    scenes: Sequence[RadiusScene], n: int, rng: np.random.Generator, weighting: str = "scene"
) -> np.ndarray:
    """(n, 3) int64 rows (scene index, row, col) of random reachable start cells.

    ``weighting="scene"``: scene uniformly among scenes with a reachable cell, then a cell uniformly;
    ``weighting="area"``: a cell uniformly among all reachable cells of all scenes.
    """
    cells = [start_cells(s.reach) for s in scenes]
    usable = [i for i, c in enumerate(cells) if len(c)]
    if not usable or n <= 0:
        return np.zeros((0, 3), dtype=np.int64)
    if weighting == "scene":
        which = np.asarray(usable)[rng.integers(0, len(usable), size=n)]
        out = np.empty((n, 3), dtype=np.int64)
        for j, si in enumerate(which):
            out[j] = (si, *cells[si][rng.integers(0, len(cells[si]))])
        return out
    if weighting == "area":
        counts = np.array([len(cells[i]) for i in usable])
        flat = rng.integers(0, int(counts.sum()), size=n)
        bounds = np.cumsum(counts)
        pos = np.searchsorted(bounds, flat, side="right")
        out = np.empty((n, 3), dtype=np.int64)
        for j, (p, f) in enumerate(zip(pos, flat)):
            si = usable[p]
            local = f - (bounds[p] - counts[p])
            out[j] = (si, *cells[si][local])
        return out
    raise ValueError(f"weighting must be 'scene' or 'area', got {weighting!r}")


# ----------------------------------------------------------------- geodesic


def _grid_graph(traversable: np.ndarray, resolution_m: float) -> coo_matrix:
    """8-connected graph over traversable cells (node = flat index), edge weights in metres."""
    h, w = traversable.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, wts = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = traversable[r0:r1, c0:c1] & traversable[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        ia = idx[r0:r1, c0:c1][a]
        ib = idx[r0 + dr : r1 + dr, c0 + dc : c1 + dc][a]
        wt = resolution_m * (np.sqrt(2.0) if dr and dc else 1.0)
        rows += [ia, ib]
        cols += [ib, ia]
        wts += [np.full(ia.size, wt), np.full(ia.size, wt)]
    r = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    v = np.concatenate(wts) if wts else np.zeros(0)
    return coo_matrix((v, (r, c)), shape=(h * w, h * w)).tocsr()


def geodesic_from_cells(reach: ReachMap, cells_rc: np.ndarray, limit_m: float = np.inf) -> np.ndarray:
    """(n, H, W) float64 driven-path metres from each start cell over traversable cells (inf = not reached)."""
    h, w = reach.traversable.shape
    if len(cells_rc) == 0:
        return np.zeros((0, h, w))
    graph = _grid_graph(np.asarray(reach.traversable, bool), reach.grid.resolution)
    src = cells_rc[:, 0] * w + cells_rc[:, 1]
    dist = dijkstra(graph, directed=False, indices=src, limit=limit_m)
    return np.asarray(dist).reshape(len(src), h, w)


def geodesic_to_points(reach: ReachMap, cell_dist: np.ndarray, points_xy: np.ndarray) -> np.ndarray:
    """(n, P) geodesic metres to points: min over the 2 x 2 cells around a point of cost + step to it."""
    h, w = reach.traversable.shape
    res = reach.grid.resolution
    fx = (points_xy[:, 0] - reach.grid.origin_xy[0]) / res - 0.5
    fy = (points_xy[:, 1] - reach.grid.origin_xy[1]) / res - 0.5
    c0 = np.floor(fx + 1e-9).astype(np.int64)
    r0 = np.floor(fy + 1e-9).astype(np.int64)
    best = np.full((cell_dist.shape[0], points_xy.shape[0]), np.inf)
    for dr in (0, 1):
        for dc in (0, 1):
            r, c = r0 + dr, c0 + dc
            ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
            if not ok.any():
                continue
            cx = reach.grid.origin_xy[0] + (c[ok] + 0.5) * res
            cy = reach.grid.origin_xy[1] + (r[ok] + 0.5) * res
            step = np.hypot(points_xy[ok, 0] - cx, points_xy[ok, 1] - cy)
            cand = cell_dist[:, r[ok], c[ok]] + step[None, :]
            best[:, ok] = np.minimum(best[:, ok], cand)
    return best


# ----------------------------------------------------------------- selection


def _select_prefix(dist: np.ndarray, score: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Index of the selected point for each radius (-1 = no scoring point within it).

    Points are visited by increasing distance; the running best keeps the first
    (nearest) point reaching a new maximum, so ties go to the nearer point.
    """
    order = np.lexsort((np.arange(dist.size), dist))
    d = dist[order]
    s = score[order]
    prev = np.concatenate([[0.0], np.maximum.accumulate(s)[:-1]])
    is_new = s > prev  # strictly better than everything nearer; score 0 never selects
    run = np.maximum.accumulate(np.where(is_new, np.arange(s.size), -1))
    n_within = np.searchsorted(d, radii + _EPS_M, side="right")
    out = np.full(radii.size, -1, dtype=np.int64)
    has = n_within > 0
    pick = run[np.maximum(n_within - 1, 0)]
    ok = has & (pick >= 0)
    out[ok] = order[pick[ok]]
    return out


def _start_distances(
    scene: RadiusScene, cells: np.ndarray, radii: np.ndarray, metrics: Sequence[str]
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Start positions (n, 2) of reach cells (n, 2) and their (n, P) straight-line and geodesic distances.

    The geodesic distances (None unless ``geodesic`` is among ``metrics``) are
    cut off a little beyond the largest radius.
    """
    res = scene.reach.grid.resolution
    start_xy = scene.reach.grid.origin_xy + (cells[:, ::-1] + 0.5) * res
    d_euc = np.hypot(
        scene.points_xy[None, :, 0] - start_xy[:, 0, None],
        scene.points_xy[None, :, 1] - start_xy[:, 1, None],
    )
    d_geo = None
    if "geodesic" in metrics:
        cell_dist = geodesic_from_cells(scene.reach, cells, limit_m=float(radii.max()) + res * 2)
        d_geo = geodesic_to_points(scene.reach, cell_dist, scene.points_xy)
    return start_xy, d_euc, d_geo


def _selection_record(
    scene: RadiusScene,
    metric: str,
    start: int,
    start_xy: np.ndarray,
    radii: np.ndarray,
    picks: np.ndarray,
    d_euc: np.ndarray,
    d_geo: np.ndarray | None,
    success_diagonal_m: float,
) -> pd.DataFrame:
    """The rows of one start and metric: the selected point per radius (``picks``, -1 = none)."""
    found = picks >= 0
    p = np.where(found, picks, 0)
    de = np.where(found, d_euc[p], np.nan)
    dg = np.where(found, d_geo[p], np.nan) if d_geo is not None else np.full(p.size, np.nan)
    diag = np.where(found, scene.best_diagonal_m[p], 0.0)
    return pd.DataFrame(
        {
            "metric": metric,
            "radius_m": radii,
            "start": start,
            "scene_id": scene.scene_id,
            "start_x": start_xy[0],
            "start_y": start_xy[1],
            "found": found,
            "x": np.where(found, scene.points_xy[p, 0], np.nan),
            "y": np.where(found, scene.points_xy[p, 1], np.nan),
            "k": np.where(found, scene.best_yaw_index[p], -1),
            "score": np.where(found, scene.best_score[p], 0.0),
            "diagonal_m": diag,
            "success": found & (diag >= success_diagonal_m - _EPS_M),
            "distance_euclidean_m": de,
            "distance_geodesic_m": dg,
            "distance_m": de if metric == "euclidean" else dg,
        }
    )


def select_poses(
    scenes: Sequence[RadiusScene],
    starts: np.ndarray,
    radii: np.ndarray,
    success_diagonal_m: float,
    metrics: Sequence[str] = METRICS,
    radius_index: np.ndarray | None = None,
) -> pd.DataFrame:
    """Per start, radius and metric: the selected pose and whether it succeeds.

    ``starts`` is (n, 3) (scene index, reach row, reach col).  With
    ``radius_index`` (n,), start j serves only radius ``radii[radius_index[j]]``;
    without it, every start serves every radius.  Columns: metric, radius_m,
    start, scene_id, start_x, start_y, found, x, y, k, score, diagonal_m,
    success, distance_euclidean_m, distance_geodesic_m, distance_m (in the
    row's metric; NaN when nothing was found).
    """
    radii = np.asarray(radii, dtype=np.float64)
    records: list[pd.DataFrame] = []
    for si in sorted({int(s) for s in starts[:, 0]}):
        scene = scenes[si]
        rows = np.flatnonzero(starts[:, 0] == si)
        start_xy, d_euc, d_geo = _start_distances(scene, starts[rows, 1:], radii, metrics)
        for metric in metrics:
            dm = d_euc if metric == "euclidean" else d_geo
            if dm is None:
                raise ValueError(f"unknown metric {metric!r}")
            for j, row in enumerate(rows):
                rad_sel = np.arange(radii.size) if radius_index is None else np.array([radius_index[row]])
                picks = _select_prefix(dm[j], scene.best_score, radii[rad_sel])
                geo = None if d_geo is None else d_geo[j]
                records.append(
                    _selection_record(
                        scene,
                        metric,
                        int(row),
                        start_xy[j],
                        radii[rad_sel],
                        picks,
                        d_euc[j],
                        geo,
                        success_diagonal_m,
                    )  # fmt: skip
                )
    if not records:
        return pd.DataFrame(columns=_SELECTION_COLUMNS)
    out = pd.concat(records, ignore_index=True)
    return out.sort_values(["metric", "radius_m", "start"], kind="stable").reset_index(drop=True)


_SELECTION_COLUMNS = [
    "metric",
    "radius_m",
    "start",
    "scene_id",
    "start_x",
    "start_y",
    "found",
    "x",
    "y",
    "k",
    "score",
    "diagonal_m",
    "success",
    "distance_euclidean_m",
    "distance_geodesic_m",
    "distance_m",
]


def dataset_rng(seed: int, dataset: str) -> np.random.Generator:
    """The start-sampling RNG of one dataset: depends on the seed and the dataset name only."""
    return np.random.default_rng([int(seed), zlib.crc32(dataset.encode("utf-8"))])


def dataset_selections(
    dataset: str,
    scenes: Sequence[RadiusScene],
    study: StudyConfig,
    seed: int,
    *,
    weighting: str = "scene",
    resample_per_radius: bool = False,
    metrics: Sequence[str] = METRICS,
) -> pd.DataFrame:
    """Sample the starts of one dataset and select poses for every radius and metric."""
    radii = radii_m(study)
    rng = dataset_rng(seed, dataset)
    n = study.samples_per_radius
    if resample_per_radius:
        starts = sample_starts(scenes, n * radii.size, rng, weighting)
        radius_index = np.repeat(np.arange(radii.size), n)[: len(starts)]
    else:
        starts = sample_starts(scenes, n, rng, weighting)
        radius_index = None
    sel = select_poses(scenes, starts, radii, study.success_diagonal_m, metrics, radius_index)
    sel.insert(0, "dataset", dataset)
    return sel


def success_table(selections: pd.DataFrame) -> pd.DataFrame:
    """Figure 3a as a tidy table: dataset, metric, radius_m, success_pct, n (stable order)."""
    cols = ["dataset", "metric", "radius_m", "success_pct", "n"]
    if selections.empty:
        return pd.DataFrame(columns=cols)
    g = selections.groupby(["dataset", "metric", "radius_m"], sort=True)
    out = g["success"].agg(["mean", "size"]).reset_index()
    out["success_pct"] = 100.0 * out["mean"]
    out = out.rename(columns={"size": "n"})[cols]
    return out.reset_index(drop=True)
