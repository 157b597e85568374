"""A synthetic home furnished step by step: the voxel maps of a map that changes, for live-scene replays.

Stage 0 is the empty home (walls, floor, ceiling, doors and windows); stage ``s`` adds the next furniture
objects, in instance order, one per stage (or ``ceil(n / (stages - 1))`` per stage when fewer stages are
asked for).  Points are sampled on the scene mesh (:func:`projscore.synth.mesh.build_mesh`), about one per
``spacing_m ** 2``, separately for the structure and for each object with seeds of their own, so a stage's
points are the previous stage's plus the new objects' and every cell no new object reaches keeps its
statistics exactly.  Each stage's labelled points go through :func:`projscore.ndt.build_voxel_map`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..config import NdtConfig
from ..errors import ConfigError
from ..io.maps import save_voxel_map
from ..ndt import build_voxel_map
from ..types import LabelledPoints, VoxelMap
from .generator import PROFILES, generate_scene, scene_seed
from .mesh import build_mesh
from .suite import scene_name

STRUCTURE_SHAPES = ("door_leaf", "pane")
"""Object shapes that belong to the home's structure (present from stage 0)."""


def _sample(tri: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    face = rng.choice(len(area), size=n, p=area / area.sum())
    a, b = rng.random(n), rng.random(n)
    flip = a + b > 1
    a[flip], b[flip] = 1 - a[flip], 1 - b[flip]
    t = tri[face]
    return t[:, 0] + a[:, None] * (t[:, 1] - t[:, 0]) + b[:, None] * (t[:, 2] - t[:, 0]), face


def furnishing_stages(
    profile: str, index: int = 0, seed: int = 0, stages: int | None = None, spacing_m: float = 0.03,
    ndt_cfg: NdtConfig | None = None,
) -> Iterator[VoxelMap]:  # fmt: skip
    """The voxel maps of scene ``index`` of ``profile`` being furnished (see the module doc)."""
    if profile not in PROFILES:
        raise ConfigError(f"unknown synthetic profile '{profile}'; known: {', '.join(PROFILES)}")
    sid = scene_name(profile, index)
    sseed = scene_seed(seed, profile, index)
    scene = generate_scene(profile, sid, sseed)
    sm = build_mesh(scene)
    tris = np.asarray(sm.mesh.triangles, dtype=np.float64)
    furniture = [o.instance for o in scene.objects if o.shape not in STRUCTURE_SHAPES]
    is_furniture = np.isin(sm.face_instance, furniture)
    groups = [np.flatnonzero(~is_furniture)] + [np.flatnonzero(sm.face_instance == i) for i in furniture]
    points = []
    for g, faces in enumerate(groups):
        if faces.size == 0:
            points.append((np.zeros((0, 3)), np.zeros(0, np.uint16), np.zeros(0, np.uint32)))
            continue
        tri = tris[faces]
        area = float(
            0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
        )
        n = max(1, int(area / spacing_m**2))
        xyz, face = _sample(tri, n, np.random.default_rng([sseed, g]))
        points.append((xyz, sm.face_semantic[faces[face]], sm.face_instance[faces[face]]))
    n_obj = len(furniture)
    n_stages = n_obj + 1 if stages is None else max(1, min(int(stages), n_obj + 1))
    per = math.ceil(n_obj / (n_stages - 1)) if n_stages > 1 else n_obj
    for s in range(n_stages):
        upto = 1 + min(n_obj, s * per)
        xyz = np.concatenate([p[0] for p in points[:upto]])
        sem = np.concatenate([p[1] for p in points[:upto]])
        ins = np.concatenate([p[2] for p in points[:upto]])
        pts = LabelledPoints(
            xyz.astype(np.float32), sem, ins, scene_id=f"{sid}_stage{s:03d}", source="synthetic"
        )
        yield build_voxel_map(pts, ndt_cfg)


def write_furnishing_stages(
    out: Path, profile: str, index: int = 0, seed: int = 0, stages: int | None = None
) -> list[Path]:
    """Write the stages as ``out/stage_000.npz``, ``stage_001.npz``... (map.npz files, in time order)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for s, vmap in enumerate(furnishing_stages(profile, index, seed, stages)):
        path = out / f"stage_{s:03d}.npz"
        save_voxel_map(path, vmap)
        paths.append(path)
    return paths
