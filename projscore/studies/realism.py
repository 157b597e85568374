"""How hard a dataset's homes are: the realism table of a scored run, one row per dataset.

Every statistic is computed the same way for real scans and for synthetic
homes, from the run's artifacts only (``map.npz``, ``walls.json`` +
``walls.npz``, ``reach.npz``, ``scores.npz``, ``surfaces.parquet``), so the
rows of real ScanNet scans and of the synthetic ScanNet profile can be put
side by side.  Per scene:

* ``floor_area_m2``: observed floor, the floor-plane area of the map columns
  holding a floor-labelled cell (voxel size squared each).
* ``reachable_share``: reachable area of ``reach.npz`` (finite cost,
  traversable) over the observed floor area.
* ``walls``, ``wall_length_m``: extracted wall segments and their summed length.
* ``free_wall_share``: of the wall-labelled cells in the projection band
  (:data:`PROJECTION_BAND_M` above the floor), the share with no obstruction
  within ``clearance_m`` in front (no other labelled cell but floor and
  ceiling whose mean lies in the prism from one voxel behind the cell's plane
  to ``clearance_m`` into the room over the cell, grown by half a voxel along
  the wall and in height).  The wall's plane and front side come from the
  cell's NDT covariance (its smallest eigenvector) and the side facing
  observed floor.  For synthetic scenes ``gt_free_wall_share`` gives the
  exact figure of the ground-truth masks over the same band.
* ``median_best_score``, ``p90_best_score``: over the score grid positions
  that are reachable, the best score over yaws (0 where none).
* ``success_cell_share``: share of those positions whose best-scoring pose
  succeeds (rectangle diagonal >= ``study.success_diagonal_m``, as in
  :mod:`.search_radius`); ``no_success`` is 1 when no position does.
* ``success_cell_share_where_any``: the same share in scenes where some
  position succeeds (NaN where none does), so its mean over scenes is the
  share of reachable cells with a success *within rooms that have one*: how
  much of a room with a usable wall cannot use it without moving.
* ``wall_found_share``: share of the wall-labelled cells in the projection
  band whose mean lies within :data:`FOUND_DISTANCE_M` of an extracted
  segment (floor-plane distance to the segment, height within its z range
  grown by one voxel).
* ``segments_per_wall``: per labelled wall instance with at least
  :data:`MIN_INSTANCE_CELLS` cells in the band, the number of extracted
  segments that hold at least a fifth of its found cells; averaged.

Per dataset, the search-radius success (Euclidean radius, the study's own
start sampling, :func:`.search_radius.dataset_selections`) is added at
:data:`TABLE_RADII_M`, and ``success_gain_0.2_1.2m``: the points of success
gained from 0.2 m to 1.2 m (what a short drive buys), and the driven distance of Figure 3b:
``driven_distance_10m``, its mean at the study's largest radius, and ``radius_driven_2.5m``, the
smallest radius where it reaches the paper's 2.5 m limit.  Scene statistics are averaged over scenes (each scene
weighs the same, as the study's start sampling does) and their range over
scenes is kept; the score distribution is also pooled over all reachable
positions of the dataset.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from ..config import StudyConfig
from ..io.maps import load_voxel_map
from ..io.scene_folder import SceneFolder
from ..types import NYU40_CEILING, NYU40_FLOOR, NYU40_WALL, VoxelMap, WallSet
from .distance import DISTANCE_LIMIT_M, distance_table, first_radius_reaching
from .loader import RunData, SceneData, load_run
from .search_radius import (
    SharedStarts,
    dataset_rng,
    dataset_selections,
    radius_scene,
    sample_starts,
    select_poses,
)

PROJECTION_BAND_M = (0.5, 2.0)
"""Heights above the floor where the study's images land, metres: a 16:9 image of the success
diagonal (0.38 m tall) up to 2 m wide, lit from 1.2 m at 1-5 m, sits in this band; below it stand
skirting furniture and sockets, above it hand-held scans often lose the wall."""
CLEARANCE_M = 0.6
"""Depth in front of a wall that must be empty for the wall to count as free, metres."""
FOUND_DISTANCE_M = 0.1
"""A labelled wall cell is found when its mean lies this close to an extracted segment, metres."""
MIN_INSTANCE_CELLS = 10
"""Wall instances with fewer cells in the band (0.1 m^2 at 0.1 m voxels) are not counted."""
TABLE_RADII_M = (0.2, 0.6, 1.2, 2.0, 5.0, 10.0)
"""Search radii of the table's success curve, metres."""

