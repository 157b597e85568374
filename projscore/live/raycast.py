"""Ray tests of many positions at once, and which (position, wall cell) rays a map change can affect.

A wall cell's visibility from a position is the outcome of the segment tests of
:func:`projscore.visibility.visible_cells` against the obstacle scenes (Open3D's Embree scenes, built
with Embree's robust flag, so a segment's outcome is the OR of exact per-triangle tests).  A changed
voxel (added or removed obstacle) adds or removes only triangles inside its own closed box (the faces
it shares with neighbours are on that box too), so a segment that misses the box, dilated by
:data:`BOX_MARGIN_M`, keeps its outcome.  :func:`rays_through_boxes` lists, from the geometry alone,
every in-range segment of every position that meets a box; only those are cast again.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..types import WallSet
from ..visibility import (
    END_GAP_M,
    SLAB_MARGIN_M,
    ObstacleScene,
    near_extent,
    obstacle_cells,
    obstacle_columns,
    occluded_rays,
    raycasting_scene,
    segment_box,
    segment_rays,
    wall_tangents,
    xy_corners,
)

BOX_MARGIN_M = 1e-4
"""Dilation of a changed voxel's box for the segment test, metres (far above float rounding)."""
BLOCK_CELLS = 4
"""Changed voxels are grouped in blocks of this many cells a side for the segment test."""


# ------------------------------------------------------------------ the obstacle scenes, part by part


def near_keep(
    walls: WallSet, i: int, slab_m: float, ijk: np.ndarray, owner: np.ndarray, reach_m: float
) -> np.ndarray:
    """(n,) bool: the cells of wall ``i``'s near scene, by the rule of
    :func:`projscore.visibility.build_obstacle_scene` (not own, reaching into the slab strip)."""
    w = walls.walls[i]
    origin = np.asarray(walls.origin, dtype=np.float64)
    corners = xy_corners(ijk, origin, float(walls.voxel_size))
    p0 = np.asarray(w.p0, dtype=np.float64)
    normal = np.asarray(w.normal, dtype=np.float64)
    tvec = np.asarray(w.p1, dtype=np.float64) - p0
    tvec = tvec / max(np.linalg.norm(tvec), 1e-12)
    delta = (corners - p0) @ normal
    u = (corners - p0) @ tvec
    s = float(slab_m)
    return (
        (owner != i)
        & (delta.min(1) <= s + SLAB_MARGIN_M)
        & (delta.max(1) >= -s - SLAB_MARGIN_M)
        & (u.max(1) >= -reach_m)
        & (u.min(1) <= w.length_m + reach_m)
    )


def updated_scene(
    old: ObstacleScene, walls: WallSet, changed_ijk: np.ndarray, reach_m: float
) -> tuple[ObstacleScene, np.ndarray]:
    """The obstacle scene of ``walls`` (same walls as ``old``'s, other cells changed by ``changed_ijk``)
    and the walls whose near scene was rebuilt.  Equal to ``build_obstacle_scene(walls, reach_m)``: the full
    scene from every cell, each near scene whose strip holds a changed cell from its cells, the others kept."""
    ijk, owner = obstacle_cells(walls)
    vs = float(walls.voxel_size)
    origin = np.asarray(walls.origin, dtype=np.float64)
    full = raycasting_scene(ijk, origin, vs)
    near = list(old.near)
    rebuilt = []
    changed = np.asarray(changed_ijk, dtype=np.int64).reshape(-1, 3)
    ch_owner = np.full(changed.shape[0], -1, dtype=np.int64)
    for i in range(len(walls.walls)):
        if not near_keep(walls, i, old.slabs.slab_m[i], changed, ch_owner, reach_m).any():
            continue
        keep = near_keep(walls, i, old.slabs.slab_m[i], ijk, owner, reach_m)
        near[i] = raycasting_scene(ijk[keep], origin, vs) if keep.any() else None
        rebuilt.append(i)
    columns = obstacle_columns(ijk, owner, origin, vs, wall_tangents(walls), near_extent(walls, reach_m))
    scene = ObstacleScene(full, near, old.slabs, int(ijk.shape[0]), old.threads, columns=columns)
    return scene, np.array(rebuilt, dtype=np.int64)


# ------------------------------------------------------------------ many origins


@njit(cache=True, nogil=True)
def _rays_many(origins, group, targets, owner, slabs, end_gap):
    """:func:`projscore.visibility.segment_rays` of each target from ``origins[group[j]]`` (same floats)."""
    n = targets.shape[0]
    rays_out = np.zeros((n, 6), dtype=np.float32)
    rays_in = np.zeros((n, 6), dtype=np.float32)
    need_out = np.zeros(n, dtype=np.bool_)
    need_in = np.zeros(n, dtype=np.bool_)
    a = 0
    while a < n:
        b = a
        while b < n and group[b] == group[a]:
            b += 1
        ro, no, ri, ni = segment_rays(origins[group[a]], targets[a:b], owner[a:b], slabs, end_gap)
        rays_out[a:b] = ro
        rays_in[a:b] = ri
        need_out[a:b] = no
        need_in[a:b] = ni
        a = b
    return rays_out, need_out, rays_in, need_in


