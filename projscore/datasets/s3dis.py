"""``s3dis``: the Stanford Large-Scale 3D Indoor Spaces dataset (original layout).

Expected tree::

    root/
    ├── Area_1/
    │   ├── office_1/
    │   │   ├── office_1.txt             whole room (not read: the annotations hold the same points)
    │   │   └── Annotations/
    │   │       ├── wall_1.txt           one object: lines "x y z r g b" (metres, colour 0-255)
    │   │       ├── chair_3.txt
    │   │       └── ...
    │   └── hallway_2/ ...
    └── Area_5/ ...

A room ``Area_N/<room>`` has the scene id ``Area_N_<room>``.  Each annotation
file ``<class>_<k>.txt`` is one instance: instance ids run 1, 2, ... over the
room's annotation files in sorted file-name order.  The 13 S3DIS classes (and
``stairs``) map to NYU40 as in :data:`~projscore.datasets.labels.S3DIS_TO_NYU40`;
any other class name is an error.  S3DIS is in metres with +z up already.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..config import Config
from ..errors import input_error
from ..io.dataset_files import read_number_table
from ..types import LabelledPoints
from . import Adapter
from ._checks import check_rgb, check_xyz
from .labels import S3DIS_TO_NYU40

_SCENE = re.compile(r"^(Area_\d+)_(.+)$")
_ANNOTATION = re.compile(r"^(.+?)_(\d+)\.txt$")


def read_annotation(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(xyz (N, 3) float64, rgb (N, 3) uint8) of one ``Annotations/<class>_<k>.txt`` file."""
    values = read_number_table(path, "annotation file", "lines 'x y z r g b'")
    if values.ndim != 2 or values.shape[1] != 6:
        raise input_error(path, f"expected 6 columns 'x y z r g b', found {values.shape[1]}")
    return check_xyz(path, values[:, :3]), check_rgb(path, values[:, 3:6])


class S3disAdapter(Adapter):
    """S3DIS rooms; see the module docstring for the tree."""

    name = "s3dis"
    profile = "s3dis"

    def list_scenes(self, root: Path) -> list[str]:
        root = self.check_root(root)
        out = []
        for area in sorted(root.glob("Area_*")):
            if not area.is_dir() or not re.fullmatch(r"Area_\d+", area.name):
                continue
            out += [f"{area.name}_{room.name}" for room in area.iterdir() if (room / "Annotations").is_dir()]
        return sorted(out)

    def scene_dir(self, root: Path, scene_id: str) -> Path:
        m = _SCENE.match(scene_id)
        if not m:
            raise input_error(Path(root) / scene_id, "S3DIS scene ids look like Area_N_<room>")
        return Path(root) / m.group(1) / m.group(2)

    def scene_files(self, root: Path, scene_id: str) -> list[Path]:
        ann = self.scene_dir(root, scene_id) / "Annotations"
        return sorted(p for p in ann.glob("*.txt") if p.is_file()) if ann.is_dir() else []

    def load(self, root: Path, scene_id: str, config: Config) -> LabelledPoints:
        ann = self.scene_dir(self.check_root(root), scene_id) / "Annotations"
        if not ann.is_dir():
            raise input_error(ann, "missing Annotations folder")
        files = self.scene_files(root, scene_id)
        if not files:
            raise input_error(ann, "empty scene (no <class>_<k>.txt annotation files)")
        xyz_parts, rgb_parts, sem_parts, ins_parts = [], [], [], []
        for instance_id, path in enumerate(files, start=1):
            m = _ANNOTATION.match(path.name)
            if not m:
                raise input_error(path, "annotation file names must be <class>_<k>.txt")
            cls = m.group(1).lower()
            if cls not in S3DIS_TO_NYU40:
                raise input_error(path, f"unknown label name '{m.group(1)}' (not an S3DIS class)")
            xyz, rgb = read_annotation(path)
            xyz_parts.append(xyz)
            rgb_parts.append(rgb)
            sem_parts.append(np.full(xyz.shape[0], S3DIS_TO_NYU40[cls], np.uint16))
            ins_parts.append(np.full(xyz.shape[0], instance_id, np.uint32))
        return LabelledPoints(
            xyz=np.concatenate(xyz_parts).astype(np.float32),
            semantic=np.concatenate(sem_parts),
            instance=np.concatenate(ins_parts),
            scene_id=scene_id,
            source=self.name,
            rgb=np.concatenate(rgb_parts),
        )


ADAPTER = S3disAdapter()
"""The registered ``s3dis`` adapter."""
