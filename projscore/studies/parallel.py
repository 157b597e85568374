"""Run independent pieces of the studies in forked worker processes, answers in the order asked.

The report's studies are pure functions of loaded runs; the pieces a report
computes for each scoring method (or each run) do not depend on each other.
:func:`in_processes` runs ``piece(item)`` for every item in up to ``workers``
processes forked from this one, so the children see everything loaded so far
(the paper run, the shared starts, the judged ground truths) without copying it,
and sends back only the answers.  The answers come back in the items' order, so
the report is the same bytes whatever the number of workers.  With one worker
(or one item) the pieces run here, in this process.  :func:`run_pieces` runs the
:class:`Pieces` of several studies in one such call.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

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


@dataclass(frozen=True)
class Pieces(Generic[R]):
    """A study split into independent calls and the function that puts their answers together, so that
    :func:`run_pieces` can hand the calls of several studies to the same workers (none waits for
    another study's slowest piece while a core is idle)."""

    calls: Sequence[Callable[[], Any]]
    """The pieces, each with no argument."""
    combine: Callable[[list[Any]], R]
    """The study's answer from the pieces' answers (in the calls' order)."""


def _call(piece: Callable[[], Any]) -> Any:
    return piece()


def _combined(studies: Sequence[Pieces], answers: Sequence[Any]) -> list[Any]:
    """Each study's :attr:`Pieces.combine` of its share of ``answers`` (all studies' calls in turn)."""
    out, at = [], 0
    for study in studies:
        out.append(study.combine(list(answers[at : at + len(study.calls)])))
        at += len(study.calls)
    return out


def run_pieces(*studies: Pieces, workers: int | None = None) -> list[Any]:
    """The answer of every study, their calls computed together by :func:`in_processes` in the order
    given (put the long ones first: the workers take the calls in turn)."""
    answers = in_processes(_call, [c for study in studies for c in study.calls], workers)
    return _combined(studies, answers)


def joined(studies: Sequence[Pieces], combine: Callable[[list[Any]], R]) -> Pieces[R]:
    """One study of several: their calls in turn; ``combine`` gets the list of their answers."""
    return Pieces(
        [c for study in studies for c in study.calls],
        lambda answers: combine(_combined(studies, answers)),
    )
