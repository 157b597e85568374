"""Precision and recall of the found projection surfaces against ground truth (paper 4.4).

The paper had three people judge the surfaces; here the judgement is made
automatically against a ground truth of free wall regions: the synthetic
scene's description, or a real scan's full-resolution labelled points
(:func:`ground_truth_from_points`) on ground-truth walls fitted from its
wall-labelled points by :func:`projscore.studies.truth_walls.fit_truth_walls`,
independently of any method's wall extraction, so that a wall a method misses
counts as a false negative and every method is judged on the same walls.  The
steps, with the choices the paper leaves open:

1. **Candidates**: the rectangles (``surfaces.parquet`` rows) of the poses
   whose score is strictly above the median of the scene's non-zero scores.
2. **Merge**: per extracted wall (``wall_id``), greedy non-maximum
   suppression by score: the best remaining rectangle becomes a surface and
   absorbs every remaining rectangle on the same wall whose IoU with it (in
   the wall's (u, z) plane) exceeds ``study.pr_merge_iou``; the surface keeps
   the best rectangle (a union of rectangles would not be a projectable
   16:9 image).
3. **Match** each surface to a ground-truth wall: the one whose plane is
   parallel within ``max_angle_deg`` and within ``max_plane_distance_m`` of
   the rectangle's centre and whose extent overlaps the rectangle along the
   wall; the nearest plane wins.  No match means "not backed by a real wall".
4. **False positive** when more than ``study.pr_obstructed_fraction`` of the
   rectangle's area (cells of the ground-truth mask whose centres fall in the
   rectangle; cells beyond the wall's mask count as not free) is not free,
   or when it has no matching wall.  Otherwise a true positive.
   Each surface gets a ``cause`` (:mod:`projscore.studies.surface_causes`): ``free
   wall`` for a true positive, else what covers most of its non-free area
   (``picture``, ``door``, ``window``, ``furniture``, ``unscanned``), or ``no
   wall``.
5. **False negative**: a free region of the ground truth (a 4-connected
   component of a wall's free mask) that holds an axis-aligned 16:9
   rectangle of diagonal ``study.pr_min_diagonal_m`` and that no true
   positive covers.  A true positive covers a region when at least
   ``cover_fraction`` (default half) of its own area lies in that region.

Comparisons of scores and IoUs use the tolerances of :mod:`projscore.studies.ties`
(a score within 1e-9 of the median is not above it, an IoU within 1e-9 of
the threshold does not exceed it, tied scores keep table order), so that
last-digit differences between machines change no judgement.

precision = TP / (TP + FP) over surfaces; recall = found / (found + FN) over the
qualifying ground-truth regions, where ``found`` counts the regions some true
positive covers; F1 is their harmonic mean (counts summed over scenes for a
dataset).  Recall counts regions, not surfaces: several true positives often
land on one free region (merging only joins rectangles with IoU above
``study.pr_merge_iou``), and counting each of them would inflate recall.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import ndimage

from ..config import StudyConfig
from ..types import NYU40_CEILING, NYU40_FLOOR, NYU40_WALL, LabelledPoints, Wall, WallSet
from .loader import SURFACE_CORNER_COLUMNS, GroundTruth, GroundTruthWall
from .surface_causes import (
    FP_CAUSES,
    FREE_WALL,
    NO_WALL,
    cause_tables,
    check_reasons,
    obstructed_cause,
    tabled_cause,
)
from .ties import IOU_TOL, above, tied_scores

PAPER_PRECISION_PCT = 79.2
PAPER_RECALL_PCT = 73.6
PAPER_F1_PCT = 76.3


@dataclass(frozen=True)
class ScenePR:
    """Precision/recall of one scene, with the per-surface and per-region judgements."""

    scene_id: str
    surfaces: pd.DataFrame
    """One row per merged surface: wall_id, score, n_merged, corners, gt_wall, free_fraction, label (TP/FP),
    cause (:mod:`projscore.studies.surface_causes`)."""
    regions: pd.DataFrame
    """One row per qualifying ground-truth free region: gt_wall, region, area_m2, covered."""
    n_candidates: int

    @property
    def tp(self) -> int:
        return int((self.surfaces["label"] == "TP").sum()) if len(self.surfaces) else 0

    @property
    def fp(self) -> int:
        return int((self.surfaces["label"] == "FP").sum()) if len(self.surfaces) else 0

    @property
    def fn(self) -> int:
        return int((~self.regions["covered"]).sum()) if len(self.regions) else 0

    @property
    def found(self) -> int:
        """Qualifying ground-truth regions that some true positive covers."""
        return int(self.regions["covered"].sum()) if len(self.regions) else 0


def prf_pct(tp: int, fp: int, fn: int, found: int) -> tuple[float, float, float]:
    """(precision over surfaces, recall over regions, F1) in percent; NaN where a denominator is 0."""
    p = 100.0 * tp / (tp + fp) if tp + fp else math.nan
    r = 100.0 * found / (found + fn) if found + fn else math.nan
    f = 2 * p * r / (p + r) if (p + r) > 0 else (0.0 if p == 0 or r == 0 else math.nan)
    return p, r, f


# ----------------------------------------------------------------- candidates and merge


def candidate_surfaces(surfaces: pd.DataFrame) -> pd.DataFrame:
    """Rows whose score is above the median of the non-zero scores (beyond :data:`~.ties.SCORE_RTOL`)."""
    nz = surfaces[surfaces["score"] > 0]
    if nz.empty:
        return nz.copy()
    med = float(np.median(nz["score"].to_numpy(np.float64)))
    return nz[above(nz["score"].to_numpy(np.float64), med)].copy()


def surface_corners(df: pd.DataFrame) -> np.ndarray:
    """(n, 4, 3) rectangle corners of surface rows."""
    return df[list(SURFACE_CORNER_COLUMNS)].to_numpy(np.float64).reshape(-1, 4, 3)


def uz_boxes(corners: np.ndarray, origin_xy: np.ndarray, dir_xy: np.ndarray) -> np.ndarray:
    """(n, 4) [u0, u1, z0, z1] of rectangles projected onto a wall line (u along dir_xy from origin_xy)."""
    u = (corners[..., 0] - origin_xy[0]) * dir_xy[0] + (corners[..., 1] - origin_xy[1]) * dir_xy[1]
    z = corners[..., 2]
    return np.stack([u.min(1), u.max(1), z.min(1), z.max(1)], axis=1)


def box_iou(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """IoU of one [u0, u1, z0, z1] box with many."""
    iw = np.clip(np.minimum(box[1], boxes[:, 1]) - np.maximum(box[0], boxes[:, 0]), 0, None)
    ih = np.clip(np.minimum(box[3], boxes[:, 3]) - np.maximum(box[2], boxes[:, 2]), 0, None)
    inter = iw * ih
    area_a = (box[1] - box[0]) * (box[3] - box[2])
    area_b = (boxes[:, 1] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 2])
    union = area_a + area_b - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1), 0.0)


def merge_surfaces(candidates: pd.DataFrame, iou_threshold: float) -> pd.DataFrame:
    """Greedy non-maximum suppression per wall (see module doc); one row per surface, best first."""
    cols = ["wall_id", "score", "n_merged", "area_m2", "diagonal_m", *SURFACE_CORNER_COLUMNS]
    if candidates.empty:
        return pd.DataFrame([], columns=cols)
    walls = candidates["wall_id"].to_numpy()
    scores = candidates["score"].to_numpy(np.float64)
    area = candidates["area_m2"].to_numpy(np.float64)
    diagonal = candidates["diagonal_m"].to_numpy(np.float64)
    corners_all = surface_corners(candidates)
    kept: list[int] = []
    n_merged: list[int] = []
    for wall_id in np.unique(walls):
        rows = np.flatnonzero(walls == wall_id)
        # Best first; scores tied up to SCORE_RTOL in table order (iy, ix, k).
        rows = rows[np.lexsort((np.arange(rows.size), -tied_scores(scores[rows])))]
        corners = corners_all[rows]
        d = corners[0, 1, :2] - corners[0, 0, :2]
        norm = float(np.hypot(*d))
        dir_xy = d / norm if norm > 1e-9 else np.array([1.0, 0.0])
        boxes = uz_boxes(corners, corners[0, 0, :2], dir_xy)
        alive = np.ones(rows.size, dtype=bool)
        for i in range(rows.size):
            if not alive[i]:
                continue
            # Every row before i is absorbed already: only the live rows from i on can be.
            rest = i + np.flatnonzero(alive[i:])
            absorb = rest[box_iou(boxes[i], boxes[rest]) > iou_threshold + IOU_TOL]
            alive[absorb] = False
            alive[i] = False
            kept.append(int(rows[i]))
            n_merged.append(int(absorb.size) + int(absorb.size == 0 or absorb[0] != i))
    at = np.asarray(kept, dtype=np.int64)
    df = pd.DataFrame(
        {
            "wall_id": walls[at].astype(np.int64),
            "score": scores[at],
            "n_merged": np.asarray(n_merged, dtype=np.int64),
            "area_m2": area[at],
            "diagonal_m": diagonal[at],
            **dict(zip(SURFACE_CORNER_COLUMNS, corners_all[at].reshape(-1, 12).T)),
        }
    )
    order = np.lexsort((np.arange(len(df)), df["wall_id"].to_numpy(), -tied_scores(df["score"].to_numpy())))
    return df.iloc[order].reset_index(drop=True)  # best first (ties: lower wall, then kept first)


# ----------------------------------------------------------------- ground truth geometry


def match_gt_wall(
    corners: np.ndarray,
    gt: GroundTruth,
    max_plane_distance_m: float = 0.15,
    max_angle_deg: float = 10.0,
) -> int:
    """Index into ``gt.walls`` of the wall a (4, 3) rectangle lies on, or -1."""
    d = corners[1, :2] - corners[0, :2]
    n = float(np.hypot(*d))
    if n < 1e-9:
        return -1
    d = d / n
    centre = corners[:, :2].mean(0)
    best, best_dist = -1, math.inf
    for i, w in enumerate(gt.walls):
        gd = w.direction
        if abs(d[0] * gd[1] - d[1] * gd[0]) > math.sin(math.radians(max_angle_deg)):
            continue
        dist = abs(float(np.dot(centre - w.p0, w.normal)))
        if dist > max_plane_distance_m:
            continue
        u = (corners[:, :2] - w.p0) @ gd
        if u.max() <= 0 or u.min() >= w.length_m:
            continue
        z = corners[:, 2]
        if z.max() <= w.z_min_m or z.min() >= w.z_max_m:
            continue
        if dist < best_dist:
            best, best_dist = i, dist
    return best


def _cell_range(a: float, b: float, res: float) -> tuple[int, int]:
    """Cells [i0, i1) whose centres (i + 0.5) * res lie in [a, b]."""
    return int(math.ceil(a / res - 0.5 - 1e-9)), int(math.floor(b / res - 0.5 + 1e-9)) + 1


def rect_cells(corners: np.ndarray, wall: GroundTruthWall) -> tuple[int, int, int, int]:
    """(iu0, iu1, iv0, iv1) mask cell ranges covered by a rectangle (may exceed the mask)."""
    u = (corners[:, :2] - wall.p0) @ wall.direction
    z = corners[:, 2] - wall.z_min_m
    iu0, iu1 = _cell_range(float(u.min()), float(u.max()), wall.resolution_m)
    iv0, iv1 = _cell_range(float(z.min()), float(z.max()), wall.resolution_m)
    return iu0, iu1, iv0, iv1


def clip_window(wall: GroundTruthWall, cells: tuple[int, int, int, int]) -> tuple[slice, slice, int]:
    iu0, iu1, iv0, iv1 = cells
    total = max(iu1 - iu0, 0) * max(iv1 - iv0, 0)
    n_v, n_u = wall.mask.shape
    sv = slice(min(max(iv0, 0), n_v), min(max(iv1, 0), n_v))
    su = slice(min(max(iu0, 0), n_u), min(max(iu1, 0), n_u))
    return sv, su, total


def surface_cause(corners: np.ndarray, gt: GroundTruth, wall_index: int, is_tp: bool) -> str:
    """``free wall`` (a TP), ``no wall`` (no matching wall) or what covers most of the non-free area."""
    if is_tp:
        return FREE_WALL
    if wall_index < 0:
        return NO_WALL
    wall = gt.walls[wall_index]
    sv, su, total = clip_window(wall, rect_cells(corners, wall))
    inside = (sv.stop - sv.start) * (su.stop - su.start)
    return obstructed_cause(wall, sv, su, total - inside)


def free_fraction(corners: np.ndarray, wall: GroundTruthWall) -> float:
    """Fraction of a rectangle's mask cells that are free (cells beyond the mask count as not free)."""
    sv, su, total = clip_window(wall, rect_cells(corners, wall))
    if total == 0:
        return 0.0
    return float(wall.mask[sv, su].sum()) / total