def visible_many(
    origins: np.ndarray, group: np.ndarray, targets: np.ndarray, owner: np.ndarray, scene: ObstacleScene
) -> np.ndarray:
    """(N,) bool: :func:`projscore.visibility.visible_cells` of target ``j`` from ``origins[group[j]]``.

    ``group`` must be sorted; the rays are the same floats as the single-origin call, so are the outcomes.
    """
    n = targets.shape[0]
    if n == 0:
        return np.zeros(0, dtype=bool)
    rays_out, need_out, rays_in, need_in = _rays_many(
        np.ascontiguousarray(origins, dtype=np.float64), np.asarray(group, np.int64),
        np.ascontiguousarray(targets, dtype=np.float64), np.asarray(owner, np.int64), scene.slabs, END_GAP_M,
    )  # fmt: skip
    return ~occluded_rays(scene, rays_out, need_out, rays_in, need_in, np.asarray(owner, np.int64))


# ------------------------------------------------------------------ which rays meet changed boxes


@njit(cache=True, nogil=True)
def _target_heights(t0, t1, zo, zlo, zhi):
    """Heights ``[z_min, z_max]`` of the targets on a vertical line whose segment from height ``zo`` meets the
    box ``[zlo, zhi]`` while its floor-plane path is inside the box's rectangle (``t in [t0, t1]``)."""
    if t1 <= 0.0:  # only the start point is over the footprint
        return (-np.inf, np.inf) if zlo <= zo <= zhi else (np.inf, -np.inf)
    if zlo < zo:
        lo = -np.inf if t0 <= 0.0 else zo + (zlo - zo) / t0
    else:
        lo = zo + (zlo - zo) / t1
    if zhi > zo:
        hi = np.inf if t0 <= 0.0 else zo + (zhi - zo) / t0
    else:
        hi = zo + (zhi - zo) / t1
    return lo, hi


@njit(cache=True, nogil=True)
def _rays_through(xy, zo, cells, reach_m, cluster_lo, cluster_hi, out_p, out_j, out_w):
    """Fill (as far as they go) and count the (position, cell, wall) triples whose segment meets a box
    ``[cluster_lo[q], cluster_hi[q]]`` (see :func:`rays_through_boxes`).

    Per wall column the targets are on a vertical line; the targets whose segment meets a box are those
    with a height in an interval (:func:`_target_heights`), so each column costs one interval per box
    whose rectangle its floor-plane segment crosses.
    """
    n = 0
    n_walls = cells.nv.shape[0]
    n_clusters = cluster_lo.shape[0]
    all_lo = cluster_lo[0].copy()
    all_hi = cluster_hi[0].copy()
    for q in range(n_clusters):
        for a in range(3):
            all_lo[a] = min(all_lo[a], cluster_lo[q, a])
            all_hi[a] = max(all_hi[a], cluster_hi[q, a])
    max_rows = 0
    for i in range(n_walls):
        max_rows = max(max_rows, cells.nv[i])
    hit_row = np.zeros(max_rows + 1, dtype=np.bool_)
    eps = 1e-9
    for p in range(xy.shape[0]):
        px = xy[p, 0]
        py = xy[p, 1]
        for i in range(n_walls):
            p0x, p0y, _tx, _ty, nx, ny = cells.line[i]
            if (px - p0x) * nx + (py - p0y) * ny <= -1e-9:  # wrong side: never a candidate wall
                continue
            nv = cells.nv[i]
            nu = cells.nu[i]
            g0 = cells.grid_off[i]
            r0 = cells.row_off[i]
            r2 = (reach_m[i] + 1e-6) ** 2
            z_first = cells.row_z[r0]
            vs = (cells.row_z[r0 + nv - 1] - z_first) / (nv - 1) if nv > 1 else 1.0
            for c in range(nu):
                cx = cells.cell_xy[g0 + c, 0]
                cy = cells.cell_xy[g0 + c, 1]
                rho2 = (cx - px) ** 2 + (cy - py) ** 2
                if rho2 > r2:
                    continue
                ux = cx - px
                uy = cy - py
                t0, t1 = segment_box(px, py, ux, uy, all_lo[0], all_lo[1], all_hi[0], all_hi[1], 1.0)
                if t0 > t1:
                    continue
                any_row = False
                for r in range(nv):
                    hit_row[r] = False
                for q in range(n_clusters):
                    lo_q = cluster_lo[q]
                    hi_q = cluster_hi[q]
                    t0, t1 = segment_box(px, py, ux, uy, lo_q[0], lo_q[1], hi_q[0], hi_q[1], 1.0)
                    if t0 > t1:
                        continue
                    zl, zh = _target_heights(t0, t1, zo, cluster_lo[q, 2], cluster_hi[q, 2])
                    if zh < z_first - eps or zl > cells.row_z[r0 + nv - 1] + eps:
                        continue
                    # Rows are one voxel apart: the rows in [zl, zh], with one row of slack each side.
                    ra = 0 if zl == -np.inf else max(0, int(math.floor((zl - z_first) / vs)))
                    rb = nv - 1 if zh == np.inf else min(nv - 1, int(math.ceil((zh - z_first) / vs)))
                    for r in range(ra, rb + 1):
                        z = cells.row_z[r0 + r]
                        if z >= zl - eps and z <= zh + eps:
                            hit_row[r] = True
                            any_row = True
                if not any_row:
                    continue
                for r in range(nv):
                    if not hit_row[r]:
                        continue
                    j = g0 + r * nu + c
                    if not cells.thin[j] or rho2 + (cells.cell_z[j] - zo) ** 2 > r2:
                        continue
                    if n < out_p.shape[0]:
                        out_p[n] = p
                        out_j[n] = j
                        out_w[n] = i
                    n += 1
    return n


