"""Read each artifact once while a long reader (the report) runs: ``with read_once(): ...``.

Inside the block, :class:`~projscore.io.scene_folder.SceneFolder`'s loads are
kept by file (path, size and modification time), so a study that asks for an
artifact another study has read gets the same value back without reading it
again.  A table comes back as a copy (callers may add columns); the other values
are shared and must be treated as read-only.  Outside the block nothing is kept.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")

_kept: dict[tuple, Any] | None = None


@contextlib.contextmanager
def read_once() -> Iterator[None]:
    """Keep every artifact loaded inside the block (nested blocks share the outer one's)."""
    global _kept
    if _kept is not None:
        yield
        return
    _kept = {}
    try:
        yield
    finally:
        _kept = None


def _stamp(path: Path) -> tuple[str, int, int] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (str(path), st.st_size, st.st_mtime_ns)


def kept(
    kind: str, paths: tuple[Path, ...], load: Callable[[], T], copy: Callable[[T], T] | None = None
) -> T:
    """``load()``, or inside :func:`read_once` the value already loaded from the same ``paths`` (``copy`` of it)."""
    if _kept is None:
        return load()
    stamps = tuple(_stamp(p) for p in paths)
    if any(s is None for s in stamps):
        return load()  # a missing file: let the loader raise its own error
    key = (kind, stamps)
    if key not in _kept:
        _kept[key] = load()
    value = _kept[key]
    return value if copy is None else copy(value)
