"""Options and the run helper shared by every stage command (build-maps, walls, reach, score, synth).

A stage command builds its list of :class:`~projscore.pipeline.engine.SceneTask` and
hands it to :func:`run_and_report`::

    @click.command("score")
    @batch_options
    def command(run_dir, workers, scheduler, force, ...):
        cfg = resolve_config(config_path, {**overrides, **batch_overrides(workers, scheduler)})
        sys.exit(run_and_report("score", tasks, score.run, cfg, run_dir, force=force))
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import click

from ..config import Config
from ..pipeline.engine import SceneTask, StageFn, run_stage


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
        type=click.IntRange(min=1),
        default=None,
        help="1 = serial; N > 1 = a local Dask cluster of N worker processes [config: batch.workers].",
    )(fn)
    return fn


INTERRUPTED = 130
"""Exit code after Ctrl-C (128 + SIGINT, as shells report it)."""


def batch_overrides(workers: int | None, scheduler: str | None) -> dict[str, Any]:
    """Dotted config overrides for the batch flags (None = not given on the command line)."""
    return {"batch.workers": workers, "batch.scheduler": scheduler}


def run_and_report(
    stage: str,
    tasks: Sequence[SceneTask],
    fn: StageFn,
    config: Config,
    run_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = True,
    describe: Callable[[dict[str, Any]], str] | None = None,
) -> int:
    """Run the stage, print its summary line and each failed scene's reason; return the exit code.

    ``describe(info)`` turns a finished scene's facts into one line printed under its key.

    0 when every scene is done or skipped, 1 when any scene failed (the
    failures are on stderr, one line per scene, and in ``RUN/manifest.json``),
    :data:`INTERRUPTED` after Ctrl-C.
    """
    try:
        report = run_stage(
            stage,
            tasks,
            fn,
            config,
            run_dir=run_dir,
            workers=workers,
            scheduler=scheduler,
            force=force,
            progress=progress,
        )
    except KeyboardInterrupt:
        click.echo(
            f"\n{stage}: interrupted; the scenes finished so far are kept, "
            "and the same command resumes the run",
            err=True,
        )
        return INTERRUPTED
    if describe is not None:
        for key in sorted(report.done):
            click.echo(f"  {key}: {describe(report.done[key])}")
    click.echo(report.summary())
    for key in sorted(report.failed):
        click.echo(f"  {key}: {report.failed[key]}", err=True)
    return 0 if report.ok else 1