def min_rectangle_m(diagonal_m: float, aspect: tuple[int, int] = (16, 9)) -> tuple[float, float]:
    """(width, height) in metres of the aspect-ratio rectangle with the given diagonal."""
    a, b = aspect
    h = diagonal_m / math.hypot(a, b)
    return a * h, b * h


def free_regions(
    wall: GroundTruthWall, min_width_m: float, min_height_m: float
) -> tuple[np.ndarray, list[int]]:
    """Label free components (4-connected) and list those that hold a min_width x min_height rectangle."""
    labels, n = ndimage.label(wall.mask)
    if n == 0:
        return labels, []
    res = wall.resolution_m
    wc = max(1, int(math.ceil(min_width_m / res - 1e-6)))
    hc = max(1, int(math.ceil(min_height_m / res - 1e-6)))
    n_v, n_u = wall.mask.shape
    if hc > n_v or wc > n_u:
        return labels, []
    sat = np.zeros((n_v + 1, n_u + 1), dtype=np.int64)
    sat[1:, 1:] = wall.mask.astype(np.int64).cumsum(0).cumsum(1)
    win = sat[hc:, wc:] - sat[:-hc, wc:] - sat[hc:, :-wc] + sat[:-hc, :-wc]
    anchors = win == hc * wc  # lower-left cell of a fully free window
    good = np.unique(labels[: n_v - hc + 1, : n_u - wc + 1][anchors])
    return labels, [int(g) for g in good if g > 0]


