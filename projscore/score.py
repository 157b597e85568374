"""The pose score (paper 3.1.3) and the brute-force score grid.

For a base pose ``(x, y, yaw)`` the projector's optical centre is at
``(x, y, floor_z + projector.height_m)``.  Each wall is a grid of cells (rows
up, one per voxel layer of its thin cells; columns along p0 -> p1, one voxel
edge apart, each thin cell in the column nearest to its centre's projection).
The target point of cell ``(r, c)`` is on the wall line at column centre
``u_c`` and row centre ``z_r``.

A cell is *usable* from a position when

* the position is on the wall's lit side (``(xy - p0) . normal > 0``),
* the cell centre's elevation seen from the optical centre lies in
  ``[tilt_min + vfov_lower, tilt_max + vfov_upper]`` (some PTU tilt can show it),
* it is visible (:func:`projscore.visibility.visible_cells`: the segment hits no
  box of B_other nor of another wall's thick cells), and
* it is within ``d_opt + d_tol + R`` of the optical centre, where ``R`` is the
  largest half-diagonal a block on that wall can have (no farther cell can be
  part of an image whose centre is in focus range; skipped with auto-focus).

Per yaw, :mod:`projscore.rectangle` finds the largest 16:9 image (exact rule
there; one image must fit in one projector frame: with the pan along the yaw,
some tilt in the PTU range puts its four corners inside the pinhole image of
:mod:`projscore.projector`, so :func:`projscore.projector.plan_projection`
accepts it unshrunk).  The search looks only at a window of columns per yaw:
those whose centre can be inside the frame at some tilt for some image height
on the wall (``|l| <= tan_h * max depth`` in the panned frame, over the tilt
range and the wall's rows), which holds every column of every image that fits.  Its score is ``area * |sin(wall_angle - pose_angle)|
* (1 - min(1, |d - d_opt| / d_tol))`` with ``pose_angle`` the direction from
the base to the image centre and ``d`` the 3D distance from the optical centre
to it; the pose score is the maximum over walls (ties: lowest wall id), 0 when
the position is unreachable or nothing fits.  Walls that cannot score are
skipped before any ray is cast: wrong side, or every cell centre out of focus
range.  That keeps the cost per pose bounded as maps grow.

Two settings beyond the paper, off by default: with ``score.appearance``
(:mod:`projscore.appearance`) cells too dark or too textured are no surface
cells, and an image's score is multiplied by the mean suitability of its
block's cells; with ``score.eye_height_m`` the factor also holds the viewing-
height factor of the image centre (:class:`projscore.rectangle.Focus`).  Both
only lower scores, so every bound above stays a bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd
from numba import njit

from .appearance import Appearance, scene_appearance
from .config import ProjectorConfig, ScoreConfig
from .rectangle import (
    Focus,
    FrameFit,
    ImageSizes,
    Placement,
    WallPatch,
    WallView,
    fit_params,
    image_sizes,
    search_wall_bounded,
)
from .types import ReachMap, ScoreGrid, WallSet
from .visibility import (
    PlanOccluders,
    build_obstacle_scene,
    build_plan_occluders,
    plan_blocked_heights,
    visible_cells,
)


@dataclass(frozen=True)
class PoseScore:
    """The best projection surface from one pose."""

    score: float
    """m^2 after the angle and distance factors; 0 if nothing scores."""
    wall_id: int
    """Index of the wall in the WallSet; -1 if nothing scores."""
    corners: np.ndarray
    """(4, 3) float64 image corners (bottom-left, bottom-right, top-right, top-left facing the wall), NaN if none."""
    area_m2: float
    diagonal_m: float
    distance_m: float
    """Optical centre to the image centre (3D), metres; NaN if none."""
    incidence_rad: float
    """Angle between the horizontal ray to the image centre and the wall normal; NaN if none."""


def _empty_pose() -> PoseScore:
    return PoseScore(0.0, -1, np.full((4, 3), np.nan), 0.0, 0.0, math.nan, math.nan)


@dataclass(frozen=True)
class WallGrid:
    """The cell grid of one wall (see module doc)."""

    thin: np.ndarray
    """(nv, nu) bool: a thin surface cell exists."""
    row_z: np.ndarray
    """(nv,) float64 z of row centres, metres."""
    col_u: np.ndarray
    """(nu,) float64 u of column centres along p0 -> p1, metres."""
    p0: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray


def wall_grid(wall, origin: np.ndarray, voxel_size: float) -> WallGrid:
    """The (row, column) grid of a wall's thin cells."""
    vs = float(voxel_size)
    p0 = np.asarray(wall.p0, dtype=np.float64)
    t = np.asarray(wall.p1, dtype=np.float64) - p0
    t = t / max(float(np.linalg.norm(t)), 1e-12)
    n = np.asarray(wall.normal, dtype=np.float64)
    n = n / max(float(np.linalg.norm(n)), 1e-12)
    ijk = np.asarray(wall.thin_ijk, dtype=np.int64).reshape(-1, 3)
    if ijk.shape[0] == 0:
        return WallGrid(np.zeros((0, 0), bool), np.zeros(0), np.zeros(0), p0, t, n)
    row, col, u_first, k_min = _thin_rows_cols(ijk, origin, vs, p0, t)
    nv, nu = int(row.max()) + 1, int(col.max()) + 1
    thin = np.zeros((nv, nu), dtype=bool)
    thin[row, col] = True
    row_z = float(origin[2]) + (k_min + np.arange(nv) + 0.5) * vs
    col_u = u_first + np.arange(nu) * vs
    return WallGrid(thin, row_z, col_u, p0, t, n)


def _thin_rows_cols(ijk: np.ndarray, origin: np.ndarray, vs: float, p0: np.ndarray, t: np.ndarray):
    """Row and column of each thin cell ``ijk (n, 3)`` in its wall's grid, the first column's u and the
    lowest voxel layer."""
    centres = np.asarray(origin, dtype=np.float64) + (ijk + 0.5) * vs
    u = (centres[:, :2] - p0) @ t
    u_first = float(u.min())
    col = np.rint((u - u_first) / vs).astype(np.int64)
    k_min = int(ijk[:, 2].min())
    return ijk[:, 2] - k_min, col, u_first, k_min


