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
   the projector has auto-focus, and so is the viewing-height factor when a
   viewing height is set (``score.eye_height_m``; it multiplies the factor), and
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
from typing import NamedTuple

import numpy as np
from numba import njit

FACTOR_TIE_REL = 1e-9
"""Factors within this relative difference of the best count as equal (then lowest row, column)."""


class FrameFit(NamedTuple):
    """The projector frame as the fit test sees it (module doc, "Fit test"); made by :func:`fit_params`."""

    tan_h: float
    """Half width of the image over the focal length (``width_px / 2 / fx``)."""
    edge_lo_rad: float
    """``atan(tan_lo)``: elevation of the image's lower edge above the optical axis, radians."""
    edge_hi_rad: float
    """``atan(tan_hi)``: elevation of the image's upper edge above the optical axis, radians."""
    tilt_lo_rad: float
    """Lowest PTU tilt, clipped to ``-pi/2``, radians."""
    tilt_hi_rad: float
    """Highest PTU tilt, clipped to ``pi/2``, radians."""
    cell_m: float
    """Edge of a wall cell (the voxel size), metres."""
    aspect_hw: float
    """Image height over width (``aspect_h / aspect_w``)."""
    tan_vfov: float
    """tan of the vertical field of view for the quick test of :func:`image_fits`; 0: not used (>= 90 deg)."""


class Focus(NamedTuple):
    """The distance factor ``1 - min(1, |d - d_opt| / d_tol)`` (1 with auto-focus)."""

    d_opt_m: float
    d_tol_m: float
    autofocus: bool
    angle_term: bool = True
    """False: the angle factor ``|cos(incidence)|`` is 1 (ablation ``no-angle``)."""
    eye_z_m: float = math.nan
    """Viewing height (world z), metres; NaN = no viewing-height factor (``score.eye_height_m``)."""
    eye_tol_m: float = 0.0
    """Image centres within this of ``eye_z_m`` keep the factor 1, metres."""
    eye_falloff_m: float = 1.0
    """Beyond the tolerance the viewing-height factor falls linearly to 0 over this many metres."""


class ImageSizes(NamedTuple):
    """Candidate minimal blocks, largest image first (:func:`image_sizes`), each (S,)."""

    rows: np.ndarray
    """int64 block height in cells."""
    cols: np.ndarray
    """int64 block width in cells."""
    width_cells: np.ndarray
    """float64 image width in cell units (height: ``width_cells * aspect_h / aspect_w``)."""
    area_m2: np.ndarray
    """float64 image area, m^2."""


class WallView(NamedTuple):
    """An optical centre ``(px, py, zo)`` and a wall line ``(p0x, p0y) + u (tx, ty)`` with unit normal ``(nx, ny)``."""

    px: float
    py: float
    zo: float
    p0x: float
    p0y: float
    tx: float
    ty: float
    nx: float
    ny: float


class WallPatch(NamedTuple):
    """Cells of (part of) one wall: ``usable (nv, nu) bool``, row centres ``row_z (nv,)`` and column centres
    ``col_u (nu,)`` (float64 metres)."""

    usable: np.ndarray
    row_z: np.ndarray
    col_u: np.ndarray


class Placement(NamedTuple):
    """Best image per yaw, each (K,): size index (-1: none), block row and column, angle x distance factor."""

    size: np.ndarray
    r0: np.ndarray
    c0: np.ndarray
    factor: np.ndarray
    factor_max: np.ndarray
    """The best factor among the winning size's blocks (``factor`` is within FACTOR_TIE_REL of it)."""


def image_sizes(max_rows: int, max_cols: int, aspect_w: int, aspect_h: int, cell_m: float) -> ImageSizes:
    """Candidate minimal blocks of at most ``max_rows x max_cols`` cells of edge ``cell_m``, largest image first."""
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
    area = np.ascontiguousarray(width**2 * (aspect_h / aspect_w) * cell_m * cell_m, dtype=np.float64)
    return ImageSizes(rows, cols, width, area)


