"""reach stage: ``map.npz`` -> ``reach.npz``, ``occupancy.pgm``/``.yaml`` and the ``walls.png`` diagnostic."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ...config import Config, config_hash, to_dict
from ...io.maps import load_voxel_map
from ...io.reach import reach_config_hash, save_reach, write_map_server
from ...reach import build_reach
from ...types import ReachMap, VoxelMap
from ..engine import SceneTask
from . import made_after
from .walls import write_diagnostic

OUTPUTS = ("reach.npz", "occupancy.pgm", "occupancy.yaml")  # walls.png: see stages.walls


def reach_hash(config: Config) -> str:
    """Hash of everything that decides the reach map of a given map."""
    return config_hash({"reach": to_dict(config.reach)})


def is_fresh(reach_path: Path, map_path: Path, config: Config) -> bool:
    """True when ``reach.npz`` exists, was made with this config and is not older than ``map.npz``."""
    return reach_config_hash(reach_path) == reach_hash(config) and made_after(reach_path, map_path)


def compute_reach(scene_dir: Path, vmap: VoxelMap, config: Config) -> ReachMap:
    """Build and write one scene's reach map and its map_server pair."""
    reach = build_reach(vmap, config.reach)
    save_reach(Path(scene_dir) / "reach.npz", reach, reach_hash(config))
    write_map_server(Path(scene_dir) / "occupancy", reach)
    return reach


def run(task: SceneTask, config: Config) -> dict:
    """Reachability of one scene: read ``map.npz``, write ``reach.npz``, the map_server pair, ``walls.png``."""
    t0 = time.perf_counter()
    vmap = load_voxel_map(task.scene_dir / "map.npz")
    reach = compute_reach(task.scene_dir, vmap, config)
    seconds = time.perf_counter() - t0
    write_diagnostic(task.scene_dir, None, reach, task.key)
    reachable = reach.reachable()
    cell_m2 = reach.grid.resolution**2
    return {
        "free_m2": round(float(np.count_nonzero(reach.occupancy == 0)) * cell_m2, 2),
        "reachable_m2": round(float(np.count_nonzero(reachable)) * cell_m2, 2),
        "max_cost_m": round(float(reach.cost_m[reachable].max()), 2),
        "start_xy": [round(float(v), 3) for v in reach.start_xy],
        "reach_seconds": round(seconds, 3),
    }


def _reach_is_fresh(task: SceneTask, config: Config) -> bool:
    return is_fresh(Path(task.scene_dir) / "reach.npz", Path(task.scene_dir) / "map.npz", config)


run.is_fresh = _reach_is_fresh
