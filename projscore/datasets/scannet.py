"""``scannet``: the official ScanNet v2 scan folders (labelled meshes).

Expected tree (``root`` may also hold the scene folders under ``root/scans/``)::

    root/
    ├── scannetv2-labels.combined.tsv            optional: raw category / label id -> NYU40
    └── scene0000_00/
        ├── scene0000_00_vh_clean_2.labels.ply   mesh: vertex x y z red green blue (alpha) label; faces
        ├── scene0000_00_vh_clean_2.0.010000.segs.json   optional: {"segIndices": [segment id per vertex]}
        ├── scene0000_00.aggregation.json        optional: {"segGroups": [{"objectId", "segments", "label"}]}
        ├── scene0000_00.txt                     optional: "axisAlignment = 16 floats" (row-major raw -> aligned)
        └── scene0000_00_vh_clean_2.ply          used only when the .labels.ply is absent

What the adapter does with a scene:

* **Semantics** come from the ``label`` vertex property of the ``.labels.ply``
  (NYU40 ids).  Values above 40 are ScanNet label ids and are mapped through the
  ``id`` column of the label table.  Without a ``.labels.ply`` the plain
  ``_vh_clean_2.ply`` is labelled from the aggregation's raw categories through
  the label table (a category missing from the table is an error).
* **Instances** are ``objectId + 1`` of the segGroup holding a vertex's segment
  (0 = none) when both the segs and the aggregation file exist, else 0.
* **Axis alignment**: the 4x4 ``axisAlignment`` of ``<scene>.txt`` is applied
  when the file has one (:func:`read_axis_alignment`, :func:`apply_axis_alignment`).
* **Surface sampling**: the decimated ScanNet meshes have few vertices on large
  flat walls, so besides every vertex the adapter samples points uniformly on
  the triangles, area-weighted, at ``surface_density_per_m2`` (default
  :data:`SURFACE_DENSITY_PER_M2` = 1000 points/m^2: 10 points expected per
  0.1 m x 0.1 m cell, so a cell of a flat wall stays empty with probability
  e^-10 = 5e-5 and a 5 m x 3 m wall has no hole in 93 % of scans).
  A sampled point takes the label, instance and colour of the nearest of its
  triangle's three vertices.  The sampling is seeded from ``config.seed`` and
  the scene id, so the same inputs give the same points.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..config import Config
from ..errors import input_error
from ..types import LabelledPoints
from . import Adapter
from ._checks import check_labels, check_rgb, check_xyz, scene_rng
from ..io import read_json
from ..io.dataset_files import read_text
from ..io.ply import read_ply
from .labels import NYU40_MAX_ID, read_scannet_label_map

SURFACE_DENSITY_PER_M2 = 1000.0
"""Default number of points sampled per square metre of mesh surface."""
LABEL_TABLE = "scannetv2-labels.combined.tsv"
"""File name of ScanNet's label table in the dataset root."""
MAX_SAMPLED_POINTS = 50_000_000
"""Refuse to sample more points than this (a mesh in millimetres would ask for 10^6 times too many)."""


# ----------------------------------------------------------------- axis alignment


def read_axis_alignment(path: str | Path) -> np.ndarray | None:
    """The 4x4 float64 ``axisAlignment`` matrix of a ScanNet ``<scene>.txt``, or None if it has none."""
    path = Path(path)
    text = read_text(path, errors="replace")
    for line in text.splitlines():
        key, sep, value = line.partition("=")
        if key.strip() != "axisAlignment":
            continue
        if not sep:
            raise input_error(path, "axisAlignment line has no '='")
        try:
            values = [float(v) for v in value.split()]
        except ValueError:
            raise input_error(path, "axisAlignment holds a value that is not a number") from None
        if len(values) != 16:
            raise input_error(path, f"axisAlignment must hold 16 numbers, found {len(values)}")
        matrix = np.array(values, dtype=np.float64).reshape(4, 4)
        if not np.isfinite(matrix).all():
            raise input_error(path, "axisAlignment holds NaN or infinite values")
        if not np.allclose(matrix[3], [0.0, 0.0, 0.0, 1.0], atol=1e-6):
            raise input_error(path, f"axisAlignment last row must be 0 0 0 1, got {matrix[3].tolist()}")
        return matrix
    return None


