"""Studies split into pieces (projscore.studies.parallel.run_pieces): the answers of the plain calls, in order."""

from __future__ import annotations

from functools import partial

import pytest

from projscore.studies.parallel import Pieces, joined, run_pieces


def _square(x: int) -> int:
    return x * x


def _study(values: list[int]) -> Pieces[tuple[int, ...]]:
    """Squares of ``values``, one piece each, put together as a tuple."""
    return Pieces([partial(_square, v) for v in values], tuple)


@pytest.mark.parametrize("workers", [1, 2])
def test_each_study_gets_its_own_answers_in_order(workers):
    a, b, empty = _study([3, 1, 2]), _study([5]), _study([])
    both = joined([_study([4, 6]), _study([7])], lambda answers: answers)
    got = run_pieces(a, empty, b, both, workers=workers)
    assert got == [(9, 1, 4), (), (25,), [(16, 36), (49,)]]


def test_a_study_may_run_alone():
    assert run_pieces(_study(list(range(10))), workers=2) == [tuple(v * v for v in range(10))]
