"""The one freshness rule, for the engine and for commands that answer from a stage's artifacts.

A scene's stage is up to date when its declared outputs exist and the manifest
recorded it as done (or skipped) for the same hash of every key of the stage's
config sections (of the current hash version), the same task parameters and the
same input fingerprint, and every output still has the size and sha256 recorded when it was written.
"""

from __future__ import annotations

from pathlib import Path

from ..config import HASH_VERSION, Config
from ..errors import InputError
from ..io.scene_folder import SceneFolder
from .manifest import (
    UP_TO_DATE,
    RunManifest,
    damaged_output,
    fingerprint_inputs,
    params_hash,
    recorded_hash_version,
)
from .stage import STAGES, SceneTask, Stage, get_stage, stage_config_hash


def stale_reason(manifest: RunManifest, stage: Stage, task: SceneTask, digest: str) -> str | None:
    """None when ``stage`` is up to date for ``task``; otherwise why not, in a few words.

    ``digest`` is :func:`~projscore.pipeline.stage.stage_config_hash` of the stage under the config in use.
    """
    entry = manifest.get(task.key, stage.name)
    if entry is None or entry.get("status") not in UP_TO_DATE:
        return f"no finished {stage.name} stage recorded for this scene"
    version = recorded_hash_version(entry)
    if version != HASH_VERSION:
        return f"recorded under config hash version {version} (now {HASH_VERSION}, which hashes every key)"
    if entry.get("config_hash") != digest:
        return f"made with other {', '.join(stage.config_sections)} settings than the current config"
    if entry.get("params_hash") != params_hash(task.params):
        return f"made with other {stage.name} parameters"
    missing = stage.missing_outputs(task)
    if missing:
        return f"{', '.join(missing)} missing"
    damaged = damaged_output(task.scene_dir, entry.get("output_digests"), stage.output_files())
    if damaged is not None:
        return damaged
    # Last: the fingerprint reads every input byte.
    recorded = entry.get("input_fingerprint")
    if recorded is None or fingerprint_inputs(stage.input_paths(task)) != recorded:
        return f"its inputs changed since the {stage.name} stage ran"
    return None


def check_current(run_dir: str | Path, scene_dir: str | Path, stage_name: str, config: Config) -> None:
    """Raise a one-line InputError when ``stage_name``'s artifacts of a scene are not current for ``config``."""
    run_dir, scene_dir = Path(run_dir), Path(scene_dir)
    folder = SceneFolder.at(scene_dir)
    task = SceneTask(folder.dataset, folder.scene_id, scene_dir)
    stage = get_stage(stage_name)
    why = stale_reason(RunManifest.load(run_dir), stage, task, stage_config_hash(stage, config))
    if why is not None:
        raise InputError(
            f"{scene_dir}: the {stage_name} artifacts are not current ({why}); "
            f"run projscore {stage_name} --run {run_dir} first"
        )


_RUN_FILE_HINTS = {
    "manifest.json": "remove it to have the next run redo every stage",
    "config.yaml": "fix it, or remove it to use the defaults",
}


def _writer(file_name: str) -> str | None:
    """The registered stage whose declared outputs include ``file_name`` (a file of a scene folder)."""
    for name in STAGES:
        if file_name in get_stage(name).output_files():
            return name
    return None


def repair_hint(message: str) -> str | None:
    """The command that rebuilds the run artifact an error message starts with (``PATH: problem``).

    None when the path is no artifact of a run folder (a folder holding ``manifest.json`` or
    ``config.yaml``) or the message names a command already.
    """
    if "projscore " in message or ": " not in message:
        return None
    path = Path(message.split(": ", 1)[0])
    run = next((p for p in list(path.parents)[:4] if (p / "manifest.json").is_file()), None)
    if run is None:
        run = next((p for p in list(path.parents)[:4] if (p / "config.yaml").is_file()), None)
    if run is None:
        return None
    parts = path.relative_to(run).parts
    if len(parts) == 1:
        hint = _RUN_FILE_HINTS.get(parts[0])
        return None if hint is None else f"{hint}"
    if len(parts) not in (3, 4):
        return None
    stage = _writer(parts[-1])
    if stage is None:
        return None
    if stage in ("build-maps", "synth"):
        return f"rerun projscore {stage} --dataset {parts[0]} ... --out {run} to rebuild it"
    method = f" --method {parts[2]}" if len(parts) == 4 else ""
    command = "score" if stage in ("walls", "reach") else stage
    return f"projscore {command} --run {run}{method} rebuilds it"


def check_intact(run_dir: str | Path, scene_dir: str | Path) -> None:
    """Raise a one-line InputError when an output a stage recorded for the scene has changed since.

    For commands that read a scene's artifacts without running its stages (query, warp, view,
    export-scene, realism): a damaged or replaced artifact is refused with the command that rebuilds it,
    instead of being read.  Outputs that are missing, or recorded without digests, are left to the readers.
    """
    run_dir, scene_dir = Path(run_dir), Path(scene_dir)
    if not (run_dir / "manifest.json").is_file():
        return
    folder = SceneFolder.at(scene_dir)
    for name, entry in sorted(RunManifest.load(run_dir).scenes.get(folder.key, {}).items()):
        digests = entry.get("output_digests")
        if entry.get("status") not in UP_TO_DATE or not isinstance(digests, dict):
            continue
        present = [f for f in digests if (scene_dir / f).is_file()]
        why = damaged_output(scene_dir, digests, present)
        if why is not None:
            file_name = why.split(" ", 1)[0]
            hint = repair_hint(f"{scene_dir / file_name}: x") or f"rerun the {name} stage"
            raise InputError(f"{scene_dir / file_name}: {why.split(' ', 1)[1]}; {hint}")
