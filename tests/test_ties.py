"""The study's discrete decisions do not flip when a score or a corner moves by its last digits."""

from __future__ import annotations

import numpy as np
import pandas as pd

from projscore.config import StudyConfig
from projscore.report.tables import round_significant, write_csv
from projscore.studies.loader import SURFACE_CORNER_COLUMNS
from projscore.studies.surfaces_pr import candidate_surfaces, merge_surfaces
from projscore.studies.ties import above, first_best, tied_scores


def nudged(values, steps):
    """``values`` moved by ``steps`` ulp each (negative: down)."""
    out = np.array(values, dtype=np.float64)
    for i, s in enumerate(steps):
        for _ in range(abs(s)):
            out[i] = np.nextafter(out[i], np.inf if s > 0 else -np.inf)
    return out


def test_ties_and_thresholds_ignore_last_digits():
    v = np.array([3.0, 1.0, 3.0, 2.0])
    for steps in ([0, 0, 0, 0], [-2, 0, 3, 0], [4, 0, -4, 0]):
        w = nudged(v, steps)
        assert first_best(w) == 0  # the two 3s are tied: the first wins whatever their last digits
        np.testing.assert_array_equal(above(w, 2.0), [True, False, True, False])
        np.testing.assert_array_equal(above(nudged([2.0], steps[:1]), 2.0), [False])
        t = tied_scores(w)
        assert t[0] == t[2] and t[3] < t[0] and t[1] < t[3]
    assert above(np.array([2.0 + 1e-6]), 2.0)[0]  # a real difference still counts


def rect(u0, u1, z0, z1, score, ix):
    corners = [(u1, 0.0, z0), (u0, 0.0, z0), (u0, 0.0, z1), (u1, 0.0, z1)]
    row = dict(zip(SURFACE_CORNER_COLUMNS, np.ravel(corners)))
    row.update(ix=ix, iy=0, k=0, wall_id=0, score=score, area_m2=(u1 - u0) * (z1 - z0), diagonal_m=1.0)
    return row


def test_merge_of_rectangles_overlapping_by_exactly_the_threshold_is_stable():
    # B overlaps A by 1/3 of A's width: IoU = (2/3) / (4/3) = 0.5 exactly, the default merge threshold.
    rows = [
        rect(0.0, 1.0, 1.0, 1.5, 5.0, 0),
        rect(1 / 3, 4 / 3, 1.0, 1.5, 5.0, 1),
        rect(2.0, 3.0, 1.0, 1.5, 1.0, 2),
    ]
    base = pd.DataFrame(rows)
    want = merge_surfaces(base, 0.5)
    assert list(want["n_merged"]) == [1, 1, 1]  # IoU equal to the threshold is not above it
    for steps in ([1, -1], [-2, 2], [3, 0]):
        moved = base.copy()
        moved["c0x"] = nudged(base["c0x"], steps + [0])
        moved["c1x"] = nudged(base["c1x"], steps[::-1] + [0])
        moved["score"] = nudged(base["score"], steps[::-1] + [0])
        got = merge_surfaces(moved, 0.5)
        assert list(got["n_merged"]) == [1, 1, 1]
        assert list(np.round(got["c1x"], 9)) == list(np.round(want["c1x"], 9))  # the same order: A, B, C
    # The median rule: scores equal to the median up to last digits are not above it.
    s = pd.DataFrame(
        [rect(0, 1, 0, 1, v, i) for i, v in enumerate(nudged([1.0, 2.0, 2.0, 2.0, 3.0], [0, 1, -1, 2, 0]))]
    )
    assert list(candidate_surfaces(s)["score"]) == [3.0]
    assert len(merge_surfaces(candidate_surfaces(s), StudyConfig().pr_merge_iou)) == 1


def test_csv_numbers_print_the_same_whatever_their_last_digits(tmp_path):
    values = [1.834375, 0.0, 2.5e-7, -0.125, 123456.75]
    texts = set()
    for steps in ([0] * 5, [1, 1, 1, 1, 1], [-1, -1, -1, -1, -1], [3, 2, -3, 2, -2]):
        moved = nudged(values, steps)
        if steps[1] < 0:
            moved[1] = -5e-17  # a computed zero elsewhere
        write_csv(pd.DataFrame({"v": moved}), tmp_path / "t.csv")
        texts.add((tmp_path / "t.csv").read_text())
    assert len(texts) == 1
    assert texts.pop().splitlines()[1:3] == ["1.83438", "0"]
    np.testing.assert_array_equal(
        round_significant(np.array([np.nan, np.inf, 0.1 + 0.2])), [np.nan, np.inf, 0.3]
    )
