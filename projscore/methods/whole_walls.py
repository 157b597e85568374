"""``whole-walls``: one segment per physical wall (:mod:`projscore.wall_model`), scored like ``paper``.

The walls come from the map's wall instances, fitted as planes and merged
across explained gaps, under the ``whole_walls`` config section; the score is
the paper's, so the comparison isolates what whole walls add.
"""

from __future__ import annotations

from ..config import Config
from ..types import VoxelMap, WallSet
from .base import Method


def _walls(vmap: VoxelMap, config: Config, alpha_m: float) -> WallSet:
    from ..wall_model import whole_walls  # scipy: loaded when walls are extracted, not by the registry

    return whole_walls(vmap, alpha_m, tuple(config.walls.surface_labels), config.whole_walls).walls


def _diagnosed(vmap: VoxelMap, config: Config, alpha_m: float) -> tuple[WallSet, list[dict]]:
    from ..wall_model import merge_record, whole_walls

    result = whole_walls(vmap, alpha_m, tuple(config.walls.surface_labels), config.whole_walls)
    return result.walls, merge_record(result)


WHOLE_WALLS = Method(
    "whole-walls",
    "one wall per physical wall: instance planes merged across explained gaps (furniture, door, unscanned)",
    walls=_walls,
    config_sections=("whole_walls",),
    diagnosed=_diagnosed,
)
