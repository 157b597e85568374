"""Artifact I/O: atomic, deterministic writes and schema-checked reads.

Every artifact is written to a hidden temporary name in its final folder and
renamed into place (``os.replace``), so a killed run never leaves a
half-written file under a real name.  ``.npz`` files are written with fixed
zip timestamps so that the same arrays always give the same bytes.
Artifact-specific readers and writers live in the submodules
(``maps``, ``walls``, ``reach``, ``scores``, ``ground_truth``, ``ply``); artifact
file names and the per-scene load/save methods are in ``scene_folder``.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import secrets
import zipfile
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, ProjscoreError, input_error

TMP_MARK = ".tmp-"
"""Temporary artifacts are named ``.<name>.tmp-<random><suffix>``."""


def temp_path_for(path: Path) -> Path:
    """A hidden temporary path beside ``path`` that keeps its suffix."""
    path = Path(path)
    return path.with_name(f".{path.stem}{TMP_MARK}{secrets.token_hex(4)}{path.suffix}")


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path; on success rename it to ``path``, else delete it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_path_for(path)
    try:
        yield tmp
        if not tmp.exists():
            raise RuntimeError(f"nothing was written to {tmp}")
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(path: str | Path, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def _json_default(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, Path):
        return str(v)
    raise TypeError(f"not JSON serialisable: {type(v).__name__}")


def dumps_json(obj: Any) -> str:
    """Stable JSON text (sorted keys, 2-space indent, trailing newline)."""
    return json.dumps(obj, indent=2, sort_keys=True, default=_json_default, allow_nan=True) + "\n"


def write_json_atomic(path: str | Path, obj: Any) -> None:
    write_text_atomic(path, dumps_json(obj))


def read_json(path: str | Path) -> Any:
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise input_error(path, "file not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise input_error(path, f"not valid JSON ({err})") from None


def read_json_object(path: str | Path) -> dict[str, Any]:
    """A JSON file that must hold an object (``summary.json``, ``timing.json`` ...)."""
    doc = read_json(path)
    if not isinstance(doc, dict):
        raise input_error(path, f"expected a JSON object, got {type(doc).__name__}")
    return doc


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """A deterministic ``.npz`` (zip of ``.npy``) holding ``arrays`` in key order."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            arr = np.asarray(arrays[name])
            if arr.dtype == object:
                raise TypeError(f"array {name!r} has dtype object; npz artifacts hold no pickles")
            member = io.BytesIO()
            np.lib.format.write_array(
                member, arr if arr.flags.c_contiguous else arr.copy(), allow_pickle=False
            )
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, member.getvalue(), compresslevel=6)
    return buf.getvalue()


def write_npz_atomic(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    write_bytes_atomic(path, npz_bytes(arrays))


def read_npz(path: str | Path, required: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Load every array of an ``.npz`` (no pickles); check that ``required`` keys exist.

    Each member is decompressed once and read whole, so that zipfile checks its CRC-32
    (``np.load`` reads the arrays without checking it).
    """
    path = Path(path)
    if path.is_file() and not zipfile.is_zipfile(path):
        raise input_error(path, "not a readable .npz archive (no zip archive inside)")
    out: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(path) as archive:
            for name in archive.namelist():
                key = name[: -len(".npy")] if name.endswith(".npy") else name
                member = io.BytesIO(archive.read(name))
                out[key] = np.lib.format.read_array(member, allow_pickle=False)
    except FileNotFoundError:
        raise input_error(path, "file not found") from None
    except (ValueError, OSError, zipfile.BadZipFile, EOFError, zlib.error) as err:
        raise input_error(path, f"not a readable .npz archive ({err})") from None
    missing = [k for k in required if k not in out]
    if missing:
        raise input_error(path, f"missing array(s) {', '.join(missing)}")
    return out


@contextlib.contextmanager
def validated(path: str | Path) -> Iterator[None]:
    """Name ``path`` in the validation errors of the types built inside (their ``__post_init__`` checks)."""
    try:
        yield
    except InputError:
        raise
    except ProjscoreError as err:
        raise InputError(f"{path}: {err}") from None


def check_schema(path: Path, found: Any, kind: str, version: int) -> None:
    """Raise if an artifact's schema tag is not ``kind`` at ``version``."""
    want = f"{kind}/{version}"
    if isinstance(found, np.ndarray):
        found = str(found)
    if found != want:
        raise InputError(f"{path}: schema is {found!r}, expected {want!r}")


def clean_stale_temporaries(folder: str | Path) -> int:
    """Delete temporary artifacts left by a killed run below ``folder``; return the count."""
    n = 0
    folder = Path(folder)
    if not folder.exists():
        return 0
    for p in folder.rglob(f".*{TMP_MARK}*"):
        if p.is_file():
            p.unlink(missing_ok=True)
            n += 1
    return n
