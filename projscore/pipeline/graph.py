"""Run stages with everything they need, in order, each as its own recorded step.

``needs`` of a :class:`~projscore.pipeline.stage.Stage` form a graph;
:func:`run_pipeline` runs the needed stages first (each resumes on its own, so
an up-to-date one only skips its scenes), and tells each stage which of its
needed stages failed for which scene.  Only the stages asked for are forced by
``force``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from pathlib import Path

from ..config import Config
from ..errors import ConfigError
from .engine import DaskSession, StageReport, run_stage
from .lock import run_lock
from .stage import NeedFailure, SceneTask, get_stage


def stage_order(targets: Sequence[str]) -> list[str]:
    """``targets`` and every stage they need, each once, needed stages first."""
    order: list[str] = []

    def visit(name: str, path: tuple[str, ...]) -> None:
        if name in path:
            raise ConfigError(f"stage needs form a cycle: {' -> '.join((*path, name))}")
        if name in order:
            return
        for need in get_stage(name).needs:
            visit(need, (*path, name))
        order.append(name)

    for target in targets:
        visit(target, ())
    return order


def run_pipeline(
    targets: Sequence[str],
    tasks: Sequence[SceneTask],
    config: Config,
    *,
    run_dir: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = True,
    on_report: Callable[[StageReport], None] | None = None,
) -> list[StageReport]:
    """Run ``targets`` (stage names) on ``tasks``, after the stages they need; one report per stage run.

    The run folder stays locked for the whole pipeline, and all stages share one Dask
    client (started only when a stage has work).  ``on_report`` is called after each stage.
    """
    order = stage_order(targets)
    n_workers = config.batch.workers if workers is None else int(workers)
    if n_workers < 1:
        raise ConfigError(f"number of workers must be at least 1, got {n_workers}")
    address = config.batch.scheduler if scheduler is None else scheduler
    failures: dict[str, dict[str, NeedFailure]] = {t.key: {} for t in tasks}
    reports: list[StageReport] = []
    module = get_stage(order[-1]).run.__module__
    with (
        run_lock(run_dir) if run_dir is not None else contextlib.nullcontext(),
        DaskSession(n_workers, address, module) as session,
    ):
        for name in order:
            stage = get_stage(name)
            given = {key: [failed[n] for n in stage.needs if n in failed] for key, failed in failures.items()}
            report = run_stage(
                stage,
                tasks,
                config,
                run_dir=run_dir,
                force=force and name in targets,
                progress=progress,
                failed_needs=given,
                session=session,
            )
            for key, failure in report.failures().items():
                failures[key][name] = failure
            reports.append(report)
            if on_report is not None:
                on_report(report)
    return reports
