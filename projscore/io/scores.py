"""``scores.npz`` (schema ``scores/1``) and ``surfaces.parquet``: the score grid artifacts."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..types import ScoreGrid
from . import atomic_path, check_schema, read_npz, validated, write_npz_atomic

if TYPE_CHECKING:  # pandas and pyarrow load with the first surfaces table, not with the score grid
    import pandas as pd
    import pyarrow as pa

SCHEMA = "scores"
VERSION = 1
SURFACE_COLUMNS: tuple[str, ...] = (
    ("ix", "iy", "k", "x", "y", "yaw_rad", "wall_id")
    + tuple(f"c{i}{a}" for i in range(4) for a in "xyz")
    + ("area_m2", "diagonal_m", "distance_m", "incidence_rad", "score")
)
"""The columns of ``surfaces.parquet``, in order (the table of :func:`projscore.score.score_grid`)."""
SURFACE_CORNER_COLUMNS: tuple[str, ...] = tuple(
    c for c in SURFACE_COLUMNS if len(c) == 3 and c[0] == "c" and c[1].isdigit()
)
"""Rectangle corner columns ``c0x c0y c0z ... c3z``: bottom-left, bottom-right, top-right, top-left."""
SURFACE_INTEGER_COLUMNS: tuple[str, ...] = ("ix", "iy", "k", "wall_id")
"""Columns that must hold integers (grid indices, yaw index, wall id)."""


def save_score_grid(path: str | Path, grid: ScoreGrid, config_hash: str = "") -> None:
    """Write ``grid`` to ``path`` atomically and deterministically."""
    write_npz_atomic(
        path,
        {
            "schema": np.array(f"{SCHEMA}/{VERSION}"),
            "config_hash": np.array(config_hash),
            "origin_xy": np.asarray(grid.origin_xy, dtype=np.float64),
            "step_m": np.array(grid.step_m, dtype=np.float64),
            "yaw_rad": np.asarray(grid.yaw_rad, dtype=np.float64),
            "score": np.asarray(grid.score, dtype=np.float32),
            "wall_id": np.asarray(grid.wall_id, dtype=np.int16),
        },
    )


def load_score_grid(path: str | Path) -> ScoreGrid:
    """Read a ``scores.npz``; a wrong schema or inconsistent shapes raise InputError naming the file."""
    path = Path(path)
    data = read_npz(path, required=("schema", "origin_xy", "step_m", "yaw_rad", "score", "wall_id"))
    check_schema(path, data["schema"], SCHEMA, VERSION)
    score, wall_id, yaw = data["score"], data["wall_id"], data["yaw_rad"]
    if score.ndim != 3:
        raise InputError(f"{path}: score must be (H, W, K), got shape {score.shape}")
    if wall_id.shape != score.shape or yaw.shape != (score.shape[2],):
        raise InputError(
            f"{path}: inconsistent shapes score {score.shape}, wall_id {wall_id.shape}, yaw_rad {yaw.shape}"
        )
    if data["origin_xy"].shape != (2,) or data["step_m"].shape != ():
        raise InputError(f"{path}: origin_xy must be (2,) and step_m a scalar")
    with validated(path):
        return ScoreGrid(
            origin_xy=data["origin_xy"].astype(np.float64),
            step_m=float(data["step_m"]),
            yaw_rad=yaw.astype(np.float64),
            score=score.astype(np.float32),
            wall_id=wall_id.astype(np.int16),
        )


def score_config_hash(path: str | Path) -> str | None:
    """The config hash stored in a ``scores.npz`` (None if absent or unreadable)."""
    try:
        data = read_npz(path)
    except InputError:
        return None
    return str(data["config_hash"]) if "config_hash" in data else None


def save_surfaces(path: str | Path, table: pd.DataFrame) -> None:
    """Write the surfaces table as Parquet (rows in the given order, no index, fixed metadata)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrow = pa.Table.from_pandas(table.reset_index(drop=True), preserve_index=False)
    arrow = arrow.replace_schema_metadata(None)
    with atomic_path(path) as tmp:
        pq.write_table(arrow, tmp, compression="zstd")


def _numbers(column: pa.ChunkedArray) -> np.ndarray:
    """A numeric Arrow column without nulls as numpy, read from its buffers (``to_numpy`` loads pandas)."""
    dtype = np.dtype(column.type.to_pandas_dtype())
    parts = [
        np.frombuffer(ch.buffers()[1], dtype=dtype)[ch.offset : ch.offset + len(ch)]
        for ch in column.chunks
        if len(ch)
    ]
    return np.concatenate(parts) if parts else np.empty(0, dtype)


def _check_surface_columns(path: Path, table: pa.Table) -> None:
    """The column checks of a surfaces table, on its Arrow columns (the stored types, before any conversion)."""
    import pyarrow.types as pat

    names = set(table.column_names)
    missing = [c for c in SURFACE_COLUMNS if c not in names]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    col = table.column
    not_int = [c for c in SURFACE_INTEGER_COLUMNS if not pat.is_integer(col(c).type) or col(c).null_count]
    if not_int:
        raise InputError(f"{path}: column(s) {', '.join(not_int)} must hold integers")
    real = [c for c in SURFACE_COLUMNS if c not in SURFACE_INTEGER_COLUMNS]
    not_real = [c for c in real if not pat.is_floating(col(c).type)]
    if not_real:
        raise InputError(f"{path}: column(s) {', '.join(not_real)} must hold real numbers")
    bad = [c for c in real if col(c).null_count or not np.isfinite(_numbers(col(c))).all()]
    if bad:
        raise InputError(f"{path}: column(s) {', '.join(bad)} hold NaN or infinite values")


def _read_surfaces_table(path: Path) -> pa.Table:
    import pyarrow.parquet as pq

    if not path.is_file():
        raise InputError(f"{path}: file not found")
    try:
        with pq.ParquetFile(path) as file:  # not pq.read_table, which loads pandas
            return file.read()
    except Exception as err:  # pyarrow raises several types for a corrupt file
        msg = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise InputError(f"{path}: not a readable Parquet file ({msg})") from None


def load_surfaces(path: str | Path) -> pd.DataFrame:
    """Read a ``surfaces.parquet`` as stored; every column of :data:`SURFACE_COLUMNS` must be there."""
    path = Path(path)
    table = _read_surfaces_table(path)
    _check_surface_columns(path, table)
    return table.to_pandas()


def load_surface_row(path: str | Path, ix: int, iy: int, k: int) -> dict[str, Any] | None:
    """The first row of ``surfaces.parquet`` at grid cell (``ix``, ``iy``) and yaw ``k`` (None if none).

    Reads the table with pyarrow alone (no pandas): a grid lookup needs one
    row.  The whole table is checked as :func:`load_surfaces` checks it.
    """
    path = Path(path)
    table = _read_surfaces_table(path)
    _check_surface_columns(path, table)
    col = table.column
    hit = np.flatnonzero(
        (_numbers(col("ix")) == ix) & (_numbers(col("iy")) == iy) & (_numbers(col("k")) == k)
    )
    if len(hit) == 0:
        return None
    return table.slice(int(hit[0]), 1).to_pylist()[0]
