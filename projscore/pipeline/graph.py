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
from .stage import NeedFailure, SceneTask, Stage, get_stage


def _resolve(stage: str | Stage) -> Stage:
    return get_stage(stage) if isinstance(stage, str) else stage


def stage_order(targets: Sequence[str | Stage]) -> list[Stage]:
    """``targets`` (names or stages) and every stage they need, each once, needed stages first."""
    order: list[Stage] = []

    def visit(stage: Stage, path: tuple[str, ...]) -> None:
        if stage.name in path:
            raise ConfigError(f"stage needs form a cycle: {' -> '.join((*path, stage.name))}")
        if any(s.name == stage.name for s in order):
            return
        for need in stage.needs:
            visit(get_stage(need), (*path, stage.name))
        order.append(stage)

    for target in targets:
        visit(_resolve(target), ())
    return order


def run_pipeline(
    targets: Sequence[str | Stage],
    tasks: Sequence[SceneTask],
    config: Config,
    *,
    run_dir: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = True,
    on_report: Callable[[StageReport], None] | None = None,
    session: DaskSession | None = None,
) -> list[StageReport]:
    """Run ``targets`` (stage names or stages) on ``tasks``, after the stages they need; one report per stage run.

    The run folder stays locked for the whole pipeline, and all stages share one Dask
    client (started only when a stage has work; ``session`` to share one with other calls).
    ``on_report`` is called after each stage.
    """
    order = stage_order(targets)
    n_workers = config.batch.workers if workers is None else int(workers)
    if n_workers < 1:
        raise ConfigError(f"number of workers must be at least 1, got {n_workers}")
    address = config.batch.scheduler if scheduler is None else scheduler
    failures: dict[str, dict[str, NeedFailure]] = {t.key: {} for t in tasks}
    reports: list[StageReport] = []
    wanted = {_resolve(t).name for t in targets}
    module = order[-1].run.__module__
    with (
        run_lock(run_dir) if run_dir is not None else contextlib.nullcontext(),
        contextlib.nullcontext(session) if session else DaskSession(n_workers, address, module) as session,
    ):
        for stage in order:
            given = {key: [failed[n] for n in stage.needs if n in failed] for key, failed in failures.items()}
            report = run_stage(
                stage,
                tasks,
                config,
                run_dir=run_dir,
                force=force and stage.name in wanted,
                progress=progress,
                failed_needs=given,
                session=session,
            )
            for key, failure in report.failures().items():
                failures[key][stage.name] = failure
            reports.append(report)
            if on_report is not None:
                on_report(report)
    return reports
