"""``projscore build-maps``: dataset scans -> labelled NDT voxel maps in a run folder."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..batch import run_stage
from ..datasets import ADAPTERS
from ..stages import build_maps
from ._common import config_option, resolve_config, seed_option, write_run_config


@click.command("build-maps")
@click.option("--dataset", required=True, type=click.Choice(sorted(ADAPTERS)), help="Dataset adapter.")
@click.option("--root", required=True, type=click.Path(path_type=Path), help="The dataset's root folder.")
@click.option("--out", "run_dir", required=True, type=click.Path(path_type=Path), help="Run folder to write.")
@click.option("--scenes", default=None, help="Comma-separated scene ids (default: all found under --root).")
@click.option("--voxel-size", type=float, default=None, help="NDT cell size, metres [config: ndt.voxel_size_m, 0.1].")
@config_option
@seed_option
def command(dataset, root, run_dir, scenes, voxel_size, config_path, seed) -> None:
    """Build RUN/<dataset>/<scene>/map.npz and summary.json for every scene of a dataset."""
    cfg = resolve_config(config_path, {"ndt.voxel_size_m": voxel_size, "seed": seed})
    wanted = [s.strip() for s in scenes.split(",") if s.strip()] if scenes else None
    tasks = build_maps.scene_tasks(dataset, root, run_dir, wanted)
    run_dir.mkdir(parents=True, exist_ok=True)
    write_run_config(run_dir, cfg)
    report = run_stage("build-maps", tasks, build_maps.run, cfg)
    for key, info in report.done.items():
        click.echo(f"  {key}: {info['points']} points -> {info['cells']} cells, floor z {info['floor_z_m']:.3f} m")
    for key, err in report.failed.items():
        click.echo(f"  {key}: FAILED: {err}", err=True)
    click.echo(report.summary())
    if not report.ok:
        sys.exit(1)
