"""The ``projscore`` command: a click group whose commands are the modules of this package.

Each module ``projscore/cli/<name>.py`` defines one thin click command named
``command``, called ``<name>`` with ``_`` spelt ``-`` (``build_maps.py`` is
``build-maps``): it parses options, resolves the config, calls one library
function and prints.  A module is imported only when its command runs (or
``--help`` lists them all), so ``projscore status`` does not load Open3D and
matplotlib, and neither do Dask workers, which run the main script again.
Known errors (:class:`ProjscoreError`) become one line on stderr and exit code
1 (naming the command that rebuilds a damaged run artifact); anything else keeps its traceback.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import click

from .. import __version__
from ..errors import ProjscoreError


def _command_modules() -> dict[str, str]:
    """Command name -> module name, for every public module of this package."""
    return {
        mod.name.replace("_", "-"): mod.name
        for mod in pkgutil.iter_modules(__path__)
        if not mod.name.startswith("_")
    }


class _Group(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*_command_modules(), *self.commands})

    def get_command(self, ctx: click.Context | None, name: str) -> click.Command | None:
        if name in self.commands:
            return self.commands[name]
        module_name = _command_modules().get(name)
        if module_name is None:
            return None
        command = getattr(importlib.import_module(f"{__name__}.{module_name}"), "command", None)
        if not isinstance(command, click.Command) or command.name != name:
            raise RuntimeError(f"{__name__}.{module_name} must define a click command named {name!r}")
        self.add_command(command)
        return command

    def invoke(self, ctx: click.Context):  # type: ignore[override]
        try:
            return super().invoke(ctx)
        except ProjscoreError as err:
            from ..pipeline.freshness import repair_hint

            hint = repair_hint(str(err))
            click.echo(f"projscore: error: {err}" + (f"; {hint}" if hint else ""), err=True)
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


def main() -> None:
    cli(prog_name="projscore")