GAIN_RADII_M = (0.2, 1.2)
"""The short drive whose success gain the table gives: from the first radius to the second, metres."""
GAIN_COLUMN = "success_gain_0.2_1.2m"
"""Column of the dataset table: success at ``GAIN_RADII_M[1]`` less success at ``GAIN_RADII_M[0]``, points."""
DISTANCE_COLUMN = "driven_distance_10m"
"""Column of the dataset table: mean straight-line distance from the start to the chosen pose at the
study's largest radius (Figure 3b's last point; 10 m by default), metres."""
CROSSING_COLUMN = "radius_driven_2.5m"
"""Column of the dataset table: the smallest study radius whose mean driven distance reaches the paper's
limit (:data:`.distance.DISTANCE_LIMIT_M`, 2.5 m), metres (NaN = never)."""

SCENE_COLUMNS: tuple[str, ...] = (
    "dataset",
    "scene_id",
    "floor_area_m2",
    "reachable_share",
    "walls",
    "wall_length_m",
    "free_wall_share",
    "gt_free_wall_share",
    "median_best_score",
    "p90_best_score",
    "success_cell_share",
    "success_cell_share_where_any",
    "no_success",
    "wall_found_share",
    "segments_per_wall",
)
"""Columns of :func:`scene_realism` rows."""

_MEAN_COLUMNS = tuple(c for c in SCENE_COLUMNS if c not in ("dataset", "scene_id", "no_success"))
"""Scene statistics averaged over a dataset's scenes (with their range)."""


# ----------------------------------------------------------------- per scene


def _band_wall_cells(vmap: VoxelMap, band_m: tuple[float, float]) -> np.ndarray:
    """Indices of the wall-labelled cells whose mean lies in the band above the floor."""
    z = vmap.mean[:, 2].astype(np.float64) - vmap.floor_z
    return np.flatnonzero((vmap.semantic == NYU40_WALL) & (z >= band_m[0]) & (z <= band_m[1]))


def _column_keys(ij: np.ndarray) -> np.ndarray:
    """(n,) int64 key of each (i, j) map column (the same key for the same column)."""
    ij = np.asarray(ij, dtype=np.int64).reshape(-1, 2)
    return ((ij[:, 0] + 2**31) << 32) | (ij[:, 1] + 2**31)


def _floor_columns(vmap: VoxelMap) -> np.ndarray:
    """Sorted int64 keys (:func:`_column_keys`) of the map columns holding a floor-labelled cell."""
    return np.unique(_column_keys(vmap.ijk[vmap.semantic == NYU40_FLOOR][:, :2]))


def _cell_normals(vmap: VoxelMap, idx: np.ndarray) -> np.ndarray:
    """(n, 2) unit floor-plane normals of cells from their covariance (smallest eigenvector, made horizontal)."""
    c = vmap.cov[idx].astype(np.float64)
    cov = np.stack(
        [
            np.stack([c[:, 0], c[:, 1], c[:, 2]], 1),
            np.stack([c[:, 1], c[:, 3], c[:, 4]], 1),
            np.stack([c[:, 2], c[:, 4], c[:, 5]], 1),
        ],
        1,
    )
    _, vec = np.linalg.eigh(cov)
    n = vec[:, :2, 0]
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.maximum(norm, 1e-12)


