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
2. the focus factor at its centre is positive (``|d - d_opt| < d_tol``), unless
   the projector has auto-focus, and
3. the image fits in one projector frame (:func:`image_fits`): with the pan
   fixed so that the optical axis heads along the yaw, some tilt in the PTU's
   range puts the image's four outer corners (3D points on the wall plane)
   inside the pinhole image with positive depth.  The image and the frame are
   convex and the image is planar, so that is the whole image inside the frame.

Fit test, closed form
---------------------
Seen from the optical centre in the panned frame (forward ``f``, left ``l``,
up ``v``; ``r = hypot(f, v)``, ``phi = atan2(v, f)``), tilting up by ``t`` gives
the OpenCV optical coordinates ``x = -l``, ``y = -(v cos t - f sin t) =
-r sin(phi - t)``, ``z = f cos t + v sin t = r cos(phi - t)``.  Inside the image
means ``tan_lo <= -y / z <= tan_hi`` (the image's lower and upper edges:
:attr:`ProjectorConfig.vfov_bounds_rad`, lens offset included) and
``|x| / z <= tan_h`` (``tan_h = width_px / 2 / fx``), i.e. ``phi - t`` in
``[atan(tan_lo), atan(tan_hi)]`` and ``cos(phi - t) >= |l| / (tan_h r)``: one
interval of tilts per corner.  The block fits when the four intervals and the
tilt range meet.  Tilts are taken in ``[-pi/2, pi/2]``, where ``phi - t`` is
unambiguous (a wider configured range is clipped to it); the optical centre is
on the pan and tilt axes (``optical_offset_m`` zero, as everywhere in the
scorer).

Per yaw the largest image size with a candidate wins; among its candidates the
one with the highest angle x distance factor (factors within a relative 1e-9
count as equal), then the lowest row, then the lowest column.

The search only looks at the columns of a per-yaw window (first to last column
whose centre can be inside the frame at some tilt and image height; see
:func:`projscore.score`), which holds every column of every fitting block, so
the window changes no result.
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
def image_fits(u_a, u_b, z_a, z_b, px, py, zo, p0x, p0y, tx, ty, cos_yaw, sin_yaw, fit):
    """Whether the wall rectangle ``u in [u_a, u_b]``, ``z in [z_a, z_b]`` fits one projector frame.

    ``fit`` is ``(tan_h, atan(tan_lo), atan(tan_hi), tilt_lo_rad, tilt_hi_rad, _, _, tan(vfov))`` (module doc,
    "Fit test"); the wall line is ``(p0x, p0y) + u (tx, ty)``, the optical centre ``(px, py, zo)`` and
    the optical axis heads along ``(cos_yaw, sin_yaw)`` before the tilt.
    """
    tan_h = fit[0]
    a_lo = fit[1]
    a_hi = fit[2]
    t_lo = fit[3]
    t_hi = fit[4]
    tan_span = fit[7]
    # Trig-free necessary conditions first (they reject most blocks; margins keep them from rejecting
    # anything the exact test below accepts): each corner within the side planes' reach
    # |l| <= tan_h * hypot(f, v), and the top and bottom corners of each side (same f, l) at most the
    # vertical field of view apart as seen from the optical centre.
    tan_h2 = tan_h * tan_h * (1.0 + 1e-9)
    v_a = z_a - zo
    v_b = z_b - zo
    for side in range(2):
        u = u_a if side == 0 else u_b
        dx = p0x + tx * u - px
        dy = p0y + ty * u - py
        f = dx * cos_yaw + dy * sin_yaw
        left = dy * cos_yaw - dx * sin_yaw
        l2 = left * left
        if l2 > tan_h2 * (f * f + v_a * v_a) + 1e-300 or l2 > tan_h2 * (f * f + v_b * v_b) + 1e-300:
            return False
        if f > 0.0 and tan_span > 0.0:
            den = f * f + v_a * v_b
            if den <= 0.0 or f * (v_b - v_a) > tan_span * den * (1.0 + 1e-9):
                return False
    for i in range(4):
        u = u_a if (i & 1) == 0 else u_b
        z = z_a if i < 2 else z_b
        dx = p0x + tx * u - px
        dy = p0y + ty * u - py
        v = z - zo
        f = dx * cos_yaw + dy * sin_yaw
        left = dy * cos_yaw - dx * sin_yaw
        r = math.sqrt(f * f + v * v)
        if r <= 0.0:
            return False
        q = abs(left) / (tan_h * r)
        if q > 1.0:
            return False
        half = math.acos(q)
        hi = min(a_hi, half)
        lo = max(a_lo, -half)
        if lo > hi:
            return False
        phi = math.atan2(v, f)
        t_lo = max(t_lo, phi - hi)
        t_hi = min(t_hi, phi - lo)
        if t_lo > t_hi:
            return False
    return True


