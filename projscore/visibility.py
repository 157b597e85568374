"""Which wall cells a projector position can light: segment tests against obstacle boxes.

The obstacles of wall ``i`` are the boxes (voxels) of ``B_other`` and of the
thick sets ``B_thick,j`` of every other wall ``j != i`` (paper 3.1.3).  A
target is visible when the segment from the optical centre to it hits none of
them; the last ``END_GAP_M`` before the target are not tested, so a box that
only touches the target point does not count.

Open3D's ``RaycastingScene`` tests all segments of one position in one call.
It cannot ignore "the target's own wall", so each segment is split where it
enters the slab ``|delta| <= s_i`` around its wall's line (``delta`` = signed
distance along the wall normal, ``s_i`` = the farthest corner of wall ``i``'s
thick cells plus a margin):

* the part outside the slab cannot touch wall ``i``'s own thick cells (they
  all lie inside the slab), so it is tested against *all* boxes;
* the part inside the slab is tested against a small per-wall scene holding
  only the non-own boxes that reach into that slab strip.

Both scenes are triangle meshes of the boundary of the union of their voxels
(faces shared by two voxels of the same set are dropped: a segment that
crosses the union crosses its boundary).  Most segments never reach them:
:func:`sure_visibility` answers those that stay clear of every box, or pass
well inside one, from the boxes by floor-plan column (docs/scoring.md).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import open3d as o3d
from numba import njit

from .types import WallSet

END_GAP_M = 1e-4
"""Length before the target that is not tested, metres (the target may sit on a box face)."""
SLAB_MARGIN_M = 1e-3
"""Margin added to the slab half-width of a wall, metres."""
FOOTPRINT_MARGIN_M = 1e-3
"""How far (in u, z or across the wall) an inner segment part must stay from every near box to go uncast,
metres (far above the float32 rounding of the rays)."""

_OFFSET = 1 << 20
# Each face: axis, side (0 = low, 1 = high) and the 4 corner offsets in cell units (counter-clockwise).
_FACE_CORNERS = {
    (0, 0): ((0, 0, 0), (0, 0, 1), (0, 1, 1), (0, 1, 0)),
    (0, 1): ((1, 0, 0), (1, 1, 0), (1, 1, 1), (1, 0, 1)),
    (1, 0): ((0, 0, 0), (1, 0, 0), (1, 0, 1), (0, 0, 1)),
    (1, 1): ((0, 1, 0), (0, 1, 1), (1, 1, 1), (1, 1, 0)),
    (2, 0): ((0, 0, 0), (0, 1, 0), (1, 1, 0), (1, 0, 0)),
    (2, 1): ((0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)),
}


def _pack(ijk: np.ndarray) -> np.ndarray:
    s = ijk.astype(np.int64) + _OFFSET
    return (s[:, 0] << 42) | (s[:, 1] << 21) | s[:, 2]


def unique_cells(ijk: np.ndarray) -> np.ndarray:
    """``np.unique(ijk, axis=0)`` of voxel indices ``(n, 3)`` (int64; the same rows in the same order), from
    packed keys: their order is the rows' lexicographic order, and sorting them is much faster."""
    keys = np.unique(_pack(np.asarray(ijk, dtype=np.int64).reshape(-1, 3)))
    mask = (1 << 21) - 1
    return np.column_stack([keys >> 42, (keys >> 21) & mask, keys & mask]) - _OFFSET


