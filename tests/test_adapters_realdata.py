"""Adapters on the real ScanNet scans of ../shared/realdata (skipped where absent)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from projscore.config import Config
from projscore.datasets import get_adapter
from projscore.datasets.scannet import apply_axis_alignment, read_axis_alignment
from projscore.ndt import build_voxel_map
from projscore.types import NYU40_FLOOR

pytestmark = pytest.mark.realdata

# Points per scene and per class, from the data folder's README.
EXPECTED = {
    "scene0000_00": (81369, {1: 13899, 2: 10234, 8: 1414, 9: 824, 22: 2509}),
    "scene0001_00": (50000, {1: 6751, 2: 17505, 8: 1022, 9: 1863, 11: 234}),
    "scene0002_00": (50000, {1: 9744, 2: 3827, 8: 3830, 9: 1665, 11: 357, 22: 1884}),
    "scene0003_00": (50000, {1: 16286, 2: 8212, 8: 2479, 22: 353}),
}


def test_axis_alignment_of_the_raw_frame_matches_the_aligned_export(realdata_scannet: Path) -> None:
    raw = np.fromfile(realdata_scannet / "scene0000_00_raw_frame.bin", dtype="<f4").reshape(-1, 6)
    aligned = np.load(realdata_scannet / "scene0000_00_vert_all.npy", allow_pickle=False)
    matrix = read_axis_alignment(realdata_scannet / "scene0000_00.txt")
    assert matrix is not None
    xyz = apply_axis_alignment(raw[:, :3], matrix)
    assert raw.shape == aligned.shape
    assert np.abs(xyz - aligned[:, :3]).max() < 1e-4
    np.testing.assert_array_equal(raw[:, 3:], aligned[:, 3:])
    # The raw frame really differs: the matrix is not the identity.
    assert np.abs(raw[:, :3] - aligned[:, :3]).max() > 1.0


def test_mmdet3d_layout_from_the_raw_frame(realdata_scannet: Path, tmp_path: Path) -> None:
    # Arrange the raw-frame points as mmdetection3d stores them (raw frame, int64
    # masks, the scene's meta file beside them): the adapter must give the aligned export.
    (tmp_path / "points").mkdir()
    (tmp_path / "semantic_mask").mkdir()
    shutil.copy(realdata_scannet / "scene0000_00_raw_frame.bin", tmp_path / "points" / "scene0000_00.bin")
    sem = np.load(realdata_scannet / "scene0000_00_sem_label_all.npy", allow_pickle=False)
    sem.astype(np.int64).tofile(tmp_path / "semantic_mask" / "scene0000_00.bin")
    shutil.copy(realdata_scannet / "scene0000_00.txt", tmp_path / "scene0000_00.txt")
    pts = get_adapter("scannet-export").load(tmp_path, "scene0000_00", Config())
    aligned = np.load(realdata_scannet / "scene0000_00_vert_all.npy", allow_pickle=False)
    assert np.abs(pts.xyz - aligned[:, :3]).max() < 1e-4
    np.testing.assert_array_equal(pts.semantic, sem)
    assert not pts.instance.any()


@pytest.mark.parametrize("scene", sorted(EXPECTED))
def test_export_scenes_load_and_the_floor_height_is_right(realdata_scannet: Path, scene: str) -> None:
    ad = get_adapter("scannet-export")
    assert scene in ad.list_scenes(realdata_scannet)
    pts = ad.load(realdata_scannet, scene, Config())
    n, per_class = EXPECTED[scene]
    assert len(pts) == n and pts.rgb is not None
    counts = np.bincount(pts.semantic, minlength=41)
    for label, count in per_class.items():
        assert counts[label] == count, (label, counts[label])
    vmap = build_voxel_map(pts, Config().ndt)
    floor_p5 = float(np.percentile(pts.xyz[pts.semantic == NYU40_FLOOR, 2].astype(np.float64), 5))
    assert abs(vmap.floor_z - floor_p5) <= 0.05, (vmap.floor_z, floor_p5)


def _official_scene(realdata_scannet: Path, tmp_path: Path, labelled: bool) -> Path:
    """A ``scannet`` root holding the official scene0000_00 files (with or without the .labels.ply)."""
    raw = realdata_scannet.parent / "scannet_raw" / "scene0000_00"
    if not (raw / "scene0000_00_vh_clean_2.labels.ply").is_file():
        pytest.skip(f"official ScanNet files not present at {raw}")
    scene = tmp_path / "scene0000_00"
    scene.mkdir()
    for f in raw.iterdir():
        if labelled or not f.name.endswith(".labels.ply"):
            (scene / f.name).symlink_to(f)
    (tmp_path / "scannetv2-labels.combined.tsv").symlink_to(
        realdata_scannet / "scannetv2-labels.combined.tsv"
    )
    return tmp_path


def test_official_labelled_mesh_reads_as_the_export(realdata_scannet: Path, tmp_path: Path) -> None:
    """The binary .labels.ply through plyfile: every vertex, label and face as the export and trimesh see them."""
    import trimesh

    from projscore.io.ply import read_ply

    root = _official_scene(realdata_scannet, tmp_path, labelled=True)
    mesh_path = root / "scene0000_00" / "scene0000_00_vh_clean_2.labels.ply"
    ply = read_ply(mesh_path)
    assert ply["vertex"]["label"].dtype == np.uint16 and ply["vertex"]["x"].dtype == np.float32
    faces = ply["face"]["vertex_indices"]
    assert faces.shape == (153587, 3) and faces.dtype == np.int32
    independent = trimesh.load(mesh_path, process=False)
    np.testing.assert_array_equal(faces, independent.faces)
    xyz = np.stack([ply["vertex"][a] for a in "xyz"], 1)
    np.testing.assert_array_equal(xyz, np.asarray(independent.vertices, dtype=np.float32))

    pts = get_adapter("scannet").load(root, "scene0000_00", Config())
    aligned = np.load(realdata_scannet / "scene0000_00_vert_all.npy", allow_pickle=False)
    sem = np.load(realdata_scannet / "scene0000_00_sem_label_all.npy", allow_pickle=False)
    ins = np.load(realdata_scannet / "scene0000_00_ins_label_all.npy", allow_pickle=False)
    n = len(aligned)
    assert len(pts) > n  # every vertex, then the surface samples
    assert np.abs(pts.xyz[:n] - aligned[:, :3]).max() < 1e-4
    np.testing.assert_array_equal(pts.semantic[:n], sem)
    # Instances: the same partition of the vertices (the ids themselves may differ).
    pairs = np.unique(np.stack([pts.instance[:n], ins], 1), axis=0)
    assert len(pairs) == len(np.unique(ins)) == len(np.unique(pts.instance[:n]))


def test_official_plain_mesh_labelled_from_the_aggregation(realdata_scannet: Path, tmp_path: Path) -> None:
    """Without the .labels.ply: vertex colours from the plain mesh, labels from segs + aggregation + table."""
    root = _official_scene(realdata_scannet, tmp_path, labelled=False)
    pts = get_adapter("scannet").load(root, "scene0000_00", Config())
    aligned = np.load(realdata_scannet / "scene0000_00_vert_all.npy", allow_pickle=False)
    sem = np.load(realdata_scannet / "scene0000_00_sem_label_all.npy", allow_pickle=False)
    n = len(aligned)
    assert np.abs(pts.xyz[:n] - aligned[:, :3]).max() < 1e-4
    np.testing.assert_array_equal(pts.rgb[:n], aligned[:, 3:].astype(np.uint8))
    np.testing.assert_array_equal(pts.semantic[:n], sem)
