"""The wall-finding section of report.md: how well each method's walls find the real walls."""

from __future__ import annotations

import pandas as pd

from ..methods import METHODS
from ..studies.wall_finding import BAND_M, COVERED_SHARE, TOLERANCE_M
from .tables import markdown_table

_COLUMNS = {
    "dataset": "dataset",
    "method": "method",
    "scenes": "scenes",
    "instances": "wall instances",
    "union_coverage": "union coverage",
    "instances_covered_share": "instances covered",
    "one_segment_recall": "one-segment recall",
    "segments_per_instance": "segments per instance",
    "precision_pct": "precision %",
    "recall_pct": "recall %",
    "f1_pct": "F1 %",
}
_DIGITS = {
    "scenes": 0,
    "instances": 0,
    "union_coverage": 3,
    "instances_covered_share": 3,
    "one_segment_recall": 3,
    "segments_per_instance": 2,
}


def wall_finding_markdown(table: pd.DataFrame, methods_table: pd.DataFrame | None) -> list[str]:
    """The section: the measures' rules, then one table for the run and one for the reference scans, with
    the methods' surfaces precision / recall / F1 (of the run; ``methods_table``) beside the run's rows."""
    if table is None or table.empty:
        return []
    out = [
        "## Wall finding",
        "",
        f"How well each method's walls find the real walls, in the projection band {BAND_M[0]:g}-{BAND_M[1]:g} m "
        f"above the floor: a truth point is covered by a wall segment within {TOLERANCE_M:g} m of its "
        "rectangle. *Union coverage*: covered truth points over all; *instances covered*: wall instances with "
        f"{COVERED_SHARE:.0%} of their points covered by some segment; *one-segment recall*: instances with "
        f"{COVERED_SHARE:.0%} covered by one single segment; *segments per instance*: segments that are the "
        "nearest cover of a fifth of an instance's covered points, per instance found. The truth is the exact "
        "walls for synthetic homes and, for real scans, the scans' own wall instance labels (instances of at "
        "least 300 points and 1 m); counts are pooled over the scenes (`wall_finding.csv`, per scene "
        "`wall_finding_scenes.csv`).",
        "",
    ]
    order = {m: i for i, m in enumerate(METHODS)}  # paper first, then the registry's order
    table = table.sort_values(
        ["source", "dataset", "method"], key=lambda c: c.map(order) if c.name == "method" else c
    )
    run_rows = table[table["source"] == "run"]
    if methods_table is not None and len(methods_table) and len(run_rows):
        pr = methods_table[["dataset", "method", "precision_pct", "recall_pct", "f1_pct"]]
        run_rows = run_rows.merge(pr, on=["dataset", "method"], how="left")
    for rows, title in (
        (run_rows, "This run"),
        (table[table["source"] == "reference"], "Real scans (reference runs)"),
    ):
        if rows.empty:
            continue
        columns = [c for c in _COLUMNS if c in rows.columns]
        out += [f"{title}:", "", markdown_table(rows, columns, [_COLUMNS[c] for c in columns], _DIGITS), ""]
    return out