# ----------------------------------------------------------------- evaluation


@dataclass(frozen=True)
class TruthWalls:
    """One ground truth's walls as arrays, and each wall's free regions: what judging the surfaces of
    any method on it shares."""

    gt: GroundTruth
    p0: np.ndarray
    """(m, 2) wall starts, metres."""
    direction: np.ndarray
    """(m, 2) unit vectors p0 -> p1."""
    normal: np.ndarray
    """(m, 2) unit normals into the room."""
    length_m: np.ndarray
    z_min_m: np.ndarray
    z_max_m: np.ndarray
    region_labels: tuple[np.ndarray, ...]
    """Per wall, its free components (:func:`free_regions`)."""
    qualifying: tuple[tuple[int, ...], ...]
    """Per wall, the labels of the components that hold the minimum rectangle."""
    _free_tables: dict[int, np.ndarray] = field(default_factory=dict, repr=False)
    _cause_tables: dict[int, dict[str, np.ndarray]] = field(default_factory=dict, repr=False)
    _region_cells: dict[tuple[int, int], int] = field(default_factory=dict, repr=False)

    def free_table(self, wall_index: int) -> np.ndarray:
        """The summed-area table of wall ``wall_index``'s free cells (made once)."""
        table = self._free_tables.get(wall_index)
        if table is None:
            mask = self.gt.walls[wall_index].mask
            table = np.zeros((mask.shape[0] + 1, mask.shape[1] + 1), dtype=np.int64)
            table[1:, 1:] = mask.astype(np.int64).cumsum(0).cumsum(1)
            self._free_tables[wall_index] = table
        return table

    def cause_tables(self, wall_index: int) -> dict[str, np.ndarray]:
        """:func:`~projscore.studies.surface_causes.cause_tables` of wall ``wall_index`` (made once)."""
        tables = self._cause_tables.get(wall_index)
        if tables is None:
            tables = self._cause_tables[wall_index] = cause_tables(self.gt.walls[wall_index])
        return tables

    def cause(self, wall_index: int, sv: slice, su: slice, outside_cells: int) -> str:
        """:func:`~projscore.studies.surface_causes.obstructed_cause` on wall ``wall_index`` (from its
        :func:`~projscore.studies.surface_causes.cause_tables`, made once)."""
        return tabled_cause(self.cause_tables(wall_index), sv, su, outside_cells)

    def causes(self, wall_index: int, windows: np.ndarray) -> np.ndarray:
        """(m,) object array: :meth:`cause` of each of the (m, 5) :func:`clipped_windows` rows on wall
        ``wall_index``, the same counts and ties (the first of :data:`FP_CAUSES`) at once."""
        counts = np.zeros((len(FP_CAUSES), len(windows)), dtype=np.int64)
        for cause, table in self.cause_tables(wall_index).items():
            counts[FP_CAUSES.index(cause)] += window_sums(table, windows)
        counts[FP_CAUSES.index(NO_WALL)] += outside_cells(windows)
        return np.array(FP_CAUSES, dtype=object)[np.argmax(counts, axis=0)]

    def region_cells(self, wall_index: int, region: int) -> int:
        """Cells of free region ``region`` of wall ``wall_index`` (counted once)."""
        key = (wall_index, region)
        if key not in self._region_cells:
            self._region_cells[key] = int((self.region_labels[wall_index] == region).sum())
        return self._region_cells[key]


