"""Checks a stage command makes before any work: settings that would exhaust memory or score nothing.

The estimates come from each scene's ``summary.json`` (the map's extent; else its reach map's grid),
an upper bound of the reachable box the score grid covers; a scene with neither is left to the stage.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..errors import ConfigError, ProjscoreError
from ..io.scene_folder import SceneFolder
from .stage import SceneTask

SCORE_GRID_BUDGET_BYTES = 2 * 2**30
"""Memory one scene's score grid may take without ``--yes`` (2 GiB)."""
BYTES_PER_POSE = 4 + 2 + 174
"""float32 score + int16 wall id, and a surface-table row (174 bytes measured) for a pose that scores."""


@dataclass(frozen=True)
class GridEstimate:
    """The score grid of one scene at one step, from its map's extent (an upper bound)."""

    key: str
    width_m: float
    depth_m: float
    positions: int
    yaws: int

    @property
    def bytes(self) -> int:
        return self.positions * self.yaws * BYTES_PER_POSE


def estimate_grid(task: SceneTask, step_m: float, yaws: int) -> GridEstimate | None:
    """The grid of ``task``'s scene at ``step_m``, or None when its summary cannot be read."""
    folder = SceneFolder.at(task.scene_dir)
    try:
        summary = folder.load_summary()
        lo, hi = summary["extent_min_m"], summary["extent_max_m"]
        width, depth = float(hi[0]) - float(lo[0]), float(hi[1]) - float(lo[1])
    except (ProjscoreError, KeyError, TypeError, ValueError, IndexError):
        try:  # a run without summaries (made by hand): the reach map's grid covers the map
            grid = folder.load_reach().grid
        except ProjscoreError:
            return None
        depth, width = (n * grid.resolution for n in grid.shape)
    if not (math.isfinite(width) and math.isfinite(depth)) or width <= 0 or depth <= 0:
        return None
    positions = (math.ceil(width / step_m) + 1) * (math.ceil(depth / step_m) + 1)
    return GridEstimate(task.key, width, depth, positions, yaws)


def check_score_grids(tasks: Sequence[SceneTask], step_m: float, yaws: int, *, confirmed: bool) -> None:
    """Refuse a step larger than a scene's map, and (unless ``confirmed``) a grid over the memory budget.

    One-line :class:`ConfigError` naming the scene, the step and the estimate.
    """
    estimates = [e for e in (estimate_grid(t, step_m, yaws) for t in tasks) if e is not None]
    for e in estimates:
        if step_m > max(e.width_m, e.depth_m):
            raise ConfigError(
                f"{e.key}: score step {step_m:g} m is larger than the map ({e.width_m:.2f} x {e.depth_m:.2f} m), "
                "so every score would be 0; choose a smaller --step"
            )
    if confirmed:
        return
    over = [e for e in estimates if e.bytes > SCORE_GRID_BUDGET_BYTES]
    if over:
        e = max(over, key=lambda g: g.bytes)
        more = f" (and {len(over) - 1} other scene(s))" if len(over) > 1 else ""
        raise ConfigError(
            f"{e.key}{more}: score step {step_m:g} m makes {e.positions:,} positions x {e.yaws} yaws, "
            f"about {e.bytes / 2**30:.1f} GiB (budget {SCORE_GRID_BUDGET_BYTES / 2**30:.0f} GiB per scene); "
            "choose a larger --step, or pass --yes to run it anyway"
        )