def wall_colour_grid(wall, grid: WallGrid, origin: np.ndarray, voxel_size: float) -> np.ndarray:
    """(nv, nu, 3) float64 mean colour (0-255) of each cell of ``grid`` (NaN: no cell or no colour)."""
    out = np.full((*grid.thin.shape, 3), np.nan)
    ijk = np.asarray(wall.thin_ijk, dtype=np.int64).reshape(-1, 3)
    if wall.thin_rgb is None or ijk.shape[0] == 0:
        return out
    row, col, _, _ = _thin_rows_cols(ijk, origin, float(voxel_size), grid.p0, grid.tangent)
    out[row, col] = np.asarray(wall.thin_rgb, dtype=np.float64)
    return out


# ---------------------------------------------------------------- what the kernels take


class WallCells(NamedTuple):
    """Every wall's :class:`WallGrid`, flattened: wall ``i``'s cells are ``grid_off[i]:grid_off[i + 1]``
    (row-major ``(nv[i], nu[i])``), its rows ``row_off[i]:row_off[i + 1]``, its columns ``col_off[i]:...``."""

    nv: np.ndarray
    """(n,) int64 rows per wall."""
    nu: np.ndarray
    """(n,) int64 columns per wall."""
    grid_off: np.ndarray
    """(n + 1,) int64 first cell of each wall."""
    thin: np.ndarray
    """(C,) bool: a thin surface cell exists."""
    row_z: np.ndarray
    """(R,) float64 z of row centres, metres."""
    row_off: np.ndarray
    """(n + 1,) int64 first row of each wall."""
    col_u: np.ndarray
    """(U,) float64 u of column centres along p0 -> p1, metres."""
    col_off: np.ndarray
    """(n + 1,) int64 first column of each wall."""
    line: np.ndarray
    """(n, 6) float64 per wall: p0 (x, y), unit tangent (x, y), unit normal (x, y)."""
    cell_xy: np.ndarray
    """(C, 2) float64 floor-plane point of each cell centre, metres."""
    cell_z: np.ndarray
    """(C,) float64 z of each cell centre, metres."""


def wall_cells(grids: list[WallGrid]) -> WallCells:
    """The :class:`WallCells` of the grids of a WallSet's walls."""
    n = len(grids)
    nv = np.array([g.thin.shape[0] for g in grids], dtype=np.int64)
    nu = np.array([g.thin.shape[1] for g in grids], dtype=np.int64)
    grid_off = np.concatenate([[0], np.cumsum(nv * nu)]).astype(np.int64)
    row_off = np.concatenate([[0], np.cumsum(nv)]).astype(np.int64)
    col_off = np.concatenate([[0], np.cumsum(nu)]).astype(np.int64)
    thin = np.concatenate([g.thin.ravel() for g in grids] + [np.zeros(0, bool)])
    row_z = np.concatenate([g.row_z for g in grids] + [np.zeros(0)])
    col_u = np.concatenate([g.col_u for g in grids] + [np.zeros(0)])
    line = np.array([[*g.p0, *g.tangent, *g.normal] for g in grids], dtype=np.float64).reshape(n, 6)
    cell_wall = np.repeat(np.arange(n), nv * nu)
    cell_row = np.concatenate([np.repeat(np.arange(g.thin.shape[0]), g.thin.shape[1]) for g in grids]
                              + [np.zeros(0, np.int64)]).astype(np.int64)  # fmt: skip
    cell_col = np.concatenate([np.tile(np.arange(g.thin.shape[1]), g.thin.shape[0]) for g in grids]
                              + [np.zeros(0, np.int64)]).astype(np.int64)  # fmt: skip
    cell_z = row_z[row_off[cell_wall] + cell_row] if n else np.zeros(0)
    cell_u = col_u[col_off[cell_wall] + cell_col] if n else np.zeros(0)
    cell_xy = line[cell_wall, 0:2] + line[cell_wall, 2:4] * cell_u[:, None] if n else np.zeros((0, 2))
    return WallCells(nv, nu, grid_off, thin, row_z, row_off, col_u, col_off, line, cell_xy, cell_z)


class ProjectorModel(NamedTuple):
    """The projector of one scene as the kernels see it."""

    optical_z_m: float
    """Height of the optical centre (floor + projector height), metres."""
    elevation_min_rad: float
    """Lowest elevation some PTU tilt can show (tilt_min + lower image edge), radians."""
    elevation_max_rad: float
    """Highest elevation some PTU tilt can show (tilt_max + upper image edge), radians."""
    fit: FrameFit
    """The frame of the fit test."""


class ScoreRule(NamedTuple):
    """What turns a fitting image into a score."""

    focus: Focus
    sizes: ImageSizes
    aspect_wh: float
    """Image width over height."""
    cell_area_m2: float
    suitability: np.ndarray = np.zeros(0)
    """(C,) float64 appearance suitability of every wall cell (:mod:`projscore.appearance`); the score
    is scaled by its mean over the image's block.  Empty: no appearance factor."""


class WallBounds(NamedTuple):
    """Per candidate wall ``j`` (m) and yaw ``k`` (K): crop box, yaw windows and bounds (:func:`_score_bounds`)."""

    crop: np.ndarray
    """(m, 4) int64 ``r_lo, r_hi, c_lo, c_hi`` of the usable cells (``r_hi < 0``: none)."""
    win_lo: np.ndarray
    """(m, K) int64 first column of the yaw's window in the crop."""
    win_hi: np.ndarray
    """(m, K) int64 last column (``< win_lo``: empty)."""
    factor_ub: np.ndarray
    """(m, K) float64 upper bound of the angle x distance factor in the window."""
    score_ub: np.ndarray
    """(m, K) float64 upper bound of the score (0: nothing can fit)."""


@njit(cache=True)
def new_wall_bounds(m, n_yaw):
    """An uninitialised :class:`WallBounds` for ``m`` walls and ``n_yaw`` yaws."""
    return WallBounds(
        np.empty((m, 4), dtype=np.int64),
        np.empty((m, n_yaw), dtype=np.int64),
        np.empty((m, n_yaw), dtype=np.int64),
        np.empty((m, n_yaw)),
        np.empty((m, n_yaw)),
    )


class YawBest(NamedTuple):
    """Best wall and image per yaw, each (K,): wall (-1: none), size index, block row and column in the
    wall's grid, angle x distance factor, score (m^2)."""

    wall: np.ndarray
    size: np.ndarray
    r0: np.ndarray
    c0: np.ndarray
    factor: np.ndarray
    score: np.ndarray


