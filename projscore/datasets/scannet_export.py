"""``scannet-export``: ScanNet scenes as preprocessed by votenet and mmdetection3d.

Expected tree (any mix of the three layouts in one root)::

    root/
    ├── scene0000_00_vert_all.npy        votenet, all vertices: (N, 6) float x y z r g b, axis-aligned
    ├── scene0000_00_sem_label_all.npy   (N,) integer NYU40 id per point
    ├── scene0000_00_ins_label_all.npy   (N,) integer instance id (optional; 0 = none)
    ├── scene0001_00_vert.npy            votenet export (often 50k points): same columns
    ├── scene0001_00_sem_label.npy
    ├── scene0001_00_ins_label.npy       optional
    ├── scene0001_00_bbox.npy            ignored
    ├── scene0001_00_axis_align_matrix.npy   optional (mmdetection3d's own export): then _vert.npy
    │                                        is in the raw frame and this 4x4 matrix is applied
    ├── points/scene0002_00.bin          mmdetection3d: raw float32, reshape (-1, 6) x y z r g b
    ├── semantic_mask/scene0002_00.bin   raw int64 (N,) NYU40 ids
    ├── instance_mask/scene0002_00.bin   raw int64 (N,) instance ids (optional)
    └── scannet_instance_data/scene0002_00_axis_align_matrix.npy   optional, see below

mmdetection3d writes its ``points/*.bin`` in ScanNet's raw (not axis-aligned)
frame and keeps the matrix apart; the adapter applies the first alignment it
finds of ``scannet_instance_data/<scene>_axis_align_matrix.npy``,
``<scene>_axis_align_matrix.npy``, ``scans/<scene>/<scene>.txt`` or
``<scene>.txt`` (ScanNet's meta file), and otherwise keeps the raw frame (still
metres, +z up).  votenet's ``_vert*.npy`` are already aligned.

Scenes are found by file name; a scene present in several layouts is read from
the first of ``_vert_all.npy``, ``_vert.npy``, ``points/<scene>.bin``.
Colours are 0-255; labels must be NYU40 ids (0..40).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config import Config
from ..errors import input_error
from ..types import LabelledPoints
from . import Adapter
from ..io.dataset_files import load_npy, load_raw
from ._checks import check_labels, check_rgb, check_xyz
from .labels import NYU40_MAX_ID
from .scannet import apply_axis_alignment, read_axis_alignment

_VOTENET_SUFFIXES = {"all": ("_vert_all.npy", "_sem_label_all.npy", "_ins_label_all.npy"),
                     "subset": ("_vert.npy", "_sem_label.npy", "_ins_label.npy")}  # fmt: skip


def _check_matrix(path: Path, m: np.ndarray) -> np.ndarray:
    if m.shape == (16,):
        m = m.reshape(4, 4)
    if m.shape != (4, 4) or m.dtype.kind not in "fiu":
        raise input_error(
            path, f"axis alignment must be a 4x4 number array, got shape {m.shape} dtype {m.dtype}"
        )
    m = m.astype(np.float64)
    if not np.isfinite(m).all():
        raise input_error(path, "axis alignment holds NaN or infinite values")
    return m


class ScannetExportAdapter(Adapter):
    """votenet / mmdetection3d ScanNet exports; see the module docstring for the tree."""

    name = "scannet-export"
    profile = "scannet"

    def list_scenes(self, root: Path) -> list[str]:
        root = self.check_root(root)
        names: set[str] = set()
        for suffixes in _VOTENET_SUFFIXES.values():
            names.update(p.name[: -len(suffixes[0])] for p in root.glob(f"*{suffixes[0]}") if p.is_file())
        if (root / "points").is_dir():
            names.update(p.stem for p in (root / "points").glob("*.bin") if p.is_file())
        return sorted(n for n in names if n)

    def scene_dir(self, root: Path, scene_id: str) -> Path:
        return Path(root)

    def _layout(self, root: Path, scene_id: str) -> tuple[str, dict[str, Path]]:
        root = Path(root)
        for kind, (vert, sem, ins) in _VOTENET_SUFFIXES.items():
            if (root / f"{scene_id}{vert}").is_file():
                return kind, {
                    "points": root / f"{scene_id}{vert}",
                    "semantic": root / f"{scene_id}{sem}",
                    "instance": root / f"{scene_id}{ins}",
                    "matrix": root / f"{scene_id}_axis_align_matrix.npy",
                }
        return "mmdet3d", {
            "points": root / "points" / f"{scene_id}.bin",
            "semantic": root / "semantic_mask" / f"{scene_id}.bin",
            "instance": root / "instance_mask" / f"{scene_id}.bin",
        }

    def _alignment_file(self, root: Path, scene_id: str, kind: str, paths: dict[str, Path]) -> Path | None:
        if kind != "mmdet3d":
            return paths["matrix"] if paths["matrix"].is_file() else None
        root = Path(root)
        for cand in (
            root / "scannet_instance_data" / f"{scene_id}_axis_align_matrix.npy",
            root / f"{scene_id}_axis_align_matrix.npy",
            root / "scans" / scene_id / f"{scene_id}.txt",
            root / f"{scene_id}.txt",
        ):
            if cand.is_file():
                return cand
        return None

    def scene_files(self, root: Path, scene_id: str) -> list[Path]:
        kind, paths = self._layout(root, scene_id)
        files = [paths[k] for k in ("points", "semantic", "instance") if paths[k].is_file()]
        align = self._alignment_file(root, scene_id, kind, paths)
        return files + ([align] if align is not None else [])

    def load(self, root: Path, scene_id: str, config: Config) -> LabelledPoints:
        root = self.check_root(root)
        kind, paths = self._layout(root, scene_id)
        pts_path = paths["points"]
        if kind == "mmdet3d":
            table = load_raw(pts_path, "float32", "point file (points/<scene>.bin)", columns=6)
        else:
            table = load_npy(pts_path, "point file")
            if table.ndim != 2 or table.shape[1] != 6 or table.dtype.kind != "f":
                raise input_error(
                    pts_path,
                    f"points must be (N, 6) float x y z r g b, got shape {table.shape} dtype {table.dtype}",
                )
        xyz = check_xyz(pts_path, table[:, :3])
        rgb = check_rgb(pts_path, table[:, 3:6])
        n = xyz.shape[0]

        sem_path, ins_path = paths["semantic"], paths["instance"]
        if kind == "mmdet3d":
            sem_raw = load_raw(sem_path, "int64", "semantic mask (semantic_mask/<scene>.bin)")
        else:
            sem_raw = load_npy(sem_path, "semantic label file")
        semantic = check_labels(sem_path, sem_raw, n, "semantic labels", max_id=NYU40_MAX_ID)
        if ins_path.is_file():
            ins_raw = (
                load_raw(ins_path, "int64", "instance mask")
                if kind == "mmdet3d"
                else load_npy(ins_path, "instance file")
            )
            instance = check_labels(ins_path, ins_raw, n, "instance labels")
        else:
            instance = np.zeros(n, np.int64)

        align = self._alignment_file(root, scene_id, kind, paths)
        if align is not None:
            if align.suffix == ".txt":
                matrix = read_axis_alignment(align)
            else:
                matrix = _check_matrix(align, load_npy(align, "axis alignment matrix"))
            if matrix is not None:
                xyz = apply_axis_alignment(xyz, matrix)
        return LabelledPoints(
            xyz=xyz.astype(np.float32),
            semantic=semantic.astype(np.uint16),
            instance=instance.astype(np.uint32),
            scene_id=scene_id,
            source=self.name,
            rgb=rgb,
        )


ADAPTER = ScannetExportAdapter()
"""The registered ``scannet-export`` adapter."""
