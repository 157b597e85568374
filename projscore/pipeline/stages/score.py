"""Stage runner ``score``: walls and reach if missing, then every pose of the grid for one scene.

Writes ``scores.npz``, ``surfaces.parquet``, ``heatmap.png`` and ``timing.json``
(seconds per part, poses, ms per pose, and a message when nothing can score).
A scene without walls or without a reachable cell gets all-zero scores and a
message, not an error.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from tqdm import tqdm

from ...config import Config
from ...errors import SceneError
from ...io import write_json_atomic
from ...types import UNKNOWN, Grid2D, ReachMap, WallSet
from ..engine import SceneTask, results_config_hash

if TYPE_CHECKING:
    from ...score import PoseScorer

# The scorer (Open3D, numba) and the table writer (pandas) are imported where they are used: a
# parent process that hands scenes to Dask workers never scores, so it starts the cluster sooner.

OUTPUTS = ("scores.npz", "surfaces.parquet", "heatmap.png", "timing.json")


def _walls_and_reach(scene_dir: Path, config: Config):
    from . import walls as walls_stage  # lazily: the walls stage pulls in RANSAC and the reach stage

    return walls_stage.ensure_walls_and_reach(scene_dir, config)


def _empty_scene() -> tuple[WallSet, ReachMap]:
    grid = Grid2D(np.zeros(2), 1.0, (1, 1))
    reach = ReachMap(
        grid, np.full((1, 1), UNKNOWN, np.int8), np.zeros((1, 1), bool), np.full((1, 1), np.inf, np.float32),
        np.zeros(2), 0.0, 0.0,
    )  # fmt: skip
    return WallSet((), np.zeros((0, 3), np.int32), 1.0, np.zeros(3), 0.0), reach


def _reachable_positions(grid, reach: ReachMap) -> int:
    """Grid points that lie in a reachable reach cell (the poses that cost real scoring work)."""
    xs, ys = grid.positions()
    row, col = reach.grid.to_cell(np.stack([xs, ys], axis=-1))
    inside = reach.grid.contains(row, col)
    ok = np.zeros(xs.shape, dtype=bool)
    ok[inside] = np.isfinite(reach.cost_m[row[inside], col[inside]])
    return int(ok.sum())


def _prepare(task: SceneTask, config: Config) -> tuple[WallSet, ReachMap, PoseScorer, list[str], dict]:
    """Walls and reach (computed if missing or stale) and the scorer of one scene."""
    scene_dir = Path(task.scene_dir)
    times: dict[str, float] = {}
    messages: list[str] = []
    t0 = time.perf_counter()
    try:
        # As stored on disk (walls.json rounds), so a fresh run and a resumed one score identical inputs.
        walls, reach = _walls_and_reach(scene_dir, config)
    except SceneError as err:
        # A scene that has no walls or no floor to stand on scores 0 everywhere; that is a result.
        messages.append(f"walls/reach could not be built ({err}): every score is 0")
        walls, reach = _empty_scene()
    times["walls_and_reach_s"] = time.perf_counter() - t0
    from ...score import PoseScorer

    t0 = time.perf_counter()
    scorer = PoseScorer(walls, reach, config.score, config.projector)
    times["setup_s"] = time.perf_counter() - t0
    if not walls.walls and not messages:
        messages.append("no walls: every score is 0")
    if int(reach.reachable().sum()) == 0 and not messages:
        messages.append("empty reachable area: every score is 0")
    return walls, reach, scorer, messages, times


def _score_rows(task: SceneTask, config: Config, scorer: PoseScorer, reach: ReachMap, rows: slice | None):
    from ...score import grid_spec, score_grid

    _, (h, w) = grid_spec(reach, config.score.step_m)
    n = h * w if rows is None else len(range(h)[rows]) * w
    show = bool(task.param("_progress", False))
    bar = tqdm(total=n, desc=task.key, unit="pos", disable=not show, leave=False)
    try:
        return score_grid(scorer, config.score, progress=bar.update, rows=rows)
    finally:
        bar.close()


def _write(task, config, grid, table, walls, reach, messages, times) -> dict:
    """Write the scene's artifacts and timing.json; return the stage's facts."""
    from ...io.scores import save_score_grid, save_surfaces
    from ...report.heatmap import write_heatmap

    scene_dir = Path(task.scene_dir)
    if grid.score.max(initial=0.0) <= 0 and not messages:
        messages.append("no pose scores above 0 (no wall in range or none visible)")
    t0 = time.perf_counter()
    digest = results_config_hash(config)
    save_score_grid(scene_dir / "scores.npz", grid, digest)
    save_surfaces(scene_dir / "surfaces.parquet", table)
    write_heatmap(scene_dir / "heatmap.png", grid, walls, reach, title=f"{task.key}: best score over yaws")
    times["write_s"] = time.perf_counter() - t0

    h, w = grid.score.shape[:2]
    n_pos = int(h * w)
    poses = n_pos * grid.yaw_rad.size
    n_reach_pos = _reachable_positions(grid, reach)
    reach_poses = n_reach_pos * grid.yaw_rad.size
    timing = {
        "scene": task.key,
        "config_hash": digest,
        "positions": n_pos,
        "reachable_positions": n_reach_pos,
        "scoring_positions": int(np.count_nonzero(grid.score.max(axis=2) > 0)) if poses else 0,
        "poses": int(poses),
        "reachable_poses": int(reach_poses),
        "walls": len(walls.walls),
        "ms_per_pose": 1000.0 * times["score_s"] / poses if poses else 0.0,
        "ms_per_reachable_pose": 1000.0 * times["score_s"] / reach_poses if reach_poses else 0.0,
        "seconds": {k: round(v, 4) for k, v in times.items()},
        "surfaces": len(table),
        "message": "; ".join(messages),
    }
    write_json_atomic(scene_dir / "timing.json", timing)
    return {
        "positions": n_pos,
        "poses": int(poses),
        "surfaces": len(table),
        "best_score_m2": float(grid.score.max(initial=0.0)),
        "ms_per_pose": round(timing["ms_per_pose"], 5),
        "message": timing["message"],
    }


def run(task: SceneTask, config: Config) -> dict:
    """Score every pose of one scene and write its artifacts; returns counts and seconds."""
    walls, reach, scorer, messages, times = _prepare(task, config)
    t0 = time.perf_counter()
    grid, table = _score_rows(task, config, scorer, reach, None)
    times["score_s"] = time.perf_counter() - t0
    return _write(task, config, grid, table, walls, reach, messages, times)


# ------------------------------------------------ chunks of grid rows (projscore.pipeline.engine protocol)


def chunks(task: SceneTask, config: Config) -> list[tuple[int, int]]:
    """Row ranges of ``config.batch.chunk_rows`` grid rows ([] = score the scene whole)."""
    if config.batch.chunk_rows <= 0:
        return []
    try:
        _, reach = _walls_and_reach(Path(task.scene_dir), config)
    except SceneError:
        return []  # nothing to split: run() writes the all-zero result
    from ...score import grid_spec

    _, (h, _w) = grid_spec(reach, config.score.step_m)
    step = int(config.batch.chunk_rows)
    return [(r, min(h, r + step)) for r in range(0, h, step)] if h > step else []


def run_chunk(task: SceneTask, config: Config, chunk: tuple[int, int]) -> dict:
    """Score grid rows ``chunk[0]:chunk[1]``; writes nothing."""
    walls, reach, scorer, messages, times = _prepare(task, config)
    t0 = time.perf_counter()
    grid, table = _score_rows(task, config, scorer, reach, slice(*chunk))
    times["score_s"] = time.perf_counter() - t0
    return {"grid": grid, "table": table, "messages": messages, "times": times}


def merge(task: SceneTask, config: Config, parts: list[dict]) -> dict:
    """Join the chunks (in row order) into the same artifacts a whole-scene run writes."""
    import dataclasses

    import pandas as pd

    walls, reach = _walls_and_reach(Path(task.scene_dir), config)
    first = parts[0]["grid"]
    score = np.maximum.reduce([p["grid"].score for p in parts])  # rows outside a chunk are 0 ...
    wall_id = np.maximum.reduce([p["grid"].wall_id for p in parts])  # ... and -1
    grid = dataclasses.replace(first, score=score, wall_id=wall_id)
    table = pd.concat([p["table"] for p in parts], ignore_index=True)
    times = {k: sum(p["times"].get(k, 0.0) for p in parts) for k in parts[0]["times"]}
    return _write(task, config, grid, table, walls, reach, list(parts[0]["messages"]), times)


run.chunks = chunks
run.run_chunk = run_chunk
run.merge = merge


def scores_are_fresh(task: SceneTask, config: Config) -> bool:
    """False when walls or reach were rewritten after ``scores.npz`` (by the walls or reach command)."""
    scene_dir = Path(task.scene_dir)
    made = (scene_dir / "scores.npz").stat().st_mtime
    return all(
        not p.is_file() or p.stat().st_mtime <= made
        for p in (scene_dir / "walls.json", scene_dir / "reach.npz")
    )


run.is_fresh = scores_are_fresh
