"""The realism table as markdown: one column per dataset, scene mean (min–max over scenes)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from ..studies.distance import DISTANCE_LIMIT_M
from ..studies.realism import CROSSING_COLUMN, DISTANCE_COLUMN, GAIN_COLUMN, GAIN_RADII_M, TABLE_RADII_M

_ROWS: tuple[tuple[str, str, str], ...] = (
    ("observed floor area (m²)", "floor_area_m2", "{:.1f}"),
    ("reachable share of it", "reachable_share", "{:.2f}"),
    ("walls per scene", "walls", "{:.1f}"),
    ("wall length per scene (m)", "wall_length_m", "{:.1f}"),
    ("free share of band wall (map)", "free_wall_share", "{:.2f}"),
    ("free share of band wall (ground truth)", "gt_free_wall_share", "{:.2f}"),
    ("median best score, reachable cells", "median_best_score", "{:.2f}"),
    ("90th pct best score, reachable cells", "p90_best_score", "{:.2f}"),
    ("share of reachable cells with a success", "success_cell_share", "{:.2f}"),
    ("same, within scenes that have one", "success_cell_share_where_any", "{:.2f}"),
    ("band wall found by a segment (≤ 0.1 m)", "wall_found_share", "{:.2f}"),
    ("segments per labelled wall instance", "segments_per_wall", "{:.2f}"),
)


def _cell(rec: pd.Series, key: str, fmt: str) -> str:
    v = rec.get(key, float("nan"))
    if not np.isfinite(v):
        return "—"
    lo, hi = rec.get(f"{key}_min", np.nan), rec.get(f"{key}_max", np.nan)
    if np.isfinite(lo) and np.isfinite(hi) and rec.get("scenes", 1) > 1:
        return f"{fmt.format(v)} ({fmt.format(lo)}–{fmt.format(hi)})"
    return fmt.format(v)


def realism_markdown(table: pd.DataFrame, radii_m: Sequence[float] = TABLE_RADII_M) -> str:
    """The dataset table as markdown: one column per dataset, scene mean (min–max over scenes)."""
    if table.empty:
        return "(no scored scenes)\n"
    cols = [str(d) for d in table["dataset"]]
    lines = ["| statistic | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    recs = [table.iloc[i] for i in range(len(table))]
    lines.append("| scenes | " + " | ".join(f"{int(r['scenes'])}" for r in recs) + " |")
    for label, key, fmt in _ROWS:
        lines.append(f"| {label} | " + " | ".join(_cell(r, key, fmt) for r in recs) + " |")
    lines.append(
        "| best score, pooled median / 90th pct | "
        + " | ".join(f"{r['pooled_median_best_score']:.2f} / {r['pooled_p90_best_score']:.2f}" for r in recs)
        + " |"
    )
    lines.append(
        "| share of scenes with no success | "
        + " | ".join(f"{r['no_success_share']:.2f}" for r in recs)
        + " |"
    )
    for rad in radii_m:
        key = f"success_pct_{rad:g}m"
        lines.append(
            f"| search-radius success at {rad:g} m (%) | " + " | ".join(f"{r[key]:.0f}" for r in recs) + " |"
        )
    lo, hi = GAIN_RADII_M
    lines.append(
        f"| success gained from {lo:g} to {hi:g} m (points) | "
        + " | ".join(_signed(r.get(GAIN_COLUMN, float("nan"))) for r in recs)
        + " |"
    )
    lines.append(
        "| driven distance at the largest radius (m) | "
        + " | ".join(_metres(r.get(DISTANCE_COLUMN, float("nan"))) for r in recs)
        + " |"
    )
    lines.append(
        f"| radius where the driven distance reaches {DISTANCE_LIMIT_M:g} m (m) | "
        + " | ".join(_metres(r.get(CROSSING_COLUMN, float("nan")), never="never") for r in recs)
        + " |"
    )
    return "\n".join(lines) + "\n"


def _metres(v: float, never: str = "—") -> str:
    return f"{v:.2f}" if np.isfinite(v) else never


def _signed(points: float) -> str:
    return f"{points:+.0f}" if np.isfinite(points) else "—"
