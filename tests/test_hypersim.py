"""Hypersim layout: the synthetic renderer and the real-dataset adapter, checked on a known room."""

from __future__ import annotations

import csv
import hashlib
import logging
import math
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from helpers.hypersim_room import (
    PICTURE,
    PICTURE_INSTANCE,
    ROOM,
    WALL_PLANES,
    H,
    W,
    render,
)

from projscore.config import Config
from projscore.datasets import get_adapter
from projscore.datasets.hypersim import (
    ADAPTER,
    FineCellAccumulator,
    HypersimAdapter,
    LoadStats,
    iter_scene_frames,
    read_hdf5,
)
from projscore.errors import InputError


@pytest.fixture(scope="module")
def rendered(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A pristine rendered root (mpau 0.0254); tests that damage files work on a copy."""
    return render(tmp_path_factory.mktemp("hypersim"), 0.0254).parent


@pytest.fixture
def scene_copy(rendered: Path, tmp_path: Path) -> Path:
    shutil.copytree(rendered, tmp_path / "root")
    return tmp_path / "root"


def plane_distance(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each point to the nearest hand-computed wall plane, and that plane's index."""
    d = np.stack([np.abs(xyz[:, axis] - value) for axis, value in WALL_PLANES], 1)
    return d.min(1), d.argmin(1)


def check_room_points(xyz: np.ndarray, sem: np.ndarray, inst: np.ndarray) -> None:
    wall = sem == 1
    dist, plane = plane_distance(xyz[wall])
    assert dist.max() < 1e-3
    assert np.bincount(plane, minlength=4).min() > 20  # every wall seen
    # Each wall point carries the instance of the plane it lies on (instances 1..4 in WALL_PLANES order).
    assert np.array_equal(inst[wall], plane + 1)
    floor, ceiling = sem == 2, sem == 22
    assert floor.any() and np.abs(xyz[floor, 2]).max() < 1e-3
    assert ceiling.any() and np.abs(xyz[ceiling, 2] - ROOM[2]).max() < 1e-3
    pic = sem == 11
    assert pic.sum() > 20
    lo, hi = np.array(PICTURE[:3]), np.array(PICTURE[3:])
    assert np.all((xyz[pic] >= lo - 1e-3) & (xyz[pic] <= hi + 1e-3))
    assert np.abs(xyz[pic, 1] - PICTURE[1]).max() < 1e-3  # only the front face is visible
    assert np.all(inst[pic] == PICTURE_INSTANCE)
    # Everything is inside the room.
    assert np.all((xyz >= -1e-3) & (xyz <= np.array(ROOM) + 1e-3))


@pytest.mark.parametrize("mpau", [0.0254, 1.0])
def test_known_room_backprojects_onto_the_wall_planes(tmp_path: Path, mpau: float) -> None:
    scene = render(tmp_path, mpau)
    # Positions are stored in asset units: metres / meters_per_asset_unit.
    stored = read_hdf5(scene / "_detail" / "cam_00" / "camera_keyframe_positions.hdf5")
    assert np.allclose(stored[0], np.array([2.5, 2.0, 1.5]) / mpau, rtol=1e-12)
    stats = LoadStats()
    frames = list(iter_scene_frames(scene, stats=stats))
    assert len(frames) == 12 and stats.frames_skipped == 0
    assert stats.valid_pixels == 12 * W * H  # a closed room: every ray hits
    check_room_points(
        np.concatenate([f.xyz_m for f in frames]),
        np.concatenate([f.semantic for f in frames]),
        np.concatenate([f.instance for f in frames]),
    )
    points, stats = HypersimAdapter().load_with_stats(tmp_path, "ai_001_001", Config())
    assert points.source == "hypersim" and points.scene_id == "ai_001_001"
    assert 0 < len(points) < stats.valid_pixels  # reduced to fine cells
    check_room_points(points.xyz.astype(np.float64), points.semantic, points.instance)


def test_written_pixels_match_hand_computed_rays(rendered: Path) -> None:
    """Pixel (row, col) looks along M_cam_from_uv @ (u, v, 1), top row = +v, as in Hypersim."""
    scene = rendered / "ai_001_001"
    detail = scene / "_detail" / "cam_01"
    centre = read_hdf5(detail / "camera_keyframe_positions.hdf5") * 0.0254
    rots = read_hdf5(detail / "camera_keyframe_orientations.hdf5")
    tx, ty = math.tan(math.pi / 6), math.tan(math.pi / 6) * H / W
    target = np.array([2.5, PICTURE[1], 1.5])  # picture centre
    seen = 0
    for frame in (2, 3):  # the frames with pitch -0.15 and +0.15 rad, which see the picture
        r = rots[frame]
        assert np.allclose(r.T @ r, np.eye(3)) and np.isclose(np.linalg.det(r), 1.0)
        p = r.T @ (target - centre[frame])  # camera frame, looking along -z
        u, v = p[0] / -p[2] / tx, p[1] / -p[2] / ty
        col, row = int((u + 1) / 2 * W), int((1 - v) / 2 * H)
        assert 0 <= col < W and 0 <= row < H
        geometry = scene / "images" / "scene_cam_01_geometry_hdf5"
        assert read_hdf5(geometry / f"frame.{frame:04d}.semantic.hdf5")[row, col] == 11
        assert (
            read_hdf5(geometry / f"frame.{frame:04d}.semantic_instance.hdf5")[row, col]
            == PICTURE_INSTANCE - 1
        )
        uc, vc = (2 * col + 1) / W - 1, 1 - (2 * row + 1) / H
        ray = r @ np.array([uc * tx, vc * ty, -1.0])
        ray /= np.linalg.norm(ray)
        expected = (PICTURE[1] - centre[frame][1]) / ray[1]  # Euclidean distance to the plane y = 3.98
        depth = read_hdf5(geometry / f"frame.{frame:04d}.depth_meters.hdf5")
        assert abs(depth[row, col] - expected) < 1e-4
        seen += 1
    assert seen == 2


def test_adapter_backprojection_by_hand(tmp_path: Path) -> None:
    """A hand-made frame: identity pose, constant depth 2 m, meters_per_asset_unit 0.5."""
    scene = tmp_path / "ai_002_003"
    geometry = scene / "images" / "scene_cam_00_geometry_hdf5"
    cam = scene / "_detail" / "cam_00"
    geometry.mkdir(parents=True)
    cam.mkdir(parents=True)
    (scene / "_detail" / "metadata_scene.csv").write_text(
        "parameter_name,parameter_value\nmeters_per_asset_unit,0.5\n"
    )

    def put(path: Path, arr: np.ndarray) -> None:
        with h5py.File(path, "w") as fh:
            fh.create_dataset("dataset", data=arr)

    put(cam / "camera_keyframe_positions.hdf5", np.array([[2.0, 0.0, 4.0]]))
    put(cam / "camera_keyframe_orientations.hdf5", np.eye(3)[None])
    depth = np.full((3, 4), 2.0, np.float16)
    depth[2, 3] = np.nan
    put(geometry / "frame.0000.depth_meters.hdf5", depth)
    put(geometry / "frame.0000.semantic.hdf5", np.full((3, 4), -1, np.int16))
    put(geometry / "frame.0000.semantic_instance.hdf5", np.full((3, 4), 4, np.int16))
    (frame,) = iter_scene_frames(scene)
    assert frame.xyz_m.shape == (11, 3)  # the NaN pixel is dropped
    tx = math.tan(math.pi / 6)
    ty = tx * 3 / 4
    ray = np.array([-tx * 3 / 4, ty * 2 / 3, -1.0])  # top-left pixel: u = -3/4, v = +2/3
    assert np.allclose(frame.xyz_m[0], [1.0, 0.0, 2.0] + 2.0 * ray / np.linalg.norm(ray), atol=1e-9)
    assert np.all(frame.semantic == 0) and np.all(frame.instance == 5)


def test_frame_step_per_trajectory_and_file_list(rendered: Path) -> None:
    per_cam = HypersimAdapter(per_trajectory=True)
    assert per_cam.list_scenes(rendered) == ["ai_001_001/cam_00", "ai_001_001/cam_01"]
    assert per_cam.scene_dir(rendered, "ai_001_001/cam_01") == rendered / "ai_001_001"
    pts, stats = per_cam.load_with_stats(rendered, "ai_001_001/cam_01", Config())
    assert stats.frames_total == 4 and pts.scene_id == "ai_001_001/cam_01"
    _, stats = HypersimAdapter(frame_step=2).load_with_stats(rendered, "ai_001_001", Config())
    assert stats.frames_total == 4 + 2
    files = HypersimAdapter(frame_step=2).scene_files(rendered, "ai_001_001")
    assert len([f for f in files if f.name.endswith("depth_meters.hdf5")]) == 6
    assert rendered / "metadata_camera_parameters.csv" in files


def test_output_is_deterministic_and_small(rendered: Path, tmp_path: Path) -> None:
    again = render(tmp_path, 0.0254).parent

    def digest(root: Path) -> dict[str, str]:
        return {
            str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*"))
            if p.is_file() and not p.name.endswith(".lock")
        }

    a, b = digest(rendered), digest(again)
    assert a == b and len(a) == 12 * 3 + 2 * 3 + 2 + 1
    size = sum((rendered / k).stat().st_size for k in a)
    assert size < 12 * 3 * W * H * 4  # compressed below raw float32 for every file


def test_global_camera_parameters_file(tmp_path: Path) -> None:
    render(tmp_path, 0.0254, "ai_001_002")
    render(tmp_path, 0.01, "ai_001_001")
    render(tmp_path, 0.0254, "ai_001_002")  # rewriting replaces its row
    with open(tmp_path / "metadata_camera_parameters.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["scene_name"] for r in rows] == ["ai_001_001", "ai_001_002"]
    assert float(rows[0]["settings_units_info_meters_scale"]) == 0.01
    assert float(rows[0]["M_cam_from_uv_00"]) == pytest.approx(math.tan(math.pi / 6))
    assert float(rows[0]["M_cam_from_uv_11"]) == pytest.approx(math.tan(math.pi / 6) * H / W)
    assert float(rows[0]["M_cam_from_uv_22"]) == -1.0
    assert float(rows[0]["M_proj_00"]) == pytest.approx(1 / math.tan(math.pi / 6))


def test_camera_parameters_are_read(scene_copy: Path) -> None:
    path = scene_copy / "metadata_camera_parameters.csv"
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    rows[0]["M_cam_from_uv_00"] = repr(math.tan(math.radians(40)))  # a wider camera than was rendered
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    pts = HypersimAdapter().load(scene_copy, "ai_001_001", Config())
    dist, _ = plane_distance(pts.xyz[pts.semantic == 1].astype(np.float64))
    assert dist.max() > 0.05  # the parameters changed the rays, so they were used
    rows[0]["settings_output_img_width"] = "100.0"  # aspect no longer matches the 64 x 48 frames
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    with pytest.raises(InputError, match="no valid depth"):
        HypersimAdapter().load(scene_copy, "ai_001_001", Config())


# ----------------------------------------------------------------- bad input


def test_missing_detail(scene_copy: Path) -> None:
    shutil.rmtree(scene_copy / "ai_001_001" / "_detail")
    assert HypersimAdapter().list_scenes(scene_copy) == ["ai_001_001"]
    with pytest.raises(InputError, match="_detail"):
        HypersimAdapter().load(scene_copy, "ai_001_001", Config())


def test_missing_metadata_scene(scene_copy: Path) -> None:
    (scene_copy / "ai_001_001" / "_detail" / "metadata_scene.csv").unlink()
    with pytest.raises(InputError, match="metadata_scene.csv"):
        HypersimAdapter().load(scene_copy, "ai_001_001", Config())


def test_wrong_shape_frames_are_skipped_and_logged(
    scene_copy: Path, caplog: pytest.LogCaptureFixture
) -> None:
    geometry = scene_copy / "ai_001_001" / "images" / "scene_cam_00_geometry_hdf5"
    bad_sem = geometry / "frame.0001.semantic.hdf5"
    bad_depth = geometry / "frame.0004.depth_meters.hdf5"
    with h5py.File(bad_sem, "w") as fh:
        fh.create_dataset("dataset", data=np.zeros((H, W - 1), np.int16))
    with h5py.File(bad_depth, "w") as fh:
        fh.create_dataset("dataset", data=np.ones((H, W, 2), np.float32))
    with caplog.at_level(logging.WARNING, logger="projscore.datasets.hypersim"):
        pts, stats = HypersimAdapter().load_with_stats(scene_copy, "ai_001_001", Config())
    assert stats.frames_total == 12 and stats.frames_skipped == 2 and stats.frames_used == 10
    assert stats.valid_pixels == 10 * W * H
    assert str(bad_sem) in caplog.text and str(bad_depth) in caplog.text
    check_room_points(pts.xyz.astype(np.float64), pts.semantic, pts.instance)


def test_orientation_not_a_rotation(scene_copy: Path) -> None:
    path = scene_copy / "ai_001_001" / "_detail" / "cam_00" / "camera_keyframe_orientations.hdf5"
    rots = read_hdf5(path)
    rots[2] *= 2.0
    with h5py.File(path, "w") as fh:
        fh.create_dataset("dataset", data=rots)
    with pytest.raises(
        InputError, match=r"camera_keyframe_orientations\.hdf5: orientation of frame 2 is not a rotation"
    ):
        HypersimAdapter().load(scene_copy, "ai_001_001", Config())


def test_all_nan_depth(scene_copy: Path) -> None:
    for path in (scene_copy / "ai_001_001" / "images").rglob("*.depth_meters.hdf5"):
        with h5py.File(path, "w") as fh:
            fh.create_dataset("dataset", data=np.full((H, W), np.nan, np.float16))
    with pytest.raises(InputError, match="no valid depth"):
        HypersimAdapter().load(scene_copy, "ai_001_001", Config())


def test_hdf5_without_dataset_and_not_hdf5(scene_copy: Path) -> None:
    geometry = scene_copy / "ai_001_001" / "images" / "scene_cam_01_geometry_hdf5"
    path = geometry / "frame.0000.semantic_instance.hdf5"
    with h5py.File(path, "w") as fh:
        fh.create_dataset("data", data=np.zeros((H, W), np.int16))
    with pytest.raises(InputError, match="no dataset named 'dataset'") as err:
        HypersimAdapter().load(scene_copy, "ai_001_001", Config())
    assert str(path) in str(err.value) and "\n" not in str(err.value)
    path.write_bytes(b"not an hdf5 file")
    with pytest.raises(InputError, match="not a readable HDF5 file"):
        HypersimAdapter().load(scene_copy, "ai_001_001", Config())


def test_no_frames(scene_copy: Path) -> None:
    shutil.rmtree(scene_copy / "ai_001_001" / "images")
    with pytest.raises(InputError, match="no depth frames"):
        HypersimAdapter().load(scene_copy, "ai_001_001", Config())


def test_accumulator_memory_does_not_grow_with_repeated_frames() -> None:
    """Streaming many views of the same surface keeps one point per (fine cell, label)."""
    rng = np.random.default_rng(1)
    xyz = np.column_stack([rng.uniform(0, 1, 5000), rng.uniform(0, 1, 5000), np.zeros(5000)])
    sem, ins = np.full(5000, 2), np.full(5000, 5)
    acc = FineCellAccumulator(0.1, "test")
    acc.add(xyz, sem, ins)
    first, _, _ = acc.result()
    for _ in range(300):
        acc.add(xyz + rng.uniform(-0.02, 0.02, xyz.shape) * [1, 1, 0], sem, ins)
    out, out_sem, out_ins = acc.result()
    cells = np.unique(np.floor(xyz[:, :2] / 0.1).astype(int), axis=0)
    assert len(first) == len(cells) and len(out) <= 12 * 12  # 10 x 10 cells, jitter reaches one more row
    assert np.all(out_sem == 2) and np.all(out_ins == 5)
    # Representatives are real samples of the first frame where it covered the cell.
    assert np.isin(first.view([("", first.dtype)] * 3), xyz.view([("", xyz.dtype)] * 3)).all()
    # Different labels in one cell are kept apart.
    acc.add(xyz[:1], np.array([11]), np.array([9]))
    _, sem2, _ = acc.result()
    assert (sem2 == 11).sum() == 1


def test_registered() -> None:
    assert get_adapter("hypersim") is ADAPTER and ADAPTER.profile == "hypersim"
