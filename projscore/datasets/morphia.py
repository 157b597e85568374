"""``morphia``: home scans as a user hands them over (labelled PLY + label map), or built maps.

Expected tree::

    root/
    ├── label_map.tsv                 optional: shared by every scene without its own
    ├── kitchen/
    │   ├── kitchen.ply               vertex x y z (float), label (int, the scan's own id),
    │   │                             optional instance (int), optional red green blue (uchar)
    │   └── label_map.tsv             tab-separated, header "id<TAB>name<TAB>nyu40"
    └── living_room/
        └── map.npz                   an already built VoxelMap (schema voxelmap/1)

``label_map.tsv`` maps the scan's label ids to NYU40: when the ``nyu40``
column is empty, ``name`` must be an NYU40 class name (``wall``, ``floor``,
``night stand`` ...; case and ``_`` ignored), else the scene fails with
"unknown label name".  Label id 0 means unlabelled unless the map lists it; any
other id missing from the map is an error.  Faces in the PLY are ignored (the
points are the vertices).

A scene folder may hold ``map.npz`` instead of (or beside) the PLY:
:meth:`MorphiaAdapter.load_map` returns that :class:`~projscore.types.VoxelMap`
(None when the folder has none), and build-maps uses it as is; :meth:`load`
then needs the PLY and raises an InputError for a map-only scene.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..config import Config
from ..errors import input_error
from ..io.maps import load_voxel_map
from ..io.artifact_names import ARTIFACTS
from ..types import LabelledPoints, VoxelMap
from . import Adapter
from ._checks import check_labels, check_rgb, check_xyz
from ..io.dataset_files import read_text, text_rows
from ..io.ply import read_ply
from .labels import NYU40_MAX_ID, nyu40_id

LABEL_MAP = "label_map.tsv"
MAP_FILE = ARTIFACTS["map"]


def read_label_map(path: Path) -> dict[int, int]:
    """A morphia ``label_map.tsv``: scan label id -> NYU40 id."""
    text = read_text(path, missing="missing label map", unreadable="cannot read the label map")
    rows = [r for r in text_rows(text, "\t") if r and "".join(r).strip()]
    if not rows:
        raise input_error(path, "empty label map")
    header = [h.strip().lower() for h in rows[0]]
    if "id" not in header or "name" not in header:
        raise input_error(path, f"label map header must be 'id<TAB>name<TAB>nyu40', got {rows[0]!r}")
    i_id, i_name = header.index("id"), header.index("name")
    i_nyu = header.index("nyu40") if "nyu40" in header else None
    out: dict[int, int] = {}
    for lineno, row in enumerate(rows[1:], start=2):
        cells = row + [""] * (len(header) - len(row))
        try:
            label = int(cells[i_id])
        except ValueError:
            raise input_error(path, f"line {lineno}: id {cells[i_id]!r} is not an integer") from None
        if label in out:
            raise input_error(path, f"line {lineno}: id {label} is listed twice")
        nyu_text = cells[i_nyu].strip() if i_nyu is not None else ""
        if nyu_text:
            try:
                nyu = int(nyu_text)
            except ValueError:
                raise input_error(path, f"line {lineno}: nyu40 {nyu_text!r} is not an integer") from None
            if not 0 <= nyu <= NYU40_MAX_ID:
                raise input_error(path, f"line {lineno}: nyu40 {nyu} is outside 0..40")
        else:
            found = nyu40_id(cells[i_name])
            if found is None:
                raise input_error(path, f"line {lineno}: unknown label name '{cells[i_name].strip()}'")
            nyu = found
        out[label] = nyu
    return out


class MorphiaAdapter(Adapter):
    """Labelled home-scan PLYs or built maps; see the module docstring for the tree."""

    name = "morphia"
    profile = "morphia"

    def list_scenes(self, root: Path) -> list[str]:
        root = self.check_root(root)
        return sorted(
            d.name
            for d in root.iterdir()
            if d.is_dir() and ((d / f"{d.name}.ply").is_file() or (d / MAP_FILE).is_file())
        )

    def scene_dir(self, root: Path, scene_id: str) -> Path:
        return Path(root) / scene_id

    def _label_map_path(self, root: Path, scene_id: str) -> Path:
        own = self.scene_dir(root, scene_id) / LABEL_MAP
        shared = Path(root) / LABEL_MAP
        return own if own.is_file() or not shared.is_file() else shared

    def scene_files(self, root: Path, scene_id: str) -> list[Path]:
        d = self.scene_dir(root, scene_id)
        ply = d / f"{scene_id}.ply"
        if ply.is_file():
            return [p for p in (ply, self._label_map_path(root, scene_id)) if p.is_file()]
        return [d / MAP_FILE] if (d / MAP_FILE).is_file() else []

    def load_map(self, root: Path, scene_id: str) -> VoxelMap | None:
        """The scene's already built ``map.npz``, or None when it has none."""
        path = self.scene_dir(root, scene_id) / MAP_FILE
        return load_voxel_map(path) if path.is_file() else None

    def load(self, root: Path, scene_id: str, config: Config) -> LabelledPoints:
        d = self.scene_dir(self.check_root(root), scene_id)
        ply_path = d / f"{scene_id}.ply"
        if not ply_path.is_file():
            if (d / MAP_FILE).is_file():
                raise input_error(
                    ply_path, f"scene holds only a built {MAP_FILE} (use load_map), no point cloud"
                )
            raise input_error(ply_path, "missing point cloud PLY")
        vertex = read_ply(ply_path).get("vertex")
        if vertex is None or not all(k in vertex for k in ("x", "y", "z")):
            raise input_error(ply_path, "PLY has no vertex element with x, y, z")
        xyz = check_xyz(ply_path, np.stack([vertex["x"], vertex["y"], vertex["z"]], 1))
        n = xyz.shape[0]
        if "label" not in vertex:
            raise input_error(ply_path, "PLY vertices have no 'label' property")
        labels = check_labels(ply_path, vertex["label"], n, "vertex 'label'")
        map_path = self._label_map_path(root, scene_id)
        table = read_label_map(map_path)
        uniq, inverse = np.unique(labels, return_inverse=True)
        missing = [int(u) for u in uniq if int(u) not in table and u != 0]
        if missing:
            raise input_error(
                map_path, f"label id {missing[0]} used in {ply_path.name} is not in the label map"
            )
        semantic = np.array([table.get(int(u), 0) for u in uniq], dtype=np.int64)[inverse.ravel()]
        instance = np.zeros(n, np.int64)
        if "instance" in vertex:
            instance = check_labels(ply_path, vertex["instance"], n, "vertex 'instance'")
        rgb = None
        if all(k in vertex for k in ("red", "green", "blue")):
            rgb = check_rgb(ply_path, np.stack([vertex["red"], vertex["green"], vertex["blue"]], 1))
        return LabelledPoints(
            xyz=xyz.astype(np.float32),
            semantic=semantic.astype(np.uint16),
            instance=instance.astype(np.uint32),
            scene_id=scene_id,
            source=self.name,
            rgb=rgb,
        )


ADAPTER = MorphiaAdapter()
"""The registered ``morphia`` adapter."""
