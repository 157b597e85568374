"""The :class:`Method` record: a name, the config switches it sets, and its wall extraction."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..config import Config
from ..types import VoxelMap, WallSet
from ..walls import extract_walls


def paper_walls(vmap: VoxelMap, config: Config, alpha_m: float) -> WallSet:
    """Algorithm 1 under ``config.walls`` (the paper's walls, or an ablation of them)."""
    return extract_walls(vmap, config.walls, alpha_m, config.seed)


@dataclass(frozen=True)
class Method:
    """One scoring method."""

    name: str
    """Registry name, also the scene sub-folder of its artifacts (``paper``: the scene folder itself)."""
    summary: str
    """One line: what the method changes with respect to ``paper``."""
    switches: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Config section -> field -> value the method sets (the ablations: one switch each)."""
    walls: Callable[[VoxelMap, Config, float], WallSet] = paper_walls
    """Walls of a scene from its voxel map, the config (after :meth:`configure`) and alpha in metres."""
    config_sections: tuple[str, ...] = ()
    """Config sections of its own that its walls depend on (besides ``walls`` and ``seed``)."""
    diagnosed: Callable[[VoxelMap, Config, float], tuple[WallSet, list[dict]]] | None = None
    """Optional: the same walls and, per wall, how it was put together (``wall_merges.json``)."""

    @property
    def scores_paper_walls(self) -> bool:
        """True when its walls are ``paper``'s, byte for byte (a score-only change: no ``walls`` switch,
        Algorithm 1 as the wall extraction, no config section of its own)."""
        return (
            self.walls is paper_walls
            and self.diagnosed is None
            and not self.config_sections
            and "walls" not in self.switches
            and "seed" not in self.switches
        )

    def configure(self, config: Config) -> Config:
        """``config`` with this method's switches set and ``method`` naming it."""
        changes: dict[str, Any] = {"method": self.name}
        for section, values in self.switches.items():
            changes[section] = dataclasses.replace(getattr(config, section), **dict(values))
        return dataclasses.replace(config, **changes)

    def extract(self, vmap: VoxelMap, config: Config, alpha_m: float) -> WallSet:
        """The walls this method scores on (``config`` as given by :meth:`configure`)."""
        return self.walls(vmap, config, alpha_m)

    def extract_diagnosed(
        self, vmap: VoxelMap, config: Config, alpha_m: float
    ) -> tuple[WallSet, list[dict] | None]:
        """:meth:`extract` and, for a method that merges pieces, its per-wall merge record (else None)."""
        if self.diagnosed is None:
            return self.extract(vmap, config, alpha_m), None
        return self.diagnosed(vmap, config, alpha_m)
