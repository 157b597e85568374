"""LabelledPoints -> VoxelMap: sparse NDT cells (PanopticNDT-like).

One normal distribution per occupied cell (count, mean, covariance), the
majority semantic and instance label, and the mean colour.  Fully vectorised:
one ``np.unique`` over packed cell keys and ``np.bincount`` sums, no per-point
Python loop (about 1 s for a million points on one core, see
``benchmarks/bench_ndt.py``).
"""

from __future__ import annotations

import numpy as np

from .config import NdtConfig
from .errors import SceneError
from .types import LabelledPoints, VoxelMap

_OFFSET = 1 << 20  # cell indices are shifted into [0, 2^21) per axis before packing


def _pack(ijk: np.ndarray) -> np.ndarray:
    shifted = ijk.astype(np.int64) + _OFFSET
    if shifted.min(initial=0) < 0 or shifted.max(initial=0) >= (1 << 21):
        raise SceneError("scene extent exceeds +-2^20 cells per axis; check the units of the input")
    return (shifted[:, 0] << 42) | (shifted[:, 1] << 21) | shifted[:, 2]


def _majority(cell: np.ndarray, label: np.ndarray, n_cells: int) -> np.ndarray:
    """Most frequent ``label`` per cell (ties: the smallest label)."""
    key = cell.astype(np.int64) * (1 << 32) + label.astype(np.int64)
    uniq, counts = np.unique(key, return_counts=True)
    ucell = uniq >> 32
    ulabel = uniq & 0xFFFFFFFF
    order = np.lexsort((ulabel, -counts, ucell))  # per cell: highest count, then smallest label
    first = np.ones(order.size, dtype=bool)
    first[1:] = ucell[order][1:] != ucell[order][:-1]
    out = np.zeros(n_cells, dtype=np.int64)
    out[ucell[order][first]] = ulabel[order][first]
    return out


def estimate_floor_z(mean_z: np.ndarray, semantic: np.ndarray, cfg: NdtConfig) -> float:
    """Floor height from floor-labelled cell means; NaN when there is no floor cell."""
    floor = mean_z[semantic == cfg.floor_label]
    if floor.size == 0:
        return float("nan")
    return float(np.percentile(floor.astype(np.float64), cfg.floor_percentile))


def build_voxel_map(points: LabelledPoints, cfg: NdtConfig | None = None) -> VoxelMap:
    """Voxelise ``points`` into NDT cells of ``cfg.voxel_size_m``; origin at the world origin."""
    cfg = cfg or NdtConfig()
    n = len(points)
    if n == 0:
        raise SceneError(f"scene {points.scene_id}: no points")
    xyz = points.xyz.astype(np.float64)
    if not np.isfinite(xyz).all():
        raise SceneError(f"scene {points.scene_id}: NaN or infinite coordinates")
    vs = float(cfg.voxel_size_m)
    ijk_pt = np.floor(xyz / vs).astype(np.int64)
    keys, inverse, counts = np.unique(_pack(ijk_pt), return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    keep = counts >= cfg.min_points_per_cell
    m = keys.size

    ijk = np.stack(
        [(keys >> 42) - _OFFSET, ((keys >> 21) & 0x1FFFFF) - _OFFSET, (keys & 0x1FFFFF) - _OFFSET], 1
    )
    # Centre on the cell corner before summing, for accurate float64 moments.
    local = xyz - ijk[inverse] * vs
    mean_local = np.stack([np.bincount(inverse, local[:, a], m) for a in range(3)], 1) / counts[:, None]
    d = local - mean_local[inverse]
    pairs = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
    cov = np.stack([np.bincount(inverse, d[:, a] * d[:, b], m) for a, b in pairs], 1) / counts[:, None]
    mean = ijk * vs + mean_local

    semantic = _majority(inverse, points.semantic, m)
    instance = _majority(inverse, points.instance, m)
    rgb_mean = None
    if points.rgb is not None:
        rgb = points.rgb.astype(np.float64)
        rgb_mean = np.stack([np.bincount(inverse, rgb[:, a], m) for a in range(3)], 1) / counts[:, None]

    sel = np.flatnonzero(keep)
    floor_z = estimate_floor_z(mean[sel, 2], semantic[sel], cfg)
    return VoxelMap(
        voxel_size=vs,
        origin=np.zeros(3),
        ijk=ijk[sel].astype(np.int32),
        mean=mean[sel].astype(np.float32),
        cov=cov[sel].astype(np.float32),
        count=counts[sel].astype(np.uint32),
        semantic=semantic[sel].astype(np.uint16),
        instance=instance[sel].astype(np.uint32),
        floor_z=floor_z,
        scene_id=points.scene_id,
        source=points.source,
        rgb_mean=None if rgb_mean is None else rgb_mean[sel].astype(np.float32),
    )


def covariance_matrix(cov6: np.ndarray) -> np.ndarray:
    """(..., 6) packed covariances -> (..., 3, 3) symmetric matrices."""
    xx, xy, xz, yy, yz, zz = np.moveaxis(np.asarray(cov6), -1, 0)
    return np.stack([np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2)
