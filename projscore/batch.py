"""Run one stage over many scenes, isolating failures.

A stage is a module-level function ``fn(task, config) -> dict`` that reads its
inputs and writes its artifacts for one scene (atomically, through
``projscore.io``) and returns a small dict of facts (timings, counts).  A
:class:`ProjscoreError` marks that scene failed with its one-line message and
the other scenes go on.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from .config import Config
from .errors import ProjscoreError


@dataclass(frozen=True)
class SceneTask:
    """One scene for one stage."""

    dataset: str
    """Dataset (profile) name, e.g. ``scannet``."""
    scene_id: str
    scene_dir: Path
    """The scene's folder in the run: ``RUN/<dataset>/<scene_id>``."""
    params: tuple[tuple[str, Any], ...] = ()
    """Stage-specific parameters (hashable key/value pairs)."""
    inputs: tuple[Path, ...] = ()
    """Files whose content decides whether the stage's artifacts are up to date."""
    outputs: tuple[str, ...] = ()
    """Artifact file names (relative to ``scene_dir``) that the stage writes."""

    @property
    def key(self) -> str:
        return f"{self.dataset}/{self.scene_id}"

    def param(self, name: str, default: Any = None) -> Any:
        return dict(self.params).get(name, default)


@dataclass
class StageReport:
    """What happened to each scene of a stage."""

    stage: str
    done: dict[str, dict[str, Any]] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.failed

    def summary(self) -> str:
        text = f"{self.stage}: {len(self.done)} done, {len(self.failed)} failed, {len(self.skipped)} skipped"
        if self.failed:
            text += " (failed: " + ", ".join(sorted(self.failed)) + ")"
        return text


StageFn = Callable[[SceneTask, Config], dict]


def run_stage(
    stage: str,
    tasks: Sequence[SceneTask],
    fn: StageFn,
    config: Config,
    *,
    progress: bool = True,
) -> StageReport:
    """Run ``fn`` on every task serially; one bad scene never stops the others."""
    report = StageReport(stage)
    bar = tqdm(tasks, desc=stage, unit="scene", disable=not progress, leave=False)
    for task in bar:
        bar.set_postfix_str(task.key)
        t0 = time.perf_counter()
        try:
            info = fn(task, config) or {}
        except ProjscoreError as err:
            report.failed[task.key] = str(err)
            continue
        except Exception as err:  # a bug: keep the traceback in the message
            last = traceback.format_exception_only(type(err), err)[-1].strip()
            report.failed[task.key] = f"internal error: {last}"
            continue
        info.setdefault("seconds", round(time.perf_counter() - t0, 3))
        report.done[task.key] = info
    return report
