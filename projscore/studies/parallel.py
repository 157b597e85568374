"""Run independent pieces of the studies in forked worker processes, answers in the order asked.

The report's studies are pure functions of loaded runs; the pieces a report
computes for each scoring method (or each run) do not depend on each other.
:func:`in_processes` runs ``piece(item)`` for every item in up to ``workers``
processes forked from this one, so the children see everything loaded so far
(the paper run, the shared starts, the judged ground truths) without copying it,
and sends back only the answers.  The answers come back in the items' order, so
the report is the same bytes whatever the number of workers.  With one worker
(or one item) the pieces run here, in this process.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")

_asked: tuple[Callable[[Any], Any], Sequence[Any]] | None = None
"""The piece and items of the running :func:`in_processes` call, inherited by the forked workers."""


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _run_piece(i: int) -> Any:
    assert _asked is not None
    piece, items = _asked
    return piece(items[i])


def in_processes(piece: Callable[[T], R], items: Sequence[T], workers: int | None = None) -> list[R]:
    """``[piece(item) for item in items]``, computed in up to ``workers`` forked processes (default: the
    usable cores).  ``piece`` may be any callable (a closure too); its answers must pickle.  A piece that
    raises raises here; pieces asking for pieces of their own run those in their process."""
    global _asked
    workers = default_workers() if workers is None else workers
    nested = _asked is not None  # a piece asking for pieces runs them itself
    if nested or workers <= 1 or len(items) <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return [piece(item) for item in items]
    _asked = (piece, items)
    try:
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=context) as pool:
            return list(pool.map(_run_piece, range(len(items))))
    finally:
        _asked = None
