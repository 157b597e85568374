"""Exact free projection regions of every wall face, at 1 cm, from a scene description.

A cell of a wall face is free when it is real wall (not inside a door, window
or doorway, and not covered by a wall-mounted picture, poster, whiteboard, TV,
mirror, curtain, shelf, wall cabinet, door frame, sill or radiator), was
scanned (not in an ``unscanned_wall`` stretch or above a ``wall_cut``: the
map has no wall there to project on) and no object lies within
``clearance_m`` in front of it,
measured along the face's inward normal.  Objects are vertical prisms (boxes
turned about +z), so the part of an object inside the slab ``0 <= d <=
clearance`` in front of the face projects onto the face as the rectangle
``[u_min, u_max] x [z_min, z_max]`` of the clipped footprint: the masks are
exact at cell centres.  Occlusion from a particular pose is not considered.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..io.ground_truth import SCHEMA, VERSION, read_ground_truth_document, save_ground_truth
from .paint import Finish, suitable_mask
from .scene import SceneDescription, SceneObject, WallFace

GT_SCHEMA = f"{SCHEMA}/{VERSION}"
RESOLUTION_M = 0.01
CLEARANCE_M = 0.6


@dataclass(frozen=True)
class WallTruth:
    """The free-region mask of one wall face."""

    face: WallFace
    mask: np.ndarray
    """(n_v, n_u) bool: cell [iv, iu] covers u in [iu, iu+1)*res, z in z_min + [iv, iv+1)*res; True = free."""
    blocked: tuple[tuple[str, float, float, float, float], ...]
    """(reason, u0, u1, z0, z1) rectangles that were removed, metres."""

    @property
    def free_area_m2(self) -> float:
        return float(self.mask.sum()) * RESOLUTION_M**2


def _clip_halfplane(poly: np.ndarray, axis: int, bound: float, keep_below: bool) -> np.ndarray:
    """Sutherland-Hodgman clip of a convex polygon (k, 2) to x[axis] <= bound (or >= bound)."""
    if len(poly) == 0:
        return poly
    sign = 1.0 if keep_below else -1.0
    inside = sign * (poly[:, axis] - bound) <= 0
    out = []
    k = len(poly)
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        ia, ib = inside[i], inside[(i + 1) % k]
        if ia:
            out.append(a)
        if ia != ib:
            t = (bound - a[axis]) / (b[axis] - a[axis])
            out.append(a + t * (b - a))
    return np.asarray(out).reshape(-1, 2)


def _cell_range(lo: float, hi: float, n: int) -> tuple[int, int]:
    """Cells whose centre (i + 0.5) * res lies in [lo, hi)."""
    i0 = int(np.ceil(lo / RESOLUTION_M - 0.5 - 1e-9))
    i1 = int(np.ceil(hi / RESOLUTION_M - 0.5 - 1e-9))
    return max(0, i0), min(n, i1)


_NEAR_MARGIN_M = 1e-6
"""Slack of :func:`_near_face`'s test, far above the rounding of a footprint's corners."""


def _near_face(
    objects: tuple[SceneObject, ...],
    p0: np.ndarray,
    d: np.ndarray,
    n: np.ndarray,
    length: float,
    depth: float,
) -> list[SceneObject]:
    """The objects whose footprint may reach the stretch ``[0, length]`` along ``d`` and ``[0, depth]`` along
    ``n`` from ``p0``: the others' footprints, inside the circle of their half diagonal about their centre,
    clip to nothing in :func:`wall_truth` (or lie wholly before or past the face), so leaving them out
    changes no mask.  In the objects' order."""
    if not objects:
        return []
    centre = np.array([o.center[:2] for o in objects], dtype=np.float64) - p0
    size = np.array([o.size[:2] for o in objects], dtype=np.float64)
    r = 0.5 * np.hypot(size[:, 0], size[:, 1]) + _NEAR_MARGIN_M
    s = centre[:, 0] * n[0] + centre[:, 1] * n[1]
    u = centre[:, 0] * d[0] + centre[:, 1] * d[1]
    near = (s + r >= 0.0) & (s - r <= depth) & (u + r >= 0.0) & (u - r <= length)
    return [objects[i] for i in np.flatnonzero(near)]


