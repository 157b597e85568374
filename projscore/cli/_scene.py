"""The ``--scene DATASET/SCENE`` option of the commands that answer for one scene, and its folder checked intact."""

from __future__ import annotations

from collections.abc import Callable

import click

from ..io.scene_folder import SceneFolder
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


def intact_scene_folder(run_dir, key: str) -> SceneFolder:
    """The folder of scene ``key`` in the run, refused when an artifact changed since its stage wrote it."""
    folder = scene_folder(run_dir, key)
    check_intact(run_dir, folder.dir)
    return folder