def _front_normals(vmap: VoxelMap, idx: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """(n, 2) normals pointing to the side with observed floor (NaN when neither or both sides has it)."""
    n = _cell_normals(vmap, idx)
    xy = vmap.mean[idx, :2].astype(np.float64)
    vs, org = vmap.voxel_size, vmap.origin[:2]

    def has_floor(p: np.ndarray) -> np.ndarray:
        return np.isin(_column_keys(np.floor((p - org) / vs)), floor)

    step = 3.5 * vs
    plus, minus = has_floor(xy + step * n), has_floor(xy - step * n)
    out = np.where((plus & ~minus)[:, None], n, np.where((minus & ~plus)[:, None], -n, np.nan))
    return out


def free_wall_share(
    vmap: VoxelMap, band_m: tuple[float, float] = PROJECTION_BAND_M, clearance_m: float = CLEARANCE_M
) -> float:
    """Share of the band's wall cells (with a front side) that nothing obstructs within ``clearance_m``."""
    idx = _band_wall_cells(vmap, band_m)
    if idx.size == 0:
        return float("nan")
    normals = _front_normals(vmap, idx, _floor_columns(vmap))
    ok = np.isfinite(normals[:, 0])
    idx, normals = idx[ok], normals[ok]
    if idx.size == 0:
        return float("nan")
    obstacle = ~np.isin(vmap.semantic, [0, NYU40_WALL, NYU40_FLOOR, NYU40_CEILING])
    obs = vmap.mean[obstacle].astype(np.float64)
    if len(obs) == 0:
        return 1.0
    vs = vmap.voxel_size
    tree = cKDTree(obs)
    pts = vmap.mean[idx].astype(np.float64)
    # Candidates: a ball around the middle of the prism in front of the cell that holds the whole prism.
    centres = pts.copy()
    centres[:, :2] += normals * ((clearance_m - vs) / 2)
    near = tree.query_ball_point(centres, math.sqrt(((clearance_m + vs) / 2) ** 2 + 2 * vs**2) + 1e-6)
    counts = np.array([len(c) for c in near], dtype=np.int64)
    if counts.sum() == 0:
        return 1.0
    owner = np.repeat(np.arange(idx.size), counts)
    rel = obs[np.concatenate([np.asarray(c, dtype=np.int64) for c in near])] - pts[owner]
    n = normals[owner]
    s = rel[:, 0] * n[:, 0] + rel[:, 1] * n[:, 1]
    u = rel[:, 0] * -n[:, 1] + rel[:, 1] * n[:, 0]
    hit = (s >= -vs) & (s <= clearance_m) & (np.abs(u) <= vs) & (np.abs(rel[:, 2]) <= vs)
    free = np.bincount(owner[hit], minlength=idx.size) == 0
    return float(free.mean())


def gt_free_wall_share(scene: SceneData, band_m: tuple[float, float] = PROJECTION_BAND_M) -> float:
    """Exact free share of the ground-truth wall area in the band (NaN without ground truth)."""
    gt = scene.ground_truth
    if gt is None or not gt.walls:
        return float("nan")
    free = total = 0
    for w in gt.walls:
        n_v = w.mask.shape[0]
        zc = w.z_min_m + (np.arange(n_v) + 0.5) * w.resolution_m
        rows = (zc >= band_m[0]) & (zc <= band_m[1])
        free += int(w.mask[rows].sum())
        total += int(rows.sum()) * w.mask.shape[1]
    return free / total if total else float("nan")


def segment_ends(walls: WallSet) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(S, 2) segment starts, (S, 2) vectors start -> end and (S,) squared lengths (at least 1e-12, so
    that a segment of length 0 divides by something): what :func:`point_segment_distance` takes."""
    p0 = np.array([w.p0 for w in walls.walls], dtype=np.float64).reshape(-1, 2)
    p1 = np.array([w.p1 for w in walls.walls], dtype=np.float64).reshape(-1, 2)
    ab = p1 - p0
    return p0, ab, np.maximum(ab[:, 0] * ab[:, 0] + ab[:, 1] * ab[:, 1], 1e-12)


def point_segment_distance(
    x: np.ndarray, y: np.ndarray, p0: np.ndarray, ab: np.ndarray, length2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Floor-plane distance of points (x, y) to segments (:func:`segment_ends` rows ``p0``, ``ab``,
    ``length2``) and position along them (0..1), element by element with numpy broadcasting: (n, 1)
    points against (S,) segments give every pair, (m,) against (m,) the pairs asked for, the same floats."""
    t = (x - p0[..., 0]) * ab[..., 0] + (y - p0[..., 1]) * ab[..., 1]
    t /= length2
    np.clip(t, 0.0, 1.0, out=t)
    dx = x - (p0[..., 0] + t * ab[..., 0])
    dy = y - (p0[..., 1] + t * ab[..., 1])
    dx *= dx
    dy *= dy
    dx += dy
    return np.sqrt(dx, out=dx), t


def segment_distance(xy: np.ndarray, walls: WallSet) -> tuple[np.ndarray, np.ndarray]:
    """(n, S) floor-plane distance of points (n, 2) to each segment and (n, S) position along it (0..1)."""
    # Per coordinate on (n, S) arrays: the same operations, in the same order, as the (n, S, 2) form.
    x = np.asarray(xy[:, 0], dtype=np.float64)[:, None]
    y = np.asarray(xy[:, 1], dtype=np.float64)[:, None]
    return point_segment_distance(x, y, *segment_ends(walls))


def wall_detection(
    vmap: VoxelMap,
    walls: WallSet,
    band_m: tuple[float, float] = PROJECTION_BAND_M,
    found_m: float = FOUND_DISTANCE_M,
) -> tuple[float, float]:
    """(share of band wall cells found by a segment, mean segments per labelled wall instance)."""
    idx = _band_wall_cells(vmap, band_m)
    if idx.size == 0:
        return float("nan"), float("nan")
    if not walls.walls:
        return 0.0, 0.0
    pts = vmap.mean[idx].astype(np.float64)
    dist, _ = segment_distance(pts[:, :2], walls)
    zlo = np.array([w.z_min for w in walls.walls]) - vmap.voxel_size
    zhi = np.array([w.z_max for w in walls.walls]) + vmap.voxel_size
    z_ok = (pts[:, 2:3] >= zlo[None]) & (pts[:, 2:3] <= zhi[None])
    dist = np.where(z_ok, dist, np.inf)
    nearest = np.argmin(dist, axis=1)
    found = dist[np.arange(len(idx)), nearest] <= found_m
    inst = vmap.instance[idx]
    counts = []
    for i in np.unique(inst):
        mine = inst == i
        if mine.sum() < MIN_INSTANCE_CELLS:
            continue
        segs = nearest[mine & found]
        if segs.size == 0:
            counts.append(0)
            continue
        per = np.bincount(segs)
        counts.append(int((per >= 0.2 * segs.size).sum()))
    return float(found.mean()), float(np.mean(counts)) if counts else float("nan")


def _reachable_positions(scene: SceneData) -> np.ndarray:
    """(P,) bool over the score grid positions (row-major): the position's reach cell is reachable."""
    xs, ys = scene.scores.positions()
    g = scene.reach.grid
    c = np.floor((xs.ravel() - g.origin_xy[0]) / g.resolution).astype(np.int64)
    r = np.floor((ys.ravel() - g.origin_xy[1]) / g.resolution).astype(np.int64)
    inside = (r >= 0) & (r < g.shape[0]) & (c >= 0) & (c < g.shape[1])
    ok = np.zeros(xs.size, dtype=bool)
    reach = np.isfinite(scene.reach.cost_m) & scene.reach.traversable
    ok[inside] = reach[r[inside], c[inside]]
    return ok


def scene_realism(
    scene: SceneData,
    vmap: VoxelMap,
    walls: WallSet,
    study: StudyConfig,
    band_m: tuple[float, float] = PROJECTION_BAND_M,
) -> tuple[dict[str, float | str], np.ndarray]:
    """One row of :data:`SCENE_COLUMNS` and the best scores of the scene's reachable positions."""
    floor = _floor_columns(vmap)
    floor_area = len(floor) * vmap.voxel_size**2
    reach = np.isfinite(scene.reach.cost_m) & scene.reach.traversable
    reach_area = float(reach.sum()) * scene.reach.grid.resolution**2
    rs = radius_scene(scene.scene_id, scene.scores, scene.surfaces, scene.reach)
    ok = _reachable_positions(scene)
    best = rs.best_score[ok]
    success = rs.best_diagonal_m[ok] >= study.success_diagonal_m - 1e-9
    found, per_wall = wall_detection(vmap, walls, band_m)
    row: dict[str, float | str] = {
        "dataset": scene.dataset,
        "scene_id": scene.scene_id,
        "floor_area_m2": floor_area,
        "reachable_share": reach_area / floor_area if floor_area > 0 else float("nan"),
        "walls": float(len(walls.walls)),
        "wall_length_m": float(sum(w.length_m for w in walls.walls)),
        "free_wall_share": free_wall_share(vmap, band_m),
        "gt_free_wall_share": gt_free_wall_share(scene, band_m),
        "median_best_score": float(np.median(best)) if best.size else 0.0,
        "p90_best_score": float(np.percentile(best, 90)) if best.size else 0.0,
        "success_cell_share": float(success.mean()) if success.size else 0.0,
        "success_cell_share_where_any": float(success.mean()) if success.any() else float("nan"),
        "no_success": float(not success.any()),
        "wall_found_share": found,
        "segments_per_wall": per_wall,
    }
    return row, best


# ----------------------------------------------------------------- per dataset


def realism_tables(
    run_dir: str | Path | RunData,
    datasets: Sequence[str] | None = None,
    radii_m: Sequence[float] = TABLE_RADII_M,
    shared: SharedStarts | None = None,
    scene_ids: Sequence[str] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per-dataset table, per-scene table) of a scored run.

    The dataset table has, per statistic of :data:`SCENE_COLUMNS`, its mean
    over scenes and ``<name>_min`` / ``<name>_max`` over scenes, plus
    ``scenes``, ``no_success_share``, ``pooled_median_best_score``,
    ``pooled_p90_best_score``, ``success_pct_<r>m`` at each radius,
    :data:`GAIN_COLUMN`, :data:`DISTANCE_COLUMN` and :data:`CROSSING_COLUMN`.
    ``run_dir`` may be a run already loaded; ``shared`` reuses the study's starts and distances.
    Scenes without a map or walls (a run folder made by hand) are left out; ``scene_ids`` keeps only
    those scenes (a subset of rooms, as the held-out check of the calibration).
    """
    run = run_dir if isinstance(run_dir, RunData) else load_run(run_dir, datasets)
    if scene_ids is not None:
        keep = set(scene_ids)
        run = replace(run, scenes=tuple(s for s in run.scenes if s.scene_id in keep))
    study = run.config.study
    rows, pooled = [], {}
    for scene in run.scenes:
        folder = SceneFolder(run.run_dir, scene.dataset, scene.scene_id)
        if not folder.has("map", "walls", "walls_cells"):
            continue
        vmap = load_voxel_map(folder.path("map"))
        walls = folder.load_walls()
        row, best = scene_realism(scene, vmap, walls, study)
        rows.append(row)
        pooled.setdefault(scene.dataset, []).append(best)
    per_scene = pd.DataFrame(rows, columns=list(SCENE_COLUMNS))
    radii = np.asarray(radii_m, dtype=np.float64)
    select_at = np.union1d(radii, np.asarray(GAIN_RADII_M, dtype=np.float64))
    out = []
    for dataset in run.datasets:
        if dataset not in pooled:  # no scene of it has a map and walls
            continue
        scenes = run.scenes_of(dataset)
        rs = [radius_scene(s.scene_id, s.scores, s.surfaces, s.reach) for s in scenes]
        # The study's own starts (as Figure 3a), read at the table's radii.
        sel = dataset_selections(dataset, rs, study, run.config.seed, metrics=("euclidean",), shared=shared)
        far, crossing = driven_distance(sel)
        on_step = np.isin(np.round(select_at, 6), np.round(sel["radius_m"].to_numpy(), 6))
        if not on_step.all():  # radii off the study's step: the same starts, selected at exactly these radii
            sel = _selections_at(dataset, rs, study, run.config.seed, select_at)
        df = per_scene[per_scene["dataset"] == dataset]
        rec: dict[str, float | str] = {"dataset": dataset, "scenes": float(len(df))}
        for c in _MEAN_COLUMNS:
            v = df[c].to_numpy(np.float64)
            v = v[np.isfinite(v)]
            rec[c] = float(v.mean()) if v.size else float("nan")
            rec[f"{c}_min"] = float(v.min()) if v.size else float("nan")
            rec[f"{c}_max"] = float(v.max()) if v.size else float("nan")
        rec["no_success_share"] = float(df["no_success"].mean())
        allbest = np.concatenate(pooled[dataset]) if pooled[dataset] else np.zeros(0)
        rec["pooled_median_best_score"] = float(np.median(allbest)) if allbest.size else 0.0
        rec["pooled_p90_best_score"] = float(np.percentile(allbest, 90)) if allbest.size else 0.0
        for r in radii:
            hit = sel[np.isclose(sel["radius_m"], r)]["success"]
            rec[f"success_pct_{r:g}m"] = 100.0 * float(hit.mean()) if len(hit) else float("nan")
        rec[GAIN_COLUMN] = success_gain(sel, GAIN_RADII_M)
        rec[DISTANCE_COLUMN] = far
        rec[CROSSING_COLUMN] = crossing
        out.append(rec)
    return pd.DataFrame(out), per_scene


def success_gain(selections: pd.DataFrame, radii_m: tuple[float, float] = GAIN_RADII_M) -> float:
    """Points of search-radius success gained from ``radii_m[0]`` to ``radii_m[1]`` (NaN if either is absent)."""
    pct = []
    for r in radii_m:
        hit = selections[np.isclose(selections["radius_m"], r)]["success"]
        pct.append(100.0 * float(hit.mean()) if len(hit) else float("nan"))
    return pct[1] - pct[0]


def driven_distance(selections: pd.DataFrame, limit_m: float = DISTANCE_LIMIT_M) -> tuple[float, float]:
    """(mean driven distance at the largest radius, smallest radius whose mean reaches ``limit_m``) of
    one dataset's selections, as Figure 3b (:func:`.distance.distance_table`); NaN where there is none."""
    curve = distance_table(selections)
    if curve.empty:
        return float("nan"), float("nan")
    curve = curve.sort_values("radius_m")
    last = float(curve["mean_distance_m"].iloc[-1])
    crossing = first_radius_reaching(curve, "mean_distance_m", limit_m)["radius_m"]
    return last, float(crossing.iloc[0]) if len(crossing) else float("nan")


def _selections_at(dataset: str, rs: list, study: StudyConfig, seed: int, radii: np.ndarray) -> pd.DataFrame:
    starts = sample_starts(rs, study.samples_per_radius, dataset_rng(seed, dataset))
    return select_poses(rs, starts, radii, study.success_diagonal_m, ("euclidean",))
