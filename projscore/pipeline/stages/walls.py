"""walls stage: ``map.npz`` (+ ``summary.json``) -> ``walls.json`` + ``walls.npz``.

Per scoring method (``walls/<method>`` for one other than ``paper``, into the scene's method folder).
"""

from __future__ import annotations

import time
from pathlib import Path

from ...config import Config, provenance_hash
from ...io import read_json, write_bytes_atomic
from ...io.maps import load_voxel_map
from ...io.reach import load_reach
from ...io.scene_folder import ARTIFACTS, DEFAULT_METHOD, method_dir
from ...io.walls import load_walls, save_wall_merges, save_walls, walls_config_hash
from ...methods import get_method
from ...types import VoxelMap, WallSet
from ..stage import SceneTask, Stage


def scene_profile(scene_dir: Path, default: str) -> str:
    """The dataset profile from ``summary.json`` (``default`` if the file or field is absent)."""
    path = Path(scene_dir) / ARTIFACTS["summary"]
    if not path.is_file():
        return default
    doc = read_json(path)
    return str(doc.get("profile") or default) if isinstance(doc, dict) else default


def walls_hash(config: Config, alpha_m: float) -> str:
    """The provenance tag written into ``walls.json`` (:func:`~projscore.config.provenance_hash`): the walls
    settings, alpha and seed (and for a method with a wall extraction of its own, its name and config
    sections)."""
    doc = {"walls": config.walls, "alpha_m": alpha_m, "seed": config.seed}
    method = get_method(config.method)
    if method.config_sections:
        doc["method"] = method.name
        doc.update({name: getattr(config, name) for name in method.config_sections})
    return provenance_hash(doc)


def compute_walls(scene_dir: Path, vmap: VoxelMap, config: Config, dataset: str) -> tuple[WallSet, float]:
    """Extract and write the walls of one scene under ``config.method``; returns them (as saved) and alpha.

    They go to the method's folder (:func:`~projscore.io.scene_folder.method_dir`).
    """
    alpha = config.walls.alpha_for(scene_profile(scene_dir, dataset))
    walls, merges = get_method(config.method).extract_diagnosed(vmap, config, alpha)
    out = method_dir(scene_dir, config.method)
    save_walls(out, walls, walls_hash(config, alpha), extra={"alpha_m": alpha, "scene_id": vmap.scene_id})
    if merges is not None:  # a method that merges pieces: its record and its own walls.png that draws it
        from ...report.scene_plots import plot_scene_topview  # matplotlib only when a figure is made

        save_wall_merges(out, merges)
        reach = (
            load_reach(Path(scene_dir) / ARTIFACTS["reach"])
            if (Path(scene_dir) / ARTIFACTS["reach"]).is_file()
            else None
        )
        title = f"{dataset}/{vmap.scene_id} {config.method}"
        plot_scene_topview(out / ARTIFACTS["walls_figure"], load_walls(out), reach, title, merges=merges)
    # The walls as saved (walls.json rounds its numbers) are what every later stage reads.
    return load_walls(out), alpha


def copy_paper_walls(scene_dir: Path, config: Config, dataset: str) -> tuple[WallSet, float] | None:
    """For a method on ``paper``'s walls (:attr:`~projscore.methods.Method.scores_paper_walls`): ``paper``'s
    walls files copied into the method's folder, when their provenance tag is the one this method's walls
    would carry (then they are the same bytes); None otherwise (extract them)."""
    method = get_method(config.method)
    if method.name == DEFAULT_METHOD or not method.scores_paper_walls:
        return None
    alpha = config.walls.alpha_for(scene_profile(scene_dir, dataset))
    if walls_config_hash(scene_dir) != walls_hash(config, alpha):
        return None
    out = method_dir(scene_dir, config.method)
    out.mkdir(parents=True, exist_ok=True)
    for name in ("walls_cells", "walls"):
        write_bytes_atomic(out / ARTIFACTS[name], (Path(scene_dir) / ARTIFACTS[name]).read_bytes())
    return load_walls(out), alpha


def run(task: SceneTask, config: Config, method: str = DEFAULT_METHOD) -> dict:
    """Walls of one scene under ``method``: read ``map.npz``, write ``walls.json``/``walls.npz`` (for a
    method on ``paper``'s walls: copy ``paper``'s, :func:`copy_paper_walls`)."""
    config = get_method(method).configure(config)
    t0 = time.perf_counter()
    copied = copy_paper_walls(Path(task.scene_dir), config, task.dataset)
    if copied is None:
        vmap = load_voxel_map(Path(task.scene_dir) / ARTIFACTS["map"])
        walls, alpha = compute_walls(Path(task.scene_dir), vmap, config, task.dataset)
    else:
        walls, alpha = copied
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
    per_method=True,
)
