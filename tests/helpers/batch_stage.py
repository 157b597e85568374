"""A build-map stage over box-room scans (module level: picklable for Dask workers), its suite and run files."""

from __future__ import annotations

from pathlib import Path

from rooms import Box, box_room

from projscore.config import Config
from projscore.io import TMP_MARK, read_npz, write_json_atomic, write_npz_atomic
from projscore.io.maps import save_voxel_map
from projscore.ndt import build_voxel_map
from projscore.pipeline.stage import SceneTask, Stage
from projscore.types import LabelledPoints

OUTPUTS = ("map.npz", "summary.json")


def build_map_stage(task: SceneTask, config: Config) -> dict:
    """Scan file -> map.npz + summary.json for one scene."""
    scan = read_npz(task.inputs[0], required=("xyz", "semantic", "instance"))
    points = LabelledPoints(
        scan["xyz"], scan["semantic"], scan["instance"], scene_id=task.scene_id, source="test"
    )
    vmap = build_voxel_map(points, config.ndt)
    save_voxel_map(Path(task.scene_dir) / "map.npz", vmap)
    write_json_atomic(
        Path(task.scene_dir) / "summary.json",
        {"scene_id": task.scene_id, "points": len(points), "cells": len(vmap.ijk), "floor_z_m": vmap.floor_z},
    )
    return {"cells": len(vmap.ijk)}


BUILD_MAP = Stage("build-maps", build_map_stage, outputs=OUTPUTS, config_sections=("ndt",))


def make_suite(root: Path, n: int = 4, spacing: float = 0.04, params: dict[int, dict] | None = None) -> list:
    """``n`` box rooms of different sizes as scan files; tasks for a run folder ``root/run``."""
    tasks = []
    for i in range(n):
        objects = [Box((0.5 + 0.3 * i, 0.5, 0.0, 1.2 + 0.3 * i, 1.0, 0.8), label=3, instance=7)]
        pts = box_room(
            (3.0 + 0.5 * i, 3.0 + 0.25 * i, 2.5), spacing=spacing, objects=objects, noise_m=0.005, seed=i
        )
        scan = root / "scans" / f"room{i}.npz"
        write_npz_atomic(scan, {"xyz": pts.xyz, "semantic": pts.semantic, "instance": pts.instance})
        tasks.append(
            SceneTask(
                dataset="test",
                scene_id=f"room{i}",
                scene_dir=root / "run" / "test" / f"room{i}",
                params=tuple(sorted((params or {}).get(i, {}).items())),
                inputs=(scan,),
            )
        )
    return tasks


def artifacts(run_dir: Path) -> dict[str, bytes]:
    """Every file of a run except the manifest (which holds timings) and the lock, by relative path."""
    return {
        str(p.relative_to(run_dir)): p.read_bytes()
        for p in sorted(run_dir.rglob("*"))
        if p.is_file() and p.name not in ("manifest.json", ".lock")
    }


def temporaries(run_dir: Path) -> list[Path]:
    return [p for p in run_dir.rglob("*") if TMP_MARK in p.name]
