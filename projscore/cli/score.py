"""``projscore score``: the brute-force pose score grid for every scene of a run folder."""

from __future__ import annotations

import dataclasses
import sys

import click

from ..methods import METHODS, get_method
from ..pipeline.lock import run_lock
from ..pipeline.preflight import check_score_grids
from ..pipeline.stage import stage_name
from ..pipeline.stages import find_scene_tasks
from ._batch import batch_options, batch_overrides, run_and_report
from ._common import (
    MAX_RADIUS_M,
    FiniteFloat,
    config_option,
    parse_scenes,
    renamed,
    run_config,
    run_scenes_options,
    write_run_config,
)


@click.command("score")
@run_scenes_options
@click.option(
    "--step",
    type=FiniteFloat(above=0.0, at_most=MAX_RADIUS_M),
    default=None,
    help="Grid step between positions, metres [config: score.step_m, 0.2].",
)
@click.option(
    "--angles", type=click.IntRange(min=1), default=None, help="Yaws per position [config: score.angles, 36]."
)
@click.option(
    "--scoring",
    default=None,
    metavar="NAME",
    help=f"Scoring method: {', '.join(METHODS)} "
    "[config: method, paper]; any but paper writes into RUN/<dataset>/<scene>/<method>/.",
)
@click.option(
    "--yes",
    "confirmed",
    is_flag=True,
    default=False,
    help="Run even a grid estimated to exceed the memory budget (2 GiB per scene).",
)
@click.option("--method", "old_method", default=None, hidden=True)
@config_option
@batch_options
def command(
    run_dir, step, angles, scoring, confirmed, old_method, scenes, config_path, workers, scheduler, force
) -> None:
    """Write scores.npz, surfaces.parquet, heatmap.png and timing.json for every scene of RUN.

    The walls and reach stages run first where their artifacts are missing or out of date.
    """
    overrides = {"score.step_m": step, "score.angles": angles, **batch_overrides(workers, scheduler)}
    cfg = run_config(run_dir, config_path, overrides, announce=True)
    method = renamed(scoring, old_method, "--method", "--scoring")
    chosen = get_method(
        cfg.method if method is None else method
    )  # the stage runs under chosen.configure(cfg)
    tasks = find_scene_tasks(run_dir, parse_scenes(scenes))
    check_score_grids(tasks, cfg.score.step_m, cfg.score.angles, confirmed=confirmed)
    show = sys.stderr.isatty()
    tasks = [dataclasses.replace(t, params=(*t.params, ("_progress", show))) for t in tasks]
    with run_lock(run_dir):
        write_run_config(run_dir, cfg)
        stage = stage_name("score", chosen.name)
        code = run_and_report([stage], tasks, cfg, run_dir, force=force, progress=show)
    sys.exit(code)
