"""The score stages of several scoring methods, the methods on ``paper``'s walls scored in one pass.

Methods whose walls are ``paper``'s (:attr:`projscore.methods.Method.scores_paper_walls`: the score-only
ablations) share ``paper``'s wall grids, obstacle scene and ray casts
(:class:`projscore.score.SharedWalls`): one job per scene scores them together
(:func:`projscore.pipeline.engine.run_shared`); each still has its own artifacts, manifest entry and
freshness, byte for byte what it gets when scored alone.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from ..config import Config
from ..io.scene_folder import DEFAULT_METHOD
from ..methods import get_method
from .cluster import DaskSession
from .engine import StageReport, run_shared, run_stage
from .graph import run_pipeline
from .stage import NeedFailure, SceneTask, get_stage, stage_name
from .stages.score import GROUP_PARAM, shared_stage


def shared_groups(methods: Sequence[str]) -> list[tuple[str, ...]]:
    """``methods`` in groups scored in one pass: ``paper`` with every method on its walls (when
    ``paper`` is among them), each other method alone; in the order of ``methods``."""
    names = list(dict.fromkeys(methods))
    if DEFAULT_METHOD not in names:
        return [(m,) for m in names]
    sharing = tuple(m for m in names if m == DEFAULT_METHOD or get_method(m).scores_paper_walls)
    groups: list[tuple[str, ...]] = []
    for m in names:
        if m == DEFAULT_METHOD:
            groups.append((DEFAULT_METHOD, *(s for s in sharing if s != DEFAULT_METHOD)))
        elif m not in sharing:
            groups.append((m,))
    return groups


def score_methods(
    methods: Sequence[str],
    tasks: Sequence[SceneTask],
    config: Config,
    *,
    run_dir: str | Path | None = None,
    session: DaskSession,
    force: bool = False,
    progress: bool = True,
    on_report: Callable[[StageReport], None] | None = None,
) -> list[StageReport]:
    """The score stage of each of ``methods`` (after the walls and reach stages they need), the groups of
    :func:`shared_groups` in one pass; the reports of the needed stages, then one per method."""
    stages = {m: get_stage(stage_name("score", m)) for m in dict.fromkeys(methods)}
    needs = list(dict.fromkeys(n for st in stages.values() for n in st.needs))
    reports = run_pipeline(
        needs, tasks, config, run_dir=run_dir, session=session, progress=progress, on_report=on_report
    )
    failures: dict[str, dict[str, NeedFailure]] = {t.key: {} for t in tasks}
    for report in reports:
        for key, failure in report.failures().items():
            failures.setdefault(key, {})[report.stage] = failure
    for group in shared_groups(list(stages)):
        members = {m: stages[m] for m in group}
        if len(group) == 1:
            st = members[group[0]]
            given = {key: [f[n] for n in st.needs if n in f] for key, f in failures.items()}
            out = [
                run_stage(
                    st, tasks, config, run_dir=run_dir, force=force, progress=progress, failed_needs=given,
                    session=session,
                )
            ]  # fmt: skip
        else:
            shared = shared_stage(list(members.values()))
            out = list(
                run_shared(
                    members, shared, GROUP_PARAM, tasks, config, run_dir=run_dir, force=force,
                    progress=progress, failed_needs=failures, session=session,
                ).values()
            )  # fmt: skip
        for report in out:
            reports.append(report)
            if on_report is not None:
                on_report(report)
    return reports