@njit(cache=True, nogil=True)
def _summed_area(usable: np.ndarray) -> np.ndarray:
    nv, nu = usable.shape
    sat = np.zeros((nv + 1, nu + 1), dtype=np.int32)
    for r in range(nv):
        acc = 0
        for c in range(nu):
            acc += 1 if usable[r, c] else 0
            sat[r + 1, c + 1] = sat[r, c + 1] + acc
    return sat


@njit(cache=True, nogil=True)
def _tallest_blocks(usable: np.ndarray) -> np.ndarray:
    """(nu + 1,) int64: entry ``w`` is the most rows of a block of ``w`` or more columns whose every cell
    is usable (0: none).

    Per row, ``up[c]`` usable cells end there in column ``c``; every largest block with its bottom on that
    row is as tall as some ``up[c]`` and as wide as the run of columns around ``c`` with ``up`` at
    least that (found with a stack, left and right), so those (width, height) pairs hold every answer."""
    nv, nu = usable.shape
    up = np.zeros(nu, dtype=np.int64)
    left = np.empty(nu, dtype=np.int64)
    stack = np.empty(nu, dtype=np.int64)
    tallest = np.zeros(nu + 2, dtype=np.int64)
    for r in range(nv):
        for c in range(nu):
            up[c] = up[c] + 1 if usable[r, c] else 0
        n = 0
        for c in range(nu):  # left[c]: the nearest column to the left lower than up[c]
            while n > 0 and up[stack[n - 1]] >= up[c]:
                n -= 1
            left[c] = stack[n - 1] if n > 0 else -1
            stack[n] = c
            n += 1
        n = 0
        for c in range(nu - 1, -1, -1):  # and to the right
            while n > 0 and up[stack[n - 1]] >= up[c]:
                n -= 1
            right = stack[n - 1] if n > 0 else nu
            stack[n] = c
            n += 1
            if up[c] > 0:
                w = right - left[c] - 1
                tallest[w] = max(tallest[w], up[c])
    for w in range(nu - 1, 0, -1):
        tallest[w] = max(tallest[w], tallest[w + 1])
    return tallest[: nu + 1].copy()


@njit(cache=True, nogil=True)
def _factors(uc, zc, view, focus):
    """(angle x distance (x viewing-height) factor, the smaller of the distance and viewing-height factors)
    of an image centred at wall coordinates (uc, zc)."""
    cx = view.p0x + view.tx * uc
    cy = view.p0y + view.ty * uc
    rx = cx - view.px
    ry = cy - view.py
    rho = math.sqrt(rx * rx + ry * ry)
    if rho <= 0.0:
        return 0.0, 0.0
    cos_inc = abs(rx * view.nx + ry * view.ny) / rho if focus.angle_term else 1.0
    if focus.autofocus:
        dist_f = 1.0
    else:
        dz = zc - view.zo
        d = math.sqrt(rho * rho + dz * dz)
        dist_f = 1.0 - min(1.0, abs(d - focus.d_opt_m) / focus.d_tol_m)
    if focus.eye_z_m == focus.eye_z_m:  # a viewing height is set (not NaN)
        off = abs(zc - focus.eye_z_m) - focus.eye_tol_m
        if off > 0.0:
            eye_f = 1.0 - min(1.0, off / focus.eye_falloff_m)
            # An image no one looks at is no candidate, like one out of focus range.
            return cos_inc * dist_f * eye_f, min(dist_f, eye_f)
    return cos_inc * dist_f, dist_f


@njit(cache=True, nogil=True)
def image_fits(u_a, u_b, z_a, z_b, view, cos_yaw, sin_yaw, fit):
    """Whether the wall rectangle ``u in [u_a, u_b]``, ``z in [z_a, z_b]`` fits one projector frame.

    ``view`` is a :class:`WallView` (optical centre and wall line), ``fit`` a :class:`FrameFit`; the optical
    axis heads along ``(cos_yaw, sin_yaw)`` before the tilt.
    """
    tan_h = fit.tan_h
    a_lo = fit.edge_lo_rad
    a_hi = fit.edge_hi_rad
    t_lo = fit.tilt_lo_rad
    t_hi = fit.tilt_hi_rad
    tan_span = fit.tan_vfov
    px, py, zo = view.px, view.py, view.zo
    # Trig-free necessary conditions first (they reject most blocks; margins keep them from rejecting
    # anything the exact test below accepts): each corner within the side planes' reach
    # |l| <= tan_h * hypot(f, v), and the top and bottom corners of each side (same f, l) at most the
    # vertical field of view apart as seen from the optical centre.
    tan_h2 = tan_h * tan_h * (1.0 + 1e-9)
    v_a = z_a - zo
    v_b = z_b - zo
    for side in range(2):
        u = u_a if side == 0 else u_b
        dx = view.p0x + view.tx * u - px
        dy = view.p0y + view.ty * u - py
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
        dx = view.p0x + view.tx * u - px
        dy = view.p0y + view.ty * u - py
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


