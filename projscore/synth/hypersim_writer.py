"""Render a synthetic scene mesh into the native Hypersim file layout.

Perfect depth and labels are ray cast with Open3D's ``RaycastingScene`` along
the given camera trajectories and written exactly where and how Hypersim
stores them, so that the real :mod:`projscore.datasets.hypersim` adapter reads
them::

    ROOT/metadata_camera_parameters.csv            global, one row per scene (upserted)
    ROOT/ai_VVV_NNN/_detail/metadata_scene.csv     meters_per_asset_unit
    ROOT/ai_VVV_NNN/_detail/metadata_cameras.csv   camera_name per trajectory
    ROOT/ai_VVV_NNN/_detail/cam_XX/camera_keyframe_{positions,orientations,frame_indices}.hdf5
    ROOT/ai_VVV_NNN/images/scene_cam_XX_geometry_hdf5/
        frame.IIII.{depth_meters,semantic,semantic_instance}.hdf5

Conventions are Hypersim's: positions in asset units (metres /
``meters_per_asset_unit``), orientations camera-to-world with the camera
looking along -z, +y up, +x right; depth is the Euclidean distance from the
optical centre in metres (NaN where the ray hits nothing); semantic is NYU40
with -1 unlabelled, semantic_instance is 0-based with -1 none; the camera is
the standard 60 degree one, ``M_cam_from_uv = diag(tan 30, tan 30 * H / W, -1)``.
Every HDF5 file holds its array in a dataset named ``dataset``.  Depth is
stored as float32 (Hypersim uses float16, whose 3.9 mm step between 4 and 8 m
would hide millimetre errors).  Output is byte-for-byte deterministic.
"""

from __future__ import annotations

import fcntl
import math
import re
from pathlib import Path

import numpy as np
import open3d as o3d
import trimesh

from ..io import write_text_atomic
from ..io.dataset_files import csv_text, read_csv_records, write_hdf5

HFOV_RAD = math.pi / 3.0
"""Horizontal field of view of the rendered camera (Hypersim's 60 degrees)."""
PITCH_PATTERN_RAD = (-0.8, -0.45, -0.15, 0.15)
"""Camera pitch cycles through these values frame by frame, so floor, walls and upper walls are all seen."""
PITCH_JITTER_RAD = 0.05
"""Seeded uniform jitter added to each frame's pitch, radians."""
COMPRESSION = "gzip"
"""h5py filter of the image files (with byte shuffling)."""
COMPRESSION_LEVEL = 4

CAMERA_PARAMETERS_FILE = "metadata_camera_parameters.csv"
_SCENE_NAME = re.compile(r"^ai_\d{3}_\d{3}$")
_NEAR, _FAR = 1.0, 1000.0  # clip planes of M_proj, as in Hypersim's camera parameter file


def camera_to_world(yaw_rad: float, pitch_rad: float) -> np.ndarray:
    """(3, 3) camera-to-world rotation: camera -z along heading ``yaw`` raised by ``pitch``; +y up."""
    cy, sy, cp, sp = math.cos(yaw_rad), math.sin(yaw_rad), math.cos(pitch_rad), math.sin(pitch_rad)
    forward = np.array([cp * cy, cp * sy, sp])
    right = np.array([sy, -cy, 0.0])
    up = np.cross(right, forward)
    return np.stack([right, up, -forward], axis=1)


def m_cam_from_uv(width_px: int, height_px: int) -> np.ndarray:
    """(3, 3) Hypersim ``M_cam_from_uv`` of the standard camera for an image size."""
    tx = math.tan(HFOV_RAD / 2.0)
    return np.diag([tx, tx * height_px / width_px, -1.0])


def _pixel_rays_cam(width_px: int, height_px: int) -> np.ndarray:
    """(H*W, 3) unit camera rays of the pixel centres, row-major, Hypersim uv convention."""
    u = (2.0 * np.arange(width_px) + 1.0) / width_px - 1.0  # left -1 .. right +1
    v = 1.0 - (2.0 * np.arange(height_px) + 1.0) / height_px  # top +1 .. bottom -1
    uu, vv = np.meshgrid(u, v)
    rays = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)], 1) @ m_cam_from_uv(width_px, height_px).T
    return rays / np.linalg.norm(rays, axis=1, keepdims=True)