def truth_walls(gt: GroundTruth, study: StudyConfig, aspect: tuple[int, int] = (16, 9)) -> TruthWalls:
    """The arrays and free regions of a ground truth (checking that every blocked reason has a cause)."""
    check_reasons(gt)
    min_w, min_h = min_rectangle_m(study.pr_min_diagonal_m, aspect)
    labels, good = [], []
    for w in gt.walls:
        lab, g = free_regions(w, min_w, min_h)
        labels.append(lab)
        good.append(tuple(g))

    def rows(values: list, width: int) -> np.ndarray:
        return np.asarray(values, dtype=np.float64).reshape(-1, width)

    return TruthWalls(
        gt=gt,
        p0=rows([w.p0 for w in gt.walls], 2),
        direction=rows([w.direction for w in gt.walls], 2),
        normal=rows([w.normal for w in gt.walls], 2),
        length_m=np.array([w.length_m for w in gt.walls], dtype=np.float64),
        z_min_m=np.array([w.z_min_m for w in gt.walls], dtype=np.float64),
        z_max_m=np.array([w.z_max_m for w in gt.walls], dtype=np.float64),
        region_labels=tuple(labels),
        qualifying=tuple(good),
    )


def match_gt_walls(
    corners: np.ndarray,
    walls: TruthWalls,
    max_plane_distance_m: float = 0.15,
    max_angle_deg: float = 10.0,
) -> np.ndarray:
    """(n,) int64 index into ``walls.gt.walls`` of the wall each (n, 4, 3) rectangle lies on, or -1:
    :func:`match_gt_wall` for many rectangles at once (the same arithmetic, the same answers)."""
    n = len(corners)
    out = np.full(n, -1, dtype=np.int64)
    if n == 0 or walls.p0.shape[0] == 0:
        return out
    d = corners[:, 1, :2] - corners[:, 0, :2]
    norm = np.hypot(d[:, 0], d[:, 1])
    ok = norm >= 1e-9
    d = d / np.where(ok, norm, 1.0)[:, None]
    centre = corners[:, :, :2].mean(axis=1)
    z_lo, z_hi = corners[:, :, 2].min(axis=1), corners[:, :, 2].max(axis=1)
    sin_max = math.sin(math.radians(max_angle_deg))
    best = np.full(n, math.inf)
    for i in range(walls.p0.shape[0]):
        gd, nrm, p0 = walls.direction[i], walls.normal[i], walls.p0[i]
        rel = centre - p0
        dist = np.abs(rel[:, 0] * nrm[0] + rel[:, 1] * nrm[1])
        u = np.matmul(corners[:, :, :2] - p0, gd)
        hit = (
            ok
            & ~(np.abs(d[:, 0] * gd[1] - d[:, 1] * gd[0]) > sin_max)
            & ~(dist > max_plane_distance_m)
            & ~(u.max(axis=1) <= 0)
            & ~(u.min(axis=1) >= walls.length_m[i])
            & ~(z_hi <= walls.z_min_m[i])
            & ~(z_lo >= walls.z_max_m[i])
            & (dist < best)
        )
        out[hit] = i
        best[hit] = dist[hit]
    return out