def voxel_boundary_mesh(
    ijk: np.ndarray, origin: np.ndarray, voxel_size: float
) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of the boundary of the union of voxels ``ijk``: vertices (V, 3) float32, triangles (T, 3) uint32."""
    ijk = unique_cells(ijk)
    if ijk.shape[0] == 0:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.uint32)
    keys = _pack(ijk)
    verts = []
    for (axis, side), corners in _FACE_CORNERS.items():
        step = np.zeros(3, dtype=np.int64)
        step[axis] = 1 if side else -1
        nb = _pack(ijk + step)
        pos = np.searchsorted(keys, nb)
        pos = np.minimum(pos, keys.size - 1)
        exposed = keys[pos] != nb
        base = ijk[exposed]
        if base.shape[0] == 0:
            continue
        quad = np.stack([base + np.asarray(c) for c in corners], axis=1)  # (F, 4, 3)
        verts.append(quad)
    quads = np.concatenate(verts).astype(np.float64)
    xyz = (np.asarray(origin, dtype=np.float64) + quads * voxel_size).reshape(-1, 3).astype(np.float32)
    f = np.arange(quads.shape[0], dtype=np.uint32) * 4
    tris = np.concatenate([np.stack([f, f + 1, f + 2], 1), np.stack([f, f + 2, f + 3], 1)])
    return xyz, tris


def raycasting_scene(
    ijk: np.ndarray, origin: np.ndarray, voxel_size: float
) -> o3d.t.geometry.RaycastingScene | None:
    verts, tris = voxel_boundary_mesh(ijk, origin, voxel_size)
    if tris.shape[0] == 0:
        return None
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(verts), o3d.core.Tensor(tris))
    # The BVH is built on the first query: do it now, so that scoring never pays for it.
    scene.test_occlusions(o3d.core.Tensor(np.zeros((1, 6), np.float32)), tnear=0.0, tfar=1.0, nthreads=1)
    return scene


def xy_corners(ijk: np.ndarray, origin: np.ndarray, vs: float) -> np.ndarray:
    """(n, 4, 2) floor-plane corners of voxels."""
    base = origin[:2] + ijk[:, :2].astype(np.float64) * vs
    offs = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.float64) * vs
    return base[:, None, :] + offs[None, :, :]


class WallSlabs(NamedTuple):
    """Per wall: the slab ``|delta| <= slab_m`` around its line that holds its own thick and thin cells."""

    p0: np.ndarray
    """(n_walls, 2) float64 wall start points, metres."""
    normal: np.ndarray
    """(n_walls, 2) float64 inward unit normals."""
    slab_m: np.ndarray
    """(n_walls,) float64 slab half-width s_i, metres."""


class NearFootprints(NamedTuple):
    """Per wall: where its near scene's boxes on the lit side lie in wall coordinates (u along the wall,
    z), as counts on a raster of voxel-sized bins.  Inner segment parts end on the wall line; one whose
    (u, z) box meets no counted bin, and that stays on the lit side, misses every box of the near scene.

    Wall ``i``'s summed-area table is ``sat[off[i]:off[i + 1]]``, row-major ``(nz[i] + 1, nu[i] + 1)``;
    bin ``(a, b)`` covers ``u in u0[i] + [b, b + 1] * bin_m``, ``z in z0[i] + [a, a + 1] * bin_m``.
    """

    p0: np.ndarray
    """(n_walls, 2) float64 origin of u, metres."""
    tangent: np.ndarray
    """(n_walls, 2) float64 unit direction of u."""
    normal: np.ndarray
    """(n_walls, 2) float64 unit normal towards the lit side."""
    u0: np.ndarray
    """(n_walls,) float64."""
    z0: np.ndarray
    """(n_walls,) float64."""
    nu: np.ndarray
    """(n_walls,) int64 bins along u (0: the near scene is empty)."""
    nz: np.ndarray
    """(n_walls,) int64 bins along z."""
    off: np.ndarray
    """(n_walls + 1,) int64."""
    sat: np.ndarray
    """int32 summed-area tables of the box counts."""
    bin_m: float


class ObstacleColumns(NamedTuple):
    """Every obstacle box (B_other and each wall's thick cells) by floor-plan column, as vertical runs of
    boxes of one owner (:func:`obstacle_columns`), for :func:`sure_visibility`.

    Column ``(ix, iy)`` covers ``x in origin_x + [ix, ix + 1] * voxel_size`` (and y alike); the raster has an
    empty column on every side.  Its runs are ``off[c]:off[c + 1]`` with ``c = ix * ny + iy``.
    """

    origin_xy: np.ndarray
    """(2,) float64 corner of column (0, 0), metres."""
    voxel_size: float
    nx: int
    ny: int
    off: np.ndarray
    """(nx * ny + 1,) int64."""
    z_lo: np.ndarray
    """(R,) float64 bottom of each run, metres."""
    z_hi: np.ndarray
    """(R,) float64 top of each run, metres."""
    owner: np.ndarray
    """(R,) int64 the wall whose thick cells the run is (-1: B_other)."""
    near: np.ndarray
    """(nx * ny,) bool: the column or one of its eight neighbours has a run."""
    tangent: np.ndarray
    """(n_walls, 2) float64 unit direction of each wall's u (from its p0, the slabs')."""
    near_u: np.ndarray
    """(n_walls, 2) float64 the u range a box of another owner inside a wall's slab must reach into to be in
    its near scene (:func:`build_obstacle_scene`); empty: no sure answer for an inner segment part."""


@dataclass
class ObstacleScene:
    """Ray-casting scenes of one WallSet, built once and used for every position."""

    full: o3d.t.geometry.RaycastingScene | None
    """All obstacle boxes (B_other and every wall's thick cells)."""
    near: list[o3d.t.geometry.RaycastingScene | None]
    """Per wall: the non-own boxes that reach into the wall's slab (None: there are none)."""
    slabs: WallSlabs
    n_boxes: int
    threads: int = 0
    """Open3D threads per call (0 = all cores)."""
    footprints: NearFootprints | None = None
    """The near scenes' boxes in wall coordinates (None: every inner segment part is cast)."""
    columns: ObstacleColumns | None = None
    """The boxes by floor-plan column, for the sure answers of :func:`sure_visibility` (None: every
    segment is cast)."""


def near_footprints(
    p0: np.ndarray,
    tangent: np.ndarray,
    normal: np.ndarray,
    boxes: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    vs: float,
) -> NearFootprints:
    """The :class:`NearFootprints` of each wall's near boxes ``(u_lo, u_hi, z_lo)`` (per box; ``z_lo`` on
    the voxel grid, the box ``vs`` high; only boxes reaching to ``delta >= -FOOTPRINT_MARGIN_M``), for
    walls with line origins ``p0``, unit ``tangent`` and ``normal``."""
    n = len(boxes)
    u0 = np.zeros(n)
    z0 = np.zeros(n)
    nu = np.zeros(n, dtype=np.int64)
    nz = np.zeros(n, dtype=np.int64)
    tables = []
    for i, (u_lo, u_hi, z_lo) in enumerate(boxes):
        if u_lo.size == 0:
            tables.append(np.zeros(1, np.int32))
            continue
        u0[i], z0[i] = float(u_lo.min()), float(z_lo.min())
        b_lo = np.floor((u_lo - u0[i]) / vs).astype(np.int64)
        b_hi = np.floor((u_hi - u0[i]) / vs).astype(np.int64)
        a = np.rint((z_lo - z0[i]) / vs).astype(np.int64)
        nu[i], nz[i] = int(b_hi.max()) + 1, int(a.max()) + 1
        diff = np.zeros((nz[i] + 1, nu[i] + 1), dtype=np.int64)
        np.add.at(diff, (a, b_lo), 1)
        np.add.at(diff, (a, b_hi + 1), -1)
        np.add.at(diff, (a + 1, b_lo), -1)
        np.add.at(diff, (a + 1, b_hi + 1), 1)
        count = diff.cumsum(0).cumsum(1)[: nz[i], : nu[i]]
        sat = np.zeros((nz[i] + 1, nu[i] + 1), dtype=np.int64)
        sat[1:, 1:] = count.cumsum(0).cumsum(1)
        tables.append(sat.astype(np.int32).ravel())
    off = np.concatenate([[0], np.cumsum([t.size for t in tables])]).astype(np.int64)
    return NearFootprints(
        *(np.ascontiguousarray(a, dtype=np.float64).reshape(n, 2) for a in (p0, tangent, normal)), u0, z0, nu, nz, off, np.concatenate(tables + [np.zeros(0, np.int32)]), float(vs),
    )  # fmt: skip


def obstacle_cells(walls: WallSet) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) int64 every obstacle cell (B_other, then each wall's thick cells) and (n,) its owner (-1: B_other)."""
    parts = [np.asarray(walls.other_ijk, dtype=np.int64).reshape(-1, 3)]
    owner = [np.full(parts[0].shape[0], -1, dtype=np.int64)]
    for i, w in enumerate(walls.walls):
        t = np.asarray(w.thick_ijk, dtype=np.int64).reshape(-1, 3)
        parts.append(t)
        owner.append(np.full(t.shape[0], i, dtype=np.int64))
    return np.concatenate(parts), np.concatenate(owner)


def build_obstacle_scene(walls: WallSet, reach_m: float = np.inf, threads: int = 0) -> ObstacleScene:
    """Build the scenes of ``walls``; ``reach_m`` bounds how far along a wall the near scenes need boxes."""
    vs = float(walls.voxel_size)
    origin = np.asarray(walls.origin, dtype=np.float64)
    all_ijk, all_owner = obstacle_cells(walls)
    full = raycasting_scene(all_ijk, origin, vs)
    corners = xy_corners(all_ijk, origin, vs)
    n_walls = len(walls.walls)
    p0 = np.zeros((n_walls, 2))
    normal = np.zeros((n_walls, 2))
    slab = np.zeros(n_walls)
    near: list[o3d.t.geometry.RaycastingScene | None] = []
    tangents = wall_tangents(walls)
    boxes = []
    for i, w in enumerate(walls.walls):
        p0[i] = w.p0
        normal[i] = w.normal
        tvec = tangents[i]
        rel = corners - p0[i]
        delta = rel @ normal[i]  # (n, 4)
        u = rel @ tvec
        delta_lo, delta_hi, u_lo, u_hi = _corner_range(delta) + _corner_range(u)
        own = all_owner == i
        s = float(np.abs(delta[own]).max()) if own.any() else 0.0
        # Thin cells (the targets) count too: the target point must lie inside the slab.
        thin = np.asarray(w.thin_ijk, dtype=np.int64).reshape(-1, 3)
        if thin.shape[0]:
            s = max(s, float(np.abs((xy_corners(thin, origin, vs) - p0[i]) @ normal[i]).max()))
        s += SLAB_MARGIN_M
        slab[i] = s
        lo = -reach_m
        hi = w.length_m + reach_m
        keep = (
            ~own
            & (delta_lo <= s + SLAB_MARGIN_M)
            & (delta_hi >= -s - SLAB_MARGIN_M)
            & (u_hi >= lo)
            & (u_lo <= hi)
        )
        near.append(raycasting_scene(all_ijk[keep], origin, vs) if keep.any() else None)
        lit = keep & (delta_hi >= -FOOTPRINT_MARGIN_M)
        boxes.append((u_lo[lit], u_hi[lit], origin[2] + all_ijk[lit, 2] * vs))
    slabs = WallSlabs(p0, normal, slab)
    footprints = near_footprints(p0, tangents, normal, boxes, vs)
    columns = obstacle_columns(all_ijk, all_owner, origin, vs, tangents, near_extent(walls, reach_m))
    return ObstacleScene(
        full, near, slabs, int(all_ijk.shape[0]), threads or default_threads(), footprints, columns
    )


def near_extent(walls: WallSet, reach_m: float) -> np.ndarray:
    """(n_walls, 2): the stretch of each wall's line, in metres from ``p0``, that its near scene covers."""
    return np.array([(-reach_m, w.length_m + reach_m) for w in walls.walls], dtype=np.float64).reshape(-1, 2)


def wall_tangents(walls: WallSet) -> np.ndarray:
    """(n_walls, 2): each wall's unit direction from ``p0`` to ``p1`` (as :func:`build_obstacle_scene`)."""
    tangents = np.zeros((len(walls.walls), 2))
    for i, w in enumerate(walls.walls):
        tvec = np.asarray(w.p1, dtype=np.float64) - np.asarray(w.p0, dtype=np.float64)
        tangents[i] = tvec / max(np.linalg.norm(tvec), 1e-12)
    return tangents


def _corner_range(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row minimum and maximum of ``values (n, 4)`` (the values of ``min(1)``/``max(1)``, faster)."""
    v = values.T
    return np.minimum(np.minimum(v[0], v[1]), np.minimum(v[2], v[3])), np.maximum(
        np.maximum(v[0], v[1]), np.maximum(v[2], v[3])
    )


def obstacle_columns(
    ijk: np.ndarray,
    owner: np.ndarray,
    origin: np.ndarray,
    vs: float,
    tangent: np.ndarray | None = None,
    near_u: np.ndarray | None = None,
) -> ObstacleColumns:
    """The :class:`ObstacleColumns` of obstacle cells ``ijk (n, 3)`` with owners ``owner (n,)``; the walls'
    unit ``tangent (n_walls, 2)`` and near-scene ``near_u (n_walls, 2)`` (None: no sure inner answers)."""
    tangent = (
        np.zeros((0, 2))
        if tangent is None
        else np.ascontiguousarray(tangent, dtype=np.float64).reshape(-1, 2)
    )
    near_u = (
        np.zeros((0, 2)) if near_u is None else np.ascontiguousarray(near_u, dtype=np.float64).reshape(-1, 2)
    )
    cells = np.column_stack([np.asarray(ijk, np.int64).reshape(-1, 3), np.asarray(owner, np.int64)])
    # Rows sorted by (ix, iy, owner, k), repeats dropped.
    cells = cells[np.lexsort((cells[:, 2], cells[:, 3], cells[:, 1], cells[:, 0]))]
    cells = (
        cells[np.concatenate([[True], (cells[1:] != cells[:-1]).any(axis=1)])] if cells.shape[0] else cells
    )
    if cells.shape[0] == 0:
        return ObstacleColumns(np.asarray(origin[:2], np.float64).copy(), float(vs), 0, 0, np.zeros(1, np.int64),
                               np.zeros(0), np.zeros(0), np.zeros(0, np.int64), np.zeros(0, bool), tangent,
                               near_u)  # fmt: skip
    lo = cells[:, :2].min(0) - 1
    nx, ny = (cells[:, :2].max(0) - lo + 2).tolist()
    col = (cells[:, 0] - lo[0]) * ny + (cells[:, 1] - lo[1])
    order = np.lexsort((cells[:, 2], cells[:, 3], col))
    col, k, own = col[order], cells[order, 2], cells[order, 3]
    start = np.ones(col.size, dtype=bool)
    start[1:] = (col[1:] != col[:-1]) | (own[1:] != own[:-1]) | (k[1:] != k[:-1] + 1)
    first = np.flatnonzero(start)
    last = np.append(first[1:], col.size) - 1
    run_col = col[first]
    off = np.searchsorted(run_col, np.arange(nx * ny + 1)).astype(np.int64)
    z0 = float(origin[2])
    filled = np.zeros((nx, ny), dtype=bool)
    filled.ravel()[run_col] = True
    near = np.zeros((nx, ny), dtype=bool)
    for a in (-1, 0, 1):
        for b in (-1, 0, 1):
            near[max(0, a) : nx + min(0, a), max(0, b) : ny + min(0, b)] |= filled[
                max(0, -a) : nx + min(0, -a), max(0, -b) : ny + min(0, -b)
            ]
    return ObstacleColumns(
        np.asarray(origin[:2], np.float64) + lo * vs, float(vs), int(nx), int(ny), off,
        z0 + k[first] * vs, z0 + (k[last] + 1) * vs, own[first].astype(np.int64), near.ravel(), tangent, near_u,
    )  # fmt: skip


def default_threads() -> int:
    """Threads for ``threads = 0``: ``OMP_NUM_THREADS`` when set (Dask workers set it to 1, so two
    worker processes do not fight over two cores), else 0 = Open3D's choice (all cores)."""
    try:
        return max(0, int(os.environ.get("OMP_NUM_THREADS", "0")))
    except ValueError:
        return 0


def _occluded(scene: o3d.t.geometry.RaycastingScene | None, rays: np.ndarray, threads: int) -> np.ndarray:
    if scene is None or rays.shape[0] == 0:
        return np.zeros(rays.shape[0], dtype=bool)
    # Small batches are faster on one thread (thread start-up costs more than the rays).
    nthreads = 1 if rays.shape[0] < 4096 else threads
    # from_numpy shares the array's memory (Tensor(rays) would copy it first).
    rays_t = o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays))
    hit = scene.test_occlusions(rays_t, tnear=0.0, tfar=1.0, nthreads=nthreads)
    return hit.numpy().astype(bool)


