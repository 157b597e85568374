"""Shared fixtures (the real-scan folder, skipped where absent; a scored room) and tests/ on sys.path for
the shared helpers (``helpers/``, ``rooms.py``)."""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from helpers.scored_room import scored_room  # noqa: E402, F401  (a fixture: test_query, test_warp)

REPO = Path(__file__).resolve().parents[1]


def realdata_root() -> Path:
    """``../shared/realdata`` beside the repository (or ``$PROJSCORE_REALDATA``)."""
    env = os.environ.get("PROJSCORE_REALDATA")
    return Path(env) if env else REPO.parent / "shared" / "realdata"


@pytest.fixture
def realdata_scannet() -> Path:
    root = realdata_root() / "scannet"
    if not (root / "scene0000_00_vert_all.npy").exists():
        pytest.skip(f"real ScanNet scans not present at {root}")
    return root


def pytest_configure(config: pytest.Config) -> None:
    # pytest-xdist's workers ignore SIGINT, and a child process inherits an ignored signal: the tests that
    # stop a command with Ctrl-C (SIGINT) need it to reach the command.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
