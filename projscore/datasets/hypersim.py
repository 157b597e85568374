"""Adapter for the Hypersim dataset (apple/ml-hypersim) and for projscore's Hypersim-like synthetic scenes.

Every depth frame is back-projected through the camera model, moved into the
world with its keyframe pose, converted from asset units to metres and merged
into one labelled point set per scene.  The folder tree it reads::

    ROOT/
      metadata_camera_parameters.csv          optional, global: one row per scene, keyed by
                                              scene_name (M_cam_from_uv_00 .. M_cam_from_uv_22,
                                              settings_output_img_width/height, ...)
      ai_VVV_NNN/                             one scene
        _detail/
          metadata_scene.csv                  parameter_name,parameter_value; row meters_per_asset_unit
          metadata_cameras.csv                optional: camera_name column (cam_00, cam_01, ...)
          cam_XX/                             one camera trajectory
            camera_keyframe_positions.hdf5        (N, 3) camera centres, ASSET units
            camera_keyframe_orientations.hdf5     (N, 3, 3) camera-to-world rotations
                                                  (camera looks along -z, +y up, +x right)
            camera_keyframe_frame_indices.hdf5    optional (N,) frame number of each keyframe
        images/
          scene_cam_XX_geometry_hdf5/
            frame.IIII.depth_meters.hdf5        (H, W) float16/32 Euclidean distance to the optical
                                                centre, METRES (not planar depth); NaN = no hit
            frame.IIII.semantic.hdf5            (H, W) int NYU40 id, -1 = unlabelled
            frame.IIII.semantic_instance.hdf5   (H, W) int instance id, -1 = none

Every HDF5 file holds its array in a dataset named ``dataset``.

Conventions (as in Hypersim): pixel ``[row, col]`` of an ``H x W`` image has
``u = 2 (col + 0.5) / W - 1`` (left -1 .. right +1) and
``v = 1 - 2 (row + 0.5) / H`` (top +1 .. bottom -1); its camera-space ray is
``M_cam_from_uv @ (u, v, 1)``.  Without a row in the camera-parameter file the
camera is the Hypersim default: 60 degree horizontal field of view and
``M_cam_from_uv = diag(tan(30 deg), tan(30 deg) * H / W, -1)``.  A pixel's world
point in metres is ``(p_asset + R @ ray_unit * depth_m / s) * s`` with ``s =
meters_per_asset_unit``: positions are in asset units, depth is in metres.
The asset frame of Hypersim is +z up, so no axis change is needed.

Labels: semantic -1 (and anything outside 1..40) becomes 0 (unlabelled);
instance -1 becomes 0 (none), any other id ``i`` becomes ``i + 1``.

Options (constructor arguments of :class:`HypersimAdapter`; the registered
:data:`ADAPTER` uses the defaults):

* ``frame_step`` (default :data:`FRAME_STEP`): use every k-th frame of each trajectory.
* ``per_trajectory`` (default False): one scene id per trajectory, ``ai_VVV_NNN/cam_XX``,
  instead of one per scene merging all trajectories.
* ``points_per_voxel_edge`` (default :data:`POINTS_PER_VOXEL_EDGE`): frames are streamed
  one at a time and reduced to one representative point per (fine cell, semantic,
  instance), fine cell edge = ``ndt.voxel_size_m / points_per_voxel_edge``, so memory
  is bounded by the scene's surface area, not by its frame count; 0 keeps every pixel.
* ``camera_parameters_csv``: the global camera-parameter file (default
  ``ROOT/metadata_camera_parameters.csv`` when it exists).
* ``hfov_rad`` (default :data:`DEFAULT_HFOV_RAD`): horizontal field of view for scenes
  without camera parameters.

Bad input: a missing ``_detail`` folder, metadata file or pose file, an HDF5 file
without a ``dataset``, or an orientation that is not a rotation matrix raises
:class:`~projscore.errors.InputError` naming the file; a frame whose files have
the wrong shape (or no pose) is skipped with a logged warning and counted; a
scene with no valid depth in any frame raises ``InputError("no valid depth")``.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import Config
from ..errors import input_error
from ..io.dataset_files import read_csv_records, read_csv_rows, read_hdf5
from ..types import LabelledPoints
from . import Adapter

log = logging.getLogger(__name__)

FRAME_STEP = 1
"""Default frame subsampling: use every frame."""
POINTS_PER_VOXEL_EDGE = 5
"""Default fine cells per NDT voxel edge (0.1 m voxels -> 2 cm fine cells)."""
DEFAULT_HFOV_RAD = math.pi / 3.0
"""Hypersim's horizontal field of view (60 degrees) when a scene has no camera parameters."""
ROTATION_TOLERANCE = 1e-3
"""Largest allowed entry of |R^T R - I| and |det R - 1| for a keyframe orientation."""
ASPECT_TOLERANCE = 0.01
"""Relative difference of a frame's W/H from the camera parameters' W/H that is still accepted."""

