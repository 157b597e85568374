"""Largest 16:9 image on a wall's cell grid (paper 3.1.3, supplementary 1.2).

A wall is a grid of cells: rows ``r`` up (z), columns ``c`` along the wall
(``u`` from p0 to p1), one voxel edge per cell.  A cell is *usable* from a
projector position when it is lit (see :mod:`projscore.score`).  The image is
an axis-aligned rectangle of the aspect ``aw:ah`` inside the union of usable
cells.

Exact rule on the grid
----------------------
The largest axis-aligned rectangle of a fixed aspect inside a union of grid
cells can always be slid left and down onto cell boundaries without leaving
the union, so it lies in a *block* of ``ceil(H)`` rows by ``ceil(W)`` columns
(``W``, ``H`` in cell units).  The candidate image sizes are therefore

* height-limited: ``h`` rows, ``ceil(aw*h/ah)`` columns, image width ``aw*h/ah`` cells;
* width-limited: ``w`` columns, ``ceil(ah*w/aw)`` rows, image width ``w`` cells;

and every candidate is a *minimal block* of one of these sizes at a cell
position ``(r0, c0)``; the image is centred in its block.  A block is a
candidate for yaw ``k`` when

1. every cell of the block is usable,
2. every column of the block lies in the yaw's horizontal window (the columns
   whose centre azimuth is within ``hfov/2`` of the yaw; contiguous along a
   straight wall),
3. the elevations of its cell centres span at most the vertical field of view
   (so one tilt shows all of it; each usable cell is already inside the range
   reachable with some tilt, so such a tilt exists), and
4. the focus factor at its centre is positive (``|d - d_opt| < d_tol``), unless
   the projector has auto-focus.

Per yaw the largest image size with a candidate wins; among its candidates the
one with the highest angle x distance factor (factors within a relative 1e-9
count as equal), then the lowest row, then the lowest column.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FACTOR_TIE_REL = 1e-9
"""Factors within this relative difference of the best count as equal (then lowest row, column)."""


def image_sizes(max_rows: int, max_cols: int, aspect_w: int, aspect_h: int) -> tuple[np.ndarray, ...]:
    """Candidate minimal blocks, largest image first.

    Returns ``rows (S,) int64``, ``cols (S,) int64`` (block size in cells) and
    ``width_cells (S,) float64`` (image width in cell units; height is
    ``width_cells * aspect_h / aspect_w``).
    """
    blocks: dict[tuple[int, int], float] = {}
    for h in range(1, max_rows + 1):
        w = -(-aspect_w * h // aspect_h)
        if w <= max_cols:
            blocks[(h, w)] = aspect_w * h / aspect_h
    for w in range(1, max_cols + 1):
        h = -(-aspect_h * w // aspect_w)
        if h <= max_rows:
            blocks[(h, w)] = float(w)
    items = sorted(blocks.items(), key=lambda kv: (-kv[1], kv[0]))
    rows = np.array([k[0] for k, _ in items], dtype=np.int64)
    cols = np.array([k[1] for k, _ in items], dtype=np.int64)
    width = np.array([v for _, v in items], dtype=np.float64)
    return rows, cols, width


@njit(cache=True)
def _summed_area(usable: np.ndarray) -> np.ndarray:
    nv, nu = usable.shape
    sat = np.zeros((nv + 1, nu + 1), dtype=np.int32)
    for r in range(nv):
        acc = 0
        for c in range(nu):
            acc += 1 if usable[r, c] else 0
            sat[r + 1, c + 1] = sat[r, c + 1] + acc
    return sat


@njit(cache=True)
def _factors(uc, zc, px, py, zo, p0x, p0y, tx, ty, nx, ny, d_opt, d_tol, autofocus):
    """(angle x distance factor, distance factor) of an image centred at wall coordinates (uc, zc)."""
    cx = p0x + tx * uc
    cy = p0y + ty * uc
    rx = cx - px
    ry = cy - py
    rho = math.sqrt(rx * rx + ry * ry)
    if rho <= 0.0:
        return 0.0, 0.0
    cos_inc = abs(rx * nx + ry * ny) / rho
    if autofocus:
        dist_f = 1.0
    else:
        dz = zc - zo
        d = math.sqrt(rho * rho + dz * dz)
        dist_f = 1.0 - min(1.0, abs(d - d_opt) / d_tol)
    return cos_inc * dist_f, dist_f


@njit(cache=True)
def _span_ok(el, r0, r1, c0, c1, foot_c, dz_top, dz_bot, vfov):
    """Elevation span of the block's cell centres <= vfov (closed form: rho is convex along the wall)."""
    near = int(round(foot_c))
    if near < c0:
        near = c0
    elif near > c1:
        near = c1
    if dz_top >= 0.0:
        top = el[r1, near]
    else:
        top = max(el[r1, c0], el[r1, c1])
    if dz_bot >= 0.0:
        bot = min(el[r0, c0], el[r0, c1])
    else:
        bot = el[r0, near]
    return top - bot <= vfov