def empty_yaw_best(k: int) -> YawBest:
    """A :class:`YawBest` of ``k`` yaws where nothing scores."""
    return YawBest(
        np.full(k, -1, np.int64), np.full(k, -1, np.int64), np.full(k, -1, np.int64), np.full(k, -1, np.int64),
        np.zeros(k), np.zeros(k),
    )  # fmt: skip


# ---------------------------------------------------------------- kernels


@njit(cache=True)
def _wall_bounds(i, usable_flat, cells, px, py, proj, yaws, focus, win_lo, win_hi, fub):
    """Crop box of wall ``i``'s usable cells, each yaw's window in it and a bound of the factor there.

    Fills ``win_lo/win_hi (K,)`` (columns of the crop; empty: hi < lo) and ``fub (K,)`` (an upper bound
    of the angle x distance factor of any block in the window).  Returns the crop
    ``(r_lo, r_hi, c_lo, c_hi)``; ``r_hi < 0``: no usable cell.  Windows are found on the whole wall,
    then cut to the crop (every block lies inside the crop box).
    """
    r_lo, r_hi, c_lo, c_hi = _usable_crop(i, usable_flat, cells)
    return _crop_bounds(i, r_lo, r_hi, c_lo, c_hi, cells, px, py, proj, yaws, focus, win_lo, win_hi, fub)


@njit(cache=True)
def _usable_crop(i, usable_flat, cells):
    """``(r_lo, r_hi, c_lo, c_hi)``: the box of wall ``i``'s usable cells (``r_hi < 0``: none)."""
    nv = cells.nv[i]
    nu = cells.nu[i]
    g0 = cells.grid_off[i]
    r_lo, r_hi, c_lo, c_hi = nv, -1, nu, -1
    for r in range(nv):
        for c in range(nu):
            if usable_flat[g0 + r * nu + c]:
                r_lo = min(r_lo, r)
                r_hi = max(r_hi, r)
                c_lo = min(c_lo, c)
                c_hi = max(c_hi, c)
    return r_lo, r_hi, c_lo, c_hi


@njit(cache=True)
def _crop_bounds(i, r_lo, r_hi, c_lo, c_hi, cells, px, py, proj, yaws, focus, win_lo, win_hi, fub):
    """:func:`_wall_bounds` of the usable cells' box ``(r_lo, r_hi, c_lo, c_hi)`` (given)."""
    n_yaw = yaws.shape[0]
    nv = cells.nv[i]
    nu = cells.nu[i]
    zo = proj.optical_z_m
    fit = proj.fit
    for k in range(n_yaw):
        win_lo[k] = 0
        win_hi[k] = -1
        fub[k] = 0.0
    if r_hi < 0:
        return r_lo, r_hi, c_lo, c_hi
    row_z = cells.row_z[cells.row_off[i] : cells.row_off[i] + nv]
    col_u = cells.col_u[cells.col_off[i] : cells.col_off[i] + nu]
    p0x, p0y, tx, ty, nx, ny = cells.line[i]
    ax = p0x - px
    ay = p0y - py
    a_n = ax * nx + ay * ny
    t_n = tx * nx + ty * ny
    u_foot = -(ax * tx + ay * ty)
    dz_min = max(0.0, row_z[r_lo] - zo, zo - row_z[r_hi])
    dz_max = max(abs(row_z[r_lo] - zo), abs(row_z[r_hi] - zo))
    # A block's column centres lie inside its image, and an image point (f, l, v) in the panned frame is
    # in the frame at tilt t only if |l| <= tan_h * (f cos t + v sin t).  The image's v lies within the
    # crop rows' outer edges [v_lo, v_hi]; the depth is linear in v, so its largest value over v and the
    # tilt range is at v_lo or v_hi: hypot(f, v) if the direction (f, v) is inside the tilt range, else
    # at the nearer tilt limit.  Columns failing that for every v cannot be in any image that fits.
    half_cell = 0.5 * fit.cell_m
    v_lo = row_z[r_lo] - half_cell - zo
    v_hi = row_z[r_hi] + half_cell - zo
    c_lo_t = math.cos(fit.tilt_lo_rad)
    s_lo_t = math.sin(fit.tilt_lo_rad)
    c_hi_t = math.cos(fit.tilt_hi_rad)
    s_hi_t = math.sin(fit.tilt_hi_rad)
    tan_h = fit.tan_h * (1.0 + 1e-9)
    for k in range(n_yaw):
        cyaw = math.cos(yaws[k])
        syaw = math.sin(yaws[k])
        lo = -1
        hi = -2
        for c in range(nu):
            dx = ax + tx * col_u[c]
            dy = ay + ty * col_u[c]
            f = dx * cyaw + dy * syaw
            left = dy * cyaw - dx * syaw
            depth = -math.inf
            for v in (v_lo, v_hi):
                if c_lo_t * v - s_lo_t * f >= 0.0 and f * s_hi_t - v * c_hi_t >= 0.0:
                    depth = max(depth, math.sqrt(f * f + v * v))
                else:
                    depth = max(depth, f * c_lo_t + v * s_lo_t, f * c_hi_t + v * s_hi_t)
            if abs(left) <= tan_h * depth + 1e-12:
                if lo < 0:
                    lo = c
                hi = c
        if lo < 0:
            continue
        lo = max(lo, c_lo)
        hi = min(hi, c_hi)
        if hi < lo:
            continue
        win_lo[k] = lo - c_lo
        win_hi[k] = hi - c_lo
        # Every image centre is on the wall line at u in [ua, ub] and z in the crop's row range.
        ua = col_u[lo]
        ub_u = col_u[hi]
        uf = min(max(u_foot, ua), ub_u)
        rho_min = math.hypot(ax + uf * tx, ay + uf * ty)
        rho_max = max(math.hypot(ax + ua * tx, ay + ua * ty), math.hypot(ax + ub_u * tx, ay + ub_u * ty))
        num_max = max(abs(a_n + ua * t_n), abs(a_n + ub_u * t_n))
        cos_ub = min(1.0, num_max / rho_min) if rho_min > 0.0 and focus.angle_term else 1.0
        if focus.autofocus:
            dist_ub = 1.0
        else:
            d_lo = math.sqrt(rho_min * rho_min + dz_min * dz_min)
            d_hi = math.sqrt(rho_max * rho_max + dz_max * dz_max)
            gap = max(0.0, d_lo - focus.d_opt_m, focus.d_opt_m - d_hi)
            dist_ub = 1.0 - min(1.0, gap / focus.d_tol_m)
        # Margins keep the bounds above the computed factors despite rounding.
        fub[k] = (cos_ub + 1e-12) * (dist_ub + 1e-12) * (1.0 + 1e-9)
    return r_lo, r_hi, c_lo, c_hi


