"""The cell grid of each wall (rows up, columns along p0 -> p1) and all walls' grids flattened for the kernels."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


@dataclass(frozen=True)
class WallGrid:
    """The cell grid of one wall (rows up, one per voxel layer; columns along p0 -> p1, one voxel edge apart)."""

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
