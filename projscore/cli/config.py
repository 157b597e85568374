"""``projscore config``: the resolved config as YAML, or the generated defaults file (every key, documented)."""

from __future__ import annotations

from pathlib import Path

import click

from ..config import dump_config, load_config
from ..config_file import defaults_yaml
from ..io import write_text_atomic


@click.command("config")
@click.option(
    "--config", "config_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
    help="YAML config file to resolve (defaults < this file).",
)  # fmt: skip
@click.option(
    "--defaults", is_flag=True, default=False,
    help="The defaults with the docs of every key as comments (the text of configs/default.yaml).",
)  # fmt: skip
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None, help="Write here.")
def command(config_path: Path | None, defaults: bool, out: Path | None) -> None:
    """Print (or write to --out) the resolved config, every key, or with --defaults the documented defaults."""
    if defaults and config_path is not None:
        raise click.UsageError("--defaults and --config exclude each other")
    text = defaults_yaml() if defaults else dump_config(load_config(config_path))
    if out is None:
        click.echo(text, nl=False)
    else:
        write_text_atomic(out, text)
        click.echo(f"config: {out}")
