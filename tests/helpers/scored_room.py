"""A scored box room (fixture) and a run folder holding it as the score stage writes it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from projscore.config import Config
from projscore.io import write_npz_atomic

CFG = Config()


@pytest.fixture(scope="module")
def scored_room():
    from rooms import Box, box_room

    from projscore.ndt import build_voxel_map
    from projscore.reach import build_reach
    from projscore.score import PoseScorer, score_grid
    from projscore.walls import extract_walls

    objects = [Box((2.0, 3.5, 0.0, 3.0, 4.0, 0.9), 3, 10), Box((4.97, 1.2, 1.0, 5.0, 2.0, 1.8), 11, 11)]
    pts = box_room(size=(5.0, 4.0, 2.6), spacing=0.03, objects=objects)
    vmap = build_voxel_map(pts, CFG.ndt)
    walls = extract_walls(vmap, CFG.walls, CFG.walls.alpha_for("scannet"), 0)
    reach = build_reach(vmap, CFG.reach)
    scorer = PoseScorer(walls, reach, CFG.score, CFG.projector)
    grid, surfaces = score_grid(scorer, CFG.score)
    return walls, reach, scorer, grid, surfaces


def write_run(tmp_path: Path, scored_room) -> Path:
    from projscore.io.reach import save_reach
    from projscore.io.walls import save_walls

    walls, reach, _, grid, surfaces = scored_room
    folder = tmp_path / "run" / "test" / "room"
    folder.mkdir(parents=True)
    save_walls(folder, walls)
    save_reach(folder / "reach.npz", reach)
    write_npz_atomic(
        folder / "scores.npz",
        {
            "schema": np.array("scores/1"),
            "origin_xy": grid.origin_xy,
            "step_m": np.array(grid.step_m),
            "yaw_rad": grid.yaw_rad,
            "score": grid.score,
            "wall_id": grid.wall_id,
        },
    )
    surfaces.to_parquet(folder / "surfaces.parquet")
    record_scored(tmp_path / "run", folder, CFG, grid, walls, reach)
    return tmp_path / "run"


def record_scored(run: Path, scene_dir: Path, cfg: Config, grid, walls, reach) -> None:
    """Complete a hand-scored scene as the score stage would (heatmap.png, timing.json) and record the
    stage in the run manifest as the engine does, so that grid answers find it current for ``cfg``."""
    from projscore.config import HASH_VERSION
    from projscore.io import write_json_atomic
    from projscore.pipeline.manifest import RunManifest, fingerprint_inputs, output_digests, params_hash
    from projscore.pipeline.stage import SceneTask, get_stage, stage_config_hash
    from projscore.report.heatmap import write_heatmap

    write_heatmap(scene_dir / "heatmap.png", grid, walls, reach, title=f"test/{scene_dir.name}")
    write_json_atomic(scene_dir / "timing.json", {"scene": f"test/{scene_dir.name}"})

    stage, task = get_stage("score"), SceneTask("test", scene_dir.name, scene_dir)
    manifest = RunManifest.load(run)
    entry = {
        "status": "done",
        "config_hash": stage_config_hash(stage, cfg),
        "hash_version": HASH_VERSION,
        "params_hash": params_hash(()),
        "input_fingerprint": fingerprint_inputs(stage.input_paths(task)),
        "output_digests": output_digests(scene_dir, stage.output_files()),
    }
    manifest.set(task.key, stage.name, entry)
    manifest.save()
