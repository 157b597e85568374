"""The ``--scene DATASET/SCENE`` option of the commands that answer for one scene (query, warp)."""

from __future__ import annotations

from collections.abc import Callable

import click

from ..plan.scene import split_scene_key


def _check_scene_key(ctx: click.Context, param: click.Parameter, value: str) -> str:
    try:
        split_scene_key(value)
    except ValueError as err:
        raise click.BadParameter(str(err)) from None
    return value


def scene_option(help_text: str) -> Callable[[Callable], Callable]:
    """``--scene`` (required): a ``DATASET/SCENE`` key; a key without ``/`` is a usage error."""
    return click.option("--scene", required=True, callback=_check_scene_key, help=help_text)