def rect_windows(corners: np.ndarray, walls: TruthWalls, wall_index: np.ndarray) -> np.ndarray:
    """(n, 4) int64 (iu0, iu1, iv0, iv1) of :func:`rect_cells` of each rectangle on its wall
    (``wall_index`` >= 0; rows of unmatched rectangles are 0)."""
    out = np.zeros((len(corners), 4), dtype=np.int64)
    for i in np.unique(wall_index[wall_index >= 0]):
        at = np.flatnonzero(wall_index == i)
        w = walls.gt.walls[i]
        u = np.matmul(corners[at, :, :2] - w.p0, w.direction)
        z = corners[at, :, 2] - w.z_min_m
        res = w.resolution_m
        out[at, 0] = np.ceil(u.min(axis=1) / res - 0.5 - 1e-9)
        out[at, 1] = np.floor(u.max(axis=1) / res - 0.5 + 1e-9) + 1
        out[at, 2] = np.ceil(z.min(axis=1) / res - 0.5 - 1e-9)
        out[at, 3] = np.floor(z.max(axis=1) / res - 0.5 + 1e-9) + 1
    return out


def clipped_windows(walls: TruthWalls, wall_index: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(n, 5) int64 (iv0, iv1, iu0, iu1, total) of :func:`clip_window` of each :func:`rect_windows` row on
    its wall: the window's rows and columns inside the mask and its cell count before clipping (rows
    of unmatched rectangles are 0)."""
    out = np.zeros((len(cells), 5), dtype=np.int64)
    for i in np.unique(wall_index[wall_index >= 0]):
        at = np.flatnonzero(wall_index == i)
        n_v, n_u = walls.gt.walls[i].mask.shape
        iu0, iu1, iv0, iv1 = cells[at].T
        out[at, 0] = np.minimum(np.maximum(iv0, 0), n_v)
        out[at, 1] = np.minimum(np.maximum(iv1, 0), n_v)
        out[at, 2] = np.minimum(np.maximum(iu0, 0), n_u)
        out[at, 3] = np.minimum(np.maximum(iu1, 0), n_u)
        out[at, 4] = np.maximum(iu1 - iu0, 0) * np.maximum(iv1 - iv0, 0)
    return out


def window_sums(table: np.ndarray, windows: np.ndarray) -> np.ndarray:
    """(m,) :func:`~projscore.studies.surface_causes.window_sum` of each :func:`clipped_windows` row."""
    v0, v1, u0, u1 = windows[:, 0], windows[:, 1], windows[:, 2], windows[:, 3]
    return table[v1, u1] - table[v0, u1] - table[v1, u0] + table[v0, u0]


def outside_cells(windows: np.ndarray) -> np.ndarray:
    """(m,) cells of each :func:`clipped_windows` row beyond the wall's mask."""
    return windows[:, 4] - (windows[:, 1] - windows[:, 0]) * (windows[:, 3] - windows[:, 2])


def free_fractions(corners: np.ndarray, walls: TruthWalls, wall_index: np.ndarray) -> np.ndarray:
    """(n,) :func:`free_fraction` of each rectangle on its wall (0 where ``wall_index`` is -1)."""
    return window_free_fractions(
        walls, wall_index, clipped_windows(walls, wall_index, rect_windows(corners, walls, wall_index))
    )


def window_free_fractions(walls: TruthWalls, wall_index: np.ndarray, windows: np.ndarray) -> np.ndarray:
    """:func:`free_fractions` of the rectangles' :func:`clipped_windows` rows ``windows``."""
    out = np.zeros(len(windows), dtype=np.float64)
    for i in np.unique(wall_index[wall_index >= 0]):
        at = np.flatnonzero(wall_index == i)
        free, total = window_sums(walls.free_table(int(i)), windows[at]), windows[at, 4]
        out[at] = np.where(total > 0, free / np.where(total > 0, total, 1), 0.0)
    return out


def free_in_truth(corners: np.ndarray, walls: TruthWalls, obstructed_fraction: float) -> np.ndarray:
    """(n,) bool: each rectangle matches a ground-truth wall and at most ``obstructed_fraction`` of it is
    not free (the rule of a true positive)."""
    wi = match_gt_walls(corners, walls)
    frac = free_fractions(corners, walls, wi)
    return (wi >= 0) & ((1.0 - frac) <= obstructed_fraction + 1e-12)


def surface_causes(
    walls: TruthWalls, wall_index: np.ndarray, is_tp: np.ndarray, windows: np.ndarray
) -> np.ndarray:
    """(n,) object array of each surface's cause: ``free wall`` for a true positive, ``no wall`` without a
    matching wall, else :meth:`TruthWalls.causes` of its :func:`clipped_windows` row."""
    out = np.where(is_tp, FREE_WALL, NO_WALL).astype(object)
    matched_fp = ~is_tp & (wall_index >= 0)
    for i in np.unique(wall_index[matched_fp]):
        at = np.flatnonzero(matched_fp & (wall_index == i))
        out[at] = walls.causes(int(i), windows[at])
    return out