@njit(cache=True)
def _base(sat, row_z, col_u, r0, c0, h, w, zo, geo, d_opt, d_tol, autofocus):
    """(every cell usable and centre in focus?, factor) of the block ``(r0, c0, h, w)``; no fit test."""
    r1 = r0 + h - 1
    c1 = c0 + w - 1
    cnt = sat[r1 + 1, c1 + 1] - sat[r0, c1 + 1] - sat[r1 + 1, c0] + sat[r0, c0]
    if cnt != h * w:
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
def _fits_block(row_z, col_u, r0, c0, h, w, half_w, half_h, zo, geo, cos_yaw, sin_yaw, fit):
    """:func:`image_fits` of the image (half sizes ``half_w, half_h``) centred in the block."""
    uc = 0.5 * (col_u[c0] + col_u[c0 + w - 1])
    zc = 0.5 * (row_z[r0] + row_z[r0 + h - 1])
    return image_fits(
        uc - half_w, uc + half_w, zc - half_h, zc + half_h, geo[0], geo[1], zo, geo[2], geo[3], geo[4], geo[5],
        cos_yaw, sin_yaw, fit,
    )  # fmt: skip


@njit(cache=True)
def _feasible(sat, row_z, col_u, r0, c0, h, w, half_w, half_h, zo, geo, cos_yaw, sin_yaw, fit, d_opt, d_tol,
              autofocus):  # fmt: skip
    """(candidate?, factor) of the block ``(r0, c0, h, w)`` whose image has half sizes ``half_w, half_h``."""
    # Usable cells (O(1)) and the fit test (mostly its trig-free part) before the factor: while the sizes
    # are too large, most blocks fail the fit.
    r1 = r0 + h - 1
    c1 = c0 + w - 1
    cnt = sat[r1 + 1, c1 + 1] - sat[r0, c1 + 1] - sat[r1 + 1, c0] + sat[r0, c0]
    if cnt != h * w:
        return False, 0.0
    if not _fits_block(row_z, col_u, r0, c0, h, w, half_w, half_h, zo, geo, cos_yaw, sin_yaw, fit):
        return False, 0.0
    return _base(sat, row_z, col_u, r0, c0, h, w, zo, geo, d_opt, d_tol, autofocus)


