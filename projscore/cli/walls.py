"""``projscore walls``: extract wall segments (Algorithm 1) for every scene of a run folder."""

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
        f"{info['walls']} walls, {info['wall_length_m']:.1f} m total (alpha {info['alpha_m']} m), "
        f"{info['other_cells']} other cells, {info['extract_seconds']:.2f} s"
    )


@click.command("walls")
@run_scenes_options
@click.option(
    "--alpha",
    type=FiniteFloat(at_least=0.0, at_most=MAX_LENGTH_M),
    default=None,
    help="RANSAC thick threshold, metres [config: walls.alpha_m; 0 = per profile].",
)
@config_option
@seed_option
@batch_options
def command(run_dir, scenes, alpha, config_path, seed, workers, scheduler, force) -> None:
    """Write walls.json and walls.npz for every scene of RUN (walls.png: see projscore reach)."""
    overrides = {"seed": seed, "walls.alpha_m": alpha, **batch_overrides(workers, scheduler)}
    cfg = run_config(run_dir, config_path, overrides, announce=True)
    tasks = find_scene_tasks(run_dir, parse_scenes(scenes))
    with run_lock(run_dir):
        write_run_config(run_dir, cfg)
        code = run_and_report(["walls"], tasks, cfg, run_dir, force=force, describe=_describe)
    sys.exit(code)
