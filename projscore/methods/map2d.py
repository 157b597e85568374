"""``2d-map``: the laser-map baseline (Stricker et al., ECMR 2015), scored like ``paper``.

The walls come from :func:`projscore.methods.map2d_walls.map2d_walls` (read its module doc
for which parts follow the 2015 paper and which are our reading); the score
is the paper's (rectangle, angle and distance terms unchanged), so the
comparison isolates what the 3D semantic map adds.
"""

from __future__ import annotations

from ..config import Config
from ..types import VoxelMap, WallSet
from .base import Method
from .map2d_walls import map2d_walls


def _walls(vmap: VoxelMap, config: Config, alpha_m: float) -> WallSet:
    return map2d_walls(vmap, config.map2d, config.walls, config.seed)


MAP2D = Method(
    "2d-map",
    "walls from the 2D laser occupancy slice, assumed free and flat to a nominal height",
    walls=_walls,
    config_sections=("map2d",),
)
