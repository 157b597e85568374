"""Shared input checks of the point-scan adapters.

Small helpers that validate coordinates, colours and label arrays (the raw
arrays are read by :mod:`projscore.io.dataset_files`), each raising a one-line
:class:`~projscore.errors.InputError` that names the file and the problem.
"""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from ..errors import input_error

MAX_COORDINATE_M = 1.0e5
"""Points farther than this from the origin (100 km) are rejected: a unit or file error, not a room."""


def check_xyz(path: Path, xyz: np.ndarray) -> np.ndarray:
    """(N, 3) float coordinates: non-empty and finite, as float64."""
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise input_error(path, f"coordinates must be (N, 3), got shape {xyz.shape}")
    if xyz.dtype.kind not in "fiu":
        raise input_error(path, f"coordinates must be numbers, got dtype {xyz.dtype}")
    if xyz.shape[0] == 0:
        raise input_error(path, "empty scene (no points)")
    with np.errstate(over="ignore", invalid="ignore"):
        xyz = xyz.astype(np.float64)
    bad = ~np.isfinite(xyz).all(axis=1)
    if bad.any():
        raise input_error(path, f"{int(bad.sum())} point(s) have NaN or infinite coordinates")
    far = np.abs(xyz).max()
    if far > MAX_COORDINATE_M:
        raise input_error(
            path, f"a coordinate is {far:.3g} m from the origin (limit {MAX_COORDINATE_M:g} m); wrong units?"
        )
    return xyz


def check_rgb(path: Path, rgb: np.ndarray) -> np.ndarray:
    """(N, 3) colours in 0..255 (float or integer) -> uint8."""
    if rgb.ndim != 2 or rgb.shape[1] != 3:
        raise input_error(path, f"colours must be (N, 3), got shape {rgb.shape}")
    if rgb.dtype.kind == "f" and not np.isfinite(rgb).all():
        raise input_error(path, "colours contain NaN or infinite values")
    if rgb.dtype.kind not in "fiu":
        raise input_error(path, f"colours must be numbers, got dtype {rgb.dtype}")
    return np.clip(np.rint(rgb.astype(np.float64)), 0, 255).astype(np.uint8)


def check_labels(path: Path, labels: np.ndarray, n: int, what: str, max_id: int | None = None) -> np.ndarray:
    """(n,) non-negative integer labels -> int64; ``max_id`` bounds them when given."""
    if (
        labels.dtype.kind == "f"
        and np.isfinite(labels).all()
        and np.all(labels == np.round(labels))
        and (labels.size == 0 or np.abs(labels).max() < 2**53)
    ):
        labels = labels.astype(np.int64)  # some tools write integer labels as floats
    if labels.dtype.kind not in "iu":
        raise input_error(path, f"{what} must be integers, got dtype {labels.dtype}")
    if labels.ndim != 1:
        raise input_error(path, f"{what} must be 1-D, got shape {labels.shape}")
    if labels.shape[0] != n:
        raise input_error(path, f"{what} has {labels.shape[0]} values for {n} points")
    out = labels.astype(np.int64)
    if n and out.min() < 0:
        raise input_error(path, f"{what} has negative values (min {out.min()})")
    if max_id is not None and n and out.max() > max_id:
        raise input_error(path, f"{what} has values above {max_id} (max {out.max()}); not NYU40 ids")
    if n and out.max() > np.iinfo(np.uint32).max:
        raise input_error(path, f"{what} has values above 2^32 - 1")
    return out


def scene_rng(seed: int, scene_id: str) -> np.random.Generator:
    """The random generator of one scene: from the config seed and the scene id (order-independent)."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(scene_id.encode("utf-8"))])