@njit(cache=True)
def _score_bounds(cand, usable_flat, cells, px, py, proj, yaws, rule, bounds):
    """Per wall of ``cand``: crop box, windows, factor bounds (:func:`_wall_bounds`) and score bounds.

    ``bounds.score_ub[j, k]`` bounds the score of wall ``cand[j]`` at yaw ``k`` from above (0: nothing can
    fit): the largest 16:9 image the window's part of the crop box can hold, times the factor bound.
    Fewer usable cells never raise it, so a bound from a superset of the usable cells holds too.
    """
    crops = np.empty((cand.shape[0], 4), dtype=np.int64)
    for j in range(cand.shape[0]):
        crops[j, 0], crops[j, 1], crops[j, 2], crops[j, 3] = _usable_crop(cand[j], usable_flat, cells)
    _crops_bounds(cand, crops, cells, px, py, proj, yaws, rule, bounds)


@njit(cache=True)
def _crops_bounds(cand, crops, cells, px, py, proj, yaws, rule, bounds):
    """:func:`_score_bounds` with each wall's box of usable cells given (``crops (m, 4)``)."""
    n_yaw = yaws.shape[0]
    win_lo, win_hi, fub, ub = bounds.win_lo, bounds.win_hi, bounds.factor_ub, bounds.score_ub
    for j in range(cand.shape[0]):
        r_lo, r_hi, c_lo, c_hi = _crop_bounds(
            cand[j], crops[j, 0], crops[j, 1], crops[j, 2], crops[j, 3], cells, px, py, proj, yaws, rule.focus,
            win_lo[j], win_hi[j], fub[j],
        )  # fmt: skip
        bounds.crop[j, 0] = r_lo
        bounds.crop[j, 1] = r_hi
        bounds.crop[j, 2] = c_lo
        bounds.crop[j, 3] = c_hi
        n_rows = r_hi - r_lo + 1
        for k in range(n_yaw):
            if win_hi[j, k] < win_lo[j, k]:
                ub[j, k] = 0.0
                continue
            width = min(float(win_hi[j, k] - win_lo[j, k] + 1), rule.aspect_wh * n_rows)
            ub[j, k] = width * width / rule.aspect_wh * rule.cell_area_m2 * fub[j, k] * (1.0 + 1e-9)


@njit(cache=True)
def _wall_order(ub):
    """Walls (rows of ``ub (m, K)``) by their largest score bound, highest first (ties: row order); walls
    whose bound is 0 at every yaw are left out."""
    m, n_yaw = ub.shape
    top = np.zeros(m)
    for j in range(m):
        for k in range(n_yaw):
            top[j] = max(top[j], ub[j, k])
    order = np.argsort(-top, kind="mergesort")
    n = 0
    while n < m and top[order[n]] > 0.0:
        n += 1
    return order[:n].copy()


@njit(cache=True)
def new_placement(n_yaw):
    """An uninitialised :class:`~projscore.rectangle.Placement` of ``n_yaw`` yaws."""
    return Placement(
        np.empty(n_yaw, dtype=np.int64), np.empty(n_yaw, dtype=np.int64), np.empty(n_yaw, dtype=np.int64),
        np.empty(n_yaw), np.empty(n_yaw),
    )  # fmt: skip


@njit(cache=True)
def _search_walls(cand, usable_flat, cells, px, py, proj, yaws, rule, best):
    """Best wall and image per yaw over the walls ``cand`` and the ``best`` (:class:`YawBest`) found before
    (ties: lowest id); ``best`` (wall -1 and score 0 at the start) is updated.

    Walls are searched in order of their largest score bound; a wall is searched only for the yaws where
    its bound reaches the best score found so far, and gives a yaw up as soon as its images get too small
    to reach it.  A skipped (wall, yaw) provably scores less than the final best, so the result equals
    searching every wall for every yaw.
    """
    n_yaw = yaws.shape[0]
    bounds = new_wall_bounds(cand.shape[0], n_yaw)
    _score_bounds(cand, usable_flat, cells, px, py, proj, yaws, rule, bounds)
    found = new_placement(n_yaw)
    score = np.empty(n_yaw)
    for j in _wall_order(bounds.score_ub):
        if _wall_images(
            j, cand, bounds, usable_flat, cells, px, py, proj, yaws, rule, best.score, found, score
        ):
            _merge_images(cand[j], found, score, best)


@njit(cache=True)
def _wall_images(j, cand, bounds, usable_flat, cells, px, py, proj, yaws, rule, floor, found, score):
    """The image per yaw (``found``, block row and column in the wall's grid; ``score``) of wall ``cand[j]``
    at the yaws where its bound (``bounds`` of :func:`_score_bounds`) reaches ``floor``; it gives a yaw up
    (size -1, score 0) once its images get too small to reach ``floor``.  False: no yaw was searched."""
    n_yaw = yaws.shape[0]
    ub = bounds.score_ub
    lo_k = np.empty(n_yaw, dtype=np.int64)
    hi_k = np.empty(n_yaw, dtype=np.int64)
    need = False
    for k in range(n_yaw):
        score[k] = 0.0
        if ub[j, k] > 0.0 and ub[j, k] >= floor[k]:
            lo_k[k] = bounds.win_lo[j, k]
            hi_k[k] = bounds.win_hi[j, k]
            need = True
        else:
            lo_k[k] = 0
            hi_k[k] = -1
    if not need:
        return False
    i = cand[j]
    r_lo, r_hi, c_lo, c_hi = bounds.crop[j, 0], bounds.crop[j, 1], bounds.crop[j, 2], bounds.crop[j, 3]
    patch = _crop_patch(cells, usable_flat, i, r_lo, r_hi, c_lo, c_hi)
    p0x, p0y, tx, ty, nx, ny = cells.line[i]
    view = WallView(px, py, proj.optical_z_m, p0x, p0y, tx, ty, nx, ny)
    search_wall_bounded(
        patch, lo_k, hi_k, yaws, rule.sizes, view, proj.fit, rule.focus, bounds.factor_ub[j], floor, found
    )
    for k in range(n_yaw):
        if found.size[k] < 0:
            continue
        found.r0[k] += r_lo
        found.c0[k] += c_lo
        s = found.size[k]
        score[k] = rule.sizes.area_m2[s] * found.factor[k]
        if rule.suitability.shape[0] > 0:
            score[k] *= _block_mean(
                rule.suitability, cells, i, found.r0[k], found.c0[k], rule.sizes.rows[s], rule.sizes.cols[s]
            )
    return True