SCENE_PATTERN = re.compile(r"^ai_\d{3}_\d{3}$")
CAMERA_PATTERN = re.compile(r"^cam_\d{2,}$")
FRAME_PATTERN = re.compile(r"^frame\.(\d+)\.depth_meters\.hdf5$")
CAMERA_PARAMETERS_FILE = "metadata_camera_parameters.csv"

_MERGE_ROWS = 1_000_000  # pending per-frame rows that trigger a merge into the accumulated set
_KEY_OFFSET = 1 << 20  # fine-cell indices are shifted into [0, 2^21) per axis before packing


# ----------------------------------------------------------------- file reading


def read_meters_per_asset_unit(detail_dir: Path) -> float:
    """``meters_per_asset_unit`` from ``_detail/metadata_scene.csv``."""
    path = Path(detail_dir) / "metadata_scene.csv"
    if not path.is_file():
        raise input_error(path, "file not found (needed for meters_per_asset_unit)")
    for row in read_csv_rows(path):
        if len(row) >= 2 and row[0].strip() == "meters_per_asset_unit":
            try:
                value = float(row[1])
            except ValueError:
                raise input_error(path, f"meters_per_asset_unit is not a number: {row[1]!r}") from None
            if not (math.isfinite(value) and value > 0):
                raise input_error(path, f"meters_per_asset_unit must be > 0, got {value}")
            return value
    raise input_error(path, "no meters_per_asset_unit row")


@dataclass(frozen=True)
class CameraModel:
    """Per-scene intrinsics: the Hypersim ``M_cam_from_uv`` matrix."""

    m_cam_from_uv: np.ndarray
    """(3, 3) float64 map from (u, v, 1) to a camera-space ray."""
    aspect: float | None = None
    """W / H of the images the matrix was made for (None = any: built from the frame shape)."""

    def rays(self, height_px: int, width_px: int) -> np.ndarray:
        """(H, W, 3) float64 unit camera-space rays of every pixel centre."""
        u = (np.arange(width_px) + 0.5) * (2.0 / width_px) - 1.0
        v = 1.0 - (np.arange(height_px) + 0.5) * (2.0 / height_px)
        uu, vv = np.meshgrid(u, v)
        uv1 = np.stack([uu, vv, np.ones_like(uu)], -1)
        rays = uv1 @ self.m_cam_from_uv.T
        return rays / np.linalg.norm(rays, axis=-1, keepdims=True)


def default_m_cam_from_uv(height_px: int, width_px: int, hfov_rad: float = DEFAULT_HFOV_RAD) -> np.ndarray:
    """Hypersim's standard-camera ``M_cam_from_uv`` for an image size."""
    tx = math.tan(hfov_rad / 2.0)
    return np.diag([tx, tx * height_px / width_px, -1.0])


def read_camera_parameters(path: Path, scene_name: str) -> CameraModel | None:
    """The scene's row of a global ``metadata_camera_parameters.csv``, or None if it has none."""
    path = Path(path)
    columns, rows = read_csv_records(path)
    names = [f"M_cam_from_uv_{i}{j}" for i in range(3) for j in range(3)]
    if "scene_name" not in columns:
        raise input_error(path, "no scene_name column")
    if not set(names) <= set(columns):
        raise input_error(path, "no M_cam_from_uv_00 .. M_cam_from_uv_22 columns")
    row = next((r for r in rows if r.get("scene_name") == scene_name), None)
    if row is None:
        return None
    try:
        m = np.array([float(row[n]) for n in names], dtype=np.float64).reshape(3, 3)
        w, h = row.get("settings_output_img_width"), row.get("settings_output_img_height")
        aspect = float(w) / float(h) if w and h else None
    except (TypeError, ValueError, ZeroDivisionError):
        raise input_error(path, f"scene {scene_name}: camera parameters are not numbers") from None
    if not np.isfinite(m).all() or abs(np.linalg.det(m)) < 1e-9:
        raise input_error(path, f"scene {scene_name}: M_cam_from_uv is not an invertible finite matrix")
    return CameraModel(m, aspect)


