"""``projscore build-maps``: dataset scans -> labelled NDT voxel maps in a run folder."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..datasets import ADAPTERS
from ..pipeline.lock import run_lock
from ..pipeline.stages import build_maps
from ._batch import batch_options, batch_overrides, run_and_report
from ._common import (
    MAX_LENGTH_M,
    FiniteFloat,
    config_option,
    parse_scenes,
    resolve_config,
    seed_option,
    write_run_config,
)


def _describe(info: dict) -> str:
    return f"{info['points']} points -> {info['cells']} cells, floor z {info['floor_z_m']:.3f} m"


@click.command("build-maps")
@click.option("--dataset", required=True, type=click.Choice(sorted(ADAPTERS)), help="Dataset adapter.")
@click.option("--root", required=True, type=click.Path(path_type=Path), help="The dataset's root folder.")
@click.option("--out", "run_dir", required=True, type=click.Path(path_type=Path), help="Run folder to write.")
@click.option("--scenes", default=None, help="Comma-separated scene ids (default: all found under --root).")
@click.option(
    "--voxel-size",
    type=FiniteFloat(above=0.0, at_most=MAX_LENGTH_M),
    default=None,
    help="NDT cell size, metres [config: ndt.voxel_size_m, 0.1].",
)
@click.option(
    "--per-trajectory",
    is_flag=True,
    default=False,
    help="Hypersim only: one scene per camera trajectory (ai_VVV_NNN/cam_XX, folder ai_VVV_NNN%2Fcam_XX).",
)
@config_option
@seed_option
@batch_options
def command(
    dataset, root, run_dir, scenes, voxel_size, per_trajectory, config_path, seed, workers, scheduler, force
) -> None:
    """Build RUN/<dataset>/<scene>/map.npz and summary.json for every scene of a dataset."""
    if per_trajectory and dataset != "hypersim":
        raise click.UsageError("--per-trajectory applies to --dataset hypersim only")
    overrides = {"ndt.voxel_size_m": voxel_size, "seed": seed, **batch_overrides(workers, scheduler)}
    cfg = resolve_config(config_path, overrides)
    options = (("per_trajectory", True),) if per_trajectory else ()
    tasks = build_maps.scene_tasks(dataset, root, run_dir, parse_scenes(scenes), adapter_options=options)
    with run_lock(run_dir):
        write_run_config(run_dir, cfg)
        code = run_and_report(["build-maps"], tasks, cfg, run_dir, force=force, describe=_describe)
    sys.exit(code)
