"""The ``--scene DATASET/SCENE`` option of the commands that answer for one scene, its folder checked
intact, and the scoring method they answer with (its artifacts must be current)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import click

from ..config import Config
from ..errors import InputError
from ..io.scene_folder import DEFAULT_METHOD, SceneFolder
from ..pipeline.freshness import check_intact
from ..plan.scene import scene_folder, split_scene_key


def _check_scene_key(ctx: click.Context, param: click.Parameter, value: str) -> str:
    try:
        split_scene_key(value)
    except ValueError as err:
        raise click.BadParameter(str(err)) from None
    return value


def scene_option(help_text: str) -> Callable[[Callable], Callable]:
    """``--scene`` (required): a ``DATASET/SCENE`` key; a key without ``/`` is a usage error."""
    return click.option("--scene", required=True, callback=_check_scene_key, help=help_text)


def intact_scene_folder(run_dir, key: str, method: str = DEFAULT_METHOD) -> SceneFolder:
    """The folder of scene ``key`` in the run, refused when an artifact changed since its stage wrote it."""
    folder = scene_folder(run_dir, key, method)
    check_intact(run_dir, folder.dir)
    return folder


def scoring_name(cfg: Config, scoring: str | None) -> str:
    """The scoring method a command answers with: ``--scoring`` or the config's ``method`` (checked)."""
    from ..methods import get_method

    return get_method(cfg.method if scoring is None else scoring).name


def answering_method(
    run_dir: str | Path, key: str, cfg: Config, scoring: str | None, command: str
) -> tuple[str, str | None]:
    """The scoring method ``query``, ``warp`` and ``view`` answer with, and the notice to print after the answer.

    ``--scoring``, else a method the config names (key ``method`` other than ``paper``), else
    :data:`~projscore.methods.ANSWER_METHOD` where the run has scored it for the scene, and ``paper`` where
    it has not, with a one-line notice naming the command that scores it (None otherwise).  A scene that is
    not there is left to the caller's own check, which names the problem.
    """
    from ..methods import ANSWER_METHOD, answer_method

    if scoring is not None or cfg.method != DEFAULT_METHOD:
        return scoring_name(cfg, scoring), None
    try:
        folder = scene_folder(run_dir, key)
    except InputError:
        return DEFAULT_METHOD, None
    if answer_method(folder) == ANSWER_METHOD:
        return ANSWER_METHOD, None
    return DEFAULT_METHOD, (
        f"notice: {command} uses {DEFAULT_METHOD}: {ANSWER_METHOD}, the default answer, is not scored "
        f"for {key} (projscore score --run {run_dir} --scoring {ANSWER_METHOD})"
    )


def method_config(run_dir: str | Path, folder: SceneFolder, cfg: Config, base: str) -> Config:
    """``cfg`` (the run's) as the folder's scoring method scores with, after a one-line InputError naming the
    command to run when the method's ``base`` stage (walls or score) of the scene is missing or not current
    for ``cfg``; ``projscore score`` runs the walls stage first, so it is the command named either way."""
    from ..methods import get_method
    from ..pipeline.freshness import stale_reason
    from ..pipeline.manifest import RunManifest
    from ..pipeline.stage import SceneTask, get_stage, stage_config_hash, stage_name

    if not folder.dir.is_dir():
        raise InputError(f"{folder.dir}: scene folder not found in the run")
    stage = get_stage(stage_name(base, folder.method))
    task = SceneTask(folder.dataset, folder.scene_id, folder.dir)
    why = stale_reason(RunManifest.load(run_dir), stage, task, stage_config_hash(stage, cfg))
    if why is not None:
        paper = folder.method == DEFAULT_METHOD
        scoring, whose = ("", "") if paper else (f" --scoring {folder.method}", f"{folder.method} ")
        raise InputError(
            f"{folder.method_dir}: the {whose}{base} artifacts are not current ({why}); "
            f"run projscore score --run {run_dir}{scoring} first"
        )
    return get_method(folder.method).configure(cfg)