@njit(cache=True, nogil=True)
def _base(sat, patch, r0, c0, h, w, view, focus):
    """(every cell usable and centre in focus?, factor) of the block ``(r0, c0, h, w)``; no fit test."""
    r1 = r0 + h - 1
    c1 = c0 + w - 1
    cnt = sat[r1 + 1, c1 + 1] - sat[r0, c1 + 1] - sat[r1 + 1, c0] + sat[r0, c0]
    if cnt != h * w:
        return False, 0.0
    uc = 0.5 * (patch.col_u[c0] + patch.col_u[c1])
    zc = 0.5 * (patch.row_z[r0] + patch.row_z[r1])
    f, dist_f = _factors(uc, zc, view, focus)
    if dist_f <= 0.0:
        return False, 0.0
    return True, f


@njit(cache=True, nogil=True)
def _fits_block(patch, r0, c0, h, w, half_w, half_h, view, cos_yaw, sin_yaw, fit):
    """:func:`image_fits` of the image (half sizes ``half_w, half_h``) centred in the block."""
    uc = 0.5 * (patch.col_u[c0] + patch.col_u[c0 + w - 1])
    zc = 0.5 * (patch.row_z[r0] + patch.row_z[r0 + h - 1])
    return image_fits(uc - half_w, uc + half_w, zc - half_h, zc + half_h, view, cos_yaw, sin_yaw, fit)


@njit(cache=True, nogil=True)
def _feasible(sat, patch, r0, c0, h, w, half_w, half_h, view, cos_yaw, sin_yaw, fit, focus):
    """(candidate?, factor) of the block ``(r0, c0, h, w)`` whose image has half sizes ``half_w, half_h``."""
    # Usable cells (O(1)) and the fit test (mostly its trig-free part) before the factor: while the sizes
    # are too large, most blocks fail the fit.
    r1 = r0 + h - 1
    c1 = c0 + w - 1
    cnt = sat[r1 + 1, c1 + 1] - sat[r0, c1 + 1] - sat[r1 + 1, c0] + sat[r0, c0]
    if cnt != h * w:
        return False, 0.0
    if not _fits_block(patch, r0, c0, h, w, half_w, half_h, view, cos_yaw, sin_yaw, fit):
        return False, 0.0
    return _base(sat, patch, r0, c0, h, w, view, focus)


@njit(cache=True, nogil=True)
def search_wall(patch, win_lo, win_hi, yaws, sizes, view, fit, focus, out):
    """Best image per yaw on one wall (rule in the module doc); results go into ``out`` (:class:`Placement`).

    ``patch`` is a :class:`WallPatch`; ``win_lo/win_hi (K,)`` are the first and last column of each yaw's
    window (``hi < lo``: empty) for the yaws ``yaws (K,)``; ``sizes`` an :class:`ImageSizes`; ``view`` a
    :class:`WallView`; ``fit`` a :class:`FrameFit` (:func:`fit_params`); ``focus`` a :class:`Focus`.
    ``out.size[k] = -1`` when nothing fits.
    """
    n_yaw = win_lo.shape[0]
    search_wall_bounded(
        patch, win_lo, win_hi, yaws, sizes, view, fit, focus, np.ones(n_yaw), np.zeros(n_yaw), out
    )