def _write_hdf5(path: Path, array: np.ndarray, compress: bool) -> None:
    write_hdf5(path, array, COMPRESSION if compress else None, COMPRESSION_LEVEL)


def _camera_parameter_row(scene: str, width_px: int, height_px: int, mpau: float) -> dict[str, str]:
    fovy = 2.0 * math.atan(height_px * math.tan(HFOV_RAD / 2.0) / width_px)
    m = m_cam_from_uv(width_px, height_px)
    proj = np.zeros((4, 4))
    proj[0, 0] = 1.0 / math.tan(HFOV_RAD / 2.0)
    proj[1, 1] = 1.0 / math.tan(fovy / 2.0)
    proj[2, 2] = -(_FAR + _NEAR) / (_FAR - _NEAR)
    proj[2, 3] = -2.0 * _FAR * _NEAR / (_FAR - _NEAR)
    proj[3, 2] = -1.0
    row = {
        "scene_name": scene,
        "settings_output_img_height": repr(float(height_px)),
        "settings_output_img_width": repr(float(width_px)),
        "settings_units_info_meters_scale": repr(float(mpau)),
        "use_camera_physical": "False",
        "settings_camera_fov": repr(HFOV_RAD),
    }
    row.update({f"M_cam_from_uv_{i}{j}": repr(float(m[i, j])) for i in range(3) for j in range(3)})
    row.update({f"M_proj_{i}{j}": repr(float(proj[i, j])) for i in range(4) for j in range(4)})
    return row