@njit(cache=True)
def _merge_images(i, found, score, best):
    """Wall ``i``'s images (:func:`_wall_images`) into ``best`` where they score more (ties: lowest id)."""
    for k in range(score.shape[0]):
        if found.size[k] < 0 or score[k] <= 0.0:
            continue
        if score[k] > best.score[k] or (score[k] == best.score[k] and i < best.wall[k]):
            best.wall[k] = i
            best.size[k] = found.size[k]
            best.r0[k] = found.r0[k]
            best.c0[k] = found.c0[k]
            best.factor[k] = found.factor[k]
            best.score[k] = score[k]


@njit(cache=True)
def _block_mean(values_flat, cells, i, r0, c0, h, w):
    """Mean of wall ``i``'s per-cell ``values_flat`` over the block of ``h x w`` cells at ``(r0, c0)``."""
    nu = cells.nu[i]
    g0 = cells.grid_off[i]
    acc = 0.0
    for r in range(r0, r0 + h):
        for c in range(c0, c0 + w):
            acc += values_flat[g0 + r * nu + c]
    return acc / (h * w)


@njit(cache=True)
def _crop_patch(cells, usable_flat, i, r_lo, r_hi, c_lo, c_hi):
    """The :class:`WallPatch` of wall ``i``'s rows ``r_lo..r_hi`` and columns ``c_lo..c_hi`` (copies)."""
    nv = cells.nv[i]
    nu = cells.nu[i]
    g0 = cells.grid_off[i]
    usable = usable_flat[g0 : g0 + nv * nu].reshape((nv, nu))
    row_z = cells.row_z[cells.row_off[i] : cells.row_off[i] + nv]
    col_u = cells.col_u[cells.col_off[i] : cells.col_off[i] + nu]
    return WallPatch(
        usable[r_lo : r_hi + 1, c_lo : c_hi + 1].copy(),
        row_z[r_lo : r_hi + 1].copy(),
        col_u[c_lo : c_hi + 1].copy(),
    )


@njit(cache=True)
def _select_cells(cand, cells, px, py, proj, reach_m, slabs, plan, use_plan):
    """Flat indices, target points and owners of the thin cells of ``cand`` that may be usable.

    Kept: inside the tilt range and reach, and (with ``use_plan``) not surely hidden behind a solid plan
    column (:func:`projscore.visibility.plan_blocked_heights`).  Only the kept cells need ray casts.
    """
    col_lo = np.zeros(cand.shape[0], dtype=np.int64)
    col_hi = cells.nu[cand] - 1
    return _select_cells_in(cand, col_lo, col_hi, cells, px, py, proj, reach_m, slabs, plan, use_plan)


@njit(cache=True)
def _select_cells_in(cand, col_lo, col_hi, cells, px, py, proj, reach_m, slabs, plan, use_plan):
    """:func:`_select_cells` on the columns ``col_lo[j]..col_hi[j]`` of each wall ``cand[j]`` only."""
    grid_off, cell_xy, cell_z, thin_flat = cells.grid_off, cells.cell_xy, cells.cell_z, cells.thin
    zo, el_min, el_max = proj.optical_z_m, proj.elevation_min_rad, proj.elevation_max_rad
    total = 0
    for j in range(cand.shape[0]):
        total += max(0, col_hi[j] - col_lo[j] + 1) * cells.nv[cand[j]]
    idx = np.empty(total, dtype=np.int64)
    own = np.empty(total, dtype=np.int64)
    n = 0
    for j in range(cand.shape[0]):
        i = cand[j]
        nv = cells.nv[i]
        nu = cells.nu[i]
        g0 = grid_off[i]
        reach2 = reach_m[i] ** 2
        # Row range of the previous column: the start of the walks below (neighbours differ little).
        ra = 0
        rb = nv
        for c in range(max(0, col_lo[j]), min(nu, col_hi[j] + 1)):
            dx = cell_xy[g0 + c, 0] - px
            dy = cell_xy[g0 + c, 1] - py
            rho = math.sqrt(dx * dx + dy * dy)
            if rho * rho > reach2:  # then rho^2 + dz^2 > reach^2 for every row
                continue
            # The elevation atan2(z_r - zo, rho) grows with the row, so the rows inside the tilt range are
            # one run [ra, rb): walk its ends from the previous column's instead of testing every row.
            while ra > 0 and math.atan2(cell_z[g0 + (ra - 1) * nu + c] - zo, rho) >= el_min:
                ra -= 1
            while ra < nv and math.atan2(cell_z[g0 + ra * nu + c] - zo, rho) < el_min:
                ra += 1
            while rb > 0 and math.atan2(cell_z[g0 + (rb - 1) * nu + c] - zo, rho) > el_max:
                rb -= 1
            while rb < nv and math.atan2(cell_z[g0 + rb * nu + c] - zo, rho) <= el_max:
                rb += 1
            first = n
            z_lo = math.inf
            z_hi = -math.inf
            for r in range(ra, rb):
                j = g0 + r * nu + c
                if not thin_flat[j]:
                    continue
                dz = cell_z[j] - zo
                if rho * rho + dz * dz > reach2:
                    continue
                idx[n] = j
                own[n] = i
                n += 1
                z_lo = min(z_lo, cell_z[j])
                z_hi = max(z_hi, cell_z[j])
            if use_plan and n > first:
                b_lo, b_hi = plan_blocked_heights(
                    plan, slabs, i, px, py, zo, cell_xy[g0 + c, 0], cell_xy[g0 + c, 1], z_lo, z_hi
                )
                if b_lo <= b_hi:
                    keep = first
                    for q in range(first, n):
                        z = cell_z[idx[q]]
                        if z < b_lo or z > b_hi:
                            idx[keep] = idx[q]
                            keep += 1
                    n = keep
    idx = idx[:n]
    owner = own[:n].copy()
    targets = np.empty((n, 3))
    for q in range(n):
        j = idx[q]
        targets[q, 0] = cell_xy[j, 0]
        targets[q, 1] = cell_xy[j, 1]
        targets[q, 2] = cell_z[j]
    return idx, targets, owner


