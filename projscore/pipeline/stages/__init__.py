"""The stages: each module declares one :class:`~projscore.pipeline.stage.Stage` as ``STAGE``.

A stage's functions load one scene's artifacts, call the core and write its
own artifacts (used by the batch engine).  This package also finds the scenes
of a run folder (:func:`find_scene_tasks`).
"""

from __future__ import annotations

from pathlib import Path

from ...errors import InputError
from ...io.scene_folder import ARTIFACTS, SceneFolder
from ..stage import SceneTask


def find_scene_tasks(run_dir: str | Path, scenes: list[str] | None = None) -> list[SceneTask]:
    """One task per ``RUN/<dataset>/<scene>/map.npz``, sorted; ``scenes`` filters by ``scene`` or ``dataset/scene``."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: run folder not found")
    folders = [SceneFolder.at(m.parent) for m in sorted(run_dir.glob(f"*/*/{ARTIFACTS['map']}"))]
    tasks = [SceneTask(f.dataset, f.scene_id, f.dir) for f in folders]
    if not tasks:
        raise InputError(f"{run_dir}: no <dataset>/<scene>/map.npz found; run build-maps first")
    if scenes:
        wanted = set(scenes)
        unknown = wanted - {t.key for t in tasks} - {t.scene_id for t in tasks}
        if unknown:
            raise InputError(f"{run_dir}: no scene(s) {', '.join(sorted(unknown))} in this run")
        tasks = [t for t in tasks if t.key in wanted or t.scene_id in wanted]
    return tasks