@njit(cache=True, nogil=True)
def segment_rays(origin, targets, owner, slabs, end_gap):
    """Rays (origin, direction; t in [0, 1]) of the part outside and the part inside each target's slab."""
    p0, normal, slab = slabs.p0, slabs.normal, slabs.slab_m
    n = targets.shape[0]
    rays_out = np.zeros((n, 6), dtype=np.float32)
    rays_in = np.zeros((n, 6), dtype=np.float32)
    need_out = np.zeros(n, dtype=np.bool_)
    need_in = np.zeros(n, dtype=np.bool_)
    for j in range(n):
        vx = targets[j, 0] - origin[0]
        vy = targets[j, 1] - origin[1]
        vz = targets[j, 2] - origin[2]
        length = math.sqrt(vx * vx + vy * vy + vz * vz)
        t_end = 1.0 - end_gap / max(length, 1e-12)
        if t_end < 0.0:
            t_end = 0.0
        t_split = t_end
        i = owner[j]
        if i >= 0:
            d0 = (origin[0] - p0[i, 0]) * normal[i, 0] + (origin[1] - p0[i, 1]) * normal[i, 1]
            s = slab[i]
            ts = 1.0 - s / d0 if d0 > s else 0.0
            if ts < t_split:
                t_split = ts
        if t_split > 0.0:
            need_out[j] = True
            rays_out[j, 0] = origin[0]
            rays_out[j, 1] = origin[1]
            rays_out[j, 2] = origin[2]
            rays_out[j, 3] = vx * t_split
            rays_out[j, 4] = vy * t_split
            rays_out[j, 5] = vz * t_split
        if i >= 0 and t_end > t_split:
            need_in[j] = True
            rays_in[j, 0] = origin[0] + vx * t_split
            rays_in[j, 1] = origin[1] + vy * t_split
            rays_in[j, 2] = origin[2] + vz * t_split
            rays_in[j, 3] = vx * (t_end - t_split)
            rays_in[j, 4] = vy * (t_end - t_split)
            rays_in[j, 5] = vz * (t_end - t_split)
    return rays_out, need_out, rays_in, need_in