def wall_truth(scene: SceneDescription, face: WallFace, clearance_m: float = CLEARANCE_M) -> WallTruth:
    """Free-region mask of one wall face."""
    length = face.length_m
    height = face.z_max_m - face.z_min_m
    n_u = int(round(length / RESOLUTION_M))
    n_v = int(round(height / RESOLUTION_M))
    mask = np.ones((n_v, n_u), dtype=bool)
    blocked: list[tuple[str, float, float, float, float]] = []
    for op, u0, u1 in scene.openings_on(face):
        blocked.append((op.kind, u0, u1, op.z0_m, op.z1_m))
    for x in scene.defects_on(face):
        blocked.append((x.kind, max(0.0, x.u0_m), min(length, x.u1_m), x.z0_m, x.z1_m))
    p0 = np.asarray(face.p0, dtype=np.float64)
    d, n = face.direction, face.normal
    for obj in _near_face(scene.objects, p0, d, n, length, clearance_m):
        z0, z1 = obj.z_range
        if z1 <= face.z_min_m or z0 >= face.z_max_m:
            continue
        rel = obj.footprint() - p0
        ud = np.stack([rel @ d, rel @ n], 1)
        ud = _clip_halfplane(ud, 1, 0.0, keep_below=False)
        ud = _clip_halfplane(ud, 1, clearance_m, keep_below=True)
        if len(ud) < 3:
            continue
        u0, u1 = float(ud[:, 0].min()), float(ud[:, 0].max())
        if u1 <= 0.0 or u0 >= length or u1 - u0 < 1e-9:
            continue
        blocked.append((obj.name, max(0.0, u0), min(length, u1), z0, z1))
    for _, u0, u1, z0, z1 in blocked:
        iu0, iu1 = _cell_range(u0, u1, n_u)
        iv0, iv1 = _cell_range(z0 - face.z_min_m, z1 - face.z_min_m, n_v)
        if iu1 > iu0 and iv1 > iv0:
            mask[iv0:iv1, iu0:iu1] = False
    return WallTruth(face=face, mask=mask, blocked=tuple(blocked))


OBJECT_SURFACE_KINDS: dict[int, str] = {8: "door", 3: "cabinet", 17: "dresser", 24: "refrigerator"}
"""NYU40 id -> surface kind (``walls.surface_classes``) of the objects whose flat fronts the ground truth
lists with ``synth.object_surfaces``: closed door leaves and box furniture (wardrobes, cabinets,
sideboards, dressers, refrigerators).  Open shelves and bookshelves have no flat front."""


def object_faces(scene: SceneDescription) -> list[tuple[SceneObject, str, WallFace]]:
    """The flat fronts of closed doors and box furniture, as faces (normal out of the object).

    An object against a wall shows the side facing away from it; a door leaf and a free-standing box show
    both sides across their depth.  Face ids count up from the walls' last id.
    """
    out: list[tuple[SceneObject, str, WallFace]] = []
    next_id = max((f.id for f in scene.faces), default=-1) + 1
    by_id = {f.id: f for f in scene.faces}
    for obj in scene.objects:
        kind = OBJECT_SURFACE_KINDS.get(obj.nyu40)
        if kind is None or obj.shape not in ("box", "door_leaf") or obj.name == "door (open)":
            continue
        c, s = math.cos(obj.yaw_rad), math.sin(obj.yaw_rad)
        ax, ay = np.array([c, s]), np.array([-s, c])
        half = (0.5 * obj.size[0], 0.5 * obj.size[1])
        wall = by_id.get(obj.wall_face) if obj.shape == "box" else None
        if wall is not None:  # the side facing the room
            n = wall.normal
            if abs(float(ax @ n)) > abs(float(ay @ n)):
                sides = [(float(np.sign(ax @ n)) * ax, half[0], half[1])]
            else:
                sides = [(float(np.sign(ay @ n)) * ay, half[1], half[0])]
        else:
            sides = [(ay, half[1], half[0]), (-ay, half[1], half[0])]
        z0, z1 = obj.z_range
        for m, depth, width in sides:
            centre = np.asarray(obj.center[:2], dtype=np.float64) + depth * m
            d = np.array([m[1], -m[0]])  # the face normal (left of p0 -> p1) is m
            p0, p1 = centre - width * d, centre + width * d
            face = WallFace(next_id, obj.room, (float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])),
                            2.0 * depth, float(z0), float(z1), obj.instance)  # fmt: skip
            out.append((obj, kind, face))
            next_id += 1
    return out