@njit(cache=True)
def _feasible(sat, el, row_z, col_u, r0, c0, h, w, foot_c, zo, vfov, geo, d_opt, d_tol, autofocus):
    r1 = r0 + h - 1
    c1 = c0 + w - 1
    cnt = sat[r1 + 1, c1 + 1] - sat[r0, c1 + 1] - sat[r1 + 1, c0] + sat[r0, c0]
    if cnt != h * w:
        return False, 0.0
    if not _span_ok(el, r0, r1, c0, c1, foot_c, row_z[r1] - zo, row_z[r0] - zo, vfov):
        return False, 0.0
    uc = 0.5 * (col_u[c0] + col_u[c1])
    zc = 0.5 * (row_z[r0] + row_z[r1])
    f, dist_f = _factors(
        uc, zc, geo[0], geo[1], zo, geo[2], geo[3], geo[4], geo[5], geo[6], geo[7], d_opt, d_tol, autofocus
    )
    if dist_f <= 0.0:
        return False, 0.0
    return True, f


@njit(cache=True)
def search_wall(
    usable,
    el,
    row_z,
    col_u,
    win_lo,
    win_hi,
    sizes_rows,
    sizes_cols,
    foot_c,
    zo,
    vfov,
    geo,
    d_opt,
    d_tol,
    autofocus,
    out_size,
    out_r0,
    out_c0,
    out_factor,
):
    """Best image per yaw on one wall (rule in the module doc); results go into the ``out_*`` arrays.

    ``win_lo/win_hi (K,)`` are the first and last column of each yaw's window
    (``hi < lo``: empty); ``geo`` is ``(px, py, p0x, p0y, tx, ty, nx, ny)``;
    ``foot_c`` is the (fractional) column of the foot of the perpendicular from
    the projector to the wall line.  ``out_size[k] = -1`` when nothing fits.
    """
    n_yaw = win_lo.shape[0]
    search_wall_bounded(
        usable, el, row_z, col_u, win_lo, win_hi, sizes_rows, sizes_cols, foot_c, zo, vfov, geo, d_opt, d_tol,
        autofocus, np.zeros(sizes_rows.shape[0]), np.ones(n_yaw), np.zeros(n_yaw),
        out_size, out_r0, out_c0, out_factor,
    )  # fmt: skip