SURE_MARGIN_M = 1e-4
"""How far a segment must stay from every box it is tested against, or pass inside one, for
:func:`sure_visibility` to answer it without a ray cast, metres (far above the float32 rounding of rays)."""


@njit(cache=True, nogil=True)
def segment_box(ox, oy, dx, dy, x0, y0, x1, y1, t_max):
    """``(t_a, t_b)``: the part of ``(ox, oy) + t (dx, dy)``, ``t in [0, t_max]``, inside the box
    ``[x0, x1] x [y0, y1]`` (``t_a > t_b``: none)."""
    ta = 0.0
    tb = t_max
    for a in range(2):
        p = ox if a == 0 else oy
        d = dx if a == 0 else dy
        lo = x0 if a == 0 else y0
        hi = x1 if a == 0 else y1
        if d == 0.0:
            if p < lo or p > hi:
                return 1.0, 0.0
        else:
            t0 = (lo - p) / d
            t1 = (hi - p) / d
            if t0 > t1:
                t0, t1 = t1, t0
            ta = max(ta, t0)
            tb = min(tb, t1)
    return ta, tb


@njit(cache=True, nogil=True)
def _linear_range(a, b, lo, hi, t0, t1):
    """``(t_a, t_b)``: the ``t in [t0, t1]`` where ``a + b t`` lies in ``[lo, hi]`` (``t_a > t_b``: none)."""
    if b == 0.0:
        if lo <= a <= hi:
            return t0, t1
        return 1.0, 0.0
    ta = (lo - a) / b
    tb = (hi - a) / b
    if ta > tb:
        ta, tb = tb, ta
    return max(t0, ta), min(t1, tb)


@njit(cache=True, nogil=True)
def _slope_range(a, b, t0, t1):
    """``(lo, hi)``: the slopes ``v`` for which ``a <= t v <= b`` at some ``t in [t0, t1]`` (``0 <= t0 <= t1``,
    ``a <= b``; ``lo > hi``: none)."""
    if t1 <= 0.0:
        return (-math.inf, math.inf) if a <= 0.0 <= b else (1.0, 0.0)
    if a >= 0.0:
        lo = a / t1
    else:
        lo = a / t0 if t0 > 0.0 else -math.inf
    if b >= 0.0:
        hi = b / t0 if t0 > 0.0 else math.inf
    else:
        hi = b / t1
    return lo, hi