@njit(cache=True)
def _candidate_walls(line, nv, u_lo, u_hi, z_lo, z_hi, zo, d_opt, d_tol, autofocus, x, y):
    """Walls that can score from (x, y) (:meth:`PoseScorer.candidate_walls`): on the lit side, with cells,
    and (without auto-focus) some cell centre closer than ``d_opt + d_tol`` and one farther than
    ``d_opt - d_tol`` (bounds from the box of the wall's cell centres)."""
    out = np.empty(line.shape[0], dtype=np.int64)
    n = 0
    for i in range(line.shape[0]):
        rx = x - line[i, 0]
        ry = y - line[i, 1]
        side = rx * line[i, 4] + ry * line[i, 5]
        if not (side > 0.0 and nv[i] > 0):
            continue
        if not autofocus:
            u = rx * line[i, 2] + ry * line[i, 3]
            du = max(0.0, max(u_lo[i] - u, u - u_hi[i]))
            dz = max(0.0, max(z_lo[i] - zo, zo - z_hi[i]))
            d_min = math.sqrt(side**2 + du**2 + dz**2)
            far_u = max(abs(u_lo[i] - u), abs(u_hi[i] - u))
            far_z = max(abs(z_lo[i] - zo), abs(zo - z_hi[i]))
            d_max = math.sqrt(side**2 + far_u**2 + far_z**2)
            if not (d_min < d_opt + d_tol and d_max > d_opt - d_tol):
                continue
        out[n] = i
        n += 1
    return out[:n].copy()


