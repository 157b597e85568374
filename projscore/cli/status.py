"""``projscore status``: the run manifest as a table (what each stage did to each scene)."""

from __future__ import annotations

from pathlib import Path

import click
import pandas as pd

from ..config import HASH_VERSION
from ..errors import ConfigError
from ..pipeline.manifest import UP_TO_DATE, RunManifest, recorded_hash_version

COLUMNS = ("scene", "stage", "status", "seconds", "peak_rss_mb", "config_hash", "input_fingerprint", "error")


def old_hash_version_note(run_dir: Path) -> str | None:
    """One line on the finished entries recorded under another config hash version (stale), or None."""
    old = [
        recorded_hash_version(entry)
        for stages in RunManifest.load(run_dir, must_exist=True).scenes.values()
        for entry in stages.values()
        if entry.get("status") in UP_TO_DATE and recorded_hash_version(entry) != HASH_VERSION
    ]
    if not old:
        return None
    versions = ", ".join(str(v) for v in sorted(set(old)))
    return (
        f"{len(old)} finished entries recorded under config hash version {versions} "
        f"(now {HASH_VERSION}, which hashes every key): stale, redone when their stage runs next"
    )


def status_table(run_dir: Path, stage: str | None = None, failed_only: bool = False) -> pd.DataFrame:
    """One row per (scene, stage) of ``RUN/manifest.json``, sorted by scene and stage."""
    manifest = RunManifest.load(run_dir, must_exist=True)
    rows = list(manifest.rows(stage))
    if stage is not None and not rows:
        known = sorted({row["stage"] for row in manifest.rows(None)})
        raise ConfigError(
            f"{run_dir}: no stage {stage!r} in the run manifest (stages: {', '.join(known) or 'none'})"
        )
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    if failed_only:
        table = table[table["status"] == "failed"]
    return table.reset_index(drop=True)


@click.command("status")
@click.option(
    "--run", "run_dir", required=True, type=click.Path(file_okay=False, path_type=Path), help="Run folder."
)
@click.option("--stage", default=None, help="Only this stage (e.g. score).")
@click.option("--failed", "failed_only", is_flag=True, default=False, help="Only failed scenes.")
def command(run_dir: Path, stage: str | None, failed_only: bool) -> None:
    """Print the run manifest: per scene and stage, status, seconds, peak memory, hashes, error."""
    table = status_table(run_dir, stage, failed_only)
    counts = table["status"].value_counts()
    with pd.option_context("display.max_colwidth", 100, "display.width", 250, "display.max_rows", None):
        click.echo(table.to_string(index=False, na_rep="-") if len(table) else "(no entries)")
    click.echo(", ".join(f"{counts.get(s, 0)} {s}" for s in ("done", "skipped", "failed", "pending")))
    note = old_hash_version_note(run_dir)
    if note:
        click.echo(note)
