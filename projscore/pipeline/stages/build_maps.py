"""build-maps: one scene's dataset files -> ``map.npz`` + ``summary.json`` (+ ground truth)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from ...config import Config
from ...datasets import GROUND_TRUTH_FILES, get_adapter
from ...errors import SceneError
from ...io import atomic_path, write_json_atomic
from ...io.maps import save_voxel_map
from ...ndt import build_voxel_map
from ...types import NYU40_NAMES, VoxelMap
from ..engine import SceneTask

OUTPUTS = ("map.npz", "summary.json")


def scene_tasks(dataset: str, root: Path, run_dir: Path, scenes: list[str] | None = None) -> list[SceneTask]:
    """One task per scene of ``dataset`` under ``root`` (all, or the ``scenes`` named)."""
    adapter = get_adapter(dataset)
    root = adapter.check_root(Path(root)).resolve()  # absolute: the same scene hashes alike from any folder
    found = adapter.list_scenes(root)
    if scenes:
        missing = [s for s in scenes if s not in found]
        if missing:
            raise SceneError(f"{root}: no scene(s) {', '.join(missing)} in this {dataset} dataset")
        found = [s for s in found if s in scenes]
    tasks = []
    for scene_id in found:
        tasks.append(
            SceneTask(
                dataset=dataset,
                scene_id=scene_id,
                scene_dir=Path(run_dir) / dataset / scene_id,
                params=(("root", str(root)),),
                inputs=tuple(adapter.scene_files(root, scene_id)),
                outputs=OUTPUTS,
            )
        )
    return tasks


def summarize(vmap: VoxelMap, n_points: int, dataset: str, profile: str, source: Path) -> dict:
    labels, counts = np.unique(vmap.semantic, return_counts=True)
    lo = vmap.mean.min(axis=0) if len(vmap) else np.zeros(3)
    hi = vmap.mean.max(axis=0) if len(vmap) else np.zeros(3)
    return {
        "scene_id": vmap.scene_id,
        "dataset": dataset,
        "profile": profile,
        "source_path": str(source),
        "points": int(n_points),
        "cells": len(vmap),
        "voxel_size_m": vmap.voxel_size,
        "floor_z_m": round(float(vmap.floor_z), 6),
        "extent_min_m": [round(float(v), 4) for v in lo],
        "extent_max_m": [round(float(v), 4) for v in hi],
        "classes": {NYU40_NAMES.get(int(lab), str(int(lab))): int(c) for lab, c in zip(labels, counts)},
    }


def run(task: SceneTask, config: Config) -> dict:
    """Build and write one scene's VoxelMap; raise SceneError if it has no floor."""
    adapter = get_adapter(task.dataset)
    root = Path(task.param("root"))
    prebuilt = getattr(adapter, "load_map", None)
    vmap = prebuilt(root, task.scene_id) if prebuilt else None
    if vmap is None:
        points = adapter.load(root, task.scene_id, config)
        vmap = build_voxel_map(points, config.ndt)
        n_points = len(points)
    else:
        n_points = int(vmap.count.sum())
    if not np.isfinite(vmap.floor_z):
        raise SceneError(f"scene {task.key}: no floor-labelled cells, cannot find the floor height")
    source = adapter.scene_dir(root, task.scene_id)
    task.scene_dir.mkdir(parents=True, exist_ok=True)
    for name in GROUND_TRUTH_FILES:
        if (source / name).is_file():
            with atomic_path(task.scene_dir / name) as tmp:
                shutil.copyfile(source / name, tmp)
    save_voxel_map(task.scene_dir / "map.npz", vmap)
    summary = summarize(vmap, n_points, task.dataset, adapter.profile, source)
    write_json_atomic(task.scene_dir / "summary.json", summary)
    return {"points": n_points, "cells": len(vmap), "floor_z_m": summary["floor_z_m"]}