# ----------------------------------------------------------------- frames


@dataclass(frozen=True)
class FramePoints:
    """The back-projected valid pixels of one frame, world metres."""

    camera: str
    frame_id: int
    xyz_m: np.ndarray
    """(n, 3) float64."""
    semantic: np.ndarray
    """(n,) int64 NYU40, 0 = unlabelled."""
    instance: np.ndarray
    """(n,) int64, 0 = none."""


@dataclass
class LoadStats:
    """What happened while reading one scene."""

    frames_total: int = 0
    """Frames selected (after subsampling)."""
    frames_used: int = 0
    """Frames that contributed (possibly zero valid pixels)."""
    frames_skipped: int = 0
    skip_reasons: list[str] = field(default_factory=list)
    valid_pixels: int = 0
    """Back-projected pixels with valid depth."""
    points: int = 0
    """Points after fine-cell reduction."""


def _cameras(scene_dir: Path) -> list[str]:
    """Trajectory names of a scene: ``_detail/cam_XX`` folders and ``images/scene_cam_XX_geometry_hdf5``."""
    names: set[str] = set()
    detail = scene_dir / "_detail"
    if detail.is_dir():
        names |= {p.name for p in detail.iterdir() if p.is_dir() and CAMERA_PATTERN.match(p.name)}
    images = scene_dir / "images"
    if images.is_dir():
        for p in images.iterdir():
            m = re.match(r"^scene_(cam_\d{2,})_geometry_hdf5$", p.name)
            if m and p.is_dir():
                names.add(m.group(1))
    return sorted(names)


def _frame_ids(geometry_dir: Path, frame_step: int) -> list[int]:
    if not geometry_dir.is_dir():
        return []
    ids = sorted(int(m.group(1)) for p in geometry_dir.iterdir() if (m := FRAME_PATTERN.match(p.name)))
    return ids[:: max(1, int(frame_step))]


def _frame_path(geometry_dir: Path, frame_id: int, kind: str) -> Path:
    return geometry_dir / f"frame.{frame_id:04d}.{kind}.hdf5"


def _check_rotation(rot: np.ndarray, path: Path, frame_id: int) -> None:
    err = np.abs(rot.T @ rot - np.eye(3)).max() if np.isfinite(rot).all() else math.inf
    det = float(np.linalg.det(rot)) if np.isfinite(rot).all() else math.nan
    if not (err <= ROTATION_TOLERANCE and abs(det - 1.0) <= ROTATION_TOLERANCE):
        raise input_error(
            path,
            f"orientation of frame {frame_id} is not a rotation matrix "
            f"(|R^T R - I| = {err:.3g}, det = {det:.3g})",
        )


class _Trajectory:
    """Keyframe poses of one camera, read once."""

    def __init__(self, detail_dir: Path, camera: str) -> None:
        cam_dir = detail_dir / camera
        if not cam_dir.is_dir():
            raise input_error(cam_dir, "camera folder not found (needed for the frame poses)")
        self.positions_path = cam_dir / "camera_keyframe_positions.hdf5"
        self.orientations_path = cam_dir / "camera_keyframe_orientations.hdf5"
        pos = read_hdf5(self.positions_path).astype(np.float64)
        rot = read_hdf5(self.orientations_path).astype(np.float64)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise input_error(self.positions_path, f"positions must be (N, 3), got shape {pos.shape}")
        if rot.shape != (pos.shape[0], 3, 3):
            raise input_error(
                self.orientations_path, f"orientations must be ({pos.shape[0]}, 3, 3), got shape {rot.shape}"
            )
        if not np.isfinite(pos).all():
            raise input_error(self.positions_path, "positions contain NaN or infinity")
        self.positions = pos
        self.orientations = rot
        index_path = cam_dir / "camera_keyframe_frame_indices.hdf5"
        self.row_of_frame: dict[int, int] | None = None
        if index_path.is_file():
            idx = read_hdf5(index_path).ravel()
            if idx.shape[0] != pos.shape[0]:
                raise input_error(index_path, f"has {idx.shape[0]} entries for {pos.shape[0]} keyframes")
            self.row_of_frame = {int(f): k for k, f in enumerate(idx)}

    def pose(self, frame_id: int) -> tuple[np.ndarray, np.ndarray] | None:
        """(position asset units, camera-to-world rotation) of a frame, None if it has no keyframe."""
        row = frame_id if self.row_of_frame is None else self.row_of_frame.get(frame_id)
        if row is None or not 0 <= row < self.positions.shape[0]:
            return None
        rot = self.orientations[row]
        _check_rotation(rot, self.orientations_path, frame_id)
        return self.positions[row], rot