def apply_axis_alignment(xyz: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """(N, 3) points mapped by the 4x4 ``matrix`` (raw -> aligned), float64."""
    xyz = np.asarray(xyz, dtype=np.float64)
    m = np.asarray(matrix, dtype=np.float64)
    return xyz @ m[:3, :3].T + m[:3, 3]


# ----------------------------------------------------------------- mesh sampling


def triangulate(faces: np.ndarray) -> np.ndarray:
    """(F, k) polygons with k >= 3 -> (F * (k - 2), 3) triangles (fan around the first vertex)."""
    faces = np.asarray(faces)
    k = faces.shape[1]
    if k == 3:
        return faces
    fans = [faces[:, [0, j, j + 1]] for j in range(1, k - 1)]
    return np.stack(fans, 1).reshape(-1, 3)


def sample_mesh_surface(
    vertices: np.ndarray, triangles: np.ndarray, density_per_m2: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted uniform points on triangles.

    Triangle ``t`` gets ``floor(density * area_t)`` points plus one more with
    probability equal to the fractional part, so the count of every triangle is
    within one of its expected value.  Returns ``(points (S, 3) float64,
    nearest (S,) int64)``: ``nearest`` is the index of the triangle vertex
    closest to each point.
    """
    v = np.asarray(vertices, dtype=np.float64)
    tri = np.asarray(triangles, dtype=np.int64)
    if density_per_m2 <= 0 or tri.shape[0] == 0:
        return np.zeros((0, 3)), np.zeros(0, np.int64)
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    expected = area * float(density_per_m2)
    total = float(expected.sum())
    if not np.isfinite(total) or total > MAX_SAMPLED_POINTS:
        raise ValueError(f"surface sampling would make {total:.3g} points; check the mesh units")
    base = np.floor(expected)
    counts = (base + (rng.random(tri.shape[0]) < expected - base)).astype(np.int64)
    which = np.repeat(np.arange(tri.shape[0]), counts)
    r1 = rng.random(which.size)
    r2 = rng.random(which.size)
    flip = r1 + r2 > 1.0  # fold the unit square onto the triangle: uniform barycentrics
    r1[flip], r2[flip] = 1.0 - r1[flip], 1.0 - r2[flip]
    a, b, c = a[which], b[which], c[which]
    points = a + r1[:, None] * (b - a) + r2[:, None] * (c - a)
    dist = np.stack([np.sum((points - q) ** 2, axis=1) for q in (a, b, c)], 1)
    corner = np.argmin(dist, axis=1)
    nearest = tri[which, corner]
    return points, nearest


# ----------------------------------------------------------------- annotations


def instances_from_aggregation(segs_path: Path, aggregation_path: Path, n_vertices: int) -> np.ndarray:
    """(n_vertices,) int64 instance id per vertex: ``objectId + 1`` of its segment's group, 0 = none."""
    seg_index = _seg_indices(segs_path, n_vertices)
    groups = _seg_groups(aggregation_path)
    seg_to_instance: dict[int, int] = {}
    for object_id, segments, _label in groups:
        for s in segments:
            seg_to_instance[s] = object_id + 1
    return _per_vertex(seg_index, seg_to_instance)


def _per_vertex(seg_index: np.ndarray, table: dict[int, int]) -> np.ndarray:
    uniq, inverse = np.unique(seg_index, return_inverse=True)
    values = np.array([table.get(int(s), 0) for s in uniq], dtype=np.int64)
    return values[inverse.ravel()]


def _seg_indices(path: Path, n_vertices: int) -> np.ndarray:
    data = read_json(path)
    if not isinstance(data, dict) or not isinstance(data.get("segIndices"), list):
        raise input_error(path, "no 'segIndices' list")
    try:
        seg = np.asarray(data["segIndices"], dtype=np.int64)
    except (ValueError, TypeError, OverflowError):
        raise input_error(path, "'segIndices' holds values that are not integers") from None
    if seg.ndim != 1 or seg.shape[0] != n_vertices:
        raise input_error(path, f"'segIndices' has {seg.size} entries for {n_vertices} mesh vertices")
    return seg


def _seg_groups(path: Path) -> list[tuple[int, list[int], str]]:
    data = read_json(path)
    if not isinstance(data, dict) or not isinstance(data.get("segGroups"), list):
        raise input_error(path, "no 'segGroups' list")
    out = []
    for i, group in enumerate(data["segGroups"]):
        if not isinstance(group, dict):
            raise input_error(path, f"segGroups[{i}] is not an object")
        object_id = group.get("objectId", group.get("id"))
        segments = group.get("segments")
        label = group.get("label", "")
        if not isinstance(object_id, int) or isinstance(object_id, bool) or object_id < 0:
            raise input_error(path, f"segGroups[{i}] has no valid 'objectId' or 'id'")
        if not isinstance(segments, list) or not all(
            isinstance(s, int) and not isinstance(s, bool) for s in segments
        ):
            raise input_error(path, f"segGroups[{i}] has no integer 'segments' list")
        if not isinstance(label, str):
            raise input_error(path, f"segGroups[{i}] 'label' is not a string")
        out.append((object_id, segments, label))
    return out


# ----------------------------------------------------------------- the adapter


class ScannetAdapter(Adapter):
    """Official ScanNet scan folders; see the module docstring for the tree."""

    name = "scannet"
    profile = "scannet"

    def __init__(
        self, surface_density_per_m2: float = SURFACE_DENSITY_PER_M2, label_table: str = LABEL_TABLE
    ):
        self.surface_density_per_m2 = float(surface_density_per_m2)
        """Points sampled per m^2 of mesh surface (0 = vertices only)."""
        self.label_table = label_table
        """Label table file name, looked up in the dataset root."""

    # -- layout

    def _scans(self, root: Path) -> Path:
        root = self.check_root(root)
        scans = root / "scans"
        return scans if scans.is_dir() else root

    def list_scenes(self, root: Path) -> list[str]:
        scans = self._scans(root)
        return sorted(
            d.name
            for d in scans.iterdir()
            if d.is_dir()
            and (
                (d / f"{d.name}_vh_clean_2.labels.ply").is_file()
                or (d / f"{d.name}_vh_clean_2.ply").is_file()
            )
        )

    def scene_dir(self, root: Path, scene_id: str) -> Path:
        return self._scans(root) / scene_id

    def _paths(self, root: Path, scene_id: str) -> dict[str, Path]:
        d = self.scene_dir(root, scene_id)
        return {
            "labels_ply": d / f"{scene_id}_vh_clean_2.labels.ply",
            "mesh_ply": d / f"{scene_id}_vh_clean_2.ply",
            "segs": d / f"{scene_id}_vh_clean_2.0.010000.segs.json",
            "aggregation": d / f"{scene_id}.aggregation.json",
            "meta": d / f"{scene_id}.txt",
            "table": Path(root) / self.label_table,
        }

    def scene_files(self, root: Path, scene_id: str) -> list[Path]:
        p = self._paths(root, scene_id)
        names = ["labels_ply"] if p["labels_ply"].is_file() else ["mesh_ply"]
        names += ["segs", "aggregation", "meta", "table"]  # the table may relabel ids above 40
        return [p[k] for k in names if p[k].is_file()]

    # -- loading

    def load(self, root: Path, scene_id: str, config: Config) -> LabelledPoints:
        p = self._paths(root, scene_id)
        if not self.scene_dir(root, scene_id).is_dir():
            raise input_error(self.scene_dir(root, scene_id), "scene folder not found")
        have_labels = p["labels_ply"].is_file()
        mesh_path = p["labels_ply"] if have_labels else p["mesh_ply"]
        if not mesh_path.is_file():
            raise input_error(p["labels_ply"], "missing labelled mesh (_vh_clean_2.labels.ply)")
        ply = read_ply(mesh_path)
        vertex = ply.get("vertex")
        if vertex is None or not all(k in vertex for k in ("x", "y", "z")):
            raise input_error(mesh_path, "PLY has no vertex element with x, y, z")
        xyz = check_xyz(mesh_path, np.stack([vertex["x"], vertex["y"], vertex["z"]], 1))
        n = xyz.shape[0]
        has_annotation = p["segs"].is_file() and p["aggregation"].is_file()

        if "label" in vertex:
            semantic = check_labels(mesh_path, vertex["label"], n, "vertex 'label'")
            if n and semantic.max() > NYU40_MAX_ID:
                semantic = self._scannet_ids_to_nyu40(p["table"], mesh_path, semantic)
        elif has_annotation:
            semantic = self._semantic_from_aggregation(p, n)
        else:
            raise input_error(
                mesh_path, "no vertex 'label' property, and no segs + aggregation files to label it from"
            )

        instance = np.zeros(n, np.int64)
        if has_annotation:
            instance = instances_from_aggregation(p["segs"], p["aggregation"], n)

        rgb = None
        if all(k in vertex for k in ("red", "green", "blue")):
            rgb = check_rgb(mesh_path, np.stack([vertex["red"], vertex["green"], vertex["blue"]], 1))

        if p["meta"].is_file():
            matrix = read_axis_alignment(p["meta"])
            if matrix is not None:
                xyz = apply_axis_alignment(xyz, matrix)

        triangles = self._triangles(mesh_path, ply, n)
        try:
            samples, nearest = sample_mesh_surface(
                xyz, triangles, self.surface_density_per_m2, scene_rng(config.seed, scene_id)
            )
        except ValueError as err:
            raise input_error(mesh_path, str(err)) from None
        xyz = np.concatenate([xyz, samples])
        semantic = np.concatenate([semantic, semantic[nearest]])
        instance = np.concatenate([instance, instance[nearest]])
        if rgb is not None:
            rgb = np.concatenate([rgb, rgb[nearest]])
        return LabelledPoints(
            xyz=xyz.astype(np.float32),
            semantic=semantic.astype(np.uint16),
            instance=instance.astype(np.uint32),
            scene_id=scene_id,
            source=self.name,
            rgb=rgb,
        )

    @staticmethod
    def _triangles(path: Path, ply: dict[str, dict[str, np.ndarray]], n: int) -> np.ndarray:
        face = ply.get("face", {})
        idx = face.get("vertex_indices", face.get("vertex_index"))
        if idx is None or idx.shape[0] == 0:
            return np.zeros((0, 3), np.int64)
        if idx.dtype.kind not in "iu" or idx.shape[1] < 3:
            raise input_error(
                path, f"face vertex indices must be integer polygons, got {idx.dtype} x {idx.shape[1]}"
            )
        idx = idx.astype(np.int64)
        if idx.min() < 0 or idx.max() >= n:
            raise input_error(path, f"face vertex index out of range 0..{n - 1}")
        return triangulate(idx)

    def _scannet_ids_to_nyu40(self, table_path: Path, mesh_path: Path, labels: np.ndarray) -> np.ndarray:
        if not table_path.is_file():
            raise input_error(
                mesh_path,
                f"vertex labels up to {labels.max()} are not NYU40 ids and there is no {self.label_table} "
                "in the dataset root to map them",
            )
        table = read_scannet_label_map(table_path).id_to_nyu40
        uniq, inverse = np.unique(labels, return_inverse=True)
        # Ids above 40 mean the file holds ScanNet label ids, so every id is one (2 = chair, not floor):
        # map them all, keeping only 0 = unlabelled.
        missing = [int(u) for u in uniq if u != 0 and int(u) not in table]
        if missing:
            raise input_error(mesh_path, f"ScanNet label id {missing[0]} is not in {table_path.name}")
        mapped = np.array([0 if u == 0 else table[int(u)] for u in uniq], dtype=np.int64)
        return mapped[inverse.ravel()]

    def _semantic_from_aggregation(self, p: dict[str, Path], n: int) -> np.ndarray:
        if not p["table"].is_file():
            raise input_error(p["table"], "missing label table (needed to label a mesh without .labels.ply)")
        table = read_scannet_label_map(p["table"]).raw_to_nyu40
        seg_index = _seg_indices(p["segs"], n)
        seg_to_label: dict[int, int] = {}
        for _object_id, segments, label in _seg_groups(p["aggregation"]):
            if label not in table:
                raise input_error(
                    p["aggregation"], f"unknown label name '{label}' (not in {p['table'].name})"
                )
            for s in segments:
                seg_to_label[s] = table[label]
        return _per_vertex(seg_index, seg_to_label)


ADAPTER = ScannetAdapter()
"""The registered ``scannet`` adapter with default options."""
