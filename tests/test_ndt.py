"""NDT map: cell counts, means, covariances and labels against hand values and a slow reference."""

from __future__ import annotations

from collections import Counter, defaultdict

import numpy as np
import pytest
from rooms import Box, box_room

from projscore.config import NdtConfig
from projscore.errors import SceneError
from projscore.io.maps import load_voxel_map, save_voxel_map
from projscore.ndt import build_voxel_map, covariance_matrix
from projscore.types import LabelledPoints


def _reference(points: LabelledPoints, vs: float) -> dict:
    cells: dict = defaultdict(list)
    for i, p in enumerate(points.xyz.astype(np.float64)):
        cells[tuple(np.floor(p / vs).astype(int))].append(i)
    out = {}
    for key, idx in cells.items():
        pts = points.xyz[idx].astype(np.float64)
        sem = Counter(points.semantic[idx].tolist())
        best = max(sem.values())
        out[key] = (
            len(idx),
            pts.mean(0),
            np.cov(pts.T, bias=True),
            min(k for k, v in sem.items() if v == best),
        )
    return out


def test_matches_slow_reference_on_random_points() -> None:
    rng = np.random.default_rng(1)
    n = 3000
    pts = LabelledPoints(rng.uniform(-1, 1, (n, 3)), rng.integers(0, 4, n), rng.integers(0, 3, n), "r", "t")
    vmap = build_voxel_map(pts, NdtConfig(voxel_size_m=0.5))
    ref = _reference(pts, 0.5)
    assert len(vmap) == len(ref)
    for k, ijk in enumerate(vmap.ijk):
        count, mean, cov, sem = ref[tuple(ijk)]
        assert vmap.count[k] == count
        np.testing.assert_allclose(vmap.mean[k], mean, atol=1e-6)
        np.testing.assert_allclose(covariance_matrix(vmap.cov[k]), cov, atol=1e-6)
        assert vmap.semantic[k] == sem


def test_box_room_cells_by_hand() -> None:
    # A 1 x 1 m floor sampled at 0.02 m spacing with 0.1 m cells: 100 cells of 25 points each.
    pts = box_room(size=(1.0, 1.0, 1.0), spacing=0.02)
    floor = pts.semantic == 2
    sub = LabelledPoints(pts.xyz[floor], pts.semantic[floor], pts.instance[floor], "f", "t")
    vmap = build_voxel_map(sub, NdtConfig(voxel_size_m=0.1))
    assert len(vmap) == 100
    assert set(vmap.count.tolist()) == {25}
    # Points at 0.01, 0.03, ..., 0.09 inside each cell: mean at the cell centre, variance 0.0008 m^2.
    centers = (vmap.ijk[:, :2] + 0.5) * 0.1
    np.testing.assert_allclose(vmap.mean[:, :2], centers, atol=1e-6)
    np.testing.assert_allclose(vmap.cov[:, 0], 0.0008, atol=1e-8)
    np.testing.assert_allclose(vmap.cov[:, 3], 0.0008, atol=1e-8)
    np.testing.assert_allclose(vmap.cov[:, [1, 2, 4, 5]], 0.0, atol=1e-9)
    assert vmap.floor_z == pytest.approx(0.0)


def test_labels_instances_floor_and_round_trip(tmp_path) -> None:
    pts = box_room(objects=[Box((1.0, 1.0, 0.0, 2.0, 1.6, 0.8), 3, 10)])
    pts = LabelledPoints(
        pts.xyz + np.float32([0, 0, 0.37]),
        pts.semantic,
        pts.instance,
        "room",
        "t",
        rgb=np.full((len(pts), 3), 200),
    )
    vmap = build_voxel_map(pts)
    assert vmap.floor_z == pytest.approx(0.37, abs=1e-5)
    cabinet = vmap.instance == 10
    assert cabinet.any() and np.all(vmap.semantic[cabinet] == 3)
    np.testing.assert_allclose(vmap.rgb_mean, 200.0)
    save_voxel_map(tmp_path / "map.npz", vmap)
    first = (tmp_path / "map.npz").read_bytes()
    again = load_voxel_map(tmp_path / "map.npz")
    for name in ("ijk", "mean", "cov", "count", "semantic", "instance", "rgb_mean"):
        np.testing.assert_array_equal(getattr(again, name), getattr(vmap, name))
    save_voxel_map(tmp_path / "map.npz", again)
    assert (tmp_path / "map.npz").read_bytes() == first  # same arrays, same bytes


def test_bad_points() -> None:
    with pytest.raises(SceneError, match="no points"):
        build_voxel_map(LabelledPoints(np.zeros((0, 3)), np.zeros(0), np.zeros(0), "e", "t"))
    xyz = np.zeros((3, 3))
    xyz[1, 2] = np.nan
    with pytest.raises(SceneError, match="NaN"):
        build_voxel_map(LabelledPoints(xyz, np.zeros(3), np.zeros(3), "n", "t"))