@njit(cache=True, nogil=True)
def _grid_walk_start(px, py, dx, dy, t0, gx, gy, vs, n_x, n_y):
    """Start of a walk (Amanatides and Woo) along ``(px, py) + t (dx, dy)`` from ``t0`` through the raster of
    ``n_x`` by ``n_y`` cells of size ``vs`` whose corner is ``(gx, gy)``: the cell ``(ix, iy)`` at ``t0``
    (clamped to the raster), the steps, the ``t`` of the next x and y cell borders and the ``t`` per cell."""
    xs = px + dx * t0
    ys = py + dy * t0
    ix = min(max(int(math.floor((xs - gx) / vs)), 0), n_x - 1)
    iy = min(max(int(math.floor((ys - gy) / vs)), 0), n_y - 1)
    tmax_x, tdelta_x = _axis_crossings(px, dx, gx, ix, vs)
    tmax_y, tdelta_y = _axis_crossings(py, dy, gy, iy, vs)
    return ix, iy, 1 if dx > 0 else -1, 1 if dy > 0 else -1, tmax_x, tmax_y, tdelta_x, tdelta_y


@njit(cache=True, nogil=True)
def _axis_crossings(p, d, g, i, vs):
    """Along one axis of :func:`_grid_walk_start`: the ``t`` where ``p + t d`` leaves cell ``i`` of the
    raster that starts at ``g``, and the ``t`` per cell (both infinite when ``d`` is 0)."""
    if d == 0.0:
        return math.inf, math.inf
    return (g + (i + (1 if d > 0 else 0)) * vs - p) / d, vs / abs(d)


