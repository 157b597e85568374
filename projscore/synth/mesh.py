"""Triangle mesh of a scene description, with an NYU40 class and an instance id per face.

Walls are the inner faces of the slabs with the openings cut out, plus the
reveals (jambs, lintel, sill) through the slab thickness, so a doorway shows
the slab's depth and the neighbouring room behind it.  Floors and ceilings
are the room polygons.  Objects are built from boxes, cylinders and spheres
inside their description box (a sofa has a seat, a back and arms, a chair legs
and a back, shelves boards, a plant a pot and foliage...).

``build_mesh(scene)`` gives the exact coarse mesh (for rendering and
voxelising).  ``build_mesh(scene, max_edge_m=0.1)`` tessellates every planar
part into a grid whose edges are at most ``max_edge_m`` (floors and ceilings:
grid cells whose centre is in the room), so that scan noise and holes can be
applied per vertex and per face.  Every triangle's normal points out of its
solid (into the room for walls, floors and ceilings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from ..types import NYU40_CEILING, NYU40_FLOOR, NYU40_WALL
from .scene import SceneDescription, SceneObject


@dataclass(frozen=True)
class SceneMesh:
    """A scene's triangles and their labels."""

    mesh: trimesh.Trimesh
    face_semantic: np.ndarray
    """(F,) int32 NYU40 id per triangle."""
    face_instance: np.ndarray
    """(F,) int32 instance id per triangle."""


class _Parts:
    """Accumulates triangles with labels; vertices are never shared between primitives."""

    def __init__(self, max_edge_m: float | None) -> None:
        self.max_edge = max_edge_m
        self.verts: list[np.ndarray] = []
        self.faces: list[np.ndarray] = []
        self.sem: list[np.ndarray] = []
        self.inst: list[np.ndarray] = []
        self.n = 0

    def add(self, v: np.ndarray, f: np.ndarray, sem: int, inst: int) -> None:
        self.verts.append(np.asarray(v, dtype=np.float64))
        self.faces.append(np.asarray(f, dtype=np.int64) + self.n)
        self.sem.append(np.full(len(f), sem, np.int32))
        self.inst.append(np.full(len(f), inst, np.int32))
        self.n += len(v)

    def quad(self, origin, u_vec, v_vec, normal, sem: int, inst: int) -> None:
        """A planar parallelogram origin + s u + t v, (s, t) in [0, 1]^2, facing ``normal``."""
        origin, u_vec, v_vec = (np.asarray(a, dtype=np.float64) for a in (origin, u_vec, v_vec))
        lu, lv = np.linalg.norm(u_vec), np.linalg.norm(v_vec)
        if lu < 1e-9 or lv < 1e-9:
            return
        nu = max(1, math.ceil(lu / self.max_edge - 1e-9)) if self.max_edge else 1
        nv = max(1, math.ceil(lv / self.max_edge - 1e-9)) if self.max_edge else 1
        s = np.linspace(0.0, 1.0, nu + 1)
        t = np.linspace(0.0, 1.0, nv + 1)
        ss, tt = np.meshgrid(s, t, indexing="ij")
        v = origin + ss.reshape(-1, 1) * u_vec + tt.reshape(-1, 1) * v_vec
        idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
        a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
        f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
        if np.dot(np.cross(u_vec, v_vec), normal) < 0:
            f = f[:, ::-1]
        self.add(v, f, sem, inst)

    def box(self, center, size, yaw: float, sem: int, inst: int, bottom: bool = True) -> None:
        c, s = math.cos(yaw), math.sin(yaw)
        ex = np.array([c, s, 0.0]) * size[0]
        ey = np.array([-s, c, 0.0]) * size[1]
        ez = np.array([0.0, 0.0, 1.0]) * size[2]
        lo = np.asarray(center, dtype=np.float64) - 0.5 * (ex + ey + ez)
        self.quad(lo, ey, ez, -ex, sem, inst)
        self.quad(lo + ex, ey, ez, ex, sem, inst)
        self.quad(lo, ex, ez, -ey, sem, inst)
        self.quad(lo + ey, ex, ez, ey, sem, inst)
        if bottom:
            self.quad(lo, ex, ey, -ez, sem, inst)
        self.quad(lo + ez, ex, ey, ez, sem, inst)

    def polygon(self, poly: np.ndarray, z: float, up: bool, sem: int, inst: int) -> None:
        """A horizontal polygon (counter-clockwise, k x 2) at height z facing +z (up) or -z."""
        if self.max_edge:
            from .generator import point_in_polygon

            e = self.max_edge
            lo, hi = poly.min(0), poly.max(0)
            nx, ny = max(1, math.ceil((hi[0] - lo[0]) / e)), max(1, math.ceil((hi[1] - lo[1]) / e))
            xs = np.linspace(lo[0], hi[0], nx + 1)
            ys = np.linspace(lo[1], hi[1], ny + 1)
            cx, cy = np.meshgrid(0.5 * (xs[:-1] + xs[1:]), 0.5 * (ys[:-1] + ys[1:]), indexing="ij")
            inside = point_in_polygon(np.stack([cx.ravel(), cy.ravel()], 1), poly).reshape(nx, ny)
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            v = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], 1)
            idx = np.arange(v.shape[0]).reshape(nx + 1, ny + 1)
            i, j = np.nonzero(inside)
            a, b, c, d = idx[i, j], idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]
            f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
            used = np.unique(f)
            remap = np.full(v.shape[0], -1, np.int64)
            remap[used] = np.arange(used.size)
            v, f = v[used], remap[f]
        else:
            f = ear_clip(poly)
            v = np.column_stack([poly, np.full(len(poly), z)])
        if not up:
            f = f[:, ::-1]
        self.add(v, f, sem, inst)

    def mesh(self, v: np.ndarray, f: np.ndarray, center, yaw: float, sem: int, inst: int) -> None:
        """A small local mesh (vertices relative to the object centre) turned by yaw and moved."""
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.add(np.asarray(v) @ rot.T + np.asarray(center), np.asarray(f), sem, inst)

    def result(self) -> SceneMesh:
        v = np.concatenate(self.verts) if self.verts else np.zeros((0, 3))
        f = np.concatenate(self.faces) if self.faces else np.zeros((0, 3), np.int64)
        m = trimesh.Trimesh(vertices=v, faces=f, process=False, validate=False)
        return SceneMesh(m, np.concatenate(self.sem), np.concatenate(self.inst))


