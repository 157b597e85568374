"""Walls as a robot with only a 2D laser occupancy map sees them (the ``2d-map`` baseline).

Stricker et al. (ECMR 2015) choose projection surfaces from a 2D laser map:
wall segments are line segments of the occupancy map, each taken as a free,
flat surface, and a pose is rated by quality measures of the image on it.
This module builds that knowledge from a scene's voxel map so that
:class:`projscore.score.PoseScorer` scores it exactly as it scores the paper's
walls (rectangle, angle and distance terms unchanged): the comparison then
isolates what the 3D semantic map adds.

What follows the 2015 paper:

* the map is one horizontal occupancy slice at the laser's height
  (:attr:`~projscore.config.Map2dConfig.laser_height_m`, 0.3 m above the floor);
* walls are line segments fitted to its occupied cells without semantics;
* a wall is assumed free and flat from the floor to a nominal height
  (:attr:`~projscore.config.Map2dConfig.nominal_height_m`, 2.5 m).

Our reading, where the paper is silent or its details are not published:

* the slice is the layer of voxel cells the laser plane cuts; a map cell is
  occupied if its voxel of that layer is, and its hit point is that voxel's
  NDT mean;
* lines are the RANSAC line fit of :mod:`projscore.walls` (threshold 0.75 of a
  cell, total least-squares refit), cut at gaps of more than one cell along the
  line (doors, openings) keeping the longest run; fitting stops at the first
  line with fewer than :attr:`~projscore.config.Map2dConfig.min_wall_cells`
  cells, as Algorithm 1 stops;
* the side of a wall that faces the room is the side with more free floor:
  floor-level cells (any label, within one voxel of the floor height) under an
  empty slice cell;
* "except where the laser sees an obstacle in front of it": the wall columns
  behind an occupied slice cell of anything but the wall itself, at most
  :attr:`~projscore.config.Map2dConfig.obstacle_depth_m` in front of the wall
  are not surface;
* visibility and obstruction come from the 2D map only: every occupied slice
  cell that is no wall's is an occluding prism from the floor to the nominal
  height (the map does not know how tall it is), and each wall occludes the
  others with its own plane.

Each wall's ``thin_ijk`` are the voxel cells of its assumed plane (one column
per voxel edge along the segment, floor to nominal height), ``thick_ijk`` the
same cells; ``other_ijk`` are the prisms.  Everything a 3D map would add above
or below the laser plane (pictures, shelves, windows, a table top) is unseen.
"""

from __future__ import annotations

import numpy as np

from ..config import Map2dConfig, WallsConfig
from ..errors import SceneError
from ..types import VoxelMap, Wall, WallSet
from ..walls import fit_line_lsq, orient, ransac_line, sorted_ijk

_LINE_THRESH_CELLS = 0.75
"""RANSAC inlier threshold, in map cells."""
_MAX_GAP_CELLS = 1
"""A run along a line may skip this many empty cells."""


def laser_slice(vmap: VoxelMap, cfg: Map2dConfig) -> tuple[np.ndarray, np.ndarray]:
    """The map cells occupied at laser height: (P, 2) int64 (i, j), sorted, and (P, 2) their hit points.

    A hit point is the NDT mean (x, y) of the voxel the laser plane cuts (the laser measures the surface,
    not the cell centre).
    """
    if not np.isfinite(vmap.floor_z):
        raise SceneError(f"scene {vmap.scene_id}: no floor height, so no laser slice for the 2D map")
    vs = float(vmap.voxel_size)
    k = int(np.floor((float(vmap.floor_z) + cfg.laser_height_m - float(vmap.origin[2])) / vs))
    sel = np.flatnonzero(vmap.ijk[:, 2] == k)
    ij = vmap.ijk[sel, :2].astype(np.int64)
    order = np.lexsort((ij[:, 1], ij[:, 0]))
    return ij[order], vmap.mean[sel[order], :2].astype(np.float64)


def _free_floor_xy(vmap: VoxelMap, occupied: np.ndarray) -> np.ndarray:
    """Centres (x, y) of floor-level cells (any label) under an empty slice cell."""
    vs = float(vmap.voxel_size)
    level = np.abs(vmap.mean[:, 2] - float(vmap.floor_z)) <= vs
    ij = np.unique(vmap.ijk[level, :2].astype(np.int64), axis=0)
    if occupied.size and ij.size:
        occ = {tuple(c) for c in occupied.tolist()}
        ij = ij[np.array([tuple(c) not in occ for c in ij.tolist()], dtype=bool)]
    return (ij + 0.5) * vs + np.asarray(vmap.origin[:2], dtype=np.float64)


def _longest_run(u: np.ndarray, vs: float) -> tuple[float, float] | None:
    """(u_lo, u_hi) cell-centre range of the longest run of occupied cells along a line."""
    if u.size == 0:
        return None
    b = np.unique(np.floor(u / vs).astype(np.int64))
    breaks = np.flatnonzero(np.diff(b) > _MAX_GAP_CELLS + 1)
    starts = np.concatenate([[0], breaks + 1])
    stops = np.concatenate([breaks, [b.size - 1]])
    best = int(np.argmax(b[stops] - b[starts]))
    return float(b[starts[best]]) * vs, float(b[stops[best]] + 1) * vs


