"""``projscore realism``: how hard a run's homes are, per dataset (the realism table), from its artifacts."""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import ConfigError
from ..io import write_text_atomic
from ..io.scene_folder import scene_folders
from ..pipeline.freshness import check_intact
from ..report.realism import realism_markdown
from ..studies.realism import realism_tables
from ._common import check_writable


@click.command("realism")
@click.option(
    "--run",
    "run_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Scored run folder.",
)
@click.option(
    "--out",
    "out_csv",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the per-dataset table to this CSV (and the per-scene rows next to it, *_scenes.csv).",
)
@click.option("--dataset", "datasets", multiple=True, help="Only these datasets of the run (repeatable).")
@click.option(
    "--scenes",
    "scenes",
    default=None,
    help="Comma-separated scene ids: only these scenes (e.g. the held-out rooms of a calibration).",
)
def command(run_dir: Path, out_csv: Path | None, datasets: tuple[str, ...], scenes: str | None) -> None:
    """Print the realism table: floor, reachability, walls, free wall, scores, success, wall detection."""
    if out_csv is not None:
        check_writable(out_csv, "--out", is_dir=False)
    for folder in scene_folders(run_dir):
        check_intact(run_dir, folder.dir)
    scene_ids = None
    if scenes is not None:
        scene_ids = [x.strip() for x in scenes.split(",") if x.strip()]
        if not scene_ids:
            raise ConfigError("--scenes: give at least one scene id")
    table, per_scene = realism_tables(run_dir, list(datasets) or None, scene_ids=scene_ids)
    if out_csv is not None:
        write_text_atomic(out_csv, table.to_csv(index=False, float_format="%.6g"))
        scenes_csv = out_csv.with_name(out_csv.stem + "_scenes.csv")
        write_text_atomic(scenes_csv, per_scene.to_csv(index=False, float_format="%.6g"))
    click.echo(realism_markdown(table), nl=False)