def _clusters(ijk: np.ndarray, size: int) -> list[np.ndarray]:
    """Changed cells grouped by the coarse block (``size`` cells a side) they fall in."""
    block = np.floor_divide(ijk, size)
    _, inverse = np.unique(block, axis=0, return_inverse=True)
    return [ijk[inverse.ravel() == g] for g in range(int(inverse.max()) + 1)] if len(ijk) else []


def rays_through_boxes(
    xy: np.ndarray,
    optical_z: float,
    cells,
    reach_m: np.ndarray,
    boxes_ijk: np.ndarray,
    origin: np.ndarray,
    voxel_size: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position index, flat wall cell, wall) of segments from a position of ``xy`` (P, 2) at ``optical_z``
    to a thin cell of a wall it may see (lit side, within the wall's reach), sorted by position: every
    segment that meets the box of a voxel of ``boxes_ijk`` dilated by :data:`BOX_MARGIN_M`, and maybe a few
    more.  The voxels are grouped in blocks of ``BLOCK_CELLS`` a side and a segment is listed when it meets
    the (dilated) bounding box of a block's changed voxels, which holds each of them: a superset, found
    with one interval of target heights per block and wall column.  Every ray whose outcome a change of
    those voxels can alter is listed."""
    ijk = np.asarray(boxes_ijk, dtype=np.int64).reshape(-1, 3)
    empty = np.zeros(0, np.int64)
    if ijk.shape[0] == 0 or xy.shape[0] == 0 or cells.nv.shape[0] == 0:
        return empty, empty, empty
    vs = float(voxel_size)
    groups = _clusters(ijk, BLOCK_CELLS)
    c_lo = np.array([origin + g.min(0) * vs - BOX_MARGIN_M for g in groups])
    c_hi = np.array([origin + (g.max(0) + 1) * vs + BOX_MARGIN_M for g in groups])
    args = (
        np.ascontiguousarray(xy, np.float64),
        float(optical_z),
        cells,
        np.asarray(reach_m, np.float64),
        c_lo,
        c_hi,
    )
    cap = 1 << 18
    while True:
        out_p, out_j, out_w = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap, np.int64)
        n = _rays_through(*args, out_p, out_j, out_w)
        if n <= cap:
            return out_p[:n], out_j[:n], out_w[:n]
        cap = n


def plan_may_change(plan, walls: WallSet, changed_ijk: np.ndarray) -> bool:
    """Can ``build_plan_occluders(walls, plan.z_m)`` differ from ``plan`` (built before ``changed_ijk``
    changed)?  Only a column holding a changed voxel can change, and only if it holds an obstacle voxel at
    the optical centre's layer (a run through that height) before or after, or the raster's extent changes."""
    changed = np.asarray(changed_ijk, dtype=np.int64).reshape(-1, 3)
    if changed.shape[0] == 0:
        return False
    ijk, _owner = obstacle_cells(walls)
    if ijk.shape[0] == 0 or plan.lo_z.size == 0:
        return True
    vs = float(walls.voxel_size)
    origin = np.asarray(walls.origin, dtype=np.float64)
    lo_ij = ijk[:, :2].min(0)
    shape = tuple((ijk[:, :2].max(0) - lo_ij + 1).tolist())
    if shape != plan.lo_z.shape or not np.array_equal(origin[:2] + lo_ij * vs, plan.origin_xy):
        return True
    k0 = math.floor((float(plan.z_m) - origin[2]) / vs)
    if (changed[:, 2] == k0).any():
        return True
    at_k0 = ijk[ijk[:, 2] == k0, :2]
    cols = np.unique(changed[:, :2], axis=0)
    key = lambda a: (a[:, 0] << 21) ^ (a[:, 1] + (1 << 20))  # noqa: E731
    return bool(np.isin(key(cols), key(at_k0)).any())
