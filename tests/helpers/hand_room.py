"""A box room's walls and reach map built by hand, each wall's cells selected by its known plane."""

from __future__ import annotations

import numpy as np
from rooms import box_room

from projscore.ndt import build_voxel_map
from projscore.types import NYU40_WALL, Grid2D, ReachMap, Wall, WallSet

ROOM = (5.0, 4.0, 2.6)
VS = 0.1


def hand_walls(size=ROOM, objects=(), spacing=0.02) -> WallSet:
    """WallSet of a box room built by hand: each wall's cells selected by its known plane."""
    length, width, _ = size
    vmap = build_voxel_map(box_room(size, spacing=spacing, objects=objects))
    c = vmap.centers()
    is_wall = vmap.semantic == NYU40_WALL
    planes = [
        ((0, 0), (0, width), (1, 0), 0, 0.0),
        ((length, width), (length, 0), (-1, 0), 0, length),
        ((length, 0), (0, 0), (0, 1), 1, 0.0),
        ((0, width), (length, width), (0, -1), 1, width),
    ]
    taken = np.zeros(len(vmap), bool)
    walls = []
    for p0, p1, n, ax, val in planes:
        d = np.abs(c[:, ax] - val)
        thick = is_wall & ~taken & (d <= 0.15)
        thin = thick & (d <= 0.1)
        taken |= thick
        k = vmap.ijk[thin, 2]
        walls.append(
            Wall(
                np.array(p0, float), np.array(p1, float), np.array(n, float),
                float(vmap.origin[2] + k.min() * VS), float(vmap.origin[2] + (k.max() + 1) * VS),
                vmap.ijk[thin], vmap.ijk[thick], 0.0, int(thin.sum()),
            )
        )  # fmt: skip
    return WallSet(tuple(walls), vmap.ijk[~taken], vmap.voxel_size, vmap.origin, vmap.floor_z)


def hand_reach(size=ROOM, margin=0.3, blocked=()) -> ReachMap:
    """Reachable: the room shrunk by ``margin``, minus rectangles ``blocked`` (x0, y0, x1, y1)."""
    length, width, _ = size
    g = Grid2D(np.array([-0.5, -0.5]), 0.1, (int(round((width + 1) / 0.1)), int(round((length + 1) / 0.1))))
    xs, ys = g.cell_centers()
    ok = (xs > margin) & (xs < length - margin) & (ys > margin) & (ys < width - margin)
    for x0, y0, x1, y1 in blocked:
        ok &= ~((xs > x0) & (xs < x1) & (ys > y0) & (ys < y1))
    cost = np.where(ok, np.hypot(xs - length / 2, ys - width / 2), np.inf).astype(np.float32)
    return ReachMap(g, np.zeros(g.shape, np.int8), ok, cost, np.array([length / 2, width / 2]), 0.0, 0.25)