def covered_regions(
    walls: TruthWalls, wall_index: np.ndarray, is_tp: np.ndarray, windows: np.ndarray, cover_fraction: float
) -> list[set[int]]:
    """Per ground-truth wall, the qualifying free regions that a true positive covers: at least
    ``cover_fraction`` of its cells (:func:`clipped_windows` row) lie in the region."""
    covered: list[set[int]] = [set() for _ in walls.gt.walls]
    for j in np.flatnonzero(is_tp):
        w = int(wall_index[j])
        if not walls.qualifying[w]:
            continue
        v0, v1, u0, u1, total = (int(v) for v in windows[j])
        counts = np.bincount(walls.region_labels[w][v0:v1, u0:u1].ravel(), minlength=1)
        for g in walls.qualifying[w]:
            if g < counts.size and counts[g] >= cover_fraction * total:
                covered[w].add(g)
    return covered


def evaluate_surfaces(
    surfaces: pd.DataFrame,
    gt: GroundTruth,
    study: StudyConfig,
    *,
    scene_id: str = "",
    aspect: tuple[int, int] = (16, 9),
    cover_fraction: float = 0.5,
    max_plane_distance_m: float = 0.15,
    max_angle_deg: float = 10.0,
    merged: tuple[int, pd.DataFrame] | None = None,
    walls: TruthWalls | None = None,
) -> ScenePR:
    """Candidates -> merged surfaces -> TP/FP per surface and FN per missed free region (module doc).

    ``merged`` (:func:`merged_candidates` of ``surfaces``) and ``walls``
    (:func:`truth_walls` of ``gt``) save computing them again.
    """
    n_candidates, merged_df = merged if merged is not None else merged_candidates(surfaces, study)
    walls = walls if walls is not None else truth_walls(gt, study, aspect)
    corners = surface_corners(merged_df) if len(merged_df) else np.zeros((0, 4, 3))
    wi = match_gt_walls(corners, walls, max_plane_distance_m, max_angle_deg)
    windows = clipped_windows(walls, wi, rect_windows(corners, walls, wi))
    fracs = window_free_fractions(walls, wi, windows)
    is_tp = (wi >= 0) & ((1.0 - fracs) <= study.pr_obstructed_fraction + 1e-12)
    covered = covered_regions(walls, wi, is_tp, windows, cover_fraction)
    merged_df = merged_df.copy()
    merged_df["gt_wall"] = np.array([gt.walls[w].wall_id if w >= 0 else -1 for w in wi], dtype=np.int64)
    merged_df["free_fraction"] = fracs
    merged_df["label"] = ["TP" if t else "FP" for t in is_tp]
    merged_df["cause"] = pd.Series(
        surface_causes(walls, wi, is_tp, windows), index=merged_df.index, dtype=object
    )
    rows = []
    for w, gw in enumerate(gt.walls):
        for g in walls.qualifying[w]:
            area = float(walls.region_cells(w, g)) * gw.resolution_m**2
            rows.append({"gt_wall": gw.wall_id, "region": g, "area_m2": area, "covered": g in covered[w]})
    regions = pd.DataFrame(rows, columns=["gt_wall", "region", "area_m2", "covered"])
    return ScenePR(
        scene_id=scene_id or gt.scene_id, surfaces=merged_df, regions=regions, n_candidates=n_candidates
    )


def merged_candidates(surfaces: pd.DataFrame, study: StudyConfig) -> tuple[int, pd.DataFrame]:
    """(number of candidates, merged surfaces) of a scene's surfaces table: steps 1 and 2 of the module
    doc, which do not depend on the ground truth."""
    cands = candidate_surfaces(surfaces)
    return len(cands), merge_surfaces(cands, study.pr_merge_iou)


class Judge:
    """Judges surfaces against ground truth, computing once what several judgements share: a surfaces
    table's merged candidates (judged against the plain and the finish ground truth) and a ground
    truth's walls and free regions (judged for every method).

    Entries are kept per object (a table or ground truth is the same one when it is the same object).
    """

    def __init__(self, study: StudyConfig) -> None:
        self.study = study
        self._merged: dict[int, tuple[pd.DataFrame, tuple[int, pd.DataFrame]]] = {}
        self._walls: dict[int, TruthWalls] = {}

    def release_surfaces(self) -> None:
        """Forget the merged candidates (and the tables they were made from), keeping the ground truths'."""
        self._merged.clear()

    def walls(self, gt: GroundTruth) -> TruthWalls:
        """:func:`truth_walls` of ``gt``, made once."""
        entry = self._walls.get(id(gt))
        if entry is None or entry.gt is not gt:
            entry = self._walls[id(gt)] = truth_walls(gt, self.study)
        return entry

    def evaluate(self, surfaces: pd.DataFrame, gt: GroundTruth, scene_id: str = "") -> ScenePR:
        """:func:`evaluate_surfaces` of ``surfaces`` on ``gt`` with the study's settings."""
        entry = self._merged.get(id(surfaces))
        if entry is None or entry[0] is not surfaces:
            entry = self._merged[id(surfaces)] = (surfaces, merged_candidates(surfaces, self.study))
        return evaluate_surfaces(
            surfaces, gt, self.study, scene_id=scene_id, merged=entry[1], walls=self.walls(gt)
        )