def iter_scene_frames(
    scene_dir: Path,
    cameras: list[str] | None = None,
    frame_step: int = FRAME_STEP,
    camera_model: CameraModel | None = None,
    hfov_rad: float = DEFAULT_HFOV_RAD,
    stats: LoadStats | None = None,
) -> Iterator[FramePoints]:
    """Back-project the frames of one scene one at a time (world metres, labels mapped to projscore's).

    ``cameras`` None = every trajectory of the scene.  Skipped frames are logged
    and counted in ``stats``.
    """
    scene_dir = Path(scene_dir)
    stats = stats if stats is not None else LoadStats()
    detail = scene_dir / "_detail"
    if not detail.is_dir():
        raise input_error(detail, "folder not found (a Hypersim scene needs _detail/ with the camera poses)")
    mpau = read_meters_per_asset_unit(detail)
    cameras = _cameras(scene_dir) if cameras is None else cameras
    ray_cache: dict[tuple[int, int], np.ndarray] = {}

    def skip(path: Path, reason: str) -> None:
        stats.frames_skipped += 1
        stats.skip_reasons.append(f"{path}: {reason}")
        log.warning("%s: skipped frame: %s", path, reason)

    for camera in cameras:
        geometry = scene_dir / "images" / f"scene_{camera}_geometry_hdf5"
        frames = _frame_ids(geometry, frame_step)
        if not frames:
            log.warning("%s: no depth frames, trajectory %s skipped", geometry, camera)
            continue
        trajectory = _Trajectory(detail, camera)
        for frame_id in frames:
            stats.frames_total += 1
            depth_path = _frame_path(geometry, frame_id, "depth_meters")
            pose = trajectory.pose(frame_id)
            if pose is None:
                skip(depth_path, f"no keyframe pose in {trajectory.positions_path}")
                continue
            sem_path = _frame_path(geometry, frame_id, "semantic")
            ins_path = _frame_path(geometry, frame_id, "semantic_instance")
            depth = read_hdf5(depth_path)
            if depth.ndim != 2 or min(depth.shape) < 1:
                skip(depth_path, f"depth must be a 2D (H, W) image, got shape {depth.shape}")
                continue
            semantic = read_hdf5(sem_path)
            instance = read_hdf5(ins_path)
            bad = next(
                ((p, a) for p, a in ((sem_path, semantic), (ins_path, instance)) if a.shape != depth.shape),
                None,
            )
            if bad is not None:
                skip(bad[0], f"shape {bad[1].shape} differs from the depth image {depth.shape}")
                continue
            h, w = depth.shape
            model = camera_model or CameraModel(default_m_cam_from_uv(h, w, hfov_rad))
            if model.aspect is not None and abs((w / h) / model.aspect - 1.0) > ASPECT_TOLERANCE:
                skip(
                    depth_path,
                    f"image {w}x{h} does not have the aspect {model.aspect:.4f} of the camera parameters",
                )
                continue
            if (h, w) not in ray_cache:
                ray_cache[(h, w)] = model.rays(h, w)
            rays = ray_cache[(h, w)]
            d = depth.astype(np.float64)
            valid = np.isfinite(d) & (d > 0)
            position, rot = pose
            # Depth is metres but positions are asset units: convert the position, not the ray.
            xyz = position * mpau + (rays[valid] * d[valid, None]) @ rot.T
            sem = semantic[valid].astype(np.int64)
            sem = np.where((sem >= 1) & (sem <= 40), sem, 0)
            ins = instance[valid].astype(np.int64)
            ins = np.where(ins >= 0, ins + 1, 0)
            stats.frames_used += 1
            stats.valid_pixels += int(valid.sum())
            yield FramePoints(camera, frame_id, xyz, sem, ins)