def ear_clip(poly: np.ndarray) -> np.ndarray:
    """(k-2, 3) triangles of a simple counter-clockwise polygon (k, 2) by ear clipping."""
    idx = list(range(len(poly)))
    tris = []
    guard = 0
    while len(idx) > 3 and guard < 10000:
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = poly[i0], poly[i1], poly[i2]
            cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
            if cross <= 1e-12:
                continue
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                p = poly[j]
                d1 = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
                d2 = (c[0] - b[0]) * (p[1] - b[1]) - (c[1] - b[1]) * (p[0] - b[0])
                d3 = (a[0] - c[0]) * (p[1] - c[1]) - (a[1] - c[1]) * (p[0] - c[0])
                if d1 >= 0 and d2 >= 0 and d3 >= 0:
                    inside = True
                    break
            if not inside:
                tris.append((i0, i1, i2))
                idx.pop(k)
                break
        else:  # degenerate (collinear) remainder: drop a vertex
            idx.pop(0)
    if len(idx) == 3:
        tris.append(tuple(idx))
    return np.asarray(tris, dtype=np.int64).reshape(-1, 3)


# ------------------------------------------------------------------ object shapes


def _object(parts: _Parts, o: SceneObject) -> None:
    w, d, h = o.size
    cx, cy, cz = o.center
    c, s = math.cos(o.yaw_rad), math.sin(o.yaw_rad)
    z0 = cz - h / 2

    def at(lx: float, ly: float, lz: float) -> np.ndarray:
        """World point of local (x, y) offset from the centre and height lz above the bottom."""
        return np.array([cx + c * lx - s * ly, cy + s * lx + c * ly, z0 + lz])

    def sub(lx: float, ly: float, lz0: float, sx: float, sy: float, sz: float, bottom: bool = True) -> None:
        parts.box(at(lx, ly, lz0 + sz / 2), (sx, sy, sz), o.yaw_rad, o.nyu40, o.instance, bottom)

    if o.shape == "table":
        top = 0.04
        sub(0, 0, h - top, w, d, top)
        leg = 0.05
        for sx in (-1, 1):
            for sy in (-1, 1):
                sub(sx * (w / 2 - leg / 2 - 0.03), sy * (d / 2 - leg / 2 - 0.03), 0, leg, leg, h - top, False)
    elif o.shape == "chair":
        seat_z, seat_t, leg = 0.45, 0.05, 0.04
        sub(0, 0, seat_z - seat_t, w, d, seat_t)
        for sx in (-1, 1):
            for sy in (-1, 1):
                sub(sx * (w / 2 - leg / 2), sy * (d / 2 - leg / 2), 0, leg, leg, seat_z - seat_t, False)
        sub(0, -d / 2 + 0.025, seat_z, w, 0.05, h - seat_z)
    elif o.shape == "sofa":
        seat = min(0.45, 0.55 * h)
        sub(0, 0.05, 0, w, d - 0.1, seat, False)
        sub(0, -d / 2 + 0.1, 0, w, 0.2, h, False)
        arm_h = min(h, seat + 0.2)
        for sx in (-1, 1):
            sub(sx * (w / 2 - 0.08), 0.05, seat, 0.16, d - 0.1, arm_h - seat)
    elif o.shape == "bed":
        base = 0.5
        sub(0, 0.03, 0, w, d - 0.06, base, False)
        sub(0, -d / 2 + 0.03, 0, w, 0.06, h, False)
    elif o.shape == "shelves":
        t = 0.03
        for sx in (-1, 1):
            sub(sx * (w / 2 - t / 2), 0, 0, t, d, h, False)
        sub(0, -d / 2 + 0.01, 0, w - 2 * t, 0.02, h, False)
        n_boards = max(2, int(h / 0.35) + 1)
        for k in range(n_boards):
            zb = min(h - t, k * (h - t) / (n_boards - 1))
            sub(0, 0.01, zb, w - 2 * t, d - 0.02, t)
    elif o.shape == "plant":
        pot_r, pot_h = 0.3 * min(w, d), 0.3 * h
        cyl = trimesh.creation.cylinder(radius=pot_r, height=pot_h, sections=12)
        parts.mesh(
            cyl.vertices + [0, 0, pot_h / 2 - h / 2], cyl.faces, (cx, cy, cz), o.yaw_rad, o.nyu40, o.instance
        )
        ball = trimesh.creation.icosphere(subdivisions=1)
        fz = h - pot_h
        v = ball.vertices * [w / 2, d / 2, fz / 2] + [0, 0, pot_h + fz / 2 - h / 2]
        parts.mesh(v, ball.faces, (cx, cy, cz), o.yaw_rad, o.nyu40, o.instance)
    elif o.shape == "lamp":
        base = trimesh.creation.cylinder(radius=0.4 * min(w, d), height=0.03, sections=12)
        parts.mesh(
            base.vertices + [0, 0, 0.015 - h / 2], base.faces, (cx, cy, cz), o.yaw_rad, o.nyu40, o.instance
        )
        pole_h = 0.8 * h
        pole = trimesh.creation.cylinder(radius=0.015, height=pole_h, sections=8)
        parts.mesh(
            pole.vertices + [0, 0, pole_h / 2 - h / 2],
            pole.faces,
            (cx, cy, cz),
            o.yaw_rad,
            o.nyu40,
            o.instance,
        )
        shade = trimesh.creation.cylinder(radius=0.5 * min(w, d), height=h - pole_h, sections=16)
        z_sh = pole_h + (h - pole_h) / 2 - h / 2
        parts.mesh(shade.vertices + [0, 0, z_sh], shade.faces, (cx, cy, cz), o.yaw_rad, o.nyu40, o.instance)
    else:  # box, pane, door_leaf
        parts.box(o.center, o.size, o.yaw_rad, o.nyu40, o.instance, bottom=o.z_range[0] > 1e-6)


