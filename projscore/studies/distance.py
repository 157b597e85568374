"""The driven-distance study (paper 4.3, Figure 3b).

For the same starts and selections as the search-radius study
(:func:`projscore.studies.search_radius.select_poses`), the mean distance from
the start to the selected pose as a function of the search radius, measured in
the row's metric: straight line (``euclidean``, as in the paper) or driven
path over the reachability map (``geodesic``).  Starts with no scoring pose
within the radius have no selected pose and are left out of the mean; their
number is reported (``n`` - ``n_found``).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

DISTANCE_LIMIT_M = 2.5
"""The paper's largest acceptable mean driving distance (to keep the user in the camera's view), metres."""


def distance_table(selections: pd.DataFrame) -> pd.DataFrame:
    """Figure 3b as a tidy table: dataset, metric, radius_m, mean_distance_m, n_found, n (stable order)."""
    cols = ["dataset", "metric", "radius_m", "mean_distance_m", "n_found", "n"]
    if selections.empty:
        return pd.DataFrame(columns=cols)
    g = selections.groupby(["dataset", "metric", "radius_m"], sort=True)
    out = g.agg(
        mean_distance_m=("distance_m", "mean"),
        n_found=("found", "sum"),
        n=("found", "size"),
    ).reset_index()
    out["n_found"] = out["n_found"].astype(np.int64)
    return out[cols].reset_index(drop=True)


def first_radius_reaching(table: pd.DataFrame, value_col: str, threshold: float) -> pd.DataFrame:
    """Per (dataset, metric), the smallest radius whose ``value_col`` is >= ``threshold`` (NaN = never)."""
    rows = []
    for (dataset, metric), grp in table.groupby(["dataset", "metric"], sort=True):
        grp = grp.sort_values("radius_m")
        hit = grp[grp[value_col] >= threshold]
        rows.append(
            {
                "dataset": dataset,
                "metric": metric,
                "radius_m": float(hit["radius_m"].iloc[0]) if len(hit) else float("nan"),
            }
        )
    return pd.DataFrame(rows, columns=["dataset", "metric", "radius_m"])
