"""How well a method's walls find the real walls: four measures per scene, for any :class:`WallSet`.

The truth is a set of wall points, each with a wall instance: a real scan's
own points labelled wall (NYU40 1), in instances of at least
:data:`MIN_INSTANCE_POINTS` points spanning at least
:data:`MIN_INSTANCE_LENGTH_M` in the floor plane
(:func:`labelled_wall_points`), or a synthetic home's exact walls sampled every
:data:`SAMPLE_SPACING_M` on their faces, openings left out, one instance per
wall (:func:`ground_truth_wall_points`).  Only points in the projection band
:data:`BAND_M` above the floor count.  A point is *covered* by a segment when
its distance to the segment's vertical rectangle (``p0 -> p1`` by ``z_min ..
z_max``) is at most :data:`TOLERANCE_M`.

* **union coverage**: covered points (by any segment) over all points.
* **instances covered**: share of the instances with at least
  :data:`COVERED_SHARE` of their points covered by some segment.
* **one-segment recall**: share of the instances with at least
  :data:`COVERED_SHARE` of their points covered by one single segment.
* **segments per wall instance**: per instance with a covered point, the
  number of segments that are the nearest covering segment of at least
  :data:`SEGMENT_SHARE` of its covered points; averaged over those instances.

Per dataset the counts are pooled over scenes (points, instances), so each
point and each instance weighs the same.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd

from ..io.scene_folder import DEFAULT_METHOD, SceneFolder, scene_folders
from ..types import NYU40_WALL, LabelledPoints, WallSet
from .loader import GroundTruth
from .parallel import Pieces, run_pieces
from .realism import point_segment_distance, segment_ends

BAND_M = (0.3, 2.5)
"""Heights above the floor whose wall points count, metres."""
TOLERANCE_M = 0.1
"""A point this close to a segment's rectangle is covered by it, metres."""
COVERED_SHARE = 0.7
"""Share of an instance's points that must be covered for it to count as covered / found by one segment."""
MIN_INSTANCE_POINTS = 300
"""Fewest labelled points of a real wall instance."""
MIN_INSTANCE_LENGTH_M = 1.0
"""Shortest wall instance counted (its points' extent along their main direction), metres."""
SEGMENT_SHARE = 0.2
"""A segment counts for an instance when it is the nearest cover of this share of its covered points."""
SAMPLE_SPACING_M = 0.05
"""Spacing of the points sampled on a synthetic home's exact walls, metres."""
OPENINGS = ("door", "doorway", "window")
"""Blocked reasons of a synthetic wall that are holes in it, not wall."""

SCENE_COLUMNS: tuple[str, ...] = (
    "dataset",
    "scene_id",
    "method",
    "segments",
    "points",
    "covered_points",
    "instances",
    "instances_covered",
    "instances_one_segment",
    "instances_found",
    "segments_on_found",
    "union_coverage",
    "instances_covered_share",
    "one_segment_recall",
    "segments_per_instance",
)
"""Columns of :func:`wall_finding` rows (with ``dataset``, ``scene_id``, ``method``)."""


@dataclass(frozen=True)
class WallPoints:
    """Truth wall points of one scene."""

    xyz: np.ndarray
    """(n, 3) float64 metres."""
    instance: np.ndarray
    """(n,) int64 wall instance of each point."""


def _main_extent(xy: np.ndarray) -> float:
    centred = xy - xy.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov(centred.T, bias=True))
    u = centred @ vecs[:, -1]
    return float(u.max() - u.min())


def labelled_wall_points(points: LabelledPoints) -> WallPoints:
    """A real scan's wall-labelled points in the instances that count (module doc)."""
    wall = (points.semantic == NYU40_WALL) & (points.instance != 0)
    xyz = points.xyz[wall].astype(np.float64)
    inst = points.instance[wall].astype(np.int64)
    keep = np.zeros(inst.size, dtype=bool)
    for i in np.unique(inst):
        mine = inst == i
        if mine.sum() >= MIN_INSTANCE_POINTS and _main_extent(xyz[mine, :2]) >= MIN_INSTANCE_LENGTH_M:
            keep |= mine
    return WallPoints(xyz[keep], inst[keep])


def ground_truth_wall_points(gt: GroundTruth, spacing_m: float = SAMPLE_SPACING_M) -> WallPoints:
    """Points on a synthetic home's exact wall faces, every ``spacing_m``, openings left out (module doc)."""
    xyz, inst = [], []
    for k, w in enumerate(gt.walls):
        if w.length_m < MIN_INSTANCE_LENGTH_M:
            continue
        u = np.arange(0.5 * spacing_m, w.length_m, spacing_m)
        z = np.arange(w.z_min_m + 0.5 * spacing_m, w.z_max_m, spacing_m)
        uu, zz = np.meshgrid(u, z)
        uu, zz = uu.ravel(), zz.ravel()
        hole = np.zeros(uu.size, dtype=bool)
        for b in w.blocked:
            if b.reason in OPENINGS:
                hole |= (uu >= b.u0_m) & (uu <= b.u1_m) & (zz >= b.z0_m) & (zz <= b.z1_m)
        uu, zz = uu[~hole], zz[~hole]
        xy = w.p0[None] + uu[:, None] * w.direction[None]
        xyz.append(np.column_stack([xy, zz]))
        inst.append(np.full(uu.size, k, dtype=np.int64))
    if not xyz:
        return WallPoints(np.zeros((0, 3)), np.zeros(0, dtype=np.int64))
    return WallPoints(np.concatenate(xyz), np.concatenate(inst))