def _upsert_camera_parameters(root: Path, row: dict[str, str]) -> None:
    """Insert or replace this scene's row of the global camera-parameter file (rows sorted by scene)."""
    path = root / CAMERA_PARAMETERS_FILE
    root.mkdir(parents=True, exist_ok=True)
    # Scenes of one root may be written by parallel workers: serialise the read-modify-write.
    with open(root / f".{CAMERA_PARAMETERS_FILE}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        columns = list(row)
        rows: dict[str, dict[str, str]] = {}
        if path.is_file():
            names, records = read_csv_records(path)
            columns = names + [c for c in row if c not in names]
            rows = {r["scene_name"]: r for r in records if r.get("scene_name")}
        rows[row["scene_name"]] = row
        table = [columns] + [[rows[s].get(c, "") or "" for c in columns] for s in sorted(rows)]
        write_text_atomic(path, csv_text(table))
        fcntl.flock(lock, fcntl.LOCK_UN)


def write_hypersim_scene(
    out_dir: Path,
    mesh: trimesh.Trimesh,
    face_semantic: np.ndarray,
    face_instance: np.ndarray,
    camera_positions_m: list[np.ndarray],
    camera_yaws_rad: list[np.ndarray],
    width_px: int = 256,
    height_px: int = 192,
    meters_per_asset_unit: float = 0.0254,
    seed: int = 0,
) -> None:
    """Render ``mesh`` (metres, +z up) into the Hypersim layout at ``out_dir`` (= ROOT/ai_VVV_NNN).

    ``face_semantic`` (F,) NYU40 per face (0 = unlabelled), ``face_instance`` (F,)
    instance per face (0 = none, as in :class:`~projscore.types.LabelledPoints`;
    written 0-based as Hypersim does).  Trajectory ``XX`` is list entry ``XX``:
    ``camera_positions_m[XX]`` (N, 3) optical centres in metres and
    ``camera_yaws_rad[XX]`` (N,) headings; frame ``IIII`` is row ``IIII``.  Pitch
    follows :data:`PITCH_PATTERN_RAD` with seeded jitter.
    """
    out_dir = Path(out_dir)
    scene = out_dir.name
    if not _SCENE_NAME.match(scene):
        raise ValueError(f"out_dir must be named ai_VVV_NNN like a Hypersim scene, got {scene!r}")
    faces = np.asarray(mesh.faces)
    face_semantic = np.asarray(face_semantic).astype(np.int64)
    face_instance = np.asarray(face_instance).astype(np.int64)
    if face_semantic.shape != (faces.shape[0],) or face_instance.shape != (faces.shape[0],):
        raise ValueError(
            f"face_semantic {face_semantic.shape} and face_instance {face_instance.shape} "
            f"must be ({faces.shape[0]},)"
        )
    if face_instance.max(initial=0) > np.iinfo(np.int16).max:
        raise ValueError("instance ids must fit in int16 (semantic_instance.hdf5 is int16)")
    if len(camera_positions_m) != len(camera_yaws_rad):
        raise ValueError("camera_positions_m and camera_yaws_rad must have one entry per trajectory")
    if not (meters_per_asset_unit > 0 and math.isfinite(meters_per_asset_unit)):
        raise ValueError(f"meters_per_asset_unit must be > 0, got {meters_per_asset_unit}")
    if width_px < 1 or height_px < 1:
        raise ValueError(f"image size must be positive, got {width_px}x{height_px}")

    raycaster = o3d.t.geometry.RaycastingScene()
    raycaster.add_triangles(
        o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
        o3d.core.Tensor(faces.astype(np.uint32)),
    )
    # Lookup tables with one extra entry for "no hit" (primitive id INVALID_ID maps to the last slot).
    sem_lut = np.append(np.where(face_semantic > 0, face_semantic, -1), -1).astype(np.int16)
    ins_lut = np.append(np.where(face_instance > 0, face_instance - 1, -1), -1).astype(np.int16)
    rays_cam = _pixel_rays_cam(width_px, height_px)

    detail = out_dir / "_detail"
    camera_names = []
    for cam_index, (positions, yaws) in enumerate(zip(camera_positions_m, camera_yaws_rad)):
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        yaws = np.asarray(yaws, dtype=np.float64).ravel()
        if yaws.shape[0] != positions.shape[0]:
            raise ValueError(
                f"trajectory {cam_index}: {positions.shape[0]} positions but {yaws.shape[0]} yaws"
            )
        camera = f"cam_{cam_index:02d}"
        camera_names.append(camera)
        rng = np.random.default_rng([seed, cam_index])
        jitter = rng.uniform(-PITCH_JITTER_RAD, PITCH_JITTER_RAD, positions.shape[0])
        pitches = np.array([PITCH_PATTERN_RAD[i % len(PITCH_PATTERN_RAD)] for i in range(positions.shape[0])])
        rotations = (
            np.stack([camera_to_world(y, p) for y, p in zip(yaws, pitches + jitter)])
            if len(yaws)
            else np.zeros((0, 3, 3))
        )
        geometry = out_dir / "images" / f"scene_{camera}_geometry_hdf5"
        for frame, (origin, rot) in enumerate(zip(positions, rotations)):
            dirs = rays_cam @ rot.T
            rays = np.concatenate([np.broadcast_to(origin, dirs.shape), dirs], 1).astype(np.float32)
            hit = raycaster.cast_rays(o3d.core.Tensor(rays))
            t_hit = hit["t_hit"].numpy()
            prim = hit["primitive_ids"].numpy().astype(np.int64)
            missed = ~np.isfinite(t_hit)
            prim[missed | (prim >= faces.shape[0])] = faces.shape[0]
            depth = np.where(missed, np.nan, t_hit).astype(np.float32).reshape(height_px, width_px)
            base = geometry / f"frame.{frame:04d}"
            _write_hdf5(Path(f"{base}.depth_meters.hdf5"), depth, compress=True)
            _write_hdf5(
                Path(f"{base}.semantic.hdf5"), sem_lut[prim].reshape(height_px, width_px), compress=True
            )
            _write_hdf5(
                Path(f"{base}.semantic_instance.hdf5"),
                ins_lut[prim].reshape(height_px, width_px),
                compress=True,
            )
        cam_dir = detail / camera
        _write_hdf5(
            cam_dir / "camera_keyframe_positions.hdf5", positions / meters_per_asset_unit, compress=False
        )
        _write_hdf5(cam_dir / "camera_keyframe_orientations.hdf5", rotations, compress=False)
        _write_hdf5(
            cam_dir / "camera_keyframe_frame_indices.hdf5",
            np.arange(positions.shape[0], dtype=np.int64),
            compress=False,
        )

    write_text_atomic(
        detail / "metadata_scene.csv",
        csv_text(
            [
                ["parameter_name", "parameter_value"],
                ["meters_per_asset_unit", repr(float(meters_per_asset_unit))],
            ]
        ),
    )
    write_text_atomic(
        detail / "metadata_cameras.csv", csv_text([["camera_name"], *[[c] for c in camera_names]])
    )
    _upsert_camera_parameters(
        out_dir.parent, _camera_parameter_row(scene, width_px, height_px, meters_per_asset_unit)
    )
