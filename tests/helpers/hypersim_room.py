"""A known box room with a picture, rendered in the Hypersim layout."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import trimesh

from projscore.synth.hypersim_writer import write_hypersim_scene

W, H = 64, 48

ROOM = (5.0, 4.0, 2.6)
PICTURE = (2.0, 3.98, 1.2, 3.0, 4.0, 1.8)  # xmin, ymin, zmin, xmax, ymax, zmax on the wall y = 4


PICTURE_INSTANCE = 7


# Hand-computed wall planes: (axis, value) for x = 0, x = 5, y = 0, y = 4.
WALL_PLANES = ((0, 0.0), (0, 5.0), (1, 0.0), (1, 4.0))


def known_room() -> tuple[trimesh.Trimesh, np.ndarray, np.ndarray]:
    """A 5 x 4 x 2.6 m box room with a 1.0 x 0.6 m picture on the wall y = 4."""
    room = trimesh.creation.box(extents=ROOM)
    room.apply_translation(np.array(ROOM) / 2)
    n, c = room.face_normals, room.triangles_center
    sem = np.where(np.abs(n[:, 2]) < 0.5, 1, np.where(c[:, 2] < 0.01, 2, 22))
    inst = np.zeros(len(room.faces), np.int64)
    for k, (axis, value) in enumerate(WALL_PLANES):
        inst[(np.abs(n[:, 2]) < 0.5) & (np.abs(c[:, axis] - value) < 1e-9)] = k + 1
    inst[sem == 2], inst[sem == 22] = 5, 6
    lo, hi = np.array(PICTURE[:3]), np.array(PICTURE[3:])
    picture = trimesh.creation.box(extents=hi - lo)
    picture.apply_translation((lo + hi) / 2)
    mesh = trimesh.util.concatenate([room, picture])
    sem = np.concatenate([sem, np.full(len(picture.faces), 11)])
    inst = np.concatenate([inst, np.full(len(picture.faces), PICTURE_INSTANCE)])
    return mesh, sem, inst


def trajectories() -> tuple[list[np.ndarray], list[np.ndarray]]:
    centre = np.tile([2.5, 2.0, 1.5], (8, 1))
    yaws = np.arange(8) * math.pi / 4
    facing_picture = np.tile([2.5, 1.0, 1.5], (4, 1))  # frames 2 and 3 (pitch -0.15, +0.15) see the picture
    return [centre, facing_picture], [yaws, np.full(4, math.pi / 2)]


def render(root: Path, mpau: float, name: str = "ai_001_001") -> Path:
    mesh, sem, inst = known_room()
    pos, yaws = trajectories()
    write_hypersim_scene(root / name, mesh, sem, inst, pos, yaws, W, H, meters_per_asset_unit=mpau, seed=3)
    return root / name
