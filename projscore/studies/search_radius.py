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

import hashlib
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


def select_prefix(dist: np.ndarray, score: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Index of the selected point for each radius (-1 = no scoring point within it), one start.

    Points are visited by increasing distance; the running best keeps the first
    (nearest) point reaching a new maximum, so ties go to the nearer point.
    The straightforward form of :func:`select_within_radii`, kept as its reference.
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


def select_within_radii(dist: np.ndarray, score: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(n, R) index of the selected point of each start (row of ``dist`` (n, P)) and radius (-1 = none).

    ``radii`` is (R,) for every start or (n, R) per start.  The rule of
    :func:`select_prefix` for all starts at once.
    """
    n, size = dist.shape
    radii = np.broadcast_to(np.asarray(radii, dtype=np.float64), (n, np.shape(radii)[-1]))
    order = np.argsort(dist, axis=1, kind="stable")  # ties in distance: grid order
    d = np.take_along_axis(dist, order, axis=1)
    s = score[order]
    prev = np.concatenate([np.zeros((n, 1)), np.maximum.accumulate(s, axis=1)[:, :-1]], axis=1)
    run = np.maximum.accumulate(np.where(s > prev, np.arange(size), -1), axis=1)
    n_within = np.stack([np.searchsorted(d[j], radii[j] + _EPS_M, side="right") for j in range(n)])
    n_within = n_within.reshape(radii.shape)
    pick = np.take_along_axis(run, np.maximum(n_within - 1, 0), axis=1)
    ok = (n_within > 0) & (pick >= 0)
    return np.where(ok, np.take_along_axis(order, np.maximum(pick, 0), axis=1), -1)


@dataclass(frozen=True)
class StartDistances:
    """The starts drawn in one scene and their distances to every grid point of it."""

    rows: np.ndarray
    """(n,) int64 indices of these starts in the dataset's start array."""
    start_xy: np.ndarray
    """(n, 2) start positions (reach cell centres), metres."""
    euclidean_m: np.ndarray
    """(n, P) straight-line metres to each grid point."""
    geodesic_m: np.ndarray | None
    """(n, P) driven-path metres, cut off a little beyond the largest radius (None when not asked)."""


def start_distances(
    scene: RadiusScene, rows: np.ndarray, cells: np.ndarray, radii: np.ndarray, metrics: Sequence[str]
) -> StartDistances:
    """The distances of the starts ``rows`` at reach cells ``cells`` (n, 2) of ``scene``.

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
    return StartDistances(np.asarray(rows, dtype=np.int64), start_xy, d_euc, d_geo)


def scene_start_distances(
    scenes: Sequence[RadiusScene], starts: np.ndarray, radii: np.ndarray, metrics: Sequence[str]
) -> dict[int, StartDistances]:
    """Scene index -> the distances of the starts ``starts`` (n, 3) drawn in it."""
    out = {}
    for si in sorted({int(s) for s in starts[:, 0]}):
        rows = np.flatnonzero(starts[:, 0] == si)
        out[si] = start_distances(scenes[si], rows, starts[rows, 1:], np.asarray(radii, np.float64), metrics)
    return out


def _selection_columns(
    scene: RadiusScene,
    metric: str,
    dist: StartDistances,
    radii: np.ndarray,
    picks: np.ndarray,
    success_diagonal_m: float,
    geodesic: bool,
) -> dict[str, np.ndarray]:
    """The rows of one scene's starts and one metric, start-major: the selected point per start and
    radius (``radii`` and ``picks`` (n, R), -1 = none); ``distance_geodesic_m`` is NaN unless ``geodesic``."""
    n, r = picks.shape
    found = picks >= 0
    p = np.where(found, picks, 0)
    de = np.where(found, np.take_along_axis(dist.euclidean_m, p, axis=1), np.nan)
    if geodesic and dist.geodesic_m is not None:
        dg = np.where(found, np.take_along_axis(dist.geodesic_m, p, axis=1), np.nan)
    else:
        dg = np.full(p.shape, np.nan)
    diag = np.where(found, scene.best_diagonal_m[p], 0.0)
    columns = {
        "metric": np.full(n * r, metric, dtype=object),
        "radius_m": radii.ravel(),
        "start": np.repeat(dist.rows, r),
        "scene_id": np.full(n * r, scene.scene_id, dtype=object),
        "start_x": np.repeat(dist.start_xy[:, 0], r),
        "start_y": np.repeat(dist.start_xy[:, 1], r),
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
    return {name: np.asarray(v).ravel() for name, v in columns.items()}


def select_poses(
    scenes: Sequence[RadiusScene],
    starts: np.ndarray,
    radii: np.ndarray,
    success_diagonal_m: float,
    metrics: Sequence[str] = METRICS,
    radius_index: np.ndarray | None = None,
    distances: dict[int, StartDistances] | None = None,
) -> pd.DataFrame:
    """Per start, radius and metric: the selected pose and whether it succeeds.

    ``starts`` is (n, 3) (scene index, reach row, reach col).  With
    ``radius_index`` (n,), start j serves only radius ``radii[radius_index[j]]``;
    without it, every start serves every radius.  ``distances``
    (:func:`scene_start_distances` of these starts, radii and metrics) saves
    measuring them again.  Columns: metric, radius_m,
    start, scene_id, start_x, start_y, found, x, y, k, score, diagonal_m,
    success, distance_euclidean_m, distance_geodesic_m, distance_m (in the
    row's metric; NaN when nothing was found).
    """
    radii = np.asarray(radii, dtype=np.float64)
    if distances is None:
        distances = scene_start_distances(scenes, starts, radii, metrics)
    parts: list[dict[str, np.ndarray]] = []
    for si, dist in sorted(distances.items()):
        scene = scenes[si]
        if radius_index is None:
            row_radii = np.broadcast_to(radii, (dist.rows.size, radii.size))
        else:
            row_radii = radii[np.asarray(radius_index)[dist.rows]][:, None]
        for metric in metrics:
            dm = dist.euclidean_m if metric == "euclidean" else dist.geodesic_m
            if metric not in METRICS or dm is None:
                raise ValueError(f"unknown metric {metric!r}")
            picks = select_within_radii(dm, scene.best_score, row_radii)
            parts.append(
                _selection_columns(
                    scene, metric, dist, row_radii, picks, success_diagonal_m, "geodesic" in metrics
                )
            )
    if not parts:
        return pd.DataFrame(columns=_SELECTION_COLUMNS)
    out = pd.DataFrame({c: np.concatenate([p[c] for p in parts]) for c in _SELECTION_COLUMNS})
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


def _scene_key(scene: RadiusScene) -> tuple:
    """What a scene's starts and distances depend on: its id, reach grid, reachable and traversable
    cells and grid positions (digests of the arrays)."""
    reach = scene.reach
    digest = hashlib.blake2b(digest_size=16)
    for a in (reach.traversable, np.isfinite(reach.cost_m), reach.grid.origin_xy, scene.points_xy):
        digest.update(np.ascontiguousarray(a).tobytes())
    return (scene.scene_id, reach.grid.shape, float(reach.grid.resolution), digest.hexdigest())


class SharedStarts:
    """The starts of each dataset and their distances, drawn and measured once for every scoring method.

    The methods of a run share the reach maps and the score grid's positions,
    hence the starts and their distances; an entry serves a call only when
    its scenes' reach grids, reachable and traversable cells and positions
    are those it was made from (otherwise it is made again).
    """

    def __init__(self) -> None:
        self._entries: dict[tuple, tuple[np.ndarray, np.ndarray | None, dict[int, StartDistances]]] = {}

    def starts(
        self,
        dataset: str,
        scenes: Sequence[RadiusScene],
        study: StudyConfig,
        seed: int,
        weighting: str,
        resample_per_radius: bool,
        metrics: Sequence[str],
    ) -> tuple[np.ndarray, np.ndarray | None, dict[int, StartDistances]]:
        """(starts, radius index or None, distances) of ``dataset`` (see :func:`dataset_selections`)."""
        radii = radii_m(study)
        key = (
            dataset, int(seed), weighting, bool(resample_per_radius), study.samples_per_radius,
            radii.tobytes(), tuple(_scene_key(s) for s in scenes),
        )  # fmt: skip
        entry = self._entries.get(key)
        geodesic = "geodesic" in metrics
        if entry is None or (geodesic and any(d.geodesic_m is None for d in entry[2].values())):
            starts, radius_index = draw_starts(scenes, study, seed, dataset, weighting, resample_per_radius)
            wanted = METRICS if geodesic else tuple(metrics)
            entry = (starts, radius_index, scene_start_distances(scenes, starts, radii, wanted))
            self._entries[key] = entry
        return entry


def draw_starts(
    scenes: Sequence[RadiusScene],
    study: StudyConfig,
    seed: int,
    dataset: str,
    weighting: str = "scene",
    resample_per_radius: bool = False,
) -> tuple[np.ndarray, np.ndarray | None]:
    """(starts (n, 3), radius index (n,) or None) of one dataset: ``samples_per_radius`` starts serving
    every radius, or as many fresh ones per radius (``resample_per_radius``)."""
    radii = radii_m(study)
    rng = dataset_rng(seed, dataset)
    n = study.samples_per_radius
    if resample_per_radius:
        starts = sample_starts(scenes, n * radii.size, rng, weighting)
        return starts, np.repeat(np.arange(radii.size), n)[: len(starts)]
    return sample_starts(scenes, n, rng, weighting), None


def dataset_selections(
    dataset: str,
    scenes: Sequence[RadiusScene],
    study: StudyConfig,
    seed: int,
    *,
    weighting: str = "scene",
    resample_per_radius: bool = False,
    metrics: Sequence[str] = METRICS,
    shared: SharedStarts | None = None,
) -> pd.DataFrame:
    """Sample the starts of one dataset and select poses for every radius and metric.

    ``shared`` keeps the starts and their distances for the next call on the
    same reach maps and positions (another scoring method of the run).
    """
    shared = shared or SharedStarts()
    starts, radius_index, distances = shared.starts(
        dataset, scenes, study, seed, weighting, resample_per_radius, metrics
    )
    sel = select_poses(
        scenes, starts, radii_m(study), study.success_diagonal_m, metrics, radius_index, distances
    )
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
