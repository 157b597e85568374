"""build-maps: one scene's dataset files -> ``map.npz`` + ``summary.json`` (+ ground truth)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from ...config import Config
from ...datasets import GROUND_TRUTH_FILES, Adapter, get_adapter
from ...errors import InputError, SceneError
from ...io import atomic_path, write_json_atomic
from ...io.maps import save_voxel_map
from ...io.scene_folder import ARTIFACTS, SceneFolder
from ...ndt import build_voxel_map
from ...types import NYU40_NAMES, VoxelMap
from ..stage import SceneTask, Stage

LAYOUTS: dict[str, str] = {
    "scannet": "ROOT[/scans]/<scene>/<scene>_vh_clean_2[.labels].ply",
    "scannet-export": "ROOT/<scene>_vert[_all].npy with _sem_label and _ins_label files (or ROOT/points/<scene>.bin)",
    "s3dis": "ROOT/Area_<N>/<room>/Annotations/",
    "morphia": "ROOT/<scene>/<scene>.ply (or <scene>/map.npz)",
    "hypersim": "ROOT/ai_VVV_NNN/_detail/ (or images/)",
}
"""The folder layout each adapter reads, for the message when a root holds no scene."""

SEARCH_DEPTH = 2
"""How many folder levels below an empty root are searched for scenes of the layout."""


def adapter_for(dataset: str, options: tuple[tuple[str, object], ...] = ()) -> Adapter:
    """The registered adapter, or one of its class built with ``options`` (e.g. Hypersim's per_trajectory)."""
    adapter = get_adapter(dataset)
    return type(adapter)(**dict(options)) if options else adapter


def _scene_count(adapter: Adapter, root: Path) -> int:
    try:
        return len(adapter.list_scenes(root))
    except (InputError, OSError):
        return 0


def _holding_folders(adapter: Adapter, root: Path) -> list[Path]:
    """Sub-folders of ``root`` (up to :data:`SEARCH_DEPTH` levels) that hold scenes of the adapter's layout."""
    found: list[Path] = []
    level = [root]
    for _ in range(SEARCH_DEPTH):
        level = sorted(
            d for parent in level for d in parent.iterdir() if d.is_dir() and not d.name.startswith(".")
        )
        found += [d for d in level if _scene_count(adapter, d)]
        if found:
            break
    return found


def no_scenes_error(dataset: str, root: Path, adapter: Adapter) -> SceneError:
    """The one-line error for a root that holds no scene of the layout, with the folder to use instead."""
    text = f"{root}: no {dataset} scenes here (expected {LAYOUTS.get(dataset, 'the ' + dataset + ' layout')})"
    holding = _holding_folders(adapter, root)
    if holding:
        text += "; did you mean " + " or ".join(f"--root {d}" for d in holding[:3])
    return SceneError(text)


def scene_tasks(
    dataset: str,
    root: Path,
    run_dir: Path,
    scenes: list[str] | None = None,
    adapter_options: tuple[tuple[str, object], ...] = (),
) -> list[SceneTask]:
    """One task per scene of ``dataset`` under ``root`` (all, or the ``scenes`` named).

    ``adapter_options`` are constructor arguments of the adapter's class (e.g.
    ``(("per_trajectory", True),)`` for Hypersim); they are a parameter of every task.
    Raises :class:`SceneError` when ``root`` holds no scene of the layout.
    """
    adapter = adapter_for(dataset, adapter_options)
    root = adapter.check_root(Path(root)).resolve()  # absolute: the same scene hashes alike from any folder
    found = adapter.list_scenes(root)
    if not found:
        raise no_scenes_error(dataset, root, adapter)
    if scenes:
        missing = [s for s in scenes if s not in found]
        if missing:
            raise SceneError(f"{root}: no scene(s) {', '.join(missing)} in this {dataset} dataset")
        found = [s for s in found if s in scenes]
    params: tuple[tuple[str, object], ...] = (("root", str(root)),)
    if adapter_options:
        params += (("adapter_options", tuple(sorted(adapter_options))),)
    return [
        SceneTask(
            dataset=dataset,
            scene_id=scene_id,
            scene_dir=SceneFolder(Path(run_dir), dataset, scene_id).dir,
            params=params,
            inputs=tuple(adapter.scene_files(root, scene_id)),
        )
        for scene_id in found
    ]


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
    adapter = adapter_for(task.dataset, task.param("adapter_options", ()))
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
    save_voxel_map(task.scene_dir / ARTIFACTS["map"], vmap)
    summary = summarize(vmap, n_points, task.dataset, adapter.profile, source)
    write_json_atomic(task.scene_dir / ARTIFACTS["summary"], summary)
    return {"points": n_points, "cells": len(vmap), "floor_z_m": summary["floor_z_m"]}


STAGE = Stage(
    name="build-maps",
    run=run,
    outputs=("map", "summary"),
    config_sections=("ndt", "seed"),  # adapters read ndt (Hypersim's fine cells) and seed (ScanNet)
)
"""Inputs: the dataset files of the scene (``task.inputs``); the ground-truth copies go with the map."""
