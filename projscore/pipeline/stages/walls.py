"""walls stage: ``map.npz`` (+ ``summary.json``) -> ``walls.json`` + ``walls.npz``."""

from __future__ import annotations

import time
from pathlib import Path

from ...config import Config, config_hash, to_dict
from ...io import read_json
from ...io.maps import load_voxel_map
from ...io.scene_folder import ARTIFACTS
from ...io.walls import load_walls, save_walls
from ...types import VoxelMap, WallSet
from ...walls import extract_walls
from ..stage import SceneTask, Stage


def scene_profile(scene_dir: Path, default: str) -> str:
    """The dataset profile from ``summary.json`` (``default`` if the file or field is absent)."""
    path = Path(scene_dir) / ARTIFACTS["summary"]
    if not path.is_file():
        return default
    doc = read_json(path)
    return str(doc.get("profile") or default) if isinstance(doc, dict) else default


def walls_hash(config: Config, alpha_m: float) -> str:
    """The provenance hash written into ``walls.json``: the walls settings, alpha and seed."""
    return config_hash({"walls": to_dict(config.walls, hashing=True), "alpha_m": alpha_m, "seed": config.seed})


def compute_walls(scene_dir: Path, vmap: VoxelMap, config: Config, dataset: str) -> tuple[WallSet, float]:
    """Extract and write the walls of one scene; returns them (as saved) and the alpha used."""
    alpha = config.walls.alpha_for(scene_profile(scene_dir, dataset))
    walls = extract_walls(vmap, config.walls, alpha, config.seed)
    save_walls(
        scene_dir, walls, walls_hash(config, alpha), extra={"alpha_m": alpha, "scene_id": vmap.scene_id}
    )
    # The walls as saved (walls.json rounds its numbers) are what every later stage reads.
    return load_walls(scene_dir), alpha


def run(task: SceneTask, config: Config) -> dict:
    """Walls of one scene: read ``map.npz``, write ``walls.json``/``walls.npz``."""
    t0 = time.perf_counter()
    vmap = load_voxel_map(Path(task.scene_dir) / ARTIFACTS["map"])
    walls, alpha = compute_walls(Path(task.scene_dir), vmap, config, task.dataset)
    return {
        "walls": len(walls.walls),
        "alpha_m": alpha,
        "wall_length_m": round(sum(w.length_m for w in walls.walls), 3),
        "other_cells": int(len(walls.other_ijk)),
        "extract_seconds": round(time.perf_counter() - t0, 3),
    }


STAGE = Stage(
    name="walls",
    run=run,
    inputs=("map", "summary"),  # summary.json: the profile, which selects alpha
    outputs=("walls", "walls_cells"),
    config_sections=("walls", "seed"),
)
