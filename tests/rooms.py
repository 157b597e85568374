"""Hand-built labelled scans with known geometry, shared by the tests.

``box_room`` samples the surfaces of an axis-aligned room (four walls, floor,
ceiling) and of box objects on a regular lattice, so every wall's position,
height and the holes that objects cut into it are known exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from projscore.types import NYU40_CEILING, NYU40_FLOOR, NYU40_WALL, LabelledPoints


@dataclass(frozen=True)
class Box:
    """An axis-aligned box object: (xmin, ymin, zmin, xmax, ymax, zmax) in metres."""

    bounds: tuple[float, float, float, float, float, float]
    label: int
    instance: int


def plane_lattice(
    a0: float, a1: float, b0: float, b1: float, spacing: float
) -> tuple[np.ndarray, np.ndarray]:
    """Flattened (a, b) cell centres of a lattice of ``spacing`` over [a0, a1) x [b0, b1)."""
    a = np.arange(a0 + spacing / 2, a1, spacing)
    b = np.arange(b0 + spacing / 2, b1, spacing)
    aa, bb = np.meshgrid(a, b, indexing="ij")
    return aa.ravel(), bb.ravel()


def _box_surface(bounds: Sequence[float], spacing: float) -> np.ndarray:
    x0, y0, z0, x1, y1, z1 = bounds
    faces = []
    for x in (x0, x1):
        u, v = plane_lattice(y0, y1, z0, z1, spacing)
        faces.append(np.stack([np.full_like(u, x), u, v], 1))
    for y in (y0, y1):
        u, v = plane_lattice(x0, x1, z0, z1, spacing)
        faces.append(np.stack([u, np.full_like(u, y), v], 1))
    for z in (z0, z1):
        u, v = plane_lattice(x0, x1, y0, y1, spacing)
        faces.append(np.stack([u, v, np.full_like(u, z)], 1))
    return np.concatenate(faces)


def box_room(
    size: tuple[float, float, float] = (5.0, 4.0, 2.6),
    spacing: float = 0.02,
    objects: Sequence[Box] = (),
    noise_m: float = 0.0,
    seed: int = 0,
    scene_id: str = "room",
    ceiling: bool = True,
    colours: dict[int, tuple[int, int, int]] | None = None,
) -> LabelledPoints:
    """Points of a room [0, L] x [0, W] x [0, H] with walls (instances 1-4), floor (5), ceiling (6).

    With ``colours`` (instance -> sRGB 0-255; unlisted instances are light grey) the points carry colours.
    """
    length, width, height = size
    parts: list[tuple[np.ndarray, int, int]] = []
    u, v = plane_lattice(0, width, 0, height, spacing)
    parts.append((np.stack([np.zeros_like(u), u, v], 1), NYU40_WALL, 1))
    parts.append((np.stack([np.full_like(u, length), u, v], 1), NYU40_WALL, 2))
    u, v = plane_lattice(0, length, 0, height, spacing)
    parts.append((np.stack([u, np.zeros_like(u), v], 1), NYU40_WALL, 3))
    parts.append((np.stack([u, np.full_like(u, width), v], 1), NYU40_WALL, 4))
    u, v = plane_lattice(0, length, 0, width, spacing)
    parts.append((np.stack([u, v, np.zeros_like(u)], 1), NYU40_FLOOR, 5))
    if ceiling:
        parts.append((np.stack([u, v, np.full_like(u, height)], 1), NYU40_CEILING, 6))
    for obj in objects:
        parts.append((_box_surface(obj.bounds, spacing), obj.label, obj.instance))

    xyz = np.concatenate([p for p, _, _ in parts])
    sem = np.concatenate([np.full(len(p), lab) for p, lab, _ in parts])
    ins = np.concatenate([np.full(len(p), i) for p, _, i in parts])
    # Room surfaces hidden inside an object (a picture on the wall, a cabinet on the floor) are not seen.
    hidden = np.zeros(len(xyz), dtype=bool)
    room = np.isin(ins, [1, 2, 3, 4, 5, 6])
    for obj in objects:
        b = np.asarray(obj.bounds)
        lo, hi = b[:3] - 1e-6, b[3:] + 1e-6
        hidden |= room & np.all((xyz >= lo) & (xyz <= hi), axis=1)
    xyz, sem, ins = xyz[~hidden], sem[~hidden], ins[~hidden]
    if noise_m > 0:
        xyz = xyz + np.random.default_rng(seed).normal(0, noise_m, xyz.shape)
    rgb = None
    if colours is not None:
        rgb = np.full((len(xyz), 3), 200, dtype=np.uint8)
        for inst, colour in colours.items():
            rgb[ins == inst] = colour
    return LabelledPoints(xyz.astype(np.float32), sem, ins, scene_id=scene_id, source="test", rgb=rgb)


def check_reference_module():
    """``benchmarks/check_reference.py`` as a module (its synthetic homes and real scans, prepared)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "check_reference.py"
    spec = importlib.util.spec_from_file_location("check_reference", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
