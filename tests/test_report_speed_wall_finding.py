"""Wall finding with pruned pairs against the full point-by-segment distance matrix it replaced.

The reference below measures every point against every segment (the study's
loop before it skipped the pairs farther than the tolerance); on random rooms
with tied distances, short and zero-length segments and points off the band,
the pruned code must give the same pairs and the same measures, exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from projscore.studies.realism import segment_distance
from projscore.studies.wall_finding import (
    BAND_M,
    COVERED_SHARE,
    SEGMENT_SHARE,
    TOLERANCE_M,
    WallPoints,
    near_pairs,
    wall_finding,
)
from projscore.types import Wall, WallSet

EMPTY = np.zeros((0, 3), dtype=np.int32)


def reference_distance(xyz: np.ndarray, walls: WallSet) -> np.ndarray:
    """(n, S) distance of every point to every segment's vertical rectangle."""
    zlo = np.array([w.z_min for w in walls.walls], dtype=np.float64)
    zhi = np.array([w.z_max for w in walls.walls], dtype=np.float64)
    dxy, _ = segment_distance(xyz[:, :2], walls)
    dz = np.maximum(zlo[None] - xyz[:, 2:3], 0.0) + np.maximum(xyz[:, 2:3] - zhi[None], 0.0)
    return np.hypot(dxy, dz)


def reference_wall_finding(truth: WallPoints, walls: WallSet, floor_z: float) -> dict[str, float]:
    """The measures from the full distance matrix, one instance at a time."""
    z = truth.xyz[:, 2] - floor_z
    band = (z >= BAND_M[0]) & (z <= BAND_M[1])
    xyz, inst = truth.xyz[band], truth.instance[band]
    n_seg = len(walls.walls)
    if n_seg and xyz.shape[0]:
        dist = reference_distance(xyz, walls)
    else:
        dist = np.full((xyz.shape[0], max(n_seg, 1)), np.inf)
    near = dist <= TOLERANCE_M
    covered = near.any(axis=1)
    nearest = np.argmin(dist, axis=1)
    n_cov = n_one = n_found = seg_sum = 0
    for i in np.unique(inst):
        mine = inst == i
        n_cov += covered[mine].mean() >= COVERED_SHARE
        n_one += near[mine].mean(axis=0).max() >= COVERED_SHARE
        hits = nearest[mine & covered]
        if hits.size:
            n_found += 1
            seg_sum += int((np.bincount(hits) >= SEGMENT_SHARE * hits.size).sum())
    return {
        "segments": float(n_seg),
        "points": float(xyz.shape[0]),
        "covered_points": float(covered.sum()),
        "instances": float(np.unique(inst).size),
        "instances_covered": float(n_cov),
        "instances_one_segment": float(n_one),
        "instances_found": float(n_found),
        "segments_on_found": float(seg_sum),
    }


def random_room(rng: np.random.Generator, n_segments: int) -> tuple[WallPoints, WallSet]:
    """Points on a 5 cm lattice near random segments (some of length 0, some doubled: exact ties)."""
    segments = []
    for s in range(n_segments):
        p0 = rng.integers(0, 80, 2) * 0.05
        p1 = p0 if s == 2 else p0 + rng.integers(-30, 30, 2) * 0.05
        z0 = float(rng.integers(0, 10)) * 0.1
        wall = Wall(
            p0, p1, np.array([0.0, 1.0]), z0, z0 + float(rng.integers(5, 25)) * 0.1, EMPTY, EMPTY, 0.0, 0
        )
        segments += [wall, wall] if s == 1 else [wall]
    xyz = np.column_stack(
        [rng.integers(0, 80, 4000) * 0.05, rng.integers(0, 80, 4000) * 0.05, rng.integers(0, 30, 4000) * 0.1]
    )
    truth = WallPoints(xyz, rng.integers(0, 6, 4000).astype(np.int64))
    return truth, WallSet(tuple(segments), EMPTY, 0.1, np.zeros(3), 0.0)


@pytest.mark.parametrize("n_segments", [0, 1, 3, 12])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pruned_measures_equal_the_full_distance_matrix(n_segments, seed):
    truth, walls = random_room(np.random.default_rng(seed), n_segments)
    got = wall_finding(truth, walls, floor_z=0.0)
    want = reference_wall_finding(truth, walls, floor_z=0.0)
    assert {k: got[k] for k in want} == want
    if n_segments >= 3:
        assert 0 < want["covered_points"] < want["points"] and want["segments_on_found"] > 0


def test_near_pairs_are_the_near_entries_of_the_full_matrix_nearest_first():
    truth, walls = random_room(np.random.default_rng(5), 12)
    dist = reference_distance(truth.xyz, walls)
    point, segment, d = near_pairs(truth.xyz, walls, TOLERANCE_M)
    want_point, want_segment = np.nonzero(dist <= TOLERANCE_M)
    order = np.lexsort((want_segment, dist[want_point, want_segment], want_point))
    np.testing.assert_array_equal(point, want_point[order])
    np.testing.assert_array_equal(segment, want_segment[order])
    np.testing.assert_array_equal(d, dist[want_point, want_segment][order])
    first = np.flatnonzero(np.diff(point, prepend=-1) != 0)
    np.testing.assert_array_equal(segment[first], np.argmin(dist[point[first]], axis=1))