@njit(cache=True)
def search_wall(
    usable,
    row_z,
    col_u,
    win_lo,
    win_hi,
    yaws,
    sizes_rows,
    sizes_cols,
    sizes_width,
    zo,
    geo,
    fit,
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
    (``hi < lo``: empty) for the yaws ``yaws (K,)``; ``sizes_width`` is the
    image width of each size in cells; ``geo`` is ``(px, py, p0x, p0y, tx, ty,
    nx, ny)``; ``fit`` is ``(tan_h, atan(tan_lo), atan(tan_hi), tilt_lo_rad,
    tilt_hi_rad, cell_m, aspect_h / aspect_w, tan(vfov) or 0)`` (:func:`fit_params`).  ``out_size[k] = -1`` when
    nothing fits.
    """
    n_yaw = win_lo.shape[0]
    search_wall_bounded(
        usable, row_z, col_u, win_lo, win_hi, yaws, sizes_rows, sizes_cols, sizes_width, zo, geo, fit, d_opt,
        d_tol, autofocus, np.zeros(sizes_rows.shape[0]), np.ones(n_yaw), np.zeros(n_yaw),
        out_size, out_r0, out_c0, out_factor,
    )  # fmt: skip


@njit(cache=True)
def search_wall_bounded(
    usable,
    row_z,
    col_u,
    win_lo_in,
    win_hi_in,
    yaws,
    sizes_rows,
    sizes_cols,
    sizes_width,
    zo,
    geo,
    fit,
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
    feas = np.zeros(nu + 1, dtype=np.int64)
    cos_yaw = np.cos(yaws)
    sin_yaw = np.sin(yaws)
    cell_m = fit[5]
    aspect_hw = fit[6]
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
        if h > nv or w > nu or w > max_width:
            continue
        if sat[nv, nu] < h * w:
            continue
        half_w = 0.5 * sizes_width[s] * cell_m
        half_h = half_w * aspect_hw
        # Prefix counts of the c0 with some fully usable block (yaw-independent): a yaw whose window
        # holds none needs no fit test at this size.
        feas[0] = 0
        for c0 in range(nu - w + 1):
            ok = 0
            for r0 in range(nv - h + 1):
                if sat[r0 + h, c0 + w] - sat[r0, c0 + w] - sat[r0 + h, c0] + sat[r0, c0] == h * w:
                    ok = 1
                    break
            feas[c0 + 1] = feas[c0] + ok
        for c0 in range(nu - w + 1, nu):
            feas[c0 + 1] = feas[c0]
        max_width = 0
        for k in range(n_yaw):
            if out_size[k] >= 0:
                continue
            lo = win_lo[k]
            last = win_hi[k] - w + 1
            width = win_hi[k] - lo + 1
            if width <= 0:
                continue
            found = False
            if last < lo or feas[last + 1] == feas[lo]:
                last = lo - 1
            for c0 in range(lo, last + 1):
                if feas[c0 + 1] == feas[c0]:
                    continue
                for r0 in range(nv - h + 1):
                    good, _f = _feasible(
                        sat, row_z, col_u, r0, c0, h, w, half_w, half_h, zo, geo, cos_yaw[k], sin_yaw[k], fit,
                        d_opt, d_tol, autofocus,
                    )  # fmt: skip
                    if good:
                        found = True
                        break
                if found:
                    break
            if found:
                out_size[k] = s
                unresolved -= 1
            elif width > max_width:
                max_width = width
        if unresolved == 0:
            break
    # Placement: the best factor among the winning size's candidates inside the window.  The factor is
    # cheap and the fit test is not, so a block is fit-tested only when its factor would matter.
    for k in range(n_yaw):
        s = out_size[k]
        if s < 0:
            continue
        h = sizes_rows[s]
        w = sizes_cols[s]
        half_w = 0.5 * sizes_width[s] * cell_m
        half_h = half_w * aspect_hw
        lo = win_lo[k]
        last = win_hi[k] - w + 1
        best = -1.0
        for r0 in range(nv - h + 1):
            for c0 in range(lo, last + 1):
                good, f = _base(sat, row_z, col_u, r0, c0, h, w, zo, geo, d_opt, d_tol, autofocus)
                if (
                    good
                    and f > best
                    and _fits_block(
                        row_z, col_u, r0, c0, h, w, half_w, half_h, zo, geo, cos_yaw[k], sin_yaw[k], fit
                    )
                ):
                    best = f
        thresh = best * (1.0 - FACTOR_TIE_REL)
        found = False
        for r0 in range(nv - h + 1):
            for c0 in range(lo, last + 1):
                good, f = _base(sat, row_z, col_u, r0, c0, h, w, zo, geo, d_opt, d_tol, autofocus)
                if (
                    good
                    and f >= thresh
                    and _fits_block(
                        row_z, col_u, r0, c0, h, w, half_w, half_h, zo, geo, cos_yaw[k], sin_yaw[k], fit
                    )
                ):
                    out_r0[k] = r0
                    out_c0[k] = c0
                    out_factor[k] = f
                    found = True
                    break
            if found:
                break


def fit_params(projector, cell_m: float, aspect_w: int, aspect_h: int) -> np.ndarray:
    """The ``fit`` array of :func:`search_wall` for a :class:`projscore.config.ProjectorConfig`."""
    tan_h = 0.5 * projector.width_px / projector.fx_px
    half_v = 0.5 * projector.height_px / projector.fx_px
    off = projector.lens_offset * half_v
    tilt_lo = max(-0.5 * math.pi, math.radians(projector.tilt_min_deg))
    tilt_hi = min(0.5 * math.pi, math.radians(projector.tilt_max_deg))
    a_lo, a_hi = math.atan(-half_v + off), math.atan(half_v + off)
    # tan of the vertical field of view for the quick test in image_fits (0: not used, >= 90 deg).
    span = a_hi - a_lo
    tan_span = math.tan(span) if span < 0.5 * math.pi - 1e-6 else 0.0
    return np.array([tan_h, a_lo, a_hi, tilt_lo, tilt_hi, float(cell_m), aspect_h / aspect_w, tan_span])
