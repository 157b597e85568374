"""walls stage: ``map.npz`` (+ ``summary.json``) -> ``walls.json``, ``walls.npz`` and the ``walls.png`` diagnostic.

Also home to :func:`ensure_walls_and_reach`, which later stages call to get
both artifacts, computing whichever is missing or stale.
"""

from __future__ import annotations

import time
from pathlib import Path

from ...config import Config, config_hash, to_dict
from ...io import read_json
from ...io.maps import load_voxel_map
from ...io.reach import load_reach
from ...io.walls import load_walls, save_walls, walls_config_hash
from ...types import ReachMap, VoxelMap, WallSet
from ...walls import extract_walls
from ..engine import SceneTask
from . import made_after

OUTPUTS = ("walls.json", "walls.npz")  # walls.png is a diagnostic both walls and reach rewrite: not tracked


def scene_profile(scene_dir: Path, default: str) -> str:
    """The dataset profile from ``summary.json`` (``default`` if the file or field is absent)."""
    path = Path(scene_dir) / "summary.json"
    if not path.is_file():
        return default
    doc = read_json(path)
    return str(doc.get("profile") or default) if isinstance(doc, dict) else default


def walls_hash(config: Config, alpha_m: float) -> str:
    """Hash of everything that decides the walls of a given map."""
    return config_hash({"walls": to_dict(config.walls), "alpha_m": alpha_m, "seed": config.seed})


def compute_walls(scene_dir: Path, vmap: VoxelMap, config: Config, dataset: str) -> tuple[WallSet, float]:
    """Extract and write the walls of one scene; returns them and the alpha used."""
    alpha = config.walls.alpha_for(scene_profile(scene_dir, dataset))
    walls = extract_walls(vmap, config.walls, alpha, config.seed)
    save_walls(
        scene_dir, walls, walls_hash(config, alpha), extra={"alpha_m": alpha, "scene_id": vmap.scene_id}
    )
    # Hand on the walls as saved (walls.json rounds its numbers): every later use, in this run or a
    # resumed one, then sees the same walls, and artifacts do not depend on where a run was killed.
    return load_walls(scene_dir), alpha


def write_diagnostic(scene_dir: Path, walls: WallSet | None, reach: ReachMap | None, title: str) -> None:
    """``walls.png`` from whatever of walls and reach exists (loaded from disk when not given)."""
    from ...report.scene_plots import plot_scene_topview  # matplotlib only when a figure is made

    scene_dir = Path(scene_dir)
    if walls is None and (scene_dir / "walls.json").is_file():
        walls = load_walls(scene_dir)
    if reach is None and (scene_dir / "reach.npz").is_file():
        reach = load_reach(scene_dir / "reach.npz")
    plot_scene_topview(scene_dir / "walls.png", walls, reach, title)


def walls_fresh(scene_dir: Path, dataset: str, config: Config) -> bool:
    """True when ``walls.json`` was made with this config's walls settings and is not older than ``map.npz``."""
    scene_dir = Path(scene_dir)
    alpha = config.walls.alpha_for(scene_profile(scene_dir, dataset))
    return walls_config_hash(scene_dir) == walls_hash(config, alpha) and made_after(
        scene_dir / "walls.json", scene_dir / "map.npz"
    )


def walls_are_fresh(task: SceneTask, config: Config) -> bool:
    """The walls stage's resume check (``score`` may have redone the walls under another config)."""
    return walls_fresh(task.scene_dir, task.dataset, config)


def run(task: SceneTask, config: Config) -> dict:
    """Walls of one scene: read ``map.npz``, write ``walls.json``/``walls.npz`` and ``walls.png``."""
    t0 = time.perf_counter()
    vmap = load_voxel_map(task.scene_dir / "map.npz")
    walls, alpha = compute_walls(task.scene_dir, vmap, config, task.dataset)
    seconds = time.perf_counter() - t0
    write_diagnostic(task.scene_dir, walls, None, task.key)
    return {
        "walls": len(walls.walls),
        "alpha_m": alpha,
        "wall_length_m": round(sum(w.length_m for w in walls.walls), 3),
        "other_cells": int(len(walls.other_ijk)),
        "extract_seconds": round(seconds, 3),
    }


def ensure_walls_and_reach(scene_dir: str | Path, config: Config) -> tuple[WallSet, ReachMap]:
    """Load a scene's walls and reach map, computing (and writing) whichever is missing or stale.

    Stale: made with another config (hash differs) or older than ``map.npz``.
    """
    from . import reach as reach_stage

    scene_dir = Path(scene_dir)
    map_path = scene_dir / "map.npz"
    dataset = scene_dir.parent.name
    vmap: VoxelMap | None = None

    changed = False
    if walls_fresh(scene_dir, dataset, config):
        walls = load_walls(scene_dir)
    else:
        vmap = load_voxel_map(map_path)
        walls, _ = compute_walls(scene_dir, vmap, config, dataset)
        changed = True
    reach_path = scene_dir / "reach.npz"
    if reach_stage.is_fresh(reach_path, map_path, config):
        reach = load_reach(reach_path)
    else:
        vmap = vmap or load_voxel_map(map_path)
        reach = reach_stage.compute_reach(scene_dir, vmap, config)
        changed = True
    if changed or not (scene_dir / "walls.png").is_file():  # a run killed before the diagnostic was written
        write_diagnostic(scene_dir, walls, reach, f"{dataset}/{scene_dir.name}")
    return walls, reach


run.is_fresh = walls_are_fresh
