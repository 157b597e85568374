"""CSV tables and Markdown table text for the report (stable row order and number format).

Floats are rounded to :data:`CSV_DIGITS` significant digits before they are
printed with ``%.6g``: a value half-way between two 6-digit numbers (common
on the synthetic homes' lattice, such as 1.834375) would otherwise print one
way or the other depending on its last binary digit, which differs between
machines.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..io import write_text_atomic

FLOAT_FORMAT = "%.6g"
CSV_DIGITS = 10
"""Significant digits floats are rounded to before printing: more than ``%.6g`` shows, far fewer than a
float64 holds, so that last-digit differences round away."""


def round_significant(values: np.ndarray, digits: int = CSV_DIGITS) -> np.ndarray:
    """``values`` rounded to ``digits`` significant digits and to 1e-12 (a computed 0 may come out as
    1e-17 elsewhere); NaN and inf unchanged."""
    v = np.round(np.asarray(values, dtype=np.float64), 12)
    out = v.copy()
    ok = np.isfinite(v) & (v != 0)
    scale = 10.0 ** (digits - 1 - np.floor(np.log10(np.abs(v[ok]))))
    out[ok] = np.round(v[ok] * scale) / scale
    return out + 0.0  # -0.0 (a tiny negative rounded) prints as 0


def write_csv(df: pd.DataFrame, path: str | Path) -> Path:
    """Write ``df`` as CSV (no index, floats rounded to :data:`CSV_DIGITS` then ``%.6g``, ``\\n`` line ends)
    atomically; return the path."""
    df = df.copy()
    for col in df.columns:
        if pd.api.types.is_float_dtype(df[col]):
            df[col] = round_significant(df[col].to_numpy())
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