@njit(cache=True, nogil=True)
def _first_fitting_sizes(sat, patch, win_lo, win_hi, cos_yaw, sin_yaw, sizes, view, fit, focus, factor_bound,
                         score_floor, out):  # fmt: skip
    """Per yaw, the first (largest) size with a candidate into ``out.size``; a yaw whose bound falls below
    ``score_floor`` is given up (its window emptied)."""
    nv, nu = patch.usable.shape
    n_yaw = win_lo.shape[0]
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
    tallest = _tallest_blocks(patch.usable)
    for s in range(sizes.rows.shape[0]):
        for k in range(n_yaw):
            if (
                out.size[k] < 0
                and win_hi[k] >= win_lo[k]
                and sizes.area_m2[s] * factor_bound[k] < score_floor[k]
            ):
                win_hi[k] = win_lo[k] - 1
                unresolved -= 1
        if unresolved == 0:
            break
        h = sizes.rows[s]
        w = sizes.cols[s]
        if h > nv or w > nu or w > max_width:
            continue
        if tallest[w] < h:  # no block of this size has every cell usable
            continue
        half_w = 0.5 * sizes.width_cells[s] * fit.cell_m
        half_h = half_w * fit.aspect_hw
        # The size's usable, in-focus blocks do not depend on the yaw: found once for the windows' columns.
        c_from = nu
        c_to = -1
        for k in range(n_yaw):
            if out.size[k] < 0 and win_hi[k] >= win_lo[k]:
                c_from = min(c_from, win_lo[k])
                c_to = max(c_to, win_hi[k])
        r0s, c0s, _fs = _size_blocks(sat, patch, s, c_from, min(c_to, nu - w), sizes, view, focus)
        max_width = 0
        for k in range(n_yaw):
            if out.size[k] >= 0:
                continue
            lo = win_lo[k]
            last = win_hi[k] - w + 1
            width = win_hi[k] - lo + 1
            if width <= 0:
                continue
            found = False
            if last >= lo:
                for q in range(r0s.shape[0]):
                    c0 = c0s[q]
                    if lo <= c0 <= last and _fits_block(
                        patch, r0s[q], c0, h, w, half_w, half_h, view, cos_yaw[k], sin_yaw[k], fit
                    ):
                        found = True
                        break
            if found:
                out.size[k] = s
                unresolved -= 1
            elif width > max_width:
                max_width = width
        if unresolved == 0:
            break


@njit(cache=True, nogil=True)
def _size_blocks(sat, patch, s, c_first, c_last, sizes, view, focus):
    """The blocks of size ``s`` with every cell usable and the centre in focus, whose column lies in
    ``c_first..c_last``: ``(r0, c0, factor)`` in row-major order (they do not depend on the yaw)."""
    nv = patch.usable.shape[0]
    h = sizes.rows[s]
    w = sizes.cols[s]
    n_max = max(0, nv - h + 1) * max(0, c_last - c_first + 1)
    r0s = np.empty(n_max, dtype=np.int64)
    c0s = np.empty(n_max, dtype=np.int64)
    fs = np.empty(n_max)
    n = 0
    for r0 in range(nv - h + 1):
        for c0 in range(c_first, c_last + 1):
            good, f = _base(sat, patch, r0, c0, h, w, view, focus)
            if good:
                r0s[n] = r0
                c0s[n] = c0
                fs[n] = f
                n += 1
    return r0s[:n], c0s[:n], fs[:n]


@njit(cache=True, nogil=True)
def _place(blocks, order, patch, win_lo, win_hi, k, cos_yaw, sin_yaw, sizes, view, fit, out):
    """The best factor among the candidates of yaw ``k``'s winning size inside its window into ``out``.

    ``blocks`` are the size's usable, in-focus blocks (:func:`_size_blocks`, row-major) and ``order``
    their indices by factor, highest first: the first of them in the window that fits has the best
    factor, then the first (row-major) within FACTOR_TIE_REL of it that fits is the one placed."""
    r0s, c0s, fs = blocks
    s = out.size[k]
    h = sizes.rows[s]
    w = sizes.cols[s]
    half_w = 0.5 * sizes.width_cells[s] * fit.cell_m
    half_h = half_w * fit.aspect_hw
    lo = win_lo[k]
    last = win_hi[k] - w + 1
    best = -1.0
    for q in order:
        c0 = c0s[q]
        if lo <= c0 <= last and _fits_block(
            patch, r0s[q], c0, h, w, half_w, half_h, view, cos_yaw, sin_yaw, fit
        ):
            best = fs[q]
            break
    out.factor_max[k] = best
    thresh = best * (1.0 - FACTOR_TIE_REL)
    for q in range(fs.shape[0]):
        c0 = c0s[q]
        if (
            lo <= c0 <= last
            and fs[q] >= thresh
            and _fits_block(patch, r0s[q], c0, h, w, half_w, half_h, view, cos_yaw, sin_yaw, fit)
        ):
            out.r0[k] = r0s[q]
            out.c0[k] = c0
            out.factor[k] = fs[q]
            return


