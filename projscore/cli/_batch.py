"""Options and the run helper shared by every stage command (build-maps, walls, reach, score, synth).

A stage command builds its list of :class:`~projscore.pipeline.stage.SceneTask` and
hands it, with the stage names to run, to :func:`run_and_report`::

    @click.command("score")
    @batch_options
    def command(run_dir, workers, scheduler, force, ...):
        cfg = resolve_config(config_path, {**overrides, **batch_overrides(workers, scheduler)})
        sys.exit(run_and_report(["score"], tasks, cfg, run_dir, force=force))

The stages they need run first (:func:`projscore.pipeline.graph.run_pipeline`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import click

from ..config import Config
from ..pipeline.engine import StageReport
from ..pipeline.graph import run_pipeline
from ..pipeline.stage import SceneTask, Stage


def batch_options(fn: Callable) -> Callable:
    """Add ``--workers N``, ``--scheduler ADDRESS`` and ``--force`` to a stage command."""
    fn = click.option(
        "--force",
        is_flag=True,
        default=False,
        help="Redo every scene, even those whose artifacts are up to date.",
    )(fn)
    fn = click.option(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="Run on an existing Dask scheduler, e.g. tcp://10.0.0.5:8786 (workers need projscore "
        "installed and the run folder at the same path) [config: batch.scheduler].",
    )(fn)
    fn = click.option(
        "--workers",
        type=click.IntRange(min=1, max=256),
        default=None,
        help="1 = serial; N > 1 = a local Dask cluster of N worker processes [config: batch.workers].",
    )(fn)
    return fn


INTERRUPTED = 130
"""Exit code after Ctrl-C (128 + SIGINT, as shells report it)."""


def batch_overrides(workers: int | None, scheduler: str | None) -> dict[str, Any]:
    """Dotted config overrides for the batch flags (None = not given on the command line)."""
    return {"batch.workers": workers, "batch.scheduler": scheduler}


def print_report(report: StageReport, describe: Callable[[dict[str, Any]], str] | None = None) -> None:
    """A stage's summary line (after one line per finished scene with ``describe``) and its failures."""
    if describe is not None:
        for key in sorted(report.done):
            click.echo(f"  {key}: {describe(report.done[key])}")
    click.echo(report.summary())
    for key in sorted(report.failed):
        click.echo(f"  {key}: {report.failed[key]}", err=True)


def run_and_report(
    stages: Sequence[str | Stage],
    tasks: Sequence[SceneTask],
    config: Config,
    run_dir: str | Path | None,
    *,
    force: bool = False,
    progress: bool = True,
    describe: Callable[[dict[str, Any]], str] | None = None,
) -> int:
    """Run the stages (after those they need), print each one's summary and failures; return the exit code.

    ``describe(info)`` turns a finished scene's facts into one line printed under its key (for the
    stages asked for).  0 when every scene of the stages asked for is done or skipped, 1 when any
    scene of any stage failed (the failures are on stderr, one line per scene, and in
    ``RUN/manifest.json``), :data:`INTERRUPTED` after Ctrl-C.
    """
    names = [s if isinstance(s, str) else s.name for s in stages]
    try:
        reports = run_pipeline(
            stages,
            tasks,
            config,
            run_dir=run_dir,
            force=force,
            progress=progress,
            on_report=lambda r: print_report(r, describe if r.stage in names else None),
        )
    except KeyboardInterrupt:
        click.echo(
            f"\n{names[-1]}: interrupted; the scenes finished so far are kept, "
            "and the same command resumes the run",
            err=True,
        )
        return INTERRUPTED
    return 0 if all(r.ok for r in reports if r.stage in names) else 1
