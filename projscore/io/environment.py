"""``environment.json``: the environment that made a results folder (:mod:`projscore.environment`)."""

from __future__ import annotations

from pathlib import Path

from ..environment import Environment
from . import read_json, write_json_atomic

ENVIRONMENT_FILE = "environment.json"


def write_environment(folder: str | Path, env: Environment) -> Path:
    """Write ``folder/environment.json`` atomically; return its path."""
    path = Path(folder) / ENVIRONMENT_FILE
    write_json_atomic(path, env.to_dict())
    return path


def read_environment(folder: str | Path) -> Environment | None:
    """The record in ``folder/environment.json``; None when there is none, a one-line error when it is bad."""
    path = Path(folder) / ENVIRONMENT_FILE
    if not path.is_file():
        return None
    return Environment.from_dict(read_json(path), path)
