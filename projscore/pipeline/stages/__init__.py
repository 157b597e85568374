"""Stage runners: load one scene's artifacts, call the core, write its artifacts (used by the batch engine).

Each module has ``run(task, config) -> dict`` and its ``OUTPUTS``; this
package also finds the scenes of a run folder (:func:`find_scene_tasks`).
"""

from __future__ import annotations

from pathlib import Path

from ...errors import InputError
from ..engine import SceneTask


def find_scene_tasks(
    run_dir: str | Path, scenes: list[str] | None = None, outputs: tuple[str, ...] = ()
) -> list[SceneTask]:
    """One task per ``RUN/<dataset>/<scene>/map.npz``, sorted; ``scenes`` filters by ``scene`` or ``dataset/scene``."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: run folder not found")
    maps = sorted(run_dir.glob("*/*/map.npz"))
    tasks = []
    for m in maps:
        scene_dir = m.parent
        dataset, scene_id = scene_dir.parent.name, scene_dir.name
        tasks.append(
            SceneTask(
                dataset=dataset,
                scene_id=scene_id,
                scene_dir=scene_dir,
                inputs=(m, scene_dir / "summary.json"),
                outputs=outputs,
            )
        )
    if not tasks:
        raise InputError(f"{run_dir}: no <dataset>/<scene>/map.npz found; run build-maps first")
    if scenes:
        wanted = set(scenes)
        unknown = wanted - {t.key for t in tasks} - {t.scene_id for t in tasks}
        if unknown:
            raise InputError(f"{run_dir}: no scene(s) {', '.join(sorted(unknown))} in this run")
        tasks = [t for t in tasks if t.key in wanted or t.scene_id in wanted]
    return tasks


def made_after(artifact: Path, source: Path) -> bool:
    """True when ``artifact`` exists and is not older than ``source`` (or ``source`` is absent)."""
    artifact, source = Path(artifact), Path(source)
    return artifact.is_file() and (not source.is_file() or artifact.stat().st_mtime >= source.stat().st_mtime)