# ------------------------------------------------------------------ the scene


def build_mesh(scene: SceneDescription, max_edge_m: float | None = None) -> SceneMesh:
    """The scene's mesh; with ``max_edge_m`` planar parts are tessellated to that edge length."""
    parts = _Parts(max_edge_m)
    height = scene.ceiling_height_m
    up = np.array([0.0, 0.0, 1.0])
    reveal_done: set[int] = set()
    for face in scene.faces:
        p0 = np.array([face.p0[0], face.p0[1], 0.0])
        d3 = np.array([face.direction[0], face.direction[1], 0.0])
        n3 = np.array([face.normal[0], face.normal[1], 0.0])
        ops = scene.openings_on(face)
        us = sorted({0.0, face.length_m, *[u for _, a, b in ops for u in (a, b)]})
        zs = sorted({face.z_min_m, face.z_max_m, *[z for op, _, _ in ops for z in (op.z0_m, op.z1_m)]})
        zs = [z for z in zs if face.z_min_m <= z <= face.z_max_m]
        for ia in range(len(us) - 1):
            for iz in range(len(zs) - 1):
                um, zm = 0.5 * (us[ia] + us[ia + 1]), 0.5 * (zs[iz] + zs[iz + 1])
                if any(a < um < b and op.z0_m < zm < op.z1_m for op, a, b in ops):
                    continue
                parts.quad(
                    p0 + d3 * us[ia] + up * zs[iz],
                    d3 * (us[ia + 1] - us[ia]),
                    up * (zs[iz + 1] - zs[iz]),
                    n3,
                    NYU40_WALL,
                    face.instance,
                )
        for op, _, _ in ops:
            key = scene.openings.index(op)
            if key in reveal_done:
                continue
            reveal_done.add(key)
            _reveal(parts, op, face.instance)
    for room in scene.rooms:
        poly = np.asarray(room.polygon, dtype=np.float64)
        parts.polygon(poly, 0.0, True, NYU40_FLOOR, room.floor_instance)
        parts.polygon(poly, height, False, NYU40_CEILING, room.ceiling_instance)
    for o in scene.objects:
        _object(parts, o)
    return parts.result()