@njit(cache=True, nogil=True)
def sure_visibility(origin, targets, owner, columns, slabs, end_gap, margin):
    """(N,) int8 per segment of :func:`visible_cells`: 1 if it is surely visible, 0 if surely blocked,
    -1 if only a ray cast can tell.

    The segment's parts are those of :func:`segment_rays`: the outer part (to ``t_split``) is tested
    against every box, the inner part (to ``t_end``) against boxes of other owners only (the near scene).
    Visible: each part stays ``margin`` away from every box it is tested against (``columns``, an
    :class:`ObstacleColumns`), so no cast can hit.  Blocked: a point of the outer part lies ``margin``
    inside a box while the optical centre is ``margin`` outside every box, so the part crosses the
    boundary of the boxes' union (the scenes' triangles; Embree's robust test does not miss it); or a point
    of the inner part lies ``margin`` inside a box of the near scene (another owner's, the point inside
    the slab and the near scene's u range) while the inner part's start is ``margin`` outside every box
    of another owner.
    Consecutive targets with the same floor-plan point and owner (a column of wall cells) share one walk
    over the plan columns.
    """
    n = targets.shape[0]
    out = np.full(n, -1, dtype=np.int8)
    nx = columns.nx
    ny = columns.ny
    if n == 0:
        return out
    if nx == 0:
        out[:] = 1
        return out
    vs = columns.voxel_size
    gx = columns.origin_xy[0]
    gy = columns.origin_xy[1]
    off, z_lo, z_hi, run_owner, near = columns.off, columns.z_lo, columns.z_hi, columns.owner, columns.near
    ox, oy, oz = origin[0], origin[1], origin[2]
    m = margin
    # The optical centre must be clear of every box.
    cx = int(math.floor((ox - gx) / vs))
    cy = int(math.floor((oy - gy) / vs))
    for a in range(cx - 1, cx + 2):
        for b in range(cy - 1, cy + 2):
            if a < 0 or a >= nx or b < 0 or b >= ny:
                continue
            c = a * ny + b
            x0 = gx + a * vs
            y0 = gy + b * vs
            if not (x0 - m <= ox <= x0 + vs + m and y0 - m <= oy <= y0 + vs + m):
                continue
            for q in range(off[c], off[c + 1]):
                if z_lo[q] - m <= oz <= z_hi[q] + m:
                    return out
    maybe = np.zeros(n, dtype=np.bool_)
    deep = np.zeros(n, dtype=np.bool_)
    deep_in = np.zeros(n, dtype=np.bool_)
    start_touch = np.zeros(n, dtype=np.bool_)
    n_inner = columns.near_u.shape[0]
    t_end = np.empty(n)
    vz_of = np.empty(n)
    t_split = np.empty(n)
    seen = np.full(nx * ny, -1, dtype=np.int64)
    raster_x1 = gx + nx * vs
    raster_y1 = gy + ny * vs
    g = 0
    while g < n:
        e = g + 1
        while (
            e < n
            and targets[e, 0] == targets[g, 0]
            and targets[e, 1] == targets[g, 1]
            and owner[e] == owner[g]
        ):
            e += 1
        i = owner[g]
        dx = targets[g, 0] - ox
        dy = targets[g, 1] - oy
        ts = 2.0
        if i >= 0:
            d0 = (ox - slabs.p0[i, 0]) * slabs.normal[i, 0] + (oy - slabs.p0[i, 1]) * slabs.normal[i, 1]
            s = slabs.slab_m[i]
            ts = 1.0 - s / d0 if d0 > s else 0.0
        end_max = 0.0
        end_min = 2.0
        vz_min = math.inf
        vz_max = -math.inf
        ascending = True
        left = e - g
        split_max = 0.0
        split_min = 2.0
        for r in range(g, e):
            vz = targets[r, 2] - oz
            vz_of[r] = vz
            ascending = ascending and (r == g or vz >= vz_of[r - 1])
            length = math.sqrt(dx * dx + dy * dy + vz * vz)
            te = 1.0 - end_gap / max(length, 1e-12)
            if te < 0.0:
                te = 0.0
            t_end[r] = te
            t_split[r] = min(te, ts)
            end_max = max(end_max, te)
            end_min = min(end_min, te)
            vz_min = min(vz_min, vz)
            vz_max = max(vz_max, vz)
            split_max = max(split_max, t_split[r])
            split_min = min(split_min, t_split[r])
        # Where the inner part may be surely blocked: inside the slab (|delta| <= s) and the near scene's
        # u range, within [split_max, end_min] (every target's inner part holds it).
        in_lo = 1.0
        in_hi = 0.0
        if 0 <= i < n_inner and split_max < end_min:
            s = slabs.slab_m[i]
            nxw = slabs.normal[i, 0]
            nyw = slabs.normal[i, 1]
            txw = columns.tangent[i, 0]
            tyw = columns.tangent[i, 1]
            rx = ox - slabs.p0[i, 0]
            ry = oy - slabs.p0[i, 1]
            in_lo, in_hi = _linear_range(
                rx * nxw + ry * nyw, dx * nxw + dy * nyw, -s + m, s - m, split_max, end_min
            )
            in_lo, in_hi = _linear_range(rx * txw + ry * tyw, dx * txw + dy * tyw, columns.near_u[i, 0] + m,
                                         columns.near_u[i, 1] - m, in_lo, in_hi)  # fmt: skip
        # Walk the plan columns the segment's floor-plan line crosses (clipped to the raster); every
        # column within the margin of it is one of their eight neighbours or themselves.
        ta, tb = segment_box(ox, oy, dx, dy, gx, gy, raster_x1, raster_y1, end_max)
        if ta <= tb:
            ix, iy, step_x, step_y, tmax_x, tmax_y, tdelta_x, tdelta_y = _grid_walk_start(
                ox, oy, dx, dy, ta, gx, gy, vs, nx, ny
            )
            while True:
                if near[ix * ny + iy]:
                    for a in range(max(0, ix - 1), min(nx, ix + 2)):
                        for b in range(max(0, iy - 1), min(ny, iy + 2)):
                            c = a * ny + b
                            if off[c] == off[c + 1] or seen[c] == g:
                                continue
                            seen[c] = g
                            x0 = gx + a * vs
                            y0 = gy + b * vs
                            wa, wb = segment_box(
                                ox, oy, dx, dy, x0 - m, y0 - m, x0 + vs + m, y0 + vs + m, end_max
                            )
                            if wa > wb:
                                continue
                            da, db = segment_box(
                                ox, oy, dx, dy, x0 + m, y0 + m, x0 + vs - m, y0 + vs - m, end_min
                            )
                            ia = max(da, in_lo)
                            ib = min(db, in_hi)
                            db = min(db, split_min)
                            for q in range(off[c], off[c + 1]):
                                own = i >= 0 and run_owner[q] == i
                                # Own boxes are tested by the outer part only.
                                mb = min(wb, split_max) if own else wb
                                if wa > mb:
                                    continue  # and the outer deep range [da, db] is empty too
                                lo_z = z_lo[q]
                                hi_z = z_hi[q]
                                # Every test below needs a ray height within the run at a t in [wa, mb].
                                z_min = oz + min(wa * vz_min, wa * vz_max, mb * vz_min, mb * vz_max)
                                z_max = oz + max(wa * vz_min, wa * vz_max, mb * vz_min, mb * vz_max)
                                if z_max < lo_z - m or z_min > hi_z + m:
                                    continue
                                # Each test as the range of the segments' vz = z_target - zo it holds for.
                                m_lo, m_hi = _slope_range(lo_z - m - oz, hi_z + m - oz, wa, mb)
                                solid = lo_z + m <= hi_z - m
                                d_lo, d_hi = _slope_range(lo_z + m - oz, hi_z - m - oz, da, db)
                                if not solid or da > db:
                                    d_lo, d_hi = 1.0, 0.0
                                i_lo, i_hi = _slope_range(lo_z + m - oz, hi_z - m - oz, ia, ib)
                                if own or not solid or ia > ib:
                                    i_lo, i_hi = 1.0, 0.0
                                r_a = g
                                r_b = e
                                if ascending:
                                    # Only the targets whose vz lies in the hull of the tests' ranges can pass one.
                                    v_lo = m_lo if wa <= mb else math.inf
                                    v_hi = m_hi if wa <= mb else -math.inf
                                    if d_lo <= d_hi:
                                        v_lo = min(v_lo, d_lo)
                                        v_hi = max(v_hi, d_hi)
                                    if i_lo <= i_hi:
                                        v_lo = min(v_lo, i_lo)
                                        v_hi = max(v_hi, i_hi)
                                    if not own and wa <= split_max and split_min <= wb:
                                        s_lo, s_hi = _slope_range(
                                            lo_z - m - oz, hi_z + m - oz, split_min, split_max
                                        )
                                        v_lo = min(v_lo, s_lo)
                                        v_hi = max(v_hi, s_hi)
                                    while r_a < e and vz_of[r_a] < v_lo:
                                        r_a += 1
                                    while r_b > r_a and vz_of[r_b - 1] > v_hi:
                                        r_b -= 1
                                for r in range(r_a, r_b):
                                    vz = vz_of[r]
                                    if m_lo <= vz <= m_hi:
                                        maybe[r] = True
                                    if d_lo <= vz <= d_hi and not deep[r]:
                                        deep[r] = True
                                        left -= 1
                                    if i_lo <= vz <= i_hi:
                                        deep_in[r] = True
                                    if not own and wa <= t_split[r] <= wb:
                                        zs = oz + t_split[r] * vz
                                        if lo_z - m <= zs <= hi_z + m:
                                            start_touch[r] = True
                if left == 0 or (tmax_x >= tb and tmax_y >= tb):
                    break  # every segment of the group is surely blocked, or the walk is done
                if tmax_x < tmax_y:
                    ix += step_x
                    tmax_x += tdelta_x
                    if ix < 0 or ix >= nx:
                        break
                else:
                    iy += step_y
                    tmax_y += tdelta_y
                    if iy < 0 or iy >= ny:
                        break
        for r in range(g, e):
            if deep[r] or (deep_in[r] and not start_touch[r]):
                out[r] = 0
            elif not maybe[r]:
                out[r] = 1
        g = e
    return out


def visible_cells(
    origin_xyz: np.ndarray, targets_xyz: np.ndarray, scene: ObstacleScene, owner: np.ndarray | None = None
) -> np.ndarray:
    """(N,) bool: the segment from ``origin_xyz`` to each target hits no obstacle box.

    ``owner (N,) int`` is the wall each target lies on (its own thick cells do
    not block it; -1 = test against every box).  Targets of wall ``i`` must lie
    inside its slab (wall cell centres do) and ``origin_xyz`` on its lit side.
    """
    origin = np.asarray(origin_xyz, dtype=np.float64).reshape(3)
    targets = np.ascontiguousarray(np.asarray(targets_xyz, dtype=np.float64).reshape(-1, 3))
    n = targets.shape[0]
    owner = np.full(n, -1, dtype=np.int64) if owner is None else np.asarray(owner, dtype=np.int64).reshape(n)
    if n == 0:
        return np.zeros(0, dtype=bool)
    if scene.columns is not None:
        sure = sure_visibility(origin, targets, owner, scene.columns, scene.slabs, END_GAP_M, SURE_MARGIN_M)
        cast = np.flatnonzero(sure < 0)
        visible = sure > 0
        if cast.size:
            visible[cast] = cast_visible(origin, targets[cast], scene, owner[cast])
        return visible
    return cast_visible(origin, targets, scene, owner)


