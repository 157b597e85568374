"""reach stage: ``map.npz`` -> ``reach.npz``, ``occupancy.pgm``/``.yaml``, and the ``walls.png`` diagnostic.

The diagnostic (a top view of the walls on the reach map) is this stage's: it
runs after the walls stage, whose artifacts it reads for the figure only.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ...config import Config, provenance_hash
from ...io.maps import load_voxel_map
from ...io.reach import save_reach, write_map_server
from ...io.scene_folder import ARTIFACTS
from ...io.walls import load_walls
from ...reach import build_reach
from ..stage import SceneTask, Stage


def reach_hash(config: Config) -> str:
    """The provenance tag written into ``reach.npz`` (:func:`~projscore.config.provenance_hash`): the reach
    settings."""
    return provenance_hash({"reach": config.reach})


def run(task: SceneTask, config: Config) -> dict:
    """Reachability of one scene: read ``map.npz``, write ``reach.npz``, the map_server pair, ``walls.png``."""
    from ...report.scene_plots import plot_scene_topview  # matplotlib only when a figure is made

    scene_dir = Path(task.scene_dir)
    t0 = time.perf_counter()
    vmap = load_voxel_map(scene_dir / ARTIFACTS["map"])
    reach = build_reach(vmap, config.reach)
    save_reach(scene_dir / ARTIFACTS["reach"], reach, reach_hash(config))
    write_map_server(scene_dir / Path(ARTIFACTS["occupancy_image"]).stem, reach)
    seconds = time.perf_counter() - t0
    plot_scene_topview(scene_dir / ARTIFACTS["walls_figure"], load_walls(scene_dir), reach, task.key)
    reachable = reach.reachable()
    cell_m2 = reach.grid.resolution**2
    return {
        "free_m2": round(float(np.count_nonzero(reach.occupancy == 0)) * cell_m2, 2),
        "reachable_m2": round(float(np.count_nonzero(reachable)) * cell_m2, 2),
        "max_cost_m": round(float(reach.cost_m[reachable].max()), 2),
        "start_xy": [round(float(v), 3) for v in reach.start_xy],
        "reach_seconds": round(seconds, 3),
    }


STAGE = Stage(
    name="reach",
    run=run,
    inputs=("map", "walls", "walls_cells"),  # the walls only for the diagnostic figure
    outputs=("reach", "occupancy_image", "occupancy_yaml", "walls_figure"),
    config_sections=("reach",),
    needs=("walls",),
)
