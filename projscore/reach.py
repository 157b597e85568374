"""Occupancy grid, start pose and reachability of a scene (paper 3.1.1 and 4.1).

* Floor height: ``vmap.floor_z`` (from the floor-labelled cells, see :mod:`projscore.ndt`).
* A 2D grid of ``cfg.resolution_m`` covers the map with one unknown cell of
  margin; its origin is a multiple of the resolution, so grids of scenes in
  the same frame line up.
* A 2D cell is OCCUPIED when the footprint of any non-floor cell whose NDT
  mean lies between ``floor + slice_min_m`` and ``floor + slice_max_m``
  overlaps it; FREE when ground was observed there (a floor-labelled cell, or
  any cell below ``floor + slice_min_m`` such as a rug or floor mat) and it is
  not occupied; UNKNOWN otherwise.  Holes in the observed floor up to about
  ``2 * cfg.floor_fill_cells`` cells wide are closed first (binary closing):
  sparse scans leave them, and an unknown cell inside the floor would
  otherwise block a robot-radius disc around it.
* Traversable: free and at least ``robot_radius_m`` from every occupied or
  unknown cell (Euclidean distance transform; clearance is measured from the
  cell centre to the nearest edge of a non-free cell).
* Start: the traversable cell whose centre is nearest to the centroid of the
  floor cells (ties: the lowest row, then column), taken within the largest
  4-connected traversable region when ``cfg.start_in_largest_region`` (the
  default): the paper's rule alone can put the robot in a closed pocket between
  furniture, from which nothing is reachable.  4-connected regions are exactly
  the sets that the corner-safe 8-connected Dijkstra below can join.
* Geodesic cost: Dijkstra (``scipy.sparse.csgraph.dijkstra``) over the
  8-connected traversable cells, in metres; a diagonal step needs both
  orthogonal neighbours traversable (no cutting corners past an obstacle).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse.csgraph import dijkstra

from .config import ReachConfig
from .errors import SceneError
from .types import FREE, NYU40_FLOOR, OCCUPIED, UNKNOWN, Grid2D, ReachMap, VoxelMap

_MARGIN_CELLS = 1
"""Unknown border around the map so that the distance transform sees an edge."""


def _grid_for(vmap: VoxelMap, res: float) -> Grid2D:
    lo = vmap.origin[:2] + vmap.ijk[:, :2].min(axis=0) * vmap.voxel_size
    hi = vmap.origin[:2] + (vmap.ijk[:, :2].max(axis=0) + 1) * vmap.voxel_size
    # A tiny tolerance keeps float noise (0.30000000000000004 / 0.1) from adding a column.
    lo_idx = np.floor(lo / res + 1e-6) - _MARGIN_CELLS
    hi_idx = np.ceil(hi / res - 1e-6) + _MARGIN_CELLS
    shape = (int(hi_idx[1] - lo_idx[1]), int(hi_idx[0] - lo_idx[0]))
    return Grid2D(origin_xy=lo_idx * res, resolution=res, shape=shape)


def _rasterise(grid: Grid2D, vmap: VoxelMap, sel: np.ndarray) -> np.ndarray:
    """(H, W) bool: 2D cells overlapped by the xy footprints of the voxels ``sel``."""
    out = np.zeros(grid.shape, dtype=bool)
    if not np.any(sel):
        return out
    vs, res = vmap.voxel_size, grid.resolution
    lo = vmap.origin[:2] + vmap.ijk[sel, :2] * vs - grid.origin_xy
    tol = 1e-6 * res
    c0 = np.floor((lo[:, 0] + tol) / res).astype(np.int64)
    c1 = np.floor((lo[:, 0] + vs - tol) / res).astype(np.int64)
    r0 = np.floor((lo[:, 1] + tol) / res).astype(np.int64)
    r1 = np.floor((lo[:, 1] + vs - tol) / res).astype(np.int64)
    span = int(max((c1 - c0).max(), (r1 - r0).max())) + 1
    for dr in range(span):
        for dc in range(span):
            ok = (r0 + dr <= r1) & (c0 + dc <= c1)
            out[r0[ok] + dr, c0[ok] + dc] = True
    return out


def occupancy_grid(vmap: VoxelMap, cfg: ReachConfig) -> tuple[Grid2D, np.ndarray]:
    """The grid and its (H, W) int8 occupancy (FREE / OCCUPIED / UNKNOWN), before inflation."""
    if len(vmap) == 0:
        raise SceneError(f"scene {vmap.scene_id}: the map has no cells")
    if not np.isfinite(vmap.floor_z):
        raise SceneError(f"scene {vmap.scene_id}: no floor-labelled cells, cannot find the floor height")
    grid = _grid_for(vmap, float(cfg.resolution_m))
    floor = vmap.semantic == NYU40_FLOOR
    z = vmap.mean[:, 2].astype(np.float64) - vmap.floor_z
    obstacle = ~floor & (z >= cfg.slice_min_m) & (z <= cfg.slice_max_m)
    occupied = _rasterise(grid, vmap, obstacle)
    seen_floor = _rasterise(grid, vmap, floor | (z < cfg.slice_min_m))
    if cfg.floor_fill_cells > 0:
        # Sparse scans leave one-cell holes in the floor; a hole in an observed floor is not a cavity.
        # Closing erodes against the grid edge; OR with the observed floor so that no seen cell is lost.
        seen_floor = seen_floor | ndimage.binary_closing(
            seen_floor, np.ones((3, 3), bool), iterations=cfg.floor_fill_cells
        )
    occ = np.full(grid.shape, UNKNOWN, dtype=np.int8)
    occ[seen_floor] = FREE
    occ[occupied] = OCCUPIED
    return grid, occ


def traversable_cells(occupancy: np.ndarray, resolution_m: float, robot_radius_m: float) -> np.ndarray:
    """(H, W) bool: free cells whose centre is at least the robot radius from any non-free cell."""
    free = occupancy == FREE
    if not free.any():
        return free
    # distance_transform_edt gives centre-to-centre distance to the nearest non-free cell (in cells);
    # subtracting half a cell measures to that cell's near edge.
    clearance_m = (ndimage.distance_transform_edt(free) - 0.5) * resolution_m
    return free & (clearance_m >= robot_radius_m - 1e-9)


def geodesic_cost(traversable: np.ndarray, start_rc: tuple[int, int], resolution_m: float) -> np.ndarray:
    """(H, W) float32 shortest 8-connected path length in metres from ``start_rc``; inf where unreachable."""
    h, w = traversable.shape
    index = np.full((h, w), -1, dtype=np.int64)
    rows, cols = np.nonzero(traversable)
    index[rows, cols] = np.arange(rows.size)
    src, dst, weight = [], [], []
    pad = np.zeros((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = traversable
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        ok = pad[1 + rows + dr, 1 + cols + dc]
        if dr and dc:  # diagonal: both orthogonal neighbours must be traversable too
            ok &= pad[1 + rows + dr, 1 + cols] & pad[1 + rows, 1 + cols + dc]
        src.append(index[rows[ok], cols[ok]])
        dst.append(index[rows[ok] + dr, cols[ok] + dc])
        weight.append(np.full(int(ok.sum()), resolution_m * (np.sqrt(2.0) if dr and dc else 1.0)))
    n = rows.size
    graph = sparse.csr_matrix(
        (np.concatenate(weight), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)
    )
    dist = dijkstra(graph, directed=False, indices=int(index[start_rc]))
    cost = np.full((h, w), np.inf, dtype=np.float32)
    cost[rows, cols] = dist.astype(np.float32)
    return cost


def largest_region(traversable: np.ndarray) -> np.ndarray:
    """(H, W) bool: the largest 4-connected region of traversable cells (ties: the lowest label)."""
    labels, n = ndimage.label(traversable)
    if n <= 1:
        return traversable.copy()
    sizes = np.bincount(labels.ravel())[1:]
    return labels == (int(np.argmax(sizes)) + 1)


def start_cell(grid: Grid2D, traversable: np.ndarray, target_xy: np.ndarray) -> tuple[int, int]:
    """Row and column of the traversable cell whose centre is nearest to ``target_xy``."""
    rows, cols = np.nonzero(traversable)  # row-major order: ties go to the lowest row, then column
    xs = grid.origin_xy[0] + (cols + 0.5) * grid.resolution
    ys = grid.origin_xy[1] + (rows + 0.5) * grid.resolution
    best = int(np.argmin((xs - target_xy[0]) ** 2 + (ys - target_xy[1]) ** 2))
    return int(rows[best]), int(cols[best])


def build_reach(vmap: VoxelMap, cfg: ReachConfig) -> ReachMap:
    """Occupancy, traversability, start and geodesic cost of ``vmap`` (see the module doc).

    Raises :class:`SceneError` when the map has no floor or no traversable cell.
    """
    grid, occ = occupancy_grid(vmap, cfg)
    res = grid.resolution
    if not (occ == FREE).any():
        raise SceneError(f"scene {vmap.scene_id}: no free floor cell in the occupancy grid")
    trav = traversable_cells(occ, res, cfg.robot_radius_m)
    if not trav.any():
        raise SceneError(
            f"scene {vmap.scene_id}: no free cell with {cfg.robot_radius_m} m clearance for the robot"
        )
    floor_xy = vmap.mean[vmap.semantic == NYU40_FLOOR, :2].astype(np.float64)
    candidates = largest_region(trav) if cfg.start_in_largest_region else trav
    r, c = start_cell(grid, candidates, floor_xy.mean(axis=0))
    cost = geodesic_cost(trav, (r, c), res)
    start_xy = grid.origin_xy + (np.array([c, r], dtype=np.float64) + 0.5) * res
    return ReachMap(
        grid=grid,
        occupancy=occ,
        traversable=trav,
        cost_m=cost,
        start_xy=start_xy,
        floor_z=float(vmap.floor_z),
        robot_radius_m=float(cfg.robot_radius_m),
    )