def cast_visible(
    origin: np.ndarray, targets: np.ndarray, scene: ObstacleScene, owner: np.ndarray
) -> np.ndarray:
    """:func:`visible_cells` by ray casts alone (``origin (3,)``, ``targets (N, 3)``, ``owner (N,)`` int64)."""
    rays_out, need_out, rays_in, need_in = segment_rays(origin, targets, owner, scene.slabs, END_GAP_M)
    return ~occluded_rays(scene, rays_out, need_out, rays_in, need_in, owner)


def occluded_rays(
    scene: ObstacleScene,
    rays_out: np.ndarray,
    need_out: np.ndarray,
    rays_in: np.ndarray,
    need_in: np.ndarray,
    owner: np.ndarray,
) -> np.ndarray:
    """(N,) bool: the segments whose outer ray part (``need_out``) hits the whole scene or whose inner
    part (``need_in``, inside the target wall's slab) hits that wall's near scene, grouped by wall.

    An inner part that :func:`inner_parts_to_cast` shows clear of every near box is not cast."""
    blocked = np.zeros(need_out.shape[0], dtype=bool)
    idx = np.flatnonzero(need_out)
    if idx.size:
        blocked[idx] = _occluded(scene.full, rays_out[idx], scene.threads)
    idx, walls, bounds = inner_parts_to_cast(rays_in, need_in, blocked, owner, scene.footprints)
    for q in range(walls.size):
        near = scene.near[int(walls[q])]
        if near is not None:
            sel = idx[bounds[q] : bounds[q + 1]]
            blocked[sel] = _occluded(near, rays_in[sel], scene.threads)
    return blocked


@njit(cache=True, nogil=True)
def inner_parts_to_cast(rays_in, need_in, blocked, owner, footprints):
    """The inner segment parts to cast, grouped by wall: ``(idx, walls, bounds)``, wall ``walls[q]``'s
    parts are ``idx[bounds[q]:bounds[q + 1]]`` (ascending).

    Left out: parts not needed (``need_in`` False), segments already ``blocked``, and (with
    ``footprints``, a :class:`NearFootprints`) parts that stay at ``delta >= -FOOTPRINT_MARGIN_M / 2``
    and whose (u, z) box, dilated by FOOTPRINT_MARGIN_M, meets no bin holding a lit-side box of the
    wall's near scene (a segment part lies inside its endpoints' box, so it then misses every near box:
    the others lie at ``delta < -FOOTPRINT_MARGIN_M``).
    """
    n = need_in.shape[0]
    n_walls = 0
    for j in range(n):
        n_walls = max(n_walls, owner[j] + 1)
    counts = np.zeros(n_walls + 1, dtype=np.int64)
    cast = np.zeros(n, dtype=np.bool_)
    m = FOOTPRINT_MARGIN_M
    for j in range(n):
        if not need_in[j] or blocked[j] or owner[j] < 0:
            continue
        i = owner[j]
        if footprints is not None:
            nu = footprints.nu[i]
            if nu == 0:
                continue
            nz = footprints.nz[i]
            bin_m = footprints.bin_m
            ax = np.float64(rays_in[j, 0])
            ay = np.float64(rays_in[j, 1])
            az = np.float64(rays_in[j, 2])
            bx = ax + np.float64(rays_in[j, 3])
            by = ay + np.float64(rays_in[j, 4])
            bz = az + np.float64(rays_in[j, 5])
            px = footprints.p0[i, 0]
            py = footprints.p0[i, 1]
            tx = footprints.tangent[i, 0]
            ty = footprints.tangent[i, 1]
            nx = footprints.normal[i, 0]
            ny = footprints.normal[i, 1]
            if min((ax - px) * nx + (ay - py) * ny, (bx - px) * nx + (by - py) * ny) < -0.5 * m:
                cast[j] = True
                counts[i + 1] += 1
                continue
            ua = (ax - px) * tx + (ay - py) * ty
            ub = (bx - px) * tx + (by - py) * ty
            c_lo = max(0.0, math.floor((min(ua, ub) - m - footprints.u0[i]) / bin_m))
            c_hi = min(nu - 1.0, math.floor((max(ua, ub) + m - footprints.u0[i]) / bin_m))
            r_lo = max(0.0, math.floor((min(az, bz) - m - footprints.z0[i]) / bin_m))
            r_hi = min(nz - 1.0, math.floor((max(az, bz) + m - footprints.z0[i]) / bin_m))
            if c_lo > c_hi or r_lo > r_hi:
                continue
            a0 = int(r_lo)
            a1 = int(r_hi) + 1
            b0 = int(c_lo)
            b1 = int(c_hi) + 1
            sat = footprints.sat
            o = footprints.off[i]
            w = nu + 1
            if sat[o + a1 * w + b1] - sat[o + a0 * w + b1] - sat[o + a1 * w + b0] + sat[o + a0 * w + b0] == 0:
                continue
        cast[j] = True
        counts[i + 1] += 1
    for i in range(n_walls):
        counts[i + 1] += counts[i]
    fill = counts[:-1].copy()
    idx = np.empty(counts[n_walls], dtype=np.int64)
    for j in range(n):
        if cast[j]:
            idx[fill[owner[j]]] = j
            fill[owner[j]] += 1
    n_runs = 0
    for i in range(n_walls):
        if counts[i + 1] > counts[i]:
            n_runs += 1
    walls = np.empty(n_runs, dtype=np.int64)
    bounds = np.empty(n_runs + 1, dtype=np.int64)
    q = 0
    for i in range(n_walls):
        if counts[i + 1] > counts[i]:
            walls[q] = i
            bounds[q] = counts[i]
            q += 1
    bounds[n_runs] = counts[n_walls]
    return idx, walls, bounds


# ------------------------------------------------------------ floor-plan pre-check

PLAN_MARGIN_M = 1e-3
"""How far inside an obstacle voxel a segment point must be for the floor-plan test to call it blocked, metres."""