# ----------------------------------------------------------------- bounded accumulation


class FineCellAccumulator:
    """Keeps one representative point per (fine cell, semantic, instance) over a stream of frames.

    The representative is the first point seen, so it is a real surface sample
    (a centroid would leave the surface at corners).  Memory grows with the
    surface area at the fine resolution, not with the number of frames.
    """

    def __init__(self, cell_m: float, where: str) -> None:
        if not cell_m > 0:
            raise ValueError(f"cell_m must be > 0, got {cell_m}")
        self.cell_m = float(cell_m)
        self.where = where
        self._key = np.zeros(0, np.int64)
        self._lab = np.zeros(0, np.int64)
        self._xyz = np.zeros((0, 3), np.float64)
        self._pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._pending_rows = 0

    @staticmethod
    def _reduce(
        key: np.ndarray, lab: np.ndarray, xyz: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        order = np.lexsort((lab, key))  # stable: the earliest row of each group comes first
        key, lab, xyz = key[order], lab[order], xyz[order]
        first = np.ones(key.size, bool)
        first[1:] = (key[1:] != key[:-1]) | (lab[1:] != lab[:-1])
        return key[first], lab[first], xyz[first]

    def add(self, xyz_m: np.ndarray, semantic: np.ndarray, instance: np.ndarray) -> None:
        if xyz_m.shape[0] == 0:
            return
        ijk = np.floor(xyz_m / self.cell_m).astype(np.int64) + _KEY_OFFSET
        if ijk.min() < 0 or ijk.max() >= (1 << 21):
            raise input_error(
                self.where, "points extend beyond +-20 km at 2 cm cells; check meters_per_asset_unit"
            )
        key = (ijk[:, 0] << 42) | (ijk[:, 1] << 21) | ijk[:, 2]
        lab = (semantic.astype(np.int64) << 32) | instance.astype(np.int64)
        reduced = self._reduce(key, lab, xyz_m)
        self._pending.append(reduced)
        self._pending_rows += reduced[0].size
        if self._pending_rows > max(_MERGE_ROWS, self._key.size):
            self._merge()

    def _merge(self) -> None:
        if not self._pending:
            return
        parts = [(self._key, self._lab, self._xyz), *self._pending]
        self._key, self._lab, self._xyz = self._reduce(
            np.concatenate([p[0] for p in parts]),
            np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2] for p in parts]),
        )
        self._pending, self._pending_rows = [], 0

    def result(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, 3) float64 points, (M,) semantic, (M,) instance; ordered by fine cell, then label."""
        self._merge()
        return self._xyz, self._lab >> 32, self._lab & 0xFFFFFFFF


# ----------------------------------------------------------------- adapter


class HypersimAdapter(Adapter):
    """Hypersim scenes (real or synthetic): ``ROOT/ai_VVV_NNN``; see the module docstring."""

    name = "hypersim"
    profile = "hypersim"

    def __init__(
        self,
        frame_step: int = FRAME_STEP,
        per_trajectory: bool = False,
        points_per_voxel_edge: int = POINTS_PER_VOXEL_EDGE,
        camera_parameters_csv: Path | None = None,
        hfov_rad: float = DEFAULT_HFOV_RAD,
    ) -> None:
        if frame_step < 1:
            raise ValueError(f"frame_step must be >= 1, got {frame_step}")
        if points_per_voxel_edge < 0:
            raise ValueError(f"points_per_voxel_edge must be >= 0, got {points_per_voxel_edge}")
        self.frame_step = int(frame_step)
        self.per_trajectory = bool(per_trajectory)
        self.points_per_voxel_edge = int(points_per_voxel_edge)
        self.camera_parameters_csv = None if camera_parameters_csv is None else Path(camera_parameters_csv)
        self.hfov_rad = float(hfov_rad)

    # scene ids are "ai_VVV_NNN", or "ai_VVV_NNN/cam_XX" per trajectory
    @staticmethod
    def _split(scene_id: str) -> tuple[str, str | None]:
        scene, _, camera = scene_id.partition("/")
        return scene, camera or None

    def list_scenes(self, root: Path) -> list[str]:
        root = self.check_root(root)
        scenes = sorted(
            p.name
            for p in root.iterdir()
            if p.is_dir()
            and SCENE_PATTERN.match(p.name)
            and ((p / "_detail").is_dir() or (p / "images").is_dir())
        )
        if not self.per_trajectory:
            return scenes
        return [f"{s}/{c}" for s in scenes for c in _cameras(root / s)]

    def scene_dir(self, root: Path, scene_id: str) -> Path:
        return Path(root) / self._split(scene_id)[0]

    def _camera_csv(self, root: Path) -> Path | None:
        if self.camera_parameters_csv is not None:
            if not self.camera_parameters_csv.is_file():
                raise input_error(self.camera_parameters_csv, "camera parameter file not found")
            return self.camera_parameters_csv
        path = Path(root) / CAMERA_PARAMETERS_FILE
        return path if path.is_file() else None

    def scene_files(self, root: Path, scene_id: str) -> list[Path]:
        scene, camera = self._split(scene_id)
        sdir = Path(root) / scene
        files = [sdir / "_detail" / "metadata_scene.csv"]
        csv_path = self._camera_csv(root)
        if csv_path is not None:
            files.append(csv_path)
        for cam in [camera] if camera else _cameras(sdir):
            cam_dir = sdir / "_detail" / cam
            files += sorted(cam_dir.glob("camera_keyframe_*.hdf5")) if cam_dir.is_dir() else []
            geometry = sdir / "images" / f"scene_{cam}_geometry_hdf5"
            for fid in _frame_ids(geometry, self.frame_step):
                files += [
                    _frame_path(geometry, fid, k) for k in ("depth_meters", "semantic", "semantic_instance")
                ]
        return [f for f in files if f.is_file()]

    def load_with_stats(self, root: Path, scene_id: str, config: Config) -> tuple[LabelledPoints, LoadStats]:
        """Read one scene; also report frame and point counts."""
        root = self.check_root(root)
        scene, camera = self._split(scene_id)
        sdir = root / scene
        if not sdir.is_dir():
            raise input_error(sdir, "scene folder not found")
        csv_path = self._camera_csv(root)
        model = read_camera_parameters(csv_path, scene) if csv_path is not None else None
        stats = LoadStats()
        cameras = [camera] if camera else None
        frames = iter_scene_frames(sdir, cameras, self.frame_step, model, self.hfov_rad, stats)
        if self.points_per_voxel_edge > 0:
            acc = FineCellAccumulator(config.ndt.voxel_size_m / self.points_per_voxel_edge, str(sdir))
            for fp in frames:
                acc.add(fp.xyz_m, fp.semantic, fp.instance)
            xyz, sem, ins = acc.result()
        else:
            chunks = [(fp.xyz_m.astype(np.float32), fp.semantic, fp.instance) for fp in frames]
            xyz = np.concatenate([c[0] for c in chunks]) if chunks else np.zeros((0, 3), np.float32)
            sem = np.concatenate([c[1] for c in chunks]) if chunks else np.zeros(0, np.int64)
            ins = np.concatenate([c[2] for c in chunks]) if chunks else np.zeros(0, np.int64)
        if stats.frames_total == 0:
            raise input_error(sdir / "images", "no depth frames (frame.IIII.depth_meters.hdf5) found")
        if stats.valid_pixels == 0:
            raise input_error(
                sdir, f"no valid depth in any of {stats.frames_total} frames ({stats.frames_skipped} skipped)"
            )
        stats.points = int(xyz.shape[0])
        if stats.frames_skipped:
            log.warning("%s: skipped %d of %d frames", sdir, stats.frames_skipped, stats.frames_total)
        points = LabelledPoints(xyz=xyz, semantic=sem, instance=ins, scene_id=scene_id, source=self.name)
        return points, stats

    def load(self, root: Path, scene_id: str, config: Config) -> LabelledPoints:
        return self.load_with_stats(root, scene_id, config)[0]


ADAPTER = HypersimAdapter()
"""The registered adapter (default options)."""