def object_truth(
    scene: SceneDescription, clearance_m: float = CLEARANCE_M
) -> list[tuple[SceneObject, str, WallTruth]]:
    """Free-region masks of the fronts of :func:`object_faces`, by the walls' rule (objects within
    ``clearance_m`` in front of a front block it; the object itself does not)."""
    out = []
    for obj, kind, face in object_faces(scene):
        others = dataclasses.replace(
            scene, objects=tuple(o for o in scene.objects if o.instance != obj.instance)
        )
        out.append((obj, kind, wall_truth(others, face, clearance_m)))
    return out


def scene_truth(scene: SceneDescription, clearance_m: float = CLEARANCE_M) -> list[WallTruth]:
    """Masks of every wall face of the scene, in face order."""
    return [wall_truth(scene, f, clearance_m) for f in scene.faces]


def truth_document(
    scene: SceneDescription,
    truths: list[WallTruth],
    clearance_m: float = CLEARANCE_M,
    finishes: dict[int, Finish] | None = None,
    objects: list[tuple[SceneObject, str, WallTruth]] | None = None,
) -> tuple[dict[str, Any], dict]:
    """``ground_truth.json`` content and the mask arrays (docs/artifacts.md, ground_truth).

    With ``finishes`` (painted walls, ``synth.paint_walls``) each wall also records its finish
    (``appearance``) and a second mask ``appearance_<mask key>``: True where the finish is suitable
    (:func:`projscore.synth.paint.suitable_mask`); the free-wall masks are unchanged.  With ``objects``
    (``synth.object_surfaces``: :func:`object_truth`) the document also lists ``surfaces``, the fronts of
    closed doors and box furniture with their free masks ``surface_<id>``.
    """
    walls = []
    masks: dict[str, np.ndarray] = {}
    for t in truths:
        f = t.face
        key = f"wall_{f.id:03d}"
        masks[key] = t.mask
        walls.append(
            {
                "id": f.id,
                "room": f.room,
                "instance": f.instance,
                "p0": [float(v) for v in f.p0],
                "p1": [float(v) for v in f.p1],
                "normal": [float(v) for v in f.normal],
                "z_min_m": float(f.z_min_m),
                "z_max_m": float(f.z_max_m),
                "length_m": f.length_m,
                "mask_key": key,
                "free_area_m2": t.free_area_m2,
                "blocked": [
                    {"reason": r, "u0_m": u0, "u1_m": u1, "z0_m": z0, "z1_m": z1}
                    for r, u0, u1, z0, z1 in t.blocked
                ],
            }
        )
        if finishes is not None:
            finish = finishes[f.id]
            masks[f"appearance_{key}"] = suitable_mask(f, finish, t.mask.shape, RESOLUTION_M)
            walls[-1]["appearance"] = {**finish.summary(), "mask_key": f"appearance_{key}"}
    surfaces = []
    for obj, kind, t in objects or ():
        f = t.face
        key = f"surface_{f.id:03d}"
        masks[key] = t.mask
        surfaces.append(
            {
                "id": f.id, "kind": kind, "object_instance": obj.instance, "name": obj.name, "room": f.room,
                "p0": [float(v) for v in f.p0], "p1": [float(v) for v in f.p1],
                "normal": [float(v) for v in f.normal], "z_min_m": float(f.z_min_m), "z_max_m": float(f.z_max_m),
                "length_m": f.length_m, "mask_key": key, "free_area_m2": t.free_area_m2,
                "blocked": [
                    {"reason": r, "u0_m": u0, "u1_m": u1, "z0_m": z0, "z1_m": z1} for r, u0, u1, z0, z1 in t.blocked
                ],
            }
        )  # fmt: skip
    doc = {
        "schema": GT_SCHEMA,
        "scene_id": scene.scene_id,
        "profile": scene.profile,
        "floor_z_m": 0.0,
        "resolution_m": RESOLUTION_M,
        "clearance_m": clearance_m,
        "walls": walls,
        # What the scan misses: wall stretches and cuts (also blocked in the wall masks above) and floor holes.
        "scan_defects": [
            {"kind": x.kind, "face": x.face, "u0_m": x.u0_m, "u1_m": x.u1_m, "z0_m": x.z0_m, "z1_m": x.z1_m}
            if x.kind != "floor_hole"
            else {"kind": x.kind, "center_xy": [float(v) for v in x.center_xy], "radius_m": x.radius_m}
            for x in scene.defects
        ],
    }
    if objects is not None:
        doc["surfaces"] = surfaces
    return doc, masks


