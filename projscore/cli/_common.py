"""Options and helpers shared by the command modules."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ..config import Config, config_hash, dump_config, load_config
from ..io import write_text_atomic


def config_option(fn: Callable) -> Callable:
    return click.option(
        "--config",
        "config_path",
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        help="YAML config file (defaults < this file < command-line flags).",
    )(fn)


def seed_option(fn: Callable) -> Callable:
    return click.option("--seed", type=int, default=None, help="Seed of every random choice [config: seed].")(
        fn
    )


def resolve_config(config_path: Path | None, overrides: dict[str, Any]) -> Config:
    return load_config(config_path, overrides)


def write_run_config(run_dir: Path, cfg: Config) -> str:
    """Write ``RUN/config.yaml`` (resolved config with its hash); return the hash."""
    digest = config_hash(cfg)
    write_text_atomic(Path(run_dir) / "config.yaml", f"# config hash: {digest}\n" + dump_config(cfg))
    return digest


def parse_xy(text: str, name: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise click.BadParameter(f"expected X,Y in metres, got {text!r}", param_hint=name) from None
    return x, y
