"""``projscore reach``: occupancy, start pose and reachability for every scene of a run folder."""

from __future__ import annotations

import sys

import click

from ..pipeline.lock import run_lock
from ..pipeline.stages import find_scene_tasks
from ._batch import batch_options, batch_overrides, run_and_report
from ._common import (
    MAX_LENGTH_M,
    FiniteFloat,
    config_option,
    parse_scenes,
    run_config,
    run_scenes_options,
    seed_option,
    write_run_config,
)


def _describe(info: dict) -> str:
    return (
        f"{info['reachable_m2']:.1f} of {info['free_m2']:.1f} m^2 free reachable, "
        f"start {info['start_xy']}, farthest {info['max_cost_m']:.1f} m, {info['reach_seconds']:.2f} s"
    )


@click.command("reach")
@run_scenes_options
@click.option(
    "--robot-radius",
    type=FiniteFloat(at_least=0.0, at_most=MAX_LENGTH_M),
    default=None,
    help="Obstacle inflation, metres [config: reach.robot_radius_m, 0.25].",
)
@click.option(
    "--resolution",
    type=FiniteFloat(above=0.0, at_most=MAX_LENGTH_M),
    default=None,
    help="2D grid cell, metres [config: reach.resolution_m, 0.1].",
)
@config_option
@seed_option
@batch_options
def command(run_dir, scenes, robot_radius, resolution, config_path, seed, workers, scheduler, force) -> None:
    """Write reach.npz, occupancy.pgm/.yaml (ROS map_server) and walls.png for every scene of RUN.

    The walls stage runs first where its artifacts are missing or out of date (walls.png shows them).
    """
    cfg = run_config(
        run_dir,
        config_path,
        {
            "seed": seed,
            "reach.robot_radius_m": robot_radius,
            "reach.resolution_m": resolution,
            **batch_overrides(workers, scheduler),
        },
        announce=True,
    )
    tasks = find_scene_tasks(run_dir, parse_scenes(scenes))
    with run_lock(run_dir):
        write_run_config(run_dir, cfg)
        code = run_and_report(["reach"], tasks, cfg, run_dir, force=force, describe=_describe)
    sys.exit(code)