PRUNE_MARGIN_M = 1e-6
"""Slack of the box test of :func:`near_pairs`: far above the rounding of a distance in metres (1e-15),
so a pair outside a segment's box grown by the tolerance and this is surely farther than the tolerance."""


def box_pairs(xyz: np.ndarray, walls: WallSet, reach_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(point index, segment index) of every point within the box of a segment's vertical rectangle
    grown by ``reach_m`` on every side; a point outside it is farther than ``reach_m`` from the rectangle.
    Points are sorted by x once, so each segment looks at the slice of its x range only."""
    order = np.argsort(xyz[:, 0], kind="stable")
    xs = xyz[order, 0]
    points, segments = [], []
    for s, w in enumerate(walls.walls):
        x_lo, x_hi = min(w.p0[0], w.p1[0]) - reach_m, max(w.p0[0], w.p1[0]) + reach_m
        y_lo, y_hi = min(w.p0[1], w.p1[1]) - reach_m, max(w.p0[1], w.p1[1]) + reach_m
        at = order[np.searchsorted(xs, x_lo, "left") : np.searchsorted(xs, x_hi, "right")]
        y, z = xyz[at, 1], xyz[at, 2]
        at = at[(y >= y_lo) & (y <= y_hi) & (z >= w.z_min - reach_m) & (z <= w.z_max + reach_m)]
        points.append(at)
        segments.append(np.full(at.size, s, dtype=np.int64))
    if not points:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(points).astype(np.int64), np.concatenate(segments)


def rectangle_distance(xyz: np.ndarray, walls: WallSet, point: np.ndarray, segment: np.ndarray) -> np.ndarray:
    """Distance of points ``xyz[point]`` to the vertical rectangles of segments ``segment``, pair by pair,
    metres: the floor-plane distance to the segment and the height beyond its z range, combined."""
    p0, ab, length2 = segment_ends(walls)
    zlo = np.array([w.z_min for w in walls.walls], dtype=np.float64)[segment]
    zhi = np.array([w.z_max for w in walls.walls], dtype=np.float64)[segment]
    p = xyz[point]
    dxy, _ = point_segment_distance(p[:, 0], p[:, 1], p0[segment], ab[segment], length2[segment])
    dz = np.maximum(zlo - p[:, 2], 0.0) + np.maximum(p[:, 2] - zhi, 0.0)
    return np.hypot(dxy, dz)


def near_pairs(
    xyz: np.ndarray, walls: WallSet, tolerance_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(point index, segment index, distance) of every point and segment whose rectangle is at most
    ``tolerance_m`` away, sorted by point, then distance, then segment (a point's nearest first).
    Only the pairs of :func:`box_pairs` are measured: no other can be that near."""
    point, segment = box_pairs(xyz, walls, tolerance_m + PRUNE_MARGIN_M)
    dist = rectangle_distance(xyz, walls, point, segment)
    near = dist <= tolerance_m
    point, segment, dist = point[near], segment[near], dist[near]
    order = np.lexsort((segment, dist, point))
    return point[order], segment[order], dist[order]


def wall_finding(truth: WallPoints, walls: WallSet, floor_z: float) -> dict[str, float]:
    """The four measures of the module doc for one scene, with the counts behind them.

    A point is covered by the segments of :func:`near_pairs`; its nearest covering segment is the
    nearest of all (the first of equally near ones).  Shares of an instance's points are counts over
    its size, as the mean of a boolean column is."""
    z = truth.xyz[:, 2] - floor_z
    band = (z >= BAND_M[0]) & (z <= BAND_M[1])
    xyz, inst = truth.xyz[band], truth.instance[band]
    n_seg = len(walls.walls)
    point, segment, _ = near_pairs(xyz, walls, TOLERANCE_M)
    first = np.flatnonzero(np.diff(point, prepend=-1) != 0)  # each covered point's nearest pair
    covered = np.zeros(xyz.shape[0], dtype=bool)
    covered[point] = True
    nearest = np.zeros(xyz.shape[0], dtype=np.int64)
    nearest[point[first]] = segment[first]
    instances, of = np.unique(inst, return_inverse=True)
    n_inst = int(instances.size)
    width = max(n_seg, 1)
    size = np.bincount(of, minlength=n_inst)
    n_covered = np.bincount(of[covered], minlength=n_inst)
    near_by_segment = np.bincount(of[point] * width + segment, minlength=n_inst * width).reshape(
        n_inst, width
    )
    hits = np.bincount(of[covered] * width + nearest[covered], minlength=n_inst * width).reshape(
        n_inst, width
    )
    counted = (hits >= SEGMENT_SHARE * n_covered[:, None]) & (n_covered[:, None] > 0)
    row: dict[str, float] = {
        "segments": float(n_seg),
        "points": float(xyz.shape[0]),
        "covered_points": float(covered.sum()),
        "instances": float(n_inst),
        "instances_covered": float((n_covered / size >= COVERED_SHARE).sum()),
        "instances_one_segment": float(
            (near_by_segment.max(axis=1, initial=0) / size >= COVERED_SHARE).sum()
        ),
        "instances_found": float((n_covered > 0).sum()),
        "segments_on_found": float(counted.sum()),
    }
    return row | _shares(row)


def _shares(counts: dict[str, float] | pd.Series) -> dict[str, float]:
    def ratio(a: float, b: float) -> float:
        return float(a) / float(b) if b else float("nan")

    return {
        "union_coverage": ratio(counts["covered_points"], counts["points"]),
        "instances_covered_share": ratio(counts["instances_covered"], counts["instances"]),
        "one_segment_recall": ratio(counts["instances_one_segment"], counts["instances"]),
        "segments_per_instance": ratio(counts["segments_on_found"], counts["instances_found"]),
    }


PointsReader = Callable[[SceneFolder], LabelledPoints | None]
"""Reads a real scan's full-resolution labelled points for its scene folder (None: not available)."""


def scene_truth(folder: SceneFolder, read_points: PointsReader | None) -> WallPoints | None:
    """The truth wall points of a scene: its synthetic ground truth, else its labelled points (or None)."""
    if folder.has_ground_truth():
        return ground_truth_wall_points(folder.load_ground_truth())
    points = None if read_points is None else read_points(folder)
    return None if points is None else labelled_wall_points(points)


def wall_finding_pieces(
    run_dir: str | Path,
    methods: Sequence[str] = (DEFAULT_METHOD,),
    read_points: PointsReader | None = None,
    datasets: Sequence[str] | None = None,
) -> Pieces[tuple[pd.DataFrame, pd.DataFrame]]:
    """:func:`wall_finding_tables` as one piece per scene, for :func:`.parallel.run_pieces` beside other
    studies."""
    wanted = [
        (method, folder)
        for method in methods
        for folder in scene_folders(run_dir, having="walls", method=method)
        if (datasets is None or folder.dataset in datasets) and folder.has("walls_cells")
    ]
    scenes = list(dict.fromkeys(folder.key for _, folder in wanted))

    def scene_rows(key: str) -> dict[str, dict]:
        here = [(m, f) for m, f in wanted if f.key == key]
        truth = scene_truth(here[0][1], read_points)
        if truth is None:
            return {}
        out = {}
        for method, folder in here:
            walls = folder.load_walls()
            out[method] = {
                "dataset": folder.dataset,
                "scene_id": folder.scene_id,
                "method": method,
            } | wall_finding(truth, walls, walls.floor_z)
        return out

    def combine(answers: list[dict[str, dict]]) -> tuple[pd.DataFrame, pd.DataFrame]:
        found = dict(zip(scenes, answers))
        rows = [found[folder.key][method] for method, folder in wanted if method in found[folder.key]]
        per_scene = pd.DataFrame(rows, columns=list(SCENE_COLUMNS))
        return dataset_table(per_scene), per_scene

    return Pieces([partial(scene_rows, key) for key in scenes], combine)


def wall_finding_tables(
    run_dir: str | Path,
    methods: Sequence[str] = (DEFAULT_METHOD,),
    read_points: PointsReader | None = None,
    datasets: Sequence[str] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per-dataset table, per-scene table) of the four measures for every method's walls in a run.

    Scenes of a method without ``walls.json`` and ``walls.npz`` are left out; real scans need ``read_points``
    (:func:`projscore.studies.dataset_points.folder_points`).  The truth of a scene is read once; the scenes
    are judged in parallel processes (:func:`wall_finding_pieces`).
    """
    return run_pieces(wall_finding_pieces(run_dir, methods, read_points, datasets))[0]


def dataset_table(per_scene: pd.DataFrame) -> pd.DataFrame:
    """Per dataset and method: scenes, pooled counts and the four measures of the pooled counts."""
    counts = [
        c for c in SCENE_COLUMNS[3:] if c not in ("union_coverage",) and not c.endswith(("share", "recall"))
    ]
    counts = [c for c in counts if c != "segments_per_instance"]
    out = []
    for (dataset, method), df in per_scene.groupby(["dataset", "method"], sort=True):
        sums = df[counts].sum()
        out.append(
            {"dataset": dataset, "method": method, "scenes": float(len(df))} | sums.to_dict() | _shares(sums)
        )
    columns = ["dataset", "method", "scenes", *counts, *_shares(dict.fromkeys(counts, 1.0))]
    return pd.DataFrame(out, columns=columns)