def _reveal(parts: _Parts, op, wall_instance: int) -> None:
    """The faces of a hole through the slab: two jambs, the lintel, the sill or a floor patch."""
    c = np.array([op.center_xy[0], op.center_xy[1], 0.0])
    d3 = np.array([op.direction[0], op.direction[1], 0.0])
    n3 = np.array([-d3[1], d3[0], 0.0])
    up = np.array([0.0, 0.0, 1.0])
    t, w = op.thickness_m, op.width_m
    left = c - d3 * (w / 2) - n3 * (t / 2)
    right = c + d3 * (w / 2) - n3 * (t / 2)
    hz = op.z1_m - op.z0_m
    parts.quad(left + up * op.z0_m, n3 * t, up * hz, d3, NYU40_WALL, wall_instance)
    parts.quad(right + up * op.z0_m, n3 * t, up * hz, -d3, NYU40_WALL, wall_instance)
    parts.quad(left + up * op.z1_m, d3 * w, n3 * t, -up, NYU40_WALL, wall_instance)
    sem = NYU40_WALL if op.z0_m > 1e-6 else NYU40_FLOOR
    parts.quad(left + up * op.z0_m, d3 * w, n3 * t, up, sem, wall_instance)


def voxel_label_agreement(
    sm: SceneMesh,
    cell_ijk: np.ndarray,
    cell_semantic: np.ndarray,
    voxel_size_m: float,
    spacing_m: float = 0.01,
    tolerance_m: float = 0.001,
    seed: int = 0,
) -> dict[str, float]:
    """How many map cells the voxelised ground-truth mesh confirms.

    The mesh is sampled about every ``spacing_m``; a map cell ``agrees on
    occupancy`` when some mesh sample falls in it, and ``on label`` when one of
    those samples has the cell's NYU40 class (a cell cut by a border holds
    several classes).  Cells are ``origin = 0`` integer coordinates, as
    :func:`projscore.ndt.build_voxel_map` makes them.
    """
    rng = np.random.default_rng(seed)
    tri = np.asarray(sm.mesh.vertices)[np.asarray(sm.mesh.faces)]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    n = int(area.sum() / spacing_m**2)
    face = rng.choice(len(tri), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    t = tri[face]
    xyz = t[:, 0] + r1[:, None] * (t[:, 1] - t[:, 0]) + r2[:, None] * (t[:, 2] - t[:, 0])

    def key(a: np.ndarray) -> np.ndarray:
        a = a.astype(np.int64) + (1 << 20)
        return (a[:, 0] << 42) | (a[:, 1] << 21) | a[:, 2]

    # A surface lying on a cell boundary (the floor at z = 0) may land in either cell: a cell
    # counts as occupied when the mesh comes within ``tolerance_m`` of it.
    keys, labels = [], []
    sem = sm.face_semantic[face].astype(np.int64)
    for axis in (None, 0, 1, 2):
        for sign in (0.0,) if axis is None else (-1.0, 1.0):
            shifted = xyz.copy()
            if axis is not None:
                shifted[:, axis] += sign * tolerance_m
            k = key(np.floor(shifted / voxel_size_m))
            keys.append(k)
            labels.append(k * 64 + sem)
    gt_key = np.unique(np.concatenate(keys))
    gt_label = np.unique(np.concatenate(labels))
    map_key = key(np.asarray(cell_ijk))
    occupied = np.isin(map_key, gt_key)
    labelled = np.isin(map_key * 64 + np.asarray(cell_semantic).astype(np.int64), gt_label)
    return {
        "cells": int(len(map_key)),
        "occupancy_agreement": float(occupied.mean()) if len(map_key) else 0.0,
        "label_agreement": float(labelled.mean()) if len(map_key) else 0.0,
    }
