"""Wall-finding measures (projscore.studies.wall_finding) on a room whose answers are worked out by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from projscore.io.ground_truth import BlockedRect, GroundTruth, GroundTruthWall
from projscore.studies.wall_finding import (
    WallPoints,
    dataset_table,
    ground_truth_wall_points,
    labelled_wall_points,
    wall_finding,
)
from projscore.types import NYU40_FLOOR, NYU40_WALL, LabelledPoints, Wall, WallSet

EMPTY = np.zeros((0, 3), dtype=np.int32)


def _segment(p0, p1, z_min=0.0, z_max=2.6) -> Wall:
    p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    return Wall(p0, p1, np.array([-d[1], d[0]]), z_min, z_max, EMPTY, EMPTY, 0.0, 0)


def _wallset(*walls: Wall) -> WallSet:
    return WallSet(tuple(walls), EMPTY, 0.1, np.zeros(3), 0.0)


def _wall_points(x0: float, x1: float, y: float, instance: int) -> tuple[np.ndarray, np.ndarray]:
    """10 x 10 points on the wall y = const from x0 to x1, at heights 0.4 .. 2.2 (inside the band)."""
    x, z = np.meshgrid(np.linspace(x0 + 0.05, x1 - 0.05, 10), np.linspace(0.4, 2.2, 10))
    xyz = np.stack([x.ravel(), np.full(x.size, y), z.ravel()], 1)
    return xyz, np.full(x.size, instance, dtype=np.int64)


def _room() -> WallPoints:
    # Wall 1 (y = 0, x 0..4), wall 2 (y = 3, x 0..4), wall 3 (y = 6, x 0..4): 100 points each, plus points
    # outside the band (z = 0.1 and z = 2.7) that must not count.
    parts = [_wall_points(0, 4, 0.0, 1), _wall_points(0, 4, 3.0, 2), _wall_points(0, 4, 6.0, 3)]
    xyz = np.concatenate([p for p, _ in parts])
    inst = np.concatenate([i for _, i in parts])
    out = np.array([[1.0, 0.0, 0.1], [1.0, 6.0, 2.7]])
    return WallPoints(np.concatenate([xyz, out]), np.concatenate([inst, [1, 3]]))


def test_measures_on_a_wall_found_whole_one_in_two_pieces_and_one_missed():
    # Wall 1 by one segment; wall 2 by two halves that meet at x = 2; wall 3 by none (a segment 0.5 m away).
    walls = _wallset(
        _segment((0, 0.02), (4, 0.02)),
        _segment((0, 3.0), (2.0, 3.0)),
        _segment((2.0, 3.0), (4, 3.0)),
        _segment((0, 6.5), (4, 6.5)),
    )
    row = wall_finding(_room(), walls, floor_z=0.0)
    assert row["points"] == 300 and row["covered_points"] == 200
    assert row["union_coverage"] == pytest.approx(2 / 3)
    assert row["instances"] == 3 and row["instances_covered"] == 2
    assert row["instances_covered_share"] == pytest.approx(2 / 3)
    # Wall 2's halves hold 50 points each: neither reaches 70 %.
    assert row["instances_one_segment"] == 1
    assert row["one_segment_recall"] == pytest.approx(1 / 3)
    # Found instances: wall 1 (1 segment) and wall 2 (2 segments).
    assert row["instances_found"] == 2 and row["segments_on_found"] == 3
    assert row["segments_per_instance"] == pytest.approx(1.5)


def test_height_counts_and_the_band_follows_the_floor():
    # A segment that stops at 1.0 m covers the points up to 1.1 m (within the 0.1 m tolerance): 4 rows of 10.
    low = _wallset(_segment((0, 0), (4, 0), 0.0, 1.0))
    truth = WallPoints(*_wall_points(0, 4, 0.0, 1))
    row = wall_finding(truth, low, floor_z=0.0)
    assert row["covered_points"] == 40 and row["instances_covered"] == 0
    # With the floor 0.6 m lower the band is 0.3 .. 2.5 m above it: heights up to 1.9 m count (8 rows).
    row = wall_finding(truth, low, floor_z=-0.6)
    assert row["points"] == 80 and row["covered_points"] == 40


def test_no_segment_covers_nothing():
    row = wall_finding(_room(), _wallset(), floor_z=0.0)
    assert row["union_coverage"] == 0.0 and row["instances_covered"] == 0
    assert np.isnan(row["segments_per_instance"])


def test_labelled_points_keep_instances_of_300_points_and_1_m():
    rng = np.random.default_rng(0)
    big = np.column_stack([rng.uniform(0, 2, 400), np.zeros(400), rng.uniform(0, 2.5, 400)])
    short = np.column_stack([rng.uniform(0, 0.8, 400), np.full(400, 3.0), rng.uniform(0, 2.5, 400)])
    few = np.column_stack([rng.uniform(0, 2, 200), np.full(200, 5.0), rng.uniform(0, 2.5, 200)])
    floor = np.column_stack([rng.uniform(0, 2, 500), rng.uniform(0, 5, 500), np.zeros(500)])
    xyz = np.concatenate([big, short, few, floor]).astype(np.float32)
    sem = np.array([NYU40_WALL] * 1000 + [NYU40_FLOOR] * 500, dtype=np.uint16)
    inst = np.array([1] * 400 + [2] * 400 + [3] * 200 + [4] * 500, dtype=np.uint32)
    pts = labelled_wall_points(LabelledPoints(xyz, sem, inst, scene_id="s", source="test"))
    assert set(np.unique(pts.instance)) == {1} and len(pts.xyz) == 400


def test_ground_truth_points_leave_out_openings():
    mask = np.ones((26, 40), dtype=bool)
    door = BlockedRect("door", 1.0, 2.0, 0.0, 2.0)
    picture = BlockedRect("picture", 3.0, 3.5, 1.0, 1.5)
    wall = GroundTruthWall(
        0,
        np.array([0.0, 0.0]),
        np.array([4.0, 0.0]),
        np.array([0.0, 1.0]),
        0.0,
        2.6,
        0.1,
        mask,
        (door, picture),
    )
    pts = ground_truth_wall_points(GroundTruth("s", (wall,)), spacing_m=0.1)
    assert len(pts.xyz) == 40 * 26 - 10 * 20  # the door's 1 m x 2 m is no wall; the picture's wall is
    u, z = pts.xyz[:, 0], pts.xyz[:, 2]
    assert not np.any((u > 1.0) & (u < 2.0) & (z < 2.0))


def test_dataset_table_pools_counts():
    walls = _wallset(_segment((0, 0.02), (4, 0.02)))
    a = {"dataset": "d", "scene_id": "a", "method": "m"} | wall_finding(_room(), walls, 0.0)
    b = {"dataset": "d", "scene_id": "b", "method": "m"} | wall_finding(
        WallPoints(*_wall_points(0, 4, 0.0, 1)), walls, 0.0
    )
    table = dataset_table(pd.DataFrame([a, b]))
    row = table.iloc[0]
    assert row["scenes"] == 2 and row["points"] == 400 and row["covered_points"] == 200
    assert row["union_coverage"] == pytest.approx(0.5)
    assert row["instances_covered_share"] == pytest.approx(2 / 4)
    assert row["segments_per_instance"] == pytest.approx(1.0)
