"""Write a synthetic scene in the native layout of each profile, with its ground truth.

* ``scannet``: the official ScanNet v2 files of one scan, in a rotated and
  shifted *raw* frame that ``<scene>.txt``'s ``axisAlignment`` maps back::

      root/sceneXXXX_00/
          sceneXXXX_00_vh_clean_2.labels.ply          binary; vertex x y z (float) red green blue alpha
                                                      (uchar) label (ushort, NYU40); face vertex_indices
          sceneXXXX_00_vh_clean_2.0.010000.segs.json  {"sceneId", "segIndices": [segment per vertex]}
          sceneXXXX_00.aggregation.json               {"sceneId", "segGroups": [{"id", "objectId", "segments", "label"}]}
          sceneXXXX_00.txt                            axisAlignment = 16 floats (row-major raw -> aligned)

  The mesh is tessellated, then scanned imperfectly: the description's scan
  defects (unscanned wall stretches, walls cut off below the ceiling, floor
  holes), the wall behind furniture, a sparse or missing ceiling, hidden surfaces removed, depth noise
  along the rays of a virtual scanner growing with distance, and a few per cent
  of wrong labels at object borders.
* ``morphia``: a labelled point cloud sampled from the surfaces with RGB-D-like
  noise, ``root/<scene>/<scene>.ply`` (x y z float, label int in the scan's own
  ids, instance int, red green blue uchar) and ``root/<scene>/label_map.tsv``.
* ``hypersim``: rendered along camera trajectories by
  :mod:`.hypersim_writer` into ``root/ai_VVV_NNN``.

Every scene folder also gets ``synthetic_scene.json`` (the description) and
``ground_truth.json`` + ``ground_truth_masks.npz`` in the aligned metric frame.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..config import SynthConfig
from ..io import write_json_atomic, write_text_atomic
from ..io.ply import write_ply
from ..types import NYU40_CEILING, NYU40_FLOOR, NYU40_NAMES, NYU40_WALL
from .generator import point_in_polygon
from .ground_truth import write_ground_truth
from .mesh import SceneMesh, build_mesh
from .paint import paint_points, scene_finishes
from .profiles import REALISM
from .scene import SceneDescription

SCENE_FILE = "synthetic_scene.json"

# Colour of each NYU40 class (RGB), for the colour channels of the scans.
_PALETTE = {
    0: (0, 0, 0), 1: (200, 196, 186), 2: (140, 110, 80), 3: (150, 100, 60), 4: (90, 110, 160),
    5: (170, 80, 60), 6: (80, 120, 90), 7: (160, 120, 70), 8: (120, 80, 50), 9: (160, 200, 230),
    10: (110, 70, 40), 11: (220, 60, 60), 12: (190, 190, 190), 14: (140, 100, 70), 15: (120, 90, 60),
    16: (200, 180, 120), 17: (170, 130, 90), 19: (210, 230, 240), 22: (235, 235, 235), 24: (230, 230, 230),
    25: (30, 30, 30), 29: (180, 150, 110), 30: (245, 245, 245), 32: (150, 110, 80), 35: (240, 220, 150),
    37: (90, 60, 90), 40: (60, 140, 60),
}  # fmt: skip


def _scan_colours(
    scene: SceneDescription, cfg: SynthConfig, xyz: np.ndarray, sem: np.ndarray, ins: np.ndarray
) -> np.ndarray:
    """(n, 3) uint8 scan colours: the class colours, with the wall finishes painted on (``synth.paint_walls``)."""
    rgb = class_colours(sem, ins)
    if cfg.paint_walls:
        rgb = paint_points(scene, scene_finishes(scene), xyz, ins, rgb)
    return rgb


def class_colours(semantic: np.ndarray, instance: np.ndarray) -> np.ndarray:
    """(n, 3) uint8 colour per element: the class colour shaded per instance (deterministic)."""
    base = np.array([_PALETTE.get(int(s), (128, 128, 128)) for s in range(41)], dtype=np.float64)
    col = base[np.clip(semantic, 0, 40)]
    shade = 0.85 + 0.3 * ((instance.astype(np.int64) * 2654435761) % 1000) / 1000.0
    return np.clip(col * shade[:, None], 0, 255).astype(np.uint8)


# ------------------------------------------------------------------ scan defects


def _inside_objects(
    scene: SceneDescription, xyz: np.ndarray, instance: np.ndarray, grow_m: float
) -> np.ndarray:
    """(n,) bool: points inside the box of an object they do not belong to (hidden surfaces)."""
    hidden = np.zeros(len(xyz), dtype=bool)
    for o in scene.objects:
        if o.shape == "pane" or o.name == "door (open)":  # a pane hides nothing; an open leaf stands free
            continue
        c, s = math.cos(o.yaw_rad), math.sin(o.yaw_rad)
        rel = xyz - np.asarray(o.center)
        lx = rel[:, 0] * c + rel[:, 1] * s
        ly = -rel[:, 0] * s + rel[:, 1] * c
        inside = (
            (np.abs(lx) <= o.size[0] / 2 + grow_m)
            & (np.abs(ly) <= o.size[1] / 2 + grow_m)
            & (np.abs(rel[:, 2]) <= o.size[2] / 2 + grow_m)
        )
        hidden |= inside & (instance != o.instance)
    return hidden


def _scan_defects(
    scene: SceneDescription,
    rng: np.random.Generator,
    xyz: np.ndarray,
    semantic: np.ndarray,
    instance: np.ndarray,
    ceiling_keep_p: float,
) -> tuple[np.ndarray, dict[str, float]]:
    """(n,) bool keep mask of elements at ``xyz`` (points or face centroids) after scan defects.

    The unscanned wall stretches, the walls cut below the ceiling and the floor holes are the
    description's own (:attr:`SceneDescription.defects`, also in the ground truth); the ceiling is
    kept in random patches with probability ``ceiling_keep_p``.
    """
    n = len(xyz)
    keep = np.ones(n, dtype=bool)
    facts: dict[str, float] = {}
    face_of = {f.id: f for f in scene.faces}
    is_wall = semantic == NYU40_WALL
    wall_gone = np.zeros(n, dtype=bool)
    for x in scene.defects:
        if x.kind == "floor_hole":
            continue
        f = face_of[x.face]
        rel = xyz[:, :2] - np.asarray(f.p0)
        u, d = rel @ f.direction, rel @ f.normal
        # Wall within 5 cm of the face's plane: the face and the first 5 cm of its reveals.
        wall_gone |= (
            is_wall
            & (np.abs(d) < 0.05)
            & (u > x.u0_m)
            & (u < x.u1_m)
            & (xyz[:, 2] > x.z0_m)
            & (xyz[:, 2] < x.z1_m)
        )
    floor_gone = np.zeros(n, dtype=bool)
    floor = semantic == NYU40_FLOOR
    for x in scene.defects:
        if x.kind == "floor_hole":
            floor_gone |= floor & (np.hypot(*(xyz[:, :2] - np.asarray(x.center_xy)).T) < x.radius_m)
    keep &= ~wall_gone & ~floor_gone
    facts["unscanned_wall_fraction"] = float(wall_gone[is_wall].mean()) if is_wall.any() else 0.0
    facts["floor_hole_fraction"] = float(floor_gone[floor].mean()) if floor.any() else 0.0
    # Sparse or missing ceiling.
    ceil = semantic == NYU40_CEILING
    if rng.random() > ceiling_keep_p:
        keep &= ~ceil
    else:
        tree = cKDTree(xyz)
        patch = np.zeros(n, dtype=bool)
        cidx = np.flatnonzero(ceil)
        for _ in range(int(rng.integers(2, 5))):
            if cidx.size == 0:
                break
            c = xyz[cidx[int(rng.integers(cidx.size))]]
            patch[tree.query_ball_point(c, float(rng.uniform(0.6, 1.4)))] = True
        keep &= ~ceil | patch
    facts["ceiling_kept_fraction"] = float(keep[ceil].mean()) if ceil.any() else 0.0
    return keep, facts


def _scanned(
    scene: SceneDescription,
    rng: np.random.Generator,
    xyz: np.ndarray,
    sem: np.ndarray,
    ins: np.ndarray,
    profile: str,
    defects: bool,
    hidden_key: str,
) -> tuple[np.ndarray, dict[str, Any]]:
    """Which surface samples (face centroids or points) a scan of ``profile`` holds, and its facts.

    Samples inside objects are never seen; with ``defects`` the profile's scan defects
    (:func:`_scan_defects`) and the wall behind furniture (:func:`_behind_furniture`) are removed too.
    """
    keep = ~_inside_objects(scene, xyz, ins, 0.008)
    facts: dict[str, Any] = {hidden_key: float(1 - keep.mean())}
    if defects:
        real = REALISM[profile]
        k2, more = _scan_defects(scene, rng, xyz, sem, ins, ceiling_keep_p=real.ceiling_kept_p)
        keep &= k2 & ~_behind_furniture(scene, xyz, sem, real.occluded_wall_gap_m)
        facts.update(more)
    return keep, facts


def _reveal_edges_gone(
    scene: SceneDescription, v: np.ndarray, f: np.ndarray, semantic: np.ndarray
) -> np.ndarray:
    """(F,) bool: reveal triangles (jambs, lintels, sills) with a vertex on a scan defect's stretch of a face.

    A jamb's triangle whose centroid lies deeper in the slab than the first 5 cm that a defect removes
    still has its front vertices on the face's plane; a mesh scan exports vertices, so those would be
    wall points where the defect says the scan saw none.
    """
    gone = np.zeros(len(f), dtype=bool)
    face_of = {w.id: w for w in scene.faces}
    is_wall = semantic == NYU40_WALL
    centroid = v[f].mean(1)
    for x in scene.defects:
        if x.kind == "floor_hole":
            continue
        w = face_of[x.face]
        p0, d, n = np.asarray(w.p0), w.direction, w.normal
        dc = (centroid[:, :2] - p0) @ n
        reveal = is_wall & (np.abs(dc) > 0.005) & (dc > -w.thickness_m - 0.005) & (dc < 0.05)
        if not reveal.any():
            continue
        rel = v[:, :2] - p0
        u, dv = rel @ d, rel @ n
        on = (np.abs(dv) < 0.05) & (u > x.u0_m) & (u < x.u1_m) & (v[:, 2] > x.z0_m) & (v[:, 2] < x.z1_m)
        gone |= reveal & on[f].any(1)
    return gone


def _behind_furniture(
    scene: SceneDescription, xyz: np.ndarray, semantic: np.ndarray, gap_m: float
) -> np.ndarray:
    """(n,) bool: wall elements a scanner cannot see, behind floor-standing furniture within ``gap_m``."""
    hidden = np.zeros(len(xyz), dtype=bool)
    if gap_m <= 0:
        return hidden
    is_wall = semantic == NYU40_WALL
    for o in scene.objects:
        if o.wall_face < 0 or o.z_range[0] > 0.05 or o.shape in ("pane", "door_leaf"):
            continue
        c, s = math.cos(o.yaw_rad), math.sin(o.yaw_rad)
        rel = xyz - np.asarray(o.center)
        lx = rel[:, 0] * c + rel[:, 1] * s
        ly = -rel[:, 0] * s + rel[:, 1] * c
        hidden |= (
            is_wall
            & (np.abs(lx) < o.size[0] / 2 - 0.05)
            & (ly < -o.size[1] / 2 + 0.01)
            & (ly > -o.size[1] / 2 - gap_m)
            & (xyz[:, 2] < o.z_range[1] - 0.05)
        )
    return hidden


def _scanner_positions(scene: SceneDescription, height_m: float) -> np.ndarray:
    """(rooms, 3) one virtual scanner per room: the room's vertex centroid at ``height_m``."""
    out = []
    for r in scene.rooms:
        p = np.asarray(r.polygon)
        c = p.mean(0)
        if not point_in_polygon(c[None], p)[0]:
            c = p[0] + 0.5 * (p[len(p) // 2] - p[0])
        out.append([c[0], c[1], height_m])
    return np.asarray(out)


def _smooth_field(rng: np.random.Generator, xyz: np.ndarray, wavelength_m: float = 1.5) -> np.ndarray:
    """(n,) a smooth, unit-variance random field (sum of six random plane waves)."""
    k = rng.normal(size=(6, 3))
    k *= (2 * math.pi / wavelength_m) / np.linalg.norm(k, axis=1, keepdims=True)
    phase = rng.uniform(0, 2 * math.pi, 6)
    return np.sin(xyz @ k.T + phase).sum(1) / math.sqrt(3.0)


def _radial_noise(
    rng: np.random.Generator, xyz: np.ndarray, scanners: np.ndarray, sigma_fn, scale: float
) -> tuple[np.ndarray, np.ndarray]:
    """Points displaced along the ray from their nearest scanner; returns (xyz, displacement_m)."""
    if scale <= 0:
        return xyz, np.zeros(len(xyz))
    nearest = cKDTree(scanners).query(xyz)[1]
    ray = xyz - scanners[nearest]
    r = np.linalg.norm(ray, axis=1)
    ray /= np.maximum(r, 1e-9)[:, None]
    sigma = sigma_fn(r) * scale
    disp = sigma * (0.8 * _smooth_field(rng, xyz) + 0.6 * rng.standard_normal(len(xyz)))
    return xyz + ray * disp[:, None], disp


def _border_label_errors(
    rng: np.random.Generator, xyz: np.ndarray, instance: np.ndarray, radius_m: float, max_fraction: float
) -> tuple[np.ndarray, np.ndarray]:
    """(flipped element indices, index of the neighbour whose labels they take) near instance borders."""
    tree = cKDTree(xyz)
    pairs = tree.query_pairs(radius_m, output_type="ndarray")
    if pairs.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    pairs = pairs[instance[pairs[:, 0]] != instance[pairs[:, 1]]]
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    first = np.ones(len(pairs), dtype=bool)
    first[1:] = pairs[1:, 0] != pairs[:-1, 0]
    pairs = pairs[first]
    n_flip = min(int(0.3 * len(pairs)), int(max_fraction * len(xyz)))
    pick = rng.choice(len(pairs), size=n_flip, replace=False) if n_flip else np.zeros(0, np.int64)
    pick = np.sort(pick)
    return pairs[pick, 0], pairs[pick, 1]


# ------------------------------------------------------------------ scannet


def _alignment(rng: np.random.Generator) -> np.ndarray:
    """A raw -> aligned 4x4: a rotation about z and a shift, as ScanNet's axisAlignment."""
    a = rng.uniform(0, 2 * math.pi)
    m = np.eye(4)
    m[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
    m[:3, 3] = [rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-0.2, 0.2)]
    return np.round(m, 9)


def write_scannet_scene(scene: SceneDescription, root: Path, cfg: SynthConfig) -> dict[str, Any]:
    """Write one ScanNet-layout scan of ``scene`` under ``root/<scene_id>``; return facts."""
    rng = np.random.default_rng(scene.seed + 1)
    sid = scene.scene_id
    out = Path(root) / sid
    sm = build_mesh(scene, cfg.scannet_max_edge_m)
    v = np.asarray(sm.mesh.vertices)
    f = np.asarray(sm.mesh.faces)
    sem, ins = sm.face_semantic, sm.face_instance
    centroid = v[f].mean(1)
    keep, facts = _scanned(
        scene, rng, centroid, sem, ins, "scannet", cfg.scan_defects, "hidden_face_fraction"
    )
    if cfg.scan_defects:
        keep &= ~_reveal_edges_gone(scene, v, f, sem)
    f, sem, ins = f[keep], sem[keep], ins[keep]
    used = np.unique(f)
    remap = np.full(len(v), -1, np.int64)
    remap[used] = np.arange(used.size)
    v, f = v[used], remap[f]
    # Vertices belong to one primitive each, so the labels of any face using them are theirs.
    v_sem = np.zeros(len(v), np.int64)
    v_ins = np.zeros(len(v), np.int64)
    v_sem[f.ravel()] = np.repeat(sem, 3)
    v_ins[f.ravel()] = np.repeat(ins, 3)
    scanner = _scanner_positions(scene, 1.4)
    v, disp = _radial_noise(
        rng, v, scanner, lambda r: cfg.scan_noise_base_m + cfg.scan_noise_per_m * r, cfg.scan_noise_scale
    )
    facts["noise_rms_m"] = float(np.sqrt(np.mean(disp**2))) if len(disp) else 0.0
    # Segments: per instance, chunks of about 0.4 m (an over-segmentation as ScanNet's).
    chunk = np.floor(v / 0.4).astype(np.int64)
    seg_key = np.stack([v_ins, chunk[:, 0], chunk[:, 1], chunk[:, 2]], 1)
    keys, seg = np.unique(seg_key, axis=0, return_inverse=True)
    seg = seg.ravel()
    seg_ins = keys[:, 0]
    if cfg.scan_defects:
        # A vertex near another object takes that object's segment (and so its instance) and label.
        flip, src = _border_label_errors(rng, v, v_ins, 0.05, cfg.label_error_fraction)
        v_sem[flip] = v_sem[src]
        seg[flip] = seg[src]
        facts["wrong_label_fraction"] = len(flip) / max(1, len(v))
    m = _alignment(rng)
    raw = (v - m[:3, 3]) @ m[:3, :3]  # inverse of aligned = R raw + t
    rgb = _scan_colours(scene, cfg, v, v_sem, v_ins)
    vert = {
        "x": raw[:, 0].astype(np.float32),
        "y": raw[:, 1].astype(np.float32),
        "z": raw[:, 2].astype(np.float32),
        "red": rgb[:, 0],
        "green": rgb[:, 1],
        "blue": rgb[:, 2],
        "alpha": np.full(len(v), 255, np.uint8),
        "label": v_sem.astype(np.uint16),
    }
    write_ply(out / f"{sid}_vh_clean_2.labels.ply", {"vertex": vert}, faces=f.astype(np.int32))
    segs = {"params": {"kThresh": "0.01", "segMinVerts": "20"}, "sceneId": sid, "segIndices": seg.tolist()}
    write_text_atomic(out / f"{sid}_vh_clean_2.0.010000.segs.json", json.dumps(segs, separators=(",", ":")))
    name_of = {o.instance: o.name for o in scene.objects}
    for face in scene.faces:
        name_of[face.instance] = "wall"
    for r in scene.rooms:
        name_of[r.floor_instance] = "floor"
        name_of[r.ceiling_instance] = "ceiling"
    groups = []
    for inst in sorted(set(seg_ins[np.unique(seg)].tolist()) - {0}):
        groups.append(
            {
                "id": inst - 1,
                "objectId": inst - 1,
                "segments": np.flatnonzero(
                    (seg_ins == inst) & np.isin(np.arange(len(seg_ins)), seg)
                ).tolist(),
                "label": name_of.get(inst, NYU40_NAMES.get(0)),
            }
        )
    agg = {
        "sceneId": f"scannet.{sid}",
        "appId": "projscore.synth.v1",
        "segGroups": groups,
        "segmentsFile": f"scannet.{sid}_vh_clean_2.0.010000.segs.json",
    }
    write_text_atomic(out / f"{sid}.aggregation.json", json.dumps(agg, separators=(",", ":")))
    kind = {"bedroom": "Bedroom / Hotel", "single_bedroom": "Bedroom / Hotel", "office": "Office"}
    txt = [
        "axisAlignment = " + " ".join(repr(float(x)) for x in m.ravel()),
        "colorHeight = 968",
        "colorWidth = 1296",
        "depthHeight = 480",
        "depthWidth = 640",
        f"sceneType = {kind.get(scene.rooms[0].kind, 'Living room / Lounge')}",
    ]
    write_text_atomic(out / f"{sid}.txt", "\n".join(txt) + "\n")
    facts.update({"vertices": int(len(v)), "faces": int(len(f))})
    _write_common(scene, out, cfg, painted=True)
    return facts


# ------------------------------------------------------------------ morphia

MORPHIA_LABELS: tuple[tuple[int, str, int], ...] = (
    (0, "unlabeled", 0), (1, "wall", 1), (2, "floor", 2), (3, "ceiling", 22), (4, "door", 8),
    (5, "window", 9), (6, "picture", 11), (7, "poster", 11), (8, "cabinet", 3), (9, "sideboard", 3),
    (10, "wardrobe", 3), (11, "dresser", 17), (12, "bed", 4), (13, "chair", 5), (14, "armchair", 5),
    (15, "sofa", 6), (16, "table", 7), (17, "coffee table", 7), (18, "desk", 14), (19, "bookshelf", 10),
    (20, "shelves", 15), (21, "curtain", 16), (22, "mirror", 19), (23, "television", 25),
    (24, "whiteboard", 30), (25, "night stand", 32), (26, "lamp", 35), (27, "plant", 40),
    (28, "counter", 12), (29, "refrigerator", 24), (30, "box", 29), (31, "bag", 37),
)  # fmt: skip
"""The scan's own label ids of the morphia profile: (id, name, NYU40 id)."""


def write_morphia_scene(scene: SceneDescription, root: Path, cfg: SynthConfig) -> dict[str, Any]:
    """Write one MORPHIA-layout labelled point cloud under ``root/<scene_id>``; return facts."""
    rng = np.random.default_rng(scene.seed + 2)
    sid = scene.scene_id
    out = Path(root) / sid
    sm = build_mesh(scene)
    tri = np.asarray(sm.mesh.vertices)[np.asarray(sm.mesh.faces)]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    n = int(round(area.sum() * cfg.morphia_points_per_m2))
    face = rng.choice(len(tri), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    t = tri[face]
    xyz = t[:, 0] + r1[:, None] * (t[:, 1] - t[:, 0]) + r2[:, None] * (t[:, 2] - t[:, 0])
    sem, ins = sm.face_semantic[face].astype(np.int64), sm.face_instance[face].astype(np.int64)
    keep, facts = _scanned(scene, rng, xyz, sem, ins, "morphia", cfg.scan_defects, "hidden_point_fraction")
    xyz, sem, ins = xyz[keep], sem[keep], ins[keep]
    fine = {o.instance: o.name.replace(" (open)", "") for o in scene.objects}
    label_of_name = {name: lid for lid, name, _ in MORPHIA_LABELS}
    nyu_default = {nyu: lid for lid, _, nyu in reversed(MORPHIA_LABELS)}
    inst_label = {}
    for o in scene.objects:
        inst_label[o.instance] = label_of_name.get(fine[o.instance], nyu_default.get(o.nyu40, 0))
    lab = np.array([inst_label.get(int(i), -1) for i in ins], dtype=np.int64)
    lab[lab < 0] = np.vectorize(lambda s: nyu_default.get(int(s), 0), otypes=[np.int64])(sem[lab < 0])
    scanners = _scanner_positions(scene, 1.2)
    xyz, disp = _radial_noise(
        rng,
        xyz,
        scanners,
        lambda r: np.minimum(0.05, cfg.scan_noise_base_m + 0.0025 * r**2),
        cfg.scan_noise_scale,
    )
    facts["noise_rms_m"] = float(np.sqrt(np.mean(disp**2))) if len(disp) else 0.0
    if cfg.scan_defects:
        flipped, src = _border_label_errors(rng, xyz, ins, 0.04, cfg.label_error_fraction)
        lab[flipped] = lab[src]
        ins[flipped] = ins[src]
        sem[flipped] = sem[src]
        facts["wrong_label_fraction"] = len(flipped) / max(1, len(xyz))
    rgb = _scan_colours(scene, cfg, xyz, sem, ins)
    vert = {
        "x": xyz[:, 0].astype(np.float32),
        "y": xyz[:, 1].astype(np.float32),
        "z": xyz[:, 2].astype(np.float32),
        "label": lab.astype(np.int32),
        "instance": ins.astype(np.int32),
        "red": rgb[:, 0],
        "green": rgb[:, 1],
        "blue": rgb[:, 2],
    }
    write_ply(out / f"{sid}.ply", {"vertex": vert})
    tsv = "id\tname\tnyu40\n" + "".join(f"{i}\t{name}\t{nyu}\n" for i, name, nyu in MORPHIA_LABELS)
    write_text_atomic(out / "label_map.tsv", tsv)
    facts["points"] = int(len(xyz))
    _write_common(scene, out, cfg, painted=True)
    return facts


# ------------------------------------------------------------------ hypersim


def camera_trajectories(
    scene: SceneDescription,
    rng: np.random.Generator,
    frames: int,
    height_m: float = 1.5,
    sweep_turns: float = 1.25,
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """One trajectory per room: positions in free space at ``height_m``, yaw sweeping ``sweep_turns`` turns."""
    positions, yaws = [], []
    res = 0.1
    for room in scene.rooms:
        poly = np.asarray(room.polygon)
        lo, hi = poly.min(0), poly.max(0)
        xs = np.arange(lo[0] + res / 2, hi[0], res)
        ys = np.arange(lo[1] + res / 2, hi[1], res)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel()], 1)
        ok = point_in_polygon(pts, poly)
        # Clearance from walls and from every object that reaches camera height.
        k = len(poly)
        for i in range(k):
            a, b = poly[i], poly[(i + 1) % k]
            ab = b - a
            t = np.clip(((pts - a) @ ab) / (ab @ ab), 0, 1)
            ok &= np.linalg.norm(pts - (a + t[:, None] * ab), axis=1) > 0.6
        for o in scene.objects:
            if o.z_range[0] > height_m + 0.3 or o.z_range[1] < height_m - 0.6:
                continue
            c, s = math.cos(o.yaw_rad), math.sin(o.yaw_rad)
            rel = pts - np.asarray(o.center[:2])
            lx, ly = rel[:, 0] * c + rel[:, 1] * s, -rel[:, 0] * s + rel[:, 1] * c
            ok &= ~((np.abs(lx) < o.size[0] / 2 + 0.4) & (np.abs(ly) < o.size[1] / 2 + 0.4))
        free = pts[ok]
        if len(free) == 0:
            continue
        # Waypoints by farthest-point sampling from a seeded start, visited in order.
        idx = [int(rng.integers(len(free)))]
        dist = np.linalg.norm(free - free[idx[0]], axis=1)
        # About one waypoint per 6 m^2 of free space (at least 4): large rooms need more viewpoints
        # for their floor to be seen past the furniture.
        n_way = int(np.clip(len(free) * res * res / 6.0, 4, 12))
        for _ in range(n_way - 1):
            idx.append(int(np.argmax(dist)))
            dist = np.minimum(dist, np.linalg.norm(free - free[idx[-1]], axis=1))
        way = free[idx]
        seg = np.linalg.norm(np.diff(way, axis=0), axis=1)
        s = np.linspace(0, seg.sum(), frames)
        cum = np.concatenate([[0], np.cumsum(seg)])
        xy = np.stack([np.interp(s, cum, way[:, 0]), np.interp(s, cum, way[:, 1])], 1)
        snap = cKDTree(free).query(xy)[1]
        xy = free[snap]  # stay in free space even where the straight path would not
        pos = np.column_stack([xy, np.full(frames, height_m)])
        yaw = rng.uniform(0, 2 * math.pi) + np.linspace(0, 2 * math.pi * sweep_turns, frames)
        positions.append(pos)
        yaws.append(np.mod(yaw, 2 * math.pi))
    return positions, yaws


def write_hypersim_scene_files(scene: SceneDescription, root: Path, cfg: SynthConfig) -> dict[str, Any]:
    """Render one Hypersim-layout scene into ``root/<scene_id>`` (ai_VVV_NNN); return facts."""
    from .hypersim_writer import write_hypersim_scene  # lazily: h5py and the renderer

    rng = np.random.default_rng(scene.seed + 3)
    out = Path(root) / scene.scene_id
    sm: SceneMesh = build_mesh(scene)
    sweep = REALISM["hypersim"].camera_sweep_turns if scene.profile == "hypersim" else 1.25
    pos, yaw = camera_trajectories(scene, rng, cfg.frames_per_camera, sweep_turns=sweep)
    write_hypersim_scene(
        out,
        sm.mesh,
        sm.face_semantic,
        sm.face_instance,
        pos,
        yaw,
        width_px=cfg.image_width_px,
        height_px=cfg.image_height_px,
        meters_per_asset_unit=cfg.meters_per_asset_unit,
        seed=scene.seed,
    )
    _write_common(scene, out, cfg)
    return {"cameras": len(pos), "frames": int(sum(len(p) for p in pos)), "faces": int(len(sm.mesh.faces))}


def _write_common(scene: SceneDescription, out: Path, cfg: SynthConfig, painted: bool = False) -> None:
    """synthetic_scene.json and the ground truth (with the wall finishes when the scan was ``painted``)."""
    finishes = scene_finishes(scene) if painted and cfg.paint_walls else None
    write_json_atomic(out / SCENE_FILE, scene.to_dict())
    write_ground_truth(scene, out, finishes=finishes, object_surfaces=cfg.object_surfaces)


WRITERS = {
    "scannet": write_scannet_scene,
    "morphia": write_morphia_scene,
    "hypersim": write_hypersim_scene_files,
}
"""Profile -> writer(scene, profile root, SynthConfig) -> facts."""