def write_ground_truth(
    scene: SceneDescription,
    scene_dir: Path,
    clearance_m: float = CLEARANCE_M,
    finishes: dict[int, Finish] | None = None,
    object_surfaces: bool = False,
) -> None:
    """Write ``ground_truth.json`` and ``ground_truth_masks.npz`` into ``scene_dir`` (``finishes``,
    ``object_surfaces``: see :func:`truth_document`)."""
    objects = object_truth(scene, clearance_m) if object_surfaces else None
    doc, masks = truth_document(scene, scene_truth(scene, clearance_m), clearance_m, finishes, objects)
    save_ground_truth(scene_dir, doc, masks)


def read_ground_truth(scene_dir: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """``ground_truth.json`` and its masks from a scene folder (:func:`projscore.io.ground_truth.read_ground_truth_document`)."""
    return read_ground_truth_document(scene_dir)


def wall_map_agreement(
    doc: dict[str, Any],
    masks: dict[str, np.ndarray],
    cell_mean: np.ndarray,
    cell_semantic: np.ndarray,
    voxel_size_m: float,
    wall_label: int = 1,
    sample_step_m: float = 0.1,
) -> dict[str, float]:
    """How well wall-labelled map cells match the ground-truth wall planes.

    * ``rms_m``: RMS distance of wall cells' means to the plane of the nearest GT
      wall face (cells within ``2 * voxel`` of some face rectangle, away from
      door and window reveals);
    * ``near_fraction``: fraction of wall cells that lie that close to a face;
    * ``free_coverage``: fraction of the GT free area (sampled every
      ``sample_step_m``) with a wall cell mean within one voxel;
    * ``walls_seen``: fraction of GT faces longer than 0.5 m with a wall cell in front of them.
    """
    from scipy.spatial import cKDTree

    pts = np.asarray(cell_mean, dtype=np.float64)[np.asarray(cell_semantic) == wall_label]
    res = float(doc["resolution_m"])
    best = np.full(len(pts), np.inf)
    samples = []
    seen, long_faces = 0, 0
    for w in doc["walls"]:
        p0, p1, n = (np.asarray(w[k], dtype=np.float64) for k in ("p0", "p1", "normal"))
        length = float(np.linalg.norm(p1 - p0))
        d = (p1 - p0) / length
        rel = pts[:, :2] - p0
        u, dist = rel @ d, rel @ n
        inside = (u >= 0) & (u <= length) & (pts[:, 2] >= w["z_min_m"]) & (pts[:, 2] <= w["z_max_m"])
        # The reveals of doors and windows are wall too, but perpendicular to the face: leave them out.
        for b in w.get("blocked", []):
            if b["reason"] in ("door", "doorway", "window"):
                m = voxel_size_m
                inside &= ~(
                    (u > b["u0_m"] - m)
                    & (u < b["u1_m"] + m)
                    & (pts[:, 2] > b["z0_m"] - m)
                    & (pts[:, 2] < b["z1_m"] + m)
                )
        close = inside & (np.abs(dist) < np.abs(best))
        best[close] = dist[close]
        if length > 0.5:
            long_faces += 1
            seen += bool((inside & (np.abs(dist) < 2 * voxel_size_m)).any())
        mask = masks[w["mask_key"]]
        step = max(1, int(round(sample_step_m / res)))
        iv, iu = np.nonzero(mask[step // 2 :: step, step // 2 :: step])
        uu = (iu * step + step // 2 + 0.5) * res
        zz = w["z_min_m"] + (iv * step + step // 2 + 0.5) * res
        xy = p0 + uu[:, None] * d
        samples.append(np.column_stack([xy, zz]))
    near = np.abs(best) < 2 * voxel_size_m
    sample = np.concatenate(samples) if samples else np.zeros((0, 3))
    if len(pts) and len(sample):
        dist_s = cKDTree(pts).query(sample)[0]
        coverage = float(np.mean(dist_s < voxel_size_m))
    else:
        coverage = 0.0
    return {
        "wall_cells": int(len(pts)),
        "rms_m": float(np.sqrt(np.mean(best[near] ** 2))) if near.any() else float("nan"),
        "near_fraction": float(near.mean()) if len(pts) else 0.0,
        "free_coverage": coverage,
        "walls_seen": seen / long_faces if long_faces else 0.0,
    }