@njit(cache=True, nogil=True)
def search_wall_bounded(
    patch, win_lo_in, win_hi_in, yaws, sizes, view, fit, focus, factor_bound, score_floor, out
):
    """:func:`search_wall` that gives up on a yaw once its image can no longer reach a score.

    Yaw ``k`` is abandoned (``out.size[k] = -1``) at the first size ``s`` with
    ``sizes.area_m2[s] * factor_bound[k] < score_floor[k]``: with ``factor_bound``
    an upper bound of the angle x distance factor of every block in the yaw's
    window, no image of this size or smaller can score ``score_floor[k]`` or
    more.  Results of the other yaws are exactly those of :func:`search_wall`.
    """
    nv, nu = patch.usable.shape
    n_yaw = win_lo_in.shape[0]
    win_lo = win_lo_in.copy()
    win_hi = win_hi_in.copy()
    for k in range(n_yaw):
        out.size[k] = -1
        out.r0[k] = -1
        out.c0[k] = -1
        out.factor[k] = 0.0
        out.factor_max[k] = 0.0
    if nv == 0 or nu == 0:
        return
    sat = _summed_area(patch.usable)
    cos_yaw = np.cos(yaws)
    sin_yaw = np.sin(yaws)
    _first_fitting_sizes(
        sat, patch, win_lo, win_hi, cos_yaw, sin_yaw, sizes, view, fit, focus, factor_bound, score_floor, out
    )
    # The yaws of one winning size share its blocks and their factors.
    placed = np.zeros(n_yaw, dtype=np.bool_)
    for k in range(n_yaw):
        if out.size[k] < 0 or placed[k]:
            continue
        s = out.size[k]
        c_first = nu
        c_last = -1
        for q in range(k, n_yaw):
            if out.size[q] == s:
                c_first = min(c_first, win_lo[q])
                c_last = max(c_last, win_hi[q] - sizes.cols[s] + 1)
        blocks = _size_blocks(sat, patch, s, c_first, c_last, sizes, view, focus)
        order = np.argsort(-blocks[2], kind="mergesort")
        for q in range(k, n_yaw):
            if out.size[q] == s:
                _place(blocks, order, patch, win_lo, win_hi, q, cos_yaw[q], sin_yaw[q], sizes, view, fit, out)
                placed[q] = True


def fit_params(projector, cell_m: float, aspect_w: int, aspect_h: int) -> FrameFit:
    """The :class:`FrameFit` of a :class:`projscore.config.ProjectorConfig` for cells of edge ``cell_m``."""
    tan_h = 0.5 * projector.width_px / projector.fx_px
    half_v = 0.5 * projector.height_px / projector.fx_px
    off = projector.lens_offset * half_v
    tilt_lo = max(-0.5 * math.pi, math.radians(projector.tilt_min_deg))
    tilt_hi = min(0.5 * math.pi, math.radians(projector.tilt_max_deg))
    a_lo, a_hi = math.atan(-half_v + off), math.atan(half_v + off)
    # tan of the vertical field of view for the quick test in image_fits (0: not used, >= 90 deg).
    span = a_hi - a_lo
    tan_span = math.tan(span) if span < 0.5 * math.pi - 1e-6 else 0.0
    return FrameFit(
        float(tan_h), float(a_lo), float(a_hi), float(tilt_lo), float(tilt_hi), float(cell_m),
        aspect_h / aspect_w, float(tan_span),
    )  # fmt: skip
