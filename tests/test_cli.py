"""The ``projscore`` command group: one command per module of ``projscore/cli``, imported on use."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import click
import pytest
from click.testing import CliRunner

import projscore.cli as cli_package
from projscore.cli import cli


def _public_modules() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(cli_package.__path__) if not m.name.startswith("_"))


def test_every_module_is_a_command_named_after_it() -> None:
    names = [m.replace("_", "-") for m in _public_modules()]
    assert "build-maps" in names and "score" in names
    assert cli.list_commands(click.Context(cli)) == sorted(names)
    for name in names:
        command = cli.get_command(None, name)
        assert isinstance(command, click.Command) and command.name == name
    assert cli.get_command(None, "no-such-command") is None


def test_help_lists_every_command_and_unknown_commands_fail() -> None:
    runner = CliRunner()
    listed = runner.invoke(cli, ["--help"])
    assert listed.exit_code == 0
    for module in _public_modules():
        assert f"  {module.replace('_', '-')} " in listed.output
    unknown = runner.invoke(cli, ["scroe"])
    assert unknown.exit_code == 2 and "No such command 'scroe'" in unknown.output


def test_a_command_imports_only_its_own_module() -> None:
    code = (
        "import sys\n"
        "from projscore.cli import cli\n"
        "try:\n"
        "    cli.main(['status', '--help'], prog_name='projscore')\n"
        "except SystemExit:\n"
        "    pass\n"
        "heavy = sorted(m for m in ('open3d', 'matplotlib', 'numba', 'projscore.cli.report') if m in sys.modules)\n"
        "print('heavy:', heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().endswith("heavy: []"), out


@pytest.mark.slow
def test_warmup_compiles_the_kernels_and_answers_a_pso_query() -> None:
    res = CliRunner().invoke(cli, ["warmup"])
    assert res.exit_code == 0, res.output
    assert "warmup: scoring kernels compiled and cached in" in res.output and "50 evaluations" in res.output
