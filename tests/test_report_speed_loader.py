"""Loading a scene's surfaces in grid order (projscore.studies.loader.in_grid_order) against pandas' stable sort."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from projscore.studies.loader import in_grid_order


def _table(rng: np.random.Generator, n: int, ordered: bool) -> pd.DataFrame:
    """Grid rows with repeated (iy, ix, k) keys (ties), in grid order or shuffled; ``row`` tells them apart."""
    keys = np.column_stack([rng.integers(0, 4, n), rng.integers(0, 4, n), rng.integers(0, 3, n)])
    if ordered:
        keys = keys[np.lexsort((keys[:, 2], keys[:, 1], keys[:, 0]))]
    return pd.DataFrame({"iy": keys[:, 0], "ix": keys[:, 1], "k": keys[:, 2], "row": np.arange(n)})


@pytest.mark.parametrize("ordered", [True, False])
@pytest.mark.parametrize("n", [0, 1, 2, 60])
def test_grid_order_is_the_stable_sort(ordered, n):
    rng = np.random.default_rng(n)
    table = _table(rng, n, ordered)
    want = table.sort_values(["iy", "ix", "k"], kind="stable").reset_index(drop=True)
    pd.testing.assert_frame_equal(in_grid_order(table), want, check_exact=True)
    shifted = table.set_axis(np.arange(n) + 5)  # an index that is not 0..n-1 comes back fresh
    pd.testing.assert_frame_equal(in_grid_order(shifted), want, check_exact=True)
