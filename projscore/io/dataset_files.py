"""Readers (and the synthetic writers' counterparts) of the files datasets ship.

The adapters in :mod:`projscore.datasets` parse what a dataset means; the bytes
are read here: text, JSON, CSV / TSV rows, whitespace-separated number tables,
``.npy`` arrays, headerless binary arrays and HDF5 datasets (PLY is in
:mod:`projscore.io.ply`).  Every problem reading a file (missing, not text, not
the format) is a one-line :class:`~projscore.errors.InputError` naming it.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import h5py
import numpy as np
import pandas as pd

from ..errors import input_error
from . import atomic_path


def require_file(path: Path, what: str) -> Path:
    """``path`` if it is a file, else an InputError saying which file is missing."""
    if not Path(path).is_file():
        raise input_error(path, f"missing {what}")
    return Path(path)


def read_text(
    path: str | Path, missing: str = "file not found", unreadable: str = "cannot read", errors: str = "strict"
) -> str:
    """A UTF-8 text file; ``missing`` / ``unreadable (reason)`` are the error messages."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8", errors=errors)
    except FileNotFoundError:
        raise input_error(path, missing) from None
    except (OSError, UnicodeDecodeError) as err:
        raise input_error(path, f"{unreadable} ({err})") from None


def text_rows(text: str, delimiter: str) -> list[list[str]]:
    """Rows of a CSV / TSV text (``csv`` module quoting rules)."""
    return list(csv.reader(text.splitlines(), delimiter=delimiter))


def read_csv_rows(path: str | Path) -> list[list[str]]:
    """Every row of a CSV file."""
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            return list(csv.reader(fh))
    except FileNotFoundError:
        raise input_error(path, "file not found") from None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise input_error(path, f"not a readable CSV file ({err})") from None


def read_csv_records(path: str | Path) -> tuple[list[str], list[dict[str, str]]]:
    """``(column names, rows as dicts)`` of a CSV file with a header line (no header: no columns)."""
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
            return list(reader.fieldnames or []), rows
    except FileNotFoundError:
        raise input_error(path, "file not found") from None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise input_error(path, f"not a readable CSV file ({err})") from None


def csv_text(rows: list[list[object]]) -> str:
    """CSV text of ``rows`` with ``\\n`` line ends."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def read_number_table(path: str | Path, kind: str = "file", expected: str = "lines of numbers") -> np.ndarray:
    """(N, C) float64 of a whitespace-separated number table (lines like ``x y z r g b``).

    ``kind`` names the file and ``expected`` its lines in the errors ("corrupt <kind>, expected <expected>").
    """
    path = Path(path)
    try:
        table = pd.read_csv(path, sep=r"\s+", header=None, dtype=np.float64, engine="c")
    except FileNotFoundError:
        raise input_error(path, "file not found") from None
    except pd.errors.EmptyDataError:
        raise input_error(path, f"empty {kind} (no rows)") from None
    except (ValueError, pd.errors.ParserError) as err:
        msg = str(err).splitlines()[0] if str(err) else "parse error"
        raise input_error(path, f"corrupt {kind}, expected {expected} ({msg})") from None
    except UnicodeDecodeError:
        raise input_error(path, f"corrupt {kind} (not text)") from None
    return table.to_numpy()


def check_npy_size(path: Path) -> None:
    """Refuse a ``.npy`` whose header declares more data than the file holds, before allocating it."""
    try:
        with open(path, "rb") as fh:
            version = np.lib.format.read_magic(fh)
            read_header = (
                np.lib.format.read_array_header_1_0
                if version == (1, 0)
                else np.lib.format.read_array_header_2_0
            )
            shape, _, dtype = read_header(fh)
            body = path.stat().st_size - fh.tell()
    except (ValueError, OSError, EOFError):
        return  # np.load names the problem
    need = math.prod(shape) * dtype.itemsize
    if not dtype.hasobject and need > body:
        raise input_error(
            path,
            f"truncated .npy file (the header declares shape {shape} of {dtype}, {need} bytes; the file holds {body})",
        )


def load_npy(path: Path, what: str) -> np.ndarray:
    """A ``.npy`` array (no pickles) or an InputError."""
    require_file(path, what)
    check_npy_size(path)
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as err:
        msg = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise input_error(path, f"not a readable .npy file ({msg})") from None
    if not isinstance(arr, np.ndarray):
        raise input_error(path, "not a .npy array (an .npz archive?)")
    return arr


def load_raw(path: Path, dtype: str, what: str, columns: int = 1) -> np.ndarray:
    """A headerless little-endian binary array of ``dtype``, reshaped to ``(-1, columns)``."""
    require_file(path, what)
    data = path.read_bytes()
    item = np.dtype(dtype).itemsize * columns
    if len(data) % item:
        raise input_error(
            path, f"size {len(data)} bytes is not a multiple of {item} ({columns} x {dtype}); truncated?"
        )
    arr = np.frombuffer(data, dtype=np.dtype(dtype).newbyteorder("<"))
    return arr.reshape(-1, columns) if columns > 1 else arr


def read_hdf5(path: Path) -> np.ndarray:
    """The array in the ``dataset`` dataset of an HDF5 file (Hypersim's layout)."""
    path = Path(path)
    if not path.is_file():
        raise input_error(path, "file not found")
    try:
        with h5py.File(path, "r") as fh:
            if "dataset" not in fh or not isinstance(fh["dataset"], h5py.Dataset):
                raise input_error(path, "HDF5 file has no dataset named 'dataset'")
            return np.asarray(fh["dataset"][()])
    except OSError as err:
        raise input_error(path, f"not a readable HDF5 file ({str(err).splitlines()[0]})") from None


def write_hdf5(path: Path, array: np.ndarray, compression: str | None = None, level: int = 4) -> None:
    """Write ``array`` as the ``dataset`` dataset of an HDF5 file, atomically and without timestamps.

    ``compression`` (e.g. ``"gzip"``, with byte shuffling) at ``level``; None stores it raw.
    """
    opts = {"compression": compression, "compression_opts": level, "shuffle": True} if compression else {}
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w", libver="earliest") as fh:
            fh.create_dataset("dataset", data=array, track_times=False, **opts)
