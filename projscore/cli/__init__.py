"""The ``projscore`` command: a click group whose commands are the modules of this package.

Each module ``projscore/cli/<name>.py`` defines one thin click command named
``command``: it parses options, resolves the config, calls one library
function and prints.  Known errors (:class:`ProjscoreError`) become one line on
stderr and exit code 1; anything else keeps its traceback.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import click

from .. import __version__
from ..errors import ProjscoreError


class _Group(click.Group):
    def invoke(self, ctx: click.Context):  # type: ignore[override]
        try:
            return super().invoke(ctx)
        except ProjscoreError as err:
            click.echo(f"projscore: error: {err}", err=True)
            sys.exit(1)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="projscore")
def cli() -> None:
    """projscore: find where a robot with a pan-tilt projector should stand to project on a wall.

    \b
    Typical run:
      projscore synth --profile scannet --scenes 3 --out datasets/synthetic
      projscore build-maps --dataset scannet --root datasets/synthetic/scannet --out runs/demo
      projscore score --run runs/demo --step 0.2 --angles 36
      projscore query --run runs/demo --scene scannet/scene0000_00 --near 1,2 --radius 2
      projscore report --run runs/demo --out results/demo
    """


def _register() -> None:
    for mod in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if mod.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{mod.name}")
        command = getattr(module, "command", None)
        if isinstance(command, click.Command):
            cli.add_command(command)


_register()


def main() -> None:
    cli(prog_name="projscore")