class PoseScorer:
    """Scores poses of one scene; obstacle scenes and wall grids are built once here."""

    def __init__(
        self,
        walls: WallSet,
        reach: ReachMap,
        score_cfg: ScoreConfig,
        projector_cfg: ProjectorConfig,
        plan_check: bool = True,
    ) -> None:
        """``plan_check=False`` turns off the floor-plan pre-check (same results, more rays; for benchmarks)."""
        self.walls = walls
        self.reach = reach
        self.score_cfg, self.projector_cfg = score_cfg, projector_cfg
        pc, sc = projector_cfg, score_cfg
        self.voxel_size = vs = float(walls.voxel_size)
        floor_z = float(walls.floor_z) if math.isfinite(float(walls.floor_z)) else float(reach.floor_z)
        self.optical_z = floor_z + float(pc.height_m)
        self.d_opt, self.d_tol, self.autofocus = float(sc.d_opt_m), float(sc.d_tol_m), bool(sc.autofocus)
        self.aspect = (int(sc.aspect_w), int(sc.aspect_h))
        self.grids = [wall_grid(w, np.asarray(walls.origin, dtype=np.float64), vs) for w in walls.walls]
        self.cells = cells = wall_cells(self.grids)
        n = len(self.grids)
        vlo, vhi = pc.vfov_bounds_rad
        self.projector = ProjectorModel(
            self.optical_z,
            math.radians(pc.tilt_min_deg) + vlo,
            math.radians(pc.tilt_max_deg) + vhi,
            fit_params(pc, vs, *self.aspect),
        )
        max_rows = int(cells.nv.max()) if n else 0
        max_cols = int(cells.nu.max()) if n else 0
        self.sizes = image_sizes(max_rows, max_cols, *self.aspect, vs)
        eye_z = floor_z + float(sc.eye_height_m) if sc.eye_height_m > 0 else math.nan
        focus = Focus(self.d_opt, self.d_tol, self.autofocus, bool(sc.angle_term), eye_z,
                      float(sc.eye_tolerance_m), float(sc.eye_falloff_m))  # fmt: skip
        suitability = np.zeros(0)
        self.appearance: list[Appearance] = []
        if sc.appearance:
            origin = np.asarray(walls.origin, dtype=np.float64)
            colours = [wall_colour_grid(w, g, origin, vs) for w, g in zip(walls.walls, self.grids)]
            self.appearance = scene_appearance(
                colours, float(sc.luminance_floor), float(sc.texture_ceiling), float(sc.colour_weight)
            )
            # Cells too dark or too textured cannot hold the image: they are no surface cell.
            # A wall without colours (a scan without them) is not judged: every cell suits fully.
            usable = np.concatenate(
                [a.usable.ravel() if w.thin_rgb is not None else np.ones(a.usable.size, bool)
                 for w, a in zip(walls.walls, self.appearance)] + [np.zeros(0, bool)]
            )  # fmt: skip
            suitability = np.concatenate(
                [a.suitability.ravel() if w.thin_rgb is not None else np.ones(a.usable.size)
                 for w, a in zip(walls.walls, self.appearance)] + [np.zeros(0)]
            )  # fmt: skip
            self.cells = cells = cells._replace(thin=cells.thin & usable)
            suitability = np.nan_to_num(suitability, nan=0.0)
        self.rule = ScoreRule(focus, self.sizes, self.aspect[0] / self.aspect[1], vs**2, suitability)
        # Largest half-diagonal of a block on each wall (rows <= nv, columns <= ceil(aw/ah * nv)).
        block_cols = np.minimum(cells.nu, -(-self.aspect[0] * cells.nv // self.aspect[1]))
        half_diag = 0.5 * vs * np.hypot(cells.nv, block_cols)
        if self.autofocus:
            self.cell_reach_m = np.full(n, np.inf)
            reach_m = np.inf
        else:
            self.cell_reach_m = self.d_opt + self.d_tol + half_diag
            reach_m = float(self.cell_reach_m.max()) if n else 0.0
        self.scene = build_obstacle_scene(walls, reach_m=reach_m, threads=int(sc.raycast_threads))
        self.occlusion = bool(sc.occlusion)
        self.plan_check = bool(plan_check) and self.occlusion
        self.plan: PlanOccluders = build_plan_occluders(walls, self.optical_z)
        # Bounds of the cell centres per wall, for culling.
        self.u_lo = np.array([g.col_u[0] if g.col_u.size else 0.0 for g in self.grids])
        self.u_hi = np.array([g.col_u[-1] if g.col_u.size else -1.0 for g in self.grids])
        self.z_lo = np.array([g.row_z[0] if g.row_z.size else 0.0 for g in self.grids])
        self.z_hi = np.array([g.row_z[-1] if g.row_z.size else -1.0 for g in self.grids])

    # ------------------------------------------------------------ internals

    def reachable(self, x: float, y: float) -> bool:
        return self.reach.reachable_point(x, y)

    def candidate_walls(self, x: float, y: float) -> np.ndarray:
        """Indices of walls that can score from (x, y): lit side and some cell centre in focus range."""
        return _candidate_walls(
            self.cells.line, self.cells.nv, self.u_lo, self.u_hi, self.z_lo, self.z_hi, self.optical_z, self.d_opt,
            self.d_tol, self.autofocus, float(x), float(y),
        )  # fmt: skip

    def _candidate_cells(self, x: float, y: float, cand: np.ndarray):
        """(flat indices, targets, owners) of the cells of ``cand`` that may be usable (no rays cast yet)."""
        return _select_cells(
            cand, self.cells, float(x), float(y), self.projector, self.cell_reach_m, self.scene.slabs, self.plan,
            self.plan_check,
        )  # fmt: skip

    def usable_cells(self, x: float, y: float, cand: np.ndarray) -> np.ndarray:
        """Flat bool over all walls' cells: usable from (x, y) (only cells of ``cand`` can be True)."""
        usable = np.zeros(self.cells.thin.shape[0], dtype=bool)
        if cand.size == 0:
            return usable
        idx, targets, owner = self._candidate_cells(x, y, cand)
        if idx.size:
            usable[idx] = self._visible(x, y, targets, owner)
        return usable

    def _visible(self, x: float, y: float, targets: np.ndarray, owner: np.ndarray) -> np.ndarray:
        """Visibility of ``targets`` from the optical centre above (x, y); all True without occlusion test."""
        if not self.occlusion:
            return np.ones(targets.shape[0], dtype=bool)
        return visible_cells(np.array([x, y, self.optical_z]), targets, self.scene, owner)

    def best_per_yaw(self, x: float, y: float, yaw_rad: np.ndarray) -> YawBest:
        """Best wall and image per yaw (:class:`YawBest`, arrays (K,)).

        Rays are cast in two rounds: first to the walls with the highest score bound of some yaw (bounds
        from the cells that may be usable), then to the walls whose bound still reaches the best score of
        some yaw.  Every other wall provably scores less than the best, so it needs no rays.
        """
        yaws = np.asarray(yaw_rad, dtype=np.float64).reshape(-1)
        k = yaws.size
        out = empty_yaw_best(k)
        if k == 0 or not self.reachable(x, y):
            return out
        cand = self.candidate_walls(x, y)
        if cand.size == 0:
            return out
        idx, targets, owner = self._candidate_cells(x, y, cand)
        if idx.size == 0:
            return out
        maybe = np.zeros(self.cells.thin.shape[0], dtype=bool)
        maybe[idx] = True
        m = cand.size
        bounds = new_wall_bounds(m, k)
        _score_bounds(cand, maybe, self.cells, float(x), float(y), self.projector, yaws, self.rule, bounds)
        ub = bounds.score_ub
        usable = np.zeros(self.cells.thin.shape[0], dtype=bool)
        done = np.zeros(m, dtype=bool)
        first = np.unique(np.argmax(ub, axis=0)[ub.max(axis=0) > 0])
        for round_ in range(2):
            if round_ == 0:
                js = first
            else:
                js = np.flatnonzero(((ub > 0) & (ub >= out.score[None, :])).any(axis=1) & ~done)
            if js.size == 0:
                continue
            done[js] = True
            walls = cand[js]
            sel = np.isin(owner, walls)
            if sel.any():
                usable[idx[sel]] = self._visible(x, y, targets[sel], owner[sel])
            _search_walls(walls, usable, self.cells, float(x), float(y), self.projector, yaws, self.rule, out)
        return out

    def surfaces(self, x: float, y: float, best: YawBest) -> dict[str, np.ndarray]:
        """Corners (K, 4, 3), area, diagonal, distance, incidence for the yaws of ``best`` with a wall."""
        wall = best.wall
        k = wall.size
        corners = np.full((k, 4, 3), np.nan)
        area = np.zeros(k)
        diag = np.zeros(k)
        dist = np.full(k, np.nan)
        inc = np.full(k, np.nan)
        sel = np.flatnonzero(wall >= 0)
        if sel.size:
            cells, sizes = self.cells, self.sizes
            i = wall[sel]
            s = best.size[sel]
            h, w = sizes.rows[s], sizes.cols[s]
            r0, c0 = best.r0[sel], best.c0[sel]
            width = sizes.width_cells[s] * self.voxel_size
            height = width * self.aspect[1] / self.aspect[0]
            cu = cells.col_off[i]
            rz = cells.row_off[i]
            uc = 0.5 * (cells.col_u[cu + c0] + cells.col_u[cu + c0 + w - 1])
            zc = 0.5 * (cells.row_z[rz + r0] + cells.row_z[rz + r0 + h - 1])
            p0, tan, nrm = cells.line[i, 0:2], cells.line[i, 2:4], cells.line[i, 4:6]
            # Viewer's right when facing the wall (looking along -normal) is (-ny, nx).
            sgn = np.where(tan[:, 0] * -nrm[:, 1] + tan[:, 1] * nrm[:, 0] > 0, 1.0, -1.0)
            u_left, u_right = uc - sgn * width / 2, uc + sgn * width / 2
            z_b, z_t = zc - height / 2, zc + height / 2
            for ci, (uu, zz) in enumerate(((u_left, z_b), (u_right, z_b), (u_right, z_t), (u_left, z_t))):
                corners[sel, ci, :2] = p0 + tan * uu[:, None]
                corners[sel, ci, 2] = zz
            ray = p0 + tan * uc[:, None] - np.array([x, y])
            rho = np.hypot(ray[:, 0], ray[:, 1])
            area[sel] = width * height
            diag[sel] = np.hypot(width, height)
            dist[sel] = np.hypot(rho, zc - self.optical_z)
            inc[sel] = np.arccos(np.minimum(1.0, np.abs(np.einsum("ij,ij->i", ray, nrm)) / rho))
        return {
            "corners": corners,
            "area_m2": area,
            "diagonal_m": diag,
            "distance_m": dist,
            "incidence_rad": inc,
        }

    # ------------------------------------------------------------ public API

    def score_position(self, x: float, y: float, yaw_rad: np.ndarray) -> list[PoseScore]:
        """Scores of all yaws at one position (visibility is computed once)."""
        best = self.best_per_yaw(x, y, yaw_rad)
        surf = self.surfaces(x, y, best)
        out = []
        for j in range(best.wall.size):
            if best.wall[j] < 0:
                out.append(_empty_pose())
                continue
            out.append(
                PoseScore(
                    score=float(best.score[j]),
                    wall_id=int(best.wall[j]),
                    corners=surf["corners"][j].copy(),
                    area_m2=float(surf["area_m2"][j]),
                    diagonal_m=float(surf["diagonal_m"][j]),
                    distance_m=float(surf["distance_m"][j]),
                    incidence_rad=float(surf["incidence_rad"][j]),
                )
            )
        return out

    def score_pose(self, x: float, y: float, yaw_rad: float) -> PoseScore:
        """Score of one pose."""
        return self.score_position(x, y, np.array([yaw_rad], dtype=np.float64))[0]


# ---------------------------------------------------------------- the grid

SURFACE_COLUMNS = (
    ["ix", "iy", "k", "x", "y", "yaw_rad", "wall_id"]
    + [f"c{i}{a}" for i in range(4) for a in "xyz"]
    + ["area_m2", "diagonal_m", "distance_m", "incidence_rad", "score"]
)


def reachable_positions(grid: ScoreGrid, reach: ReachMap) -> np.ndarray:
    """(H, W) bool: the grid positions that lie in a reachable reach cell (the poses that cost scoring work)."""
    xs, ys = grid.positions()
    row, col = reach.grid.to_cell(np.stack([xs, ys], axis=-1))
    inside = reach.grid.contains(row, col)
    ok = np.zeros(xs.shape, dtype=bool)
    ok[inside] = np.isfinite(reach.cost_m[row[inside], col[inside]])
    return ok


def grid_spec(reach: ReachMap, step_m: float) -> tuple[np.ndarray, tuple[int, int]]:
    """Origin (2,) and shape (H, W) of the position grid: multiples of ``step_m`` over the reachable box.

    With no reachable cell: a single point at the start (or the origin), aligned to the step.
    """
    step = float(step_m)
    reach_cells = np.argwhere(reach.reachable())
    g = reach.grid
    if reach_cells.size == 0:
        start = np.nan_to_num(np.asarray(reach.start_xy, dtype=np.float64))
        return np.round(start / step) * step, (1, 1)
    lo = g.origin_xy + reach_cells.min(0)[::-1] * g.resolution
    hi = g.origin_xy + (reach_cells.max(0)[::-1] + 1) * g.resolution
    i_lo = np.floor(lo / step + 1e-9).astype(np.int64)
    i_hi = np.ceil(hi / step - 1e-9).astype(np.int64)
    origin = i_lo * step
    shape = (int(i_hi[1] - i_lo[1] + 1), int(i_hi[0] - i_lo[0] + 1))
    return origin.astype(np.float64), shape


def score_grid(
    scorer: PoseScorer,
    score_cfg: ScoreConfig,
    progress: Callable[[int], None] | None = None,
    rows: slice | None = None,
) -> tuple[ScoreGrid, pd.DataFrame]:
    """Score every pose of the position grid (``score_cfg.step_m``, ``score_cfg.angles`` yaws from 0).

    Returns the :class:`ScoreGrid` and the surfaces table (one row per pose
    with score > 0, columns per docs/artifacts.md, ordered by iy, ix, k).
    With ``rows`` only those grid rows are scored (the others stay 0 / -1), so
    chunks combine by ``np.maximum`` and concatenation.  ``progress(n)`` is
    called with the number of positions finished since the last call.
    """
    sc = score_cfg
    origin, (h, w) = grid_spec(scorer.reach, sc.step_m)
    k = int(sc.angles)
    yaws = 2.0 * np.pi * np.arange(k) / k
    score = np.zeros((h, w, k), dtype=np.float32)
    wall_id = np.full((h, w, k), -1, dtype=np.int16)
    records: list[dict[str, np.ndarray]] = []
    row_range = range(h)[rows] if rows is not None else range(h)
    for iy in row_range:
        y = float(origin[1] + iy * sc.step_m)
        for ix in range(w):
            x = float(origin[0] + ix * sc.step_m)
            best = scorer.best_per_yaw(x, y, yaws)
            if not (best.wall >= 0).any():
                continue
            score[iy, ix] = best.score
            wall_id[iy, ix] = best.wall
            records.append(surface_record(scorer, ix, iy, x, y, yaws, best))
        if progress is not None:
            progress(w)
    grid = ScoreGrid(origin_xy=origin, step_m=float(sc.step_m), yaw_rad=yaws, score=score, wall_id=wall_id)
    return grid, _surfaces_frame(records)


def surface_record(
    scorer: PoseScorer, ix: int, iy: int, x: float, y: float, yaws: np.ndarray, best: YawBest
) -> dict[str, np.ndarray]:
    """The surfaces-table columns of grid position (ix, iy) at (x, y): one entry per yaw with a wall."""
    surf = scorer.surfaces(x, y, best)
    sel = np.flatnonzero(best.wall >= 0)
    return {
        "ix": np.full(sel.size, ix),
        "iy": np.full(sel.size, iy),
        "k": sel,
        "x": np.full(sel.size, x),
        "y": np.full(sel.size, y),
        "yaw_rad": yaws[sel],
        "wall_id": best.wall[sel],
        "corners": surf["corners"][sel].reshape(sel.size, 12),
        **{name: surf[name][sel] for name in ("area_m2", "diagonal_m", "distance_m", "incidence_rad")},
        "score": best.score[sel],
    }


def _surfaces_frame(records: list[dict[str, np.ndarray]]) -> pd.DataFrame:
    def cat(name: str, width: int = 0) -> np.ndarray:
        if not records:
            return np.zeros((0, width)) if width else np.zeros(0)
        return np.concatenate([r[name] for r in records])

    corners = cat("corners", 12)
    data: dict[str, np.ndarray] = {
        "ix": cat("ix").astype(np.int32),
        "iy": cat("iy").astype(np.int32),
        "k": cat("k").astype(np.int32),
        "x": cat("x").astype(np.float64),
        "y": cat("y").astype(np.float64),
        "yaw_rad": cat("yaw_rad").astype(np.float64),
        "wall_id": cat("wall_id").astype(np.int16),
    }
    names = [f"c{i}{a}" for i in range(4) for a in "xyz"]
    for j, name in enumerate(names):
        data[name] = corners[:, j].astype(np.float64)
    for name in ("area_m2", "diagonal_m", "distance_m", "incidence_rad"):
        data[name] = cat(name).astype(np.float64)
    data["score"] = cat("score").astype(np.float64)
    return pd.DataFrame(data, columns=SURFACE_COLUMNS)
