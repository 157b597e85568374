"""The tolerances of the study's discrete decisions, so that a last-digit difference never flips one.

Scores, corners and overlaps computed with other package versions (another
libm, BLAS or numba) differ in their last digits, and the synthetic homes'
lattice geometry makes exact ties common (two rectangles overlapping by
exactly half, mirror poses with equal scores).  A comparison against a
threshold therefore counts values within the tolerance of it as equal to
it, and a best pose is the first (in table order) of those within the
tolerance of the maximum.
"""

from __future__ import annotations

import numpy as np

SCORE_RTOL = 1e-9
"""Scores closer than this, relative to the larger, are tied (a float64 score carries ~1e-16)."""
IOU_TOL = 1e-9
"""An intersection over union within this of the merge threshold is not above it."""


def above(values: np.ndarray, threshold: float, rtol: float = SCORE_RTOL) -> np.ndarray:
    """``values > threshold`` where values within ``rtol * |threshold|`` of it count as equal to it."""
    return np.asarray(values, dtype=np.float64) > threshold + rtol * abs(threshold)


def first_best(values: np.ndarray, rtol: float = SCORE_RTOL) -> int:
    """Index of the first value within ``rtol`` (relative) of the maximum (``np.argmax`` up to ties)."""
    v = np.asarray(values, dtype=np.float64)
    best = float(v.max())
    return int(np.flatnonzero(v >= best - rtol * abs(best))[0])


def tied_scores(values: np.ndarray, rtol: float = SCORE_RTOL) -> np.ndarray:
    """``values`` for ranking, with ties made exact: in decreasing order, a value within ``rtol``
    (relative) of the one before it gets the same rank value (that of the first of its run), so that
    tied scores sort by the next key."""
    v = np.asarray(values, dtype=np.float64)
    if v.size == 0:
        return v.copy()
    order = np.argsort(-v, kind="stable")
    s = v[order]
    starts = np.concatenate([[True], s[1:] < s[:-1] - rtol * np.abs(s[:-1])])
    out = np.empty_like(v)
    out[order] = s[np.flatnonzero(starts)][np.cumsum(starts) - 1]
    return out
