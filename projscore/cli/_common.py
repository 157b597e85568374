"""Options and helpers shared by the command modules."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ..config import Config, load_config
from ..pipeline.run_config import write_run_config

__all__ = ["config_option", "parse_scenes", "parse_xy", "resolve_config", "run_config", "write_run_config"]


def config_option(fn: Callable) -> Callable:
    return click.option(
        "--config",
        "config_path",
        type=click.Path(dir_okay=False, path_type=Path),
        default=None,
        help="YAML config file (defaults < this file < command-line flags).",
    )(fn)


def run_scenes_options(fn: Callable) -> Callable:
    """``--run RUN`` (a run folder made by build-maps) and ``--scenes a,b`` for the per-scene stages."""
    fn = click.option(
        "--scenes", default=None, help="Comma-separated scene ids or dataset/scene keys (default: all)."
    )(fn)
    return click.option(
        "--run",
        "run_dir",
        required=True,
        type=click.Path(path_type=Path),
        help="Run folder (from build-maps).",
    )(fn)


def seed_option(fn: Callable) -> Callable:
    return click.option("--seed", type=int, default=None, help="Seed of every random choice [config: seed].")(
        fn
    )


def resolve_config(config_path: Path | None, overrides: dict[str, Any]) -> Config:
    return load_config(config_path, overrides)


def run_config(run_dir: Path, config_path: Path | None, overrides: dict[str, Any]) -> Config:
    """``--config`` if given, else the run's own ``config.yaml`` (if any), then the flags."""
    if config_path is None and (Path(run_dir) / "config.yaml").is_file():
        config_path = Path(run_dir) / "config.yaml"
    return resolve_config(config_path, overrides)


def parse_scenes(scenes: str | None) -> list[str] | None:
    """``a,b`` -> ``["a", "b"]``; None or empty -> None (every scene)."""
    return [s.strip() for s in scenes.split(",") if s.strip()] if scenes else None


def parse_xy(text: str, name: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise click.BadParameter(f"expected X,Y in metres, got {text!r}", param_hint=name) from None
    return x, y