def pr_tables(results: Sequence[tuple[str, ScenePR]]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per-scene table, per-dataset table) from (dataset, ScenePR) pairs; paper values beside them."""
    cols = ["dataset", "scene_id", "candidates", "surfaces", "regions", "tp", "fp", "found", "fn"]
    rows = []
    for dataset, r in results:
        rows.append(
            {
                "dataset": dataset,
                "scene_id": r.scene_id,
                "candidates": r.n_candidates,
                "surfaces": len(r.surfaces),
                "regions": len(r.regions),
                "tp": r.tp,
                "fp": r.fp,
                "found": r.found,
                "fn": r.fn,
            }
        )
    scenes = pd.DataFrame(rows, columns=cols).sort_values(["dataset", "scene_id"], kind="stable")
    scenes = _with_prf(scenes.reset_index(drop=True))
    if scenes.empty:
        per_ds = pd.DataFrame(columns=["dataset", "scenes", *cols[2:]])
    else:
        per_ds = scenes.groupby("dataset", sort=True)[cols[2:]].sum().reset_index()
        per_ds.insert(1, "scenes", scenes.groupby("dataset", sort=True).size().to_numpy())
    per_ds = _with_prf(per_ds)
    for t in (scenes, per_ds):
        t["paper_precision_pct"] = PAPER_PRECISION_PCT
        t["paper_recall_pct"] = PAPER_RECALL_PCT
        t["paper_f1_pct"] = PAPER_F1_PCT
    return scenes, per_ds


def fp_causes(pr: Sequence[tuple[str, ScenePR]]) -> pd.DataFrame:
    """False positives by cause: one row per (dataset, cause of :data:`FP_CAUSES`), with ``fp`` (count)
    and ``share_pct`` (of the dataset's false positives; NaN when it has none)."""
    rows = []
    for dataset in sorted({ds for ds, _ in pr}):
        judged = [r.surfaces for ds, r in pr if ds == dataset and len(r.surfaces)]
        table = pd.concat(judged) if judged else pd.DataFrame({"label": [], "cause": []})
        causes = table.loc[table["label"] == "FP", "cause"]
        total = len(causes)
        for cause in FP_CAUSES:
            n = int((causes == cause).sum())
            rows.append(
                {
                    "dataset": dataset,
                    "cause": cause,
                    "fp": n,
                    "share_pct": 100.0 * n / total if total else np.nan,
                }
            )
    return pd.DataFrame(rows, columns=["dataset", "cause", "fp", "share_pct"])


def _with_prf(df: pd.DataFrame) -> pd.DataFrame:
    df = df.copy()
    vals = [
        prf_pct(int(a), int(b), int(c), int(d))
        for a, b, c, d in zip(df["tp"], df["fp"], df["fn"], df["found"])
    ]
    df["precision_pct"] = [v[0] for v in vals]
    df["recall_pct"] = [v[1] for v in vals]
    df["f1_pct"] = [v[2] for v in vals]
    return df


# ----------------------------------------------------------------- real labelled scans


def _closed(mask: np.ndarray, cells: int) -> np.ndarray:
    """``mask`` with gaps up to ``cells`` wide closed (dilation then erosion; borders stay)."""
    if cells <= 0:
        return mask
    st = np.ones((2 * cells + 1, 2 * cells + 1), dtype=bool)
    return ndimage.binary_erosion(ndimage.binary_dilation(mask, st), st, border_value=1)


def _grown(mask: np.ndarray, cells: int) -> np.ndarray:
    """``mask`` dilated by ``cells`` in every direction."""
    if cells <= 0:
        return mask
    return ndimage.binary_dilation(mask, np.ones((2 * cells + 1,) * 2, dtype=bool))


def _majority_labels(cells: np.ndarray, labels: np.ndarray, n_cells: int) -> np.ndarray:
    """(n_cells,) most frequent label per cell (ties: smallest id; 0 where no point)."""
    out = np.zeros(n_cells, dtype=np.uint16)
    if cells.size == 0:
        return out
    values, inverse = np.unique(labels, return_inverse=True)
    counts = np.zeros((n_cells, values.size), dtype=np.int64)
    np.add.at(counts, (cells, inverse), 1)
    has = counts.sum(1) > 0
    out[has] = values[counts[has].argmax(1)]
    return out


def _spread_labels(labels: np.ndarray, region: np.ndarray) -> np.ndarray:
    """``labels`` with the unlabelled cells of ``region`` given the label of the nearest labelled cell."""
    if not labels.any():
        return labels
    _, (iv, iu) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    return np.where(region & (labels == 0), labels[iv, iu], labels)


def _wall_truth(
    wall_id: int,
    w: Wall,
    xyz: np.ndarray,
    semantic: np.ndarray,
    is_surface: np.ndarray,
    is_obstacle: np.ndarray,
    resolution_m: float,
    wall_band_m: float,
    clearance_m: float,
    fill_cells: int,
    obstacle_grow_cells: int,
) -> GroundTruthWall:
    """One wall's free mask: cells backed by surface points and with no obstacle point in front;
    and per obstructed cell the majority NYU40 class of the points in front of it."""
    p0 = np.asarray(w.p0, dtype=np.float64)
    p1 = np.asarray(w.p1, dtype=np.float64)
    normal = np.asarray(w.normal, dtype=np.float64)
    length = float(np.linalg.norm(p1 - p0))
    d = (p1 - p0) / max(length, 1e-12)
    n_u = max(1, int(math.ceil(length / resolution_m - 1e-9)))
    n_v = max(1, int(math.ceil((w.z_max - w.z_min) / resolution_m - 1e-9)))
    rel = xyz[:, :2] - p0
    u = rel @ d
    s = rel @ normal
    iu = np.floor(u / resolution_m).astype(np.int64)
    iv = np.floor((xyz[:, 2] - w.z_min) / resolution_m).astype(np.int64)
    inside = (iu >= 0) & (iu < n_u) & (iv >= 0) & (iv < n_v)
    on_wall = inside & is_surface & (np.abs(s) <= wall_band_m)
    in_front = inside & is_obstacle & (s >= -wall_band_m) & (s <= clearance_m)
    backed = np.zeros((n_v, n_u), dtype=bool)
    backed[iv[on_wall], iu[on_wall]] = True
    blocked = np.zeros((n_v, n_u), dtype=bool)
    blocked[iv[in_front], iu[in_front]] = True
    grown = _grown(blocked, obstacle_grow_cells)
    cells = iv[in_front] * n_u + iu[in_front]
    labels = _majority_labels(cells, semantic[in_front], n_v * n_u).reshape(n_v, n_u)
    return GroundTruthWall(
        wall_id=wall_id,
        p0=p0,
        p1=p1,
        normal=normal,
        z_min_m=float(w.z_min),
        z_max_m=float(w.z_min + n_v * resolution_m),
        resolution_m=resolution_m,
        mask=_closed(backed, fill_cells) & ~grown,
        obstruction=_spread_labels(labels, grown),
    )


def ground_truth_from_points(
    xyz: np.ndarray,
    semantic: np.ndarray,
    walls: Sequence[Wall] | WallSet,
    *,
    scene_id: str = "",
    resolution_m: float = 0.05,
    surface_labels: Sequence[int] = (NYU40_WALL,),
    ignore_labels: Sequence[int] = (0, NYU40_FLOOR, NYU40_CEILING),
    wall_band_m: float = 0.1,
    clearance_m: float = 0.6,
    fill_cells: int = 2,
    obstacle_grow_cells: int = 1,
) -> GroundTruth:
    """Free-region masks of each given wall from full-resolution labelled points.

    A mask cell (``resolution_m`` square in the wall's (u, z) plane) is free
    when surface-labelled points lie on the wall there (within ``wall_band_m``
    of its plane; gaps of the point sampling up to ``fill_cells`` cells are
    closed) and no other point lies in front of it in the projector's line of
    sight: the prism from ``wall_band_m`` behind the plane to ``clearance_m``
    into the room over that cell (doors, windows and pictures on the wall
    itself, furniture before it).  Obstructed cells are grown by
    ``obstacle_grow_cells`` for the point spacing.  Floor, ceiling and
    unlabelled points (``ignore_labels``) neither obstruct nor back a wall.
    Each wall's ``obstruction`` holds per obstructed cell the most frequent
    NYU40 class of the points in front of it (ties: the smallest id; a grown
    cell takes the class of the nearest obstructed cell; 0 elsewhere), which
    names the cause of a false positive there.
    """
    wall_list = walls.walls if isinstance(walls, WallSet) else tuple(walls)
    xyz = np.asarray(xyz, dtype=np.float64)
    semantic = np.asarray(semantic)
    is_surface = np.isin(semantic, np.asarray(surface_labels))
    is_obstacle = ~is_surface & ~np.isin(semantic, np.asarray(ignore_labels))
    options = (resolution_m, wall_band_m, clearance_m, fill_cells, obstacle_grow_cells)
    truths = [
        _wall_truth(i, w, xyz, semantic, is_surface, is_obstacle, *options) for i, w in enumerate(wall_list)
    ]
    return GroundTruth(scene_id=scene_id, walls=tuple(truths))


def run_real_scan_pr(
    points: LabelledPoints,
    walls: Sequence[Wall] | WallSet,
    surfaces: pd.DataFrame,
    study: StudyConfig,
    **ground_truth_options: float,
) -> ScenePR:
    """Precision/recall of one real labelled scan on given walls: ground truth from its points on
    ``walls``, then :func:`evaluate_surfaces`.

    The studies pass walls fitted from the points
    (:func:`projscore.studies.dataset_points.real_scan_truths`); ``walls`` may
    also be a method's extracted walls (walls.json), for comparison.
    ``ground_truth_options`` go to :func:`ground_truth_from_points`.
    """
    gt = ground_truth_from_points(
        points.xyz, points.semantic, walls, scene_id=points.scene_id, **ground_truth_options
    )
    return evaluate_surfaces(surfaces, gt, study, scene_id=points.scene_id)
