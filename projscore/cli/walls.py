"""``projscore walls``: extract wall segments (Algorithm 1) for every scene of a run folder."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ..batch import run_stage
from ..stages import walls as walls_stage
from ._batch import batch_options, batch_overrides
from ._common import config_option, resolve_config, seed_option


def run_config(run_dir: Path, config_path: Path | None, overrides: dict):
    """``--config`` if given, else the run's own ``config.yaml`` (if any), then the flags."""
    if config_path is None and (run_dir / "config.yaml").is_file():
        config_path = run_dir / "config.yaml"
    return resolve_config(config_path, overrides)


def parse_scenes(scenes: str | None) -> list[str] | None:
    return [s.strip() for s in scenes.split(",") if s.strip()] if scenes else None


@click.command("walls")
@click.option(
    "--run", "run_dir", required=True, type=click.Path(path_type=Path), help="Run folder (from build-maps)."
)
@click.option(
    "--scenes", default=None, help="Comma-separated scene ids or dataset/scene keys (default: all)."
)
@click.option(
    "--alpha",
    type=float,
    default=None,
    help="RANSAC thick threshold, metres [config: walls.alpha_m; 0 = per profile].",
)
@config_option
@seed_option
@batch_options
def command(run_dir, scenes, alpha, config_path, seed, workers, scheduler, force) -> None:
    """Write walls.json, walls.npz and walls.png for every scene of RUN."""
    cfg = run_config(
        run_dir, config_path, {"seed": seed, "walls.alpha_m": alpha, **batch_overrides(workers, scheduler)}
    )
    tasks = walls_stage.find_scene_tasks(run_dir, parse_scenes(scenes), walls_stage.OUTPUTS)
    report = run_stage("walls", tasks, walls_stage.run, cfg, run_dir=run_dir, force=force)
    for key, info in report.done.items():
        click.echo(
            f"  {key}: {info['walls']} walls, {info['wall_length_m']:.1f} m total (alpha {info['alpha_m']} m), "
            f"{info['other_cells']} other cells, {info['extract_seconds']:.2f} s"
        )
    for key, err in report.failed.items():
        click.echo(f"  {key}: FAILED: {err}", err=True)
    click.echo(report.summary())
    if not report.ok:
        sys.exit(1)
