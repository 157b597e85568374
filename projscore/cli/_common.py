"""Options and helpers shared by the command modules."""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ..config import Config, load_config, to_dict
from ..pipeline.run_config import write_run_config

__all__ = [
    "FiniteFloat",
    "check_writable",
    "config_option",
    "parse_scenes",
    "parse_xy",
    "resolve_config",
    "run_config",
    "write_run_config",
]

MAX_RADIUS_M = 1000.0
"""Largest search radius a command takes, metres (a home fits in far less)."""


class FiniteFloat(click.ParamType):
    """A finite number (NaN and infinities refused), optionally > ``above``, >= ``at_least`` and
    <= ``at_most`` (click's ``FloatRange`` lets NaN through)."""

    name = "number"

    def __init__(
        self, above: float | None = None, at_most: float | None = None, at_least: float | None = None
    ) -> None:
        self.above, self.at_most, self.at_least = above, at_most, at_least

    def convert(self, value, param, ctx) -> float:
        try:
            number = float(value)
        except (TypeError, ValueError):
            self.fail(f"expected a number, got {value!r}", param, ctx)
        if not math.isfinite(number):
            self.fail(f"must be a finite number, got {value!r}", param, ctx)
        if self.above is not None and not number > self.above:
            self.fail(f"must be > {self.above:g}, got {number:g}", param, ctx)
        if self.at_least is not None and number < self.at_least:
            self.fail(f"must be at least {self.at_least:g}, got {number:g}", param, ctx)
        if self.at_most is not None and number > self.at_most:
            self.fail(f"must be at most {self.at_most:g}, got {number:g}", param, ctx)
        return number


MAX_COORDINATE = 1e6
"""Largest size of a coordinate (metres) or an angle (degrees) a command takes: a home fits in far less,
and larger numbers overflow the grid indices."""

MAX_LENGTH_M = 10.0
"""Largest cell size, robot radius or RANSAC threshold a command takes, metres."""


RADIUS_M = FiniteFloat(above=0.0, at_most=MAX_RADIUS_M)
"""The ``--radius`` option's type: metres, > 0 and at most :data:`MAX_RADIUS_M`."""


def check_writable(path: Path, option: str, is_dir: bool) -> None:
    """Refuse, before any work, an output path that cannot be written.

    ``path`` (a folder when ``is_dir``, else a file) may not exist yet: its nearest
    existing ancestor must be a folder in which a file can be created.
    """
    path = Path(path)
    if path.exists() and path.is_dir() != is_dir:
        kind = "a file" if is_dir else "a folder"
        raise click.BadParameter(f"{path} is {kind}", param_hint=option)
    parent = path if is_dir else path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise click.BadParameter(f"{path}: {parent} is a file, not a folder", param_hint=option)
    try:
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".projscore-probe-"):
            pass
    except OSError as err:
        raise click.BadParameter(
            f"{path}: cannot write in {parent} ({os.strerror(err.errno or 0)})", param_hint=option
        ) from None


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


def scoring_option(fn: Callable) -> Callable:
    """``--scoring NAME``: the scoring method whose walls and scores answer [config: method]."""
    return click.option(
        "--scoring",
        default=None,
        metavar="NAME",
        help="Scoring method (paper, whole-walls, the ablations, appearance, ...) [config: method, paper].",
    )(fn)


def answer_scoring_option(fn: Callable) -> Callable:
    """``--scoring NAME`` of ``query``, ``warp`` and ``view``, whose default answer is ``whole-walls``."""
    return click.option(
        "--scoring",
        default=None,
        metavar="NAME",
        help="Scoring method (paper, whole-walls, the ablations, appearance, ...) [config: method; "
        "else whole-walls where the run scored it, paper where not].",
    )(fn)


def search_options(fn: Callable) -> Callable:
    """``--search grid|pso``, and its old spelling ``--method grid|pso`` (hidden, with a notice)."""
    fn = click.option(
        "--method", "old_search", type=click.Choice(["grid", "pso"]), default=None, hidden=True
    )(fn)
    return click.option(
        "--search",
        type=click.Choice(["grid", "pso"]),
        default=None,
        help="grid = the scored scores.npz; pso = live scoring [config: query.method].",
    )(fn)


def renamed(new: Any, old: Any, old_name: str, new_name: str) -> Any:
    """The value of an option given under its new or its old name (the old one with a notice on stderr)."""
    if old is None:
        return new
    click.echo(f"notice: {old_name} is now {new_name} ({old_name} will go away)", err=True)
    if new is not None and new != old:
        raise click.UsageError(f"{old_name} {old} and {new_name} {new} disagree")
    return old


def seed_option(fn: Callable) -> Callable:
    return click.option(
        "--seed", type=click.IntRange(min=0), default=None, help="Seed of every random choice [config: seed]."
    )(fn)


def resolve_config(config_path: Path | None, overrides: dict[str, Any]) -> Config:
    return load_config(config_path, overrides)


def run_config(
    run_dir: Path, config_path: Path | None, overrides: dict[str, Any], *, announce: bool = False
) -> Config:
    """``--config`` if given, else the run's own ``config.yaml`` (if any), then the flags.

    ``announce`` (the stage commands, which redo work under these settings): say on stderr which
    stored settings differ from the defaults when the run's own file is used.
    """
    if config_path is None and (Path(run_dir) / "config.yaml").is_file():
        config_path = Path(run_dir) / "config.yaml"
        note = stored_settings_note(config_path, overrides) if announce else None
        if note:
            click.echo(note, err=True)
    return resolve_config(config_path, overrides)


def stored_settings_note(config_path: Path, overrides: dict[str, Any]) -> str | None:
    """One line naming the settings of a run's ``config.yaml`` that differ from the defaults (and that
    no flag overrides), or None when it holds only defaults."""
    stored, default = _flat(to_dict(load_config(config_path))), _flat(to_dict(Config()))
    given = {k for k, v in overrides.items() if v is not None}
    changed = [
        k for k in stored if stored[k] != default.get(k) and k not in given and not k.startswith("batch.")
    ]
    if not changed:
        return None
    shown = ", ".join(f"{k}={stored[k]!r} (default {default.get(k)!r})" for k in changed[:4])
    more = f" and {len(changed) - 4} more" if len(changed) > 4 else ""
    return f"using the settings stored in {config_path}: {shown}{more}"


def _flat(doc: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in doc.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def parse_scenes(scenes: str | None) -> list[str] | None:
    """``a,b`` -> ``["a", "b"]``; None or empty -> None (every scene)."""
    return [s.strip() for s in scenes.split(",") if s.strip()] if scenes else None


def parse_numbers(text: str, name: str, count: int, what: str) -> tuple[float, ...]:
    """``count`` comma-separated finite numbers; :class:`click.BadParameter` naming ``what`` otherwise."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise click.BadParameter(f"expected {what}, got {text!r}", param_hint=name)
    if not all(math.isfinite(v) for v in values):
        raise click.BadParameter(f"expected {what} as finite numbers, got {text!r}", param_hint=name)
    if not all(abs(v) <= MAX_COORDINATE for v in values):
        raise click.BadParameter(
            f"expected {what} of at most {MAX_COORDINATE:g} in size, got {text!r}", param_hint=name
        )
    return values


def parse_xy(text: str, name: str) -> tuple[float, float]:
    x, y = parse_numbers(text, name, 2, "X,Y in metres")
    return x, y