def _lines(xy: np.ndarray, vs: float, cfg: Map2dConfig, walls_cfg: WallsConfig, rng: np.random.Generator):
    """Segments ``(normal, offset, u_lo, u_hi, members, rms)`` fitted one by one to the occupied cells."""
    thresh = _LINE_THRESH_CELLS * vs
    remaining = np.arange(xy.shape[0])
    out = []
    while len(out) < walls_cfg.max_walls and remaining.size >= 2:
        model = ransac_line(xy[remaining], thresh, walls_cfg.ransac_iterations, 2.0 * vs, rng)
        if model is None:
            break
        normal, offset = model
        inl = remaining[np.abs(xy[remaining] @ normal - offset) < thresh]
        if inl.size >= 2:
            normal, offset = fit_line_lsq(xy[inl])
            inl = remaining[np.abs(xy[remaining] @ normal - offset) < thresh]
        direction = np.array([normal[1], -normal[0]])
        u = xy[inl] @ direction
        run = _longest_run(u, vs)
        if run is None:
            break
        members = inl[(u >= run[0]) & (u < run[1])]
        if members.size < cfg.min_wall_cells:
            break
        um = xy[members] @ direction
        half = 0.5 * vs * (abs(direction[0]) + abs(direction[1]))
        dist = xy[members] @ normal - offset
        out.append((normal, offset, float(um.min()) - half, float(um.max()) + half, members,
                    float(np.sqrt(np.mean(dist * dist)))))  # fmt: skip
        remaining = np.setdiff1d(remaining, members, assume_unique=True)
    return out


def map2d_walls(vmap: VoxelMap, cfg: Map2dConfig, walls_cfg: WallsConfig, seed: int) -> WallSet:
    """The walls and occluders of ``vmap`` as its 2D laser map shows them (see the module doc)."""
    vs = float(vmap.voxel_size)
    origin = np.asarray(vmap.origin, dtype=np.float64)
    occupied, xy = laser_slice(vmap, cfg)
    if occupied.shape[0] == 0:
        raise SceneError(f"scene {vmap.scene_id}: the laser slice at {cfg.laser_height_m} m sees nothing")
    free_xy = _free_floor_xy(vmap, occupied)
    fallback = free_xy.mean(axis=0) if free_xy.shape[0] else xy.mean(axis=0)
    lines = _lines(xy, vs, cfg, walls_cfg, np.random.default_rng(seed))
    on_wall = np.zeros(xy.shape[0], dtype=bool)
    for line in lines:
        on_wall[line[4]] = True
    z0 = float(origin[2])
    k_lo = int(np.floor((float(vmap.floor_z) - z0) / vs))
    k_hi = int(np.ceil((float(vmap.floor_z) + cfg.nominal_height_m - z0) / vs - 1e-9))
    ks = np.arange(k_lo, k_hi, dtype=np.int64)
    walls: list[Wall] = []
    for normal, offset, u_lo, u_hi, members, rms in lines:
        if orient(normal, offset, u_lo, u_hi, free_xy, fallback) < 0:
            normal, offset, u_lo, u_hi = -normal, -offset, -u_hi, -u_lo
        direction = np.array([normal[1], -normal[0]])
        n_col = max(1, int(round((u_hi - u_lo) / vs)))
        u_col = u_lo + (np.arange(n_col) + 0.5) * (u_hi - u_lo) / n_col
        free = np.ones(n_col, dtype=bool)
        others = np.ones(xy.shape[0], dtype=bool)
        others[members] = False
        obstacle_xy = xy[others]  # whatever the laser sees in front, another wall's line included
        if obstacle_xy.shape[0]:
            s = obstacle_xy @ normal - offset
            uo = obstacle_xy @ direction
            front = (s > 0) & (s <= cfg.obstacle_depth_m + 0.5 * vs)
            half_col = (
                0.5 * (u_hi - u_lo) / n_col + 1e-6
            )  # a hit on a column border (float32 means) blocks both
            for u_ob in uo[front]:
                free &= np.abs(u_col - u_ob) > half_col
        if not free.any():
            continue
        foot = offset * normal
        col_xy = foot + u_col[free, None] * direction
        col_ij = np.floor((col_xy - origin[:2]) / vs).astype(np.int64)
        ijk = np.concatenate(
            [np.repeat(col_ij, ks.size, axis=0), np.tile(ks, col_ij.shape[0])[:, None]], axis=1
        )
        ijk = sorted_ijk(np.unique(ijk, axis=0))
        walls.append(
            Wall(
                p0=foot + u_lo * direction,
                p1=foot + u_hi * direction,
                normal=normal.copy(),
                z_min=z0 + k_lo * vs,
                z_max=z0 + k_hi * vs,
                thin_ijk=ijk,
                thick_ijk=ijk.copy(),
                rms_m=rms,
                inliers=int(members.size),
            )
        )
    prisms = np.concatenate(
        [np.repeat(occupied[~on_wall], ks.size, axis=0), np.tile(ks, int((~on_wall).sum()))[:, None]], axis=1
    )
    return WallSet(
        walls=tuple(walls),
        other_ijk=sorted_ijk(prisms),
        voxel_size=vs,
        origin=origin.copy(),
        floor_z=float(vmap.floor_z),
    )
