"""CSV tables and Markdown table text for the report (stable row order and number format)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd

from ..io import write_text_atomic

FLOAT_FORMAT = "%.6g"


def write_csv(df: pd.DataFrame, path: str | Path) -> Path:
    """Write ``df`` as CSV (no index, ``%.6g`` floats, ``\\n`` line ends) atomically; return the path."""
    text = df.to_csv(index=False, float_format=FLOAT_FORMAT, lineterminator="\n")
    write_text_atomic(path, text)
    return Path(path)


def fmt(value: object, digits: int = 1) -> str:
    """A number for a Markdown cell: fixed ``digits``, ``n/a`` for NaN / None."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (int,)) and not isinstance(value, bool):
        return str(value)
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(v):
        return "n/a"
    if v.is_integer() and digits == 0:
        return str(int(v))
    return f"{v:.{digits}f}"


def markdown_table(
    df: pd.DataFrame,
    columns: Sequence[str],
    headers: Sequence[str] | None = None,
    digits: Mapping[str, int] | None = None,
) -> str:
    """A GitHub Markdown table of ``columns`` of ``df`` (numbers via :func:`fmt`)."""
    headers = list(headers or columns)
    digits = dict(digits or {})
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    for _, row in df.iterrows():
        cells = []
        for c in columns:
            v = row[c]
            cells.append(fmt(v, digits.get(c, 1)) if not isinstance(v, str) else v)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