@njit(cache=True)
def search_wall_bounded(
    usable,
    el,
    row_z,
    col_u,
    win_lo_in,
    win_hi_in,
    sizes_rows,
    sizes_cols,
    foot_c,
    zo,
    vfov,
    geo,
    d_opt,
    d_tol,
    autofocus,
    sizes_area,
    factor_bound,
    score_floor,
    out_size,
    out_r0,
    out_c0,
    out_factor,
):
    """:func:`search_wall` that gives up on a yaw once its image can no longer reach a score.

    Yaw ``k`` is abandoned (``out_size[k] = -1``) at the first size ``s`` with
    ``sizes_area[s] * factor_bound[k] < score_floor[k]``: with ``factor_bound``
    an upper bound of the angle x distance factor of every block in the yaw's
    window, no image of this size or smaller can score ``score_floor[k]`` or
    more.  Results of the other yaws are exactly those of :func:`search_wall`.
    """
    nv, nu = usable.shape
    n_yaw = win_lo_in.shape[0]
    win_lo = win_lo_in.copy()
    win_hi = win_hi_in.copy()
    for k in range(n_yaw):
        out_size[k] = -1
        out_r0[k] = -1
        out_c0[k] = -1
        out_factor[k] = 0.0
    if nv == 0 or nu == 0:
        return
    sat = _summed_area(usable)
    unresolved = 0
    max_width = 0
    for k in range(n_yaw):
        width = win_hi[k] - win_lo[k] + 1
        if width > 0:
            unresolved += 1
            if width > max_width:
                max_width = width
    if unresolved == 0 or sat[nv, nu] == 0:
        return
    # A block's elevation span is at least that of one of its columns, and a column's span is smallest at
    # the wall end farthest from the projector: taller blocks than fit there can never fit.
    far_c = 0 if abs(foot_c) > abs(foot_c - (nu - 1)) else nu - 1
    h_cap = 0
    r_lo = 0
    for r_hi in range(nv):
        while el[r_hi, far_c] - el[r_lo, far_c] > vfov:
            r_lo += 1
        if r_hi - r_lo + 1 > h_cap:
            h_cap = r_hi - r_lo + 1
    feas = np.zeros(nu + 1, dtype=np.int32)  # prefix counts of feasible c0
    for s in range(sizes_rows.shape[0]):
        for k in range(n_yaw):
            if (
                out_size[k] < 0
                and win_hi[k] >= win_lo[k]
                and sizes_area[s] * factor_bound[k] < score_floor[k]
            ):
                win_hi[k] = win_lo[k] - 1
                unresolved -= 1
        if unresolved == 0:
            break
        h = sizes_rows[s]
        w = sizes_cols[s]
        if h > nv or h > h_cap or w > nu or w > max_width:
            continue
        if sat[nv, nu] < h * w:
            continue
        feas[0] = 0
        for c0 in range(nu - w + 1):
            ok = False
            for r0 in range(nv - h + 1):
                good, _f = _feasible(
                    sat, el, row_z, col_u, r0, c0, h, w, foot_c, zo, vfov, geo, d_opt, d_tol, autofocus
                )
                if good:
                    ok = True
                    break
            feas[c0 + 1] = feas[c0] + (1 if ok else 0)
        for c0 in range(nu - w + 1, nu):
            feas[c0 + 1] = feas[c0]
        if feas[nu] == 0:
            continue
        max_width = 0
        for k in range(n_yaw):
            if out_size[k] >= 0:
                continue
            lo = win_lo[k]
            last = win_hi[k] - w + 1
            width = win_hi[k] - lo + 1
            if width <= 0:
                continue
            if last >= lo and feas[last + 1] - feas[lo] > 0:
                out_size[k] = s
                unresolved -= 1
            elif width > max_width:
                max_width = width
        if unresolved == 0:
            break
    # Placement: the best factor among the winning size's candidates inside the window.
    for k in range(n_yaw):
        s = out_size[k]
        if s < 0:
            continue
        h = sizes_rows[s]
        w = sizes_cols[s]
        lo = win_lo[k]
        last = win_hi[k] - w + 1
        best = -1.0
        for r0 in range(nv - h + 1):
            for c0 in range(lo, last + 1):
                good, f = _feasible(
                    sat, el, row_z, col_u, r0, c0, h, w, foot_c, zo, vfov, geo, d_opt, d_tol, autofocus
                )
                if good and f > best:
                    best = f
        thresh = best * (1.0 - FACTOR_TIE_REL)
        found = False
        for r0 in range(nv - h + 1):
            for c0 in range(lo, last + 1):
                good, f = _feasible(
                    sat, el, row_z, col_u, r0, c0, h, w, foot_c, zo, vfov, geo, d_opt, d_tol, autofocus
                )
                if good and f >= thresh:
                    out_r0[k] = r0
                    out_c0[k] = c0
                    out_factor[k] = f
                    found = True
                    break
            if found:
                break