class PlanOccluders(NamedTuple):
    """Floor-plan columns of obstacle voxels that are solid at one height (a cheap, conservative occlusion test).

    Column ``(ix, iy)`` covers ``x in origin_x + [ix, ix + 1] * voxel_size`` (and y alike).  Where the
    column's obstacle voxels (B_other and every wall's thick cells) form an unbroken run through height
    ``z_m``, ``lo_z``/``hi_z`` are the bottom and top of that run; elsewhere ``lo_z = +inf``,
    ``hi_z = -inf``.  A segment from a point at ``z_m`` that passes through the inside of such a column
    while its height is inside the run goes through an obstacle box: it is blocked, whatever else the
    scene holds.  Only "blocked" is ever concluded from it; everything else is left to the ray casts.
    """

    origin_xy: np.ndarray
    """(2,) float64 corner of column (0, 0), metres."""
    voxel_size: float
    lo_z: np.ndarray
    """(nx, ny) float64, metres."""
    hi_z: np.ndarray
    """(nx, ny) float64, metres."""
    z_m: float


def build_plan_occluders(walls: WallSet, z_m: float) -> PlanOccluders:
    """The :class:`PlanOccluders` of ``walls`` at height ``z_m`` (the projector's optical centre)."""
    vs = float(walls.voxel_size)
    origin = np.asarray(walls.origin, dtype=np.float64)
    parts = [np.asarray(walls.other_ijk, dtype=np.int64).reshape(-1, 3)]
    parts += [np.asarray(w.thick_ijk, dtype=np.int64).reshape(-1, 3) for w in walls.walls]
    ijk = unique_cells(np.concatenate(parts))
    if ijk.shape[0] == 0:
        empty = np.zeros((0, 0))
        return PlanOccluders(origin[:2].copy(), vs, empty, empty.copy(), float(z_m))
    lo_ij = ijk[:, :2].min(0)
    nx, ny = (ijk[:, :2].max(0) - lo_ij + 1).tolist()
    k0 = math.floor((float(z_m) - origin[2]) / vs)
    keys = np.sort(_pack(ijk))
    # Columns with a voxel at the height, then the run grown down and up one layer at a time.
    cols = np.unique(ijk[ijk[:, 2] == k0, :2], axis=0)
    lo_z = np.full((nx, ny), np.inf)
    hi_z = np.full((nx, ny), -np.inf)
    if cols.shape[0]:

        def present(k: np.ndarray) -> np.ndarray:
            q = _pack(np.column_stack([cols, k]))
            pos = np.minimum(np.searchsorted(keys, q), keys.size - 1)
            return keys[pos] == q

        k_lo = np.full(cols.shape[0], k0, dtype=np.int64)
        k_hi = k_lo.copy()
        grow = np.ones(cols.shape[0], dtype=bool)
        while grow.any():
            grow &= present(k_lo - 1)
            k_lo -= grow
        grow = np.ones(cols.shape[0], dtype=bool)
        while grow.any():
            grow &= present(k_hi + 1)
            k_hi += grow
        ix, iy = (cols - lo_ij).T
        lo_z[ix, iy] = origin[2] + k_lo * vs
        hi_z[ix, iy] = origin[2] + (k_hi + 1) * vs
    return PlanOccluders(origin[:2] + lo_ij * vs, vs, lo_z, hi_z, float(z_m))


@njit(cache=True, nogil=True)
def plan_blocked_heights(plan, slabs, i, px, py, zo, tx, ty, z_need_lo, z_need_hi):
    """Target heights ``[lo, hi]`` whose segment from ``(px, py, zo)`` to ``(tx, ty, z)`` is surely blocked.

    ``plan`` is a :class:`PlanOccluders`.  The target lies on wall ``i``'s line (``slabs``: its ``p0``, unit
    normal ``n`` and slab half-width); only plan columns
    entirely outside that slab count, so the wall's own thick cells never block.  A column counts when the
    segment's point halfway through it lies at least PLAN_MARGIN_M inside the column and inside its solid
    run.  The walk stops once ``[z_need_lo, z_need_hi]`` is covered.  ``lo > hi``: nothing is surely blocked.
    """
    p0x, p0y = slabs.p0[i, 0], slabs.p0[i, 1]
    nx, ny = slabs.normal[i, 0], slabs.normal[i, 1]
    slab = slabs.slab_m[i]
    ox, oy = plan.origin_xy[0], plan.origin_xy[1]
    vs, lo_z, hi_z = plan.voxel_size, plan.lo_z, plan.hi_z
    m = PLAN_MARGIN_M
    blo = math.inf
    bhi = -math.inf
    d0 = (px - p0x) * nx + (py - p0y) * ny
    n_x, n_y = lo_z.shape[0], lo_z.shape[1]
    if d0 <= slab or n_x == 0:
        return blo, bhi
    t_stop = 1.0 - slab / d0
    dx = tx - px
    dy = ty - py
    # Clip the 2D segment to the raster box.
    t0, t1 = segment_box(px, py, dx, dy, ox, oy, ox + n_x * vs, oy + n_y * vs, t_stop)
    if t0 >= t1:
        return blo, bhi
    ix, iy, step_x, step_y, tmax_x, tmax_y, tdelta_x, tdelta_y = _grid_walk_start(
        px, py, dx, dy, t0, ox, oy, vs, n_x, n_y
    )
    corner_lo = vs * (min(0.0, nx) + min(0.0, ny))
    t = t0
    while t < t1:
        t_next = min(tmax_x, tmax_y, t1)
        lo = lo_z[ix, iy]
        hi = hi_z[ix, iy]
        if lo + m <= zo and zo <= hi - m and t_next > t:
            cx0 = ox + ix * vs
            cy0 = oy + iy * vs
            if (cx0 - p0x) * nx + (cy0 - p0y) * ny + corner_lo > slab:
                s = 0.5 * (t + t_next)
                qx = px + dx * s
                qy = py + dy * s
                if s > 0.0 and cx0 + m <= qx <= cx0 + vs - m and cy0 + m <= qy <= cy0 + vs - m:
                    blo = min(blo, zo + (lo + m - zo) / s)
                    bhi = max(bhi, zo + (hi - m - zo) / s)
                    if blo <= z_need_lo and bhi >= z_need_hi:
                        break
        if tmax_x < tmax_y:
            ix += step_x
            t = tmax_x
            tmax_x += tdelta_x
            if ix < 0 or ix >= n_x:
                break
        else:
            iy += step_y
            t = tmax_y
            tmax_y += tdelta_y
            if iy < 0 or iy >= n_y:
                break
    return blo, bhi
