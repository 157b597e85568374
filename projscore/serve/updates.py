"""The update log of one served scene: every acknowledged map change, in order, beside its ``map.npz``.

The log is the folder ``RUN/<dataset>/<scene>/serve_updates/``: entry ``n`` (the change that made map
version ``n`` from version ``n - 1``; version 0 is ``map.npz``) is the file ``NNNNNN.npz``, written to a
temporary name, fsync'd, renamed into place and its folder fsync'd, so an entry is either whole or absent
after a crash, and an acknowledged one survives ``kill -9``.  Each entry names the SHA-256 of the
``map.npz`` it was made on: a log of another map is refused, never replayed onto this one.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io import atomic_path, npz_bytes, read_npz
from ..live.changes import CellChanges

LOG_DIR = "serve_updates"
"""The log's folder name inside the scene folder."""
SCHEMA = "serve_update/1"
_ENTRY = re.compile(r"^(\d{6})\.npz$")
_ARRAYS = ("set_ijk", "set_mean", "set_cov", "set_count", "set_semantic", "set_instance", "removed_ijk")


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class UpdateLog:
    """The append-only log of the scene folder ``scene_dir`` for the base map of SHA-256 ``base_sha256``."""

    def __init__(self, scene_dir: str | Path, base_sha256: str) -> None:
        self.dir = Path(scene_dir) / LOG_DIR
        self.base_sha256 = base_sha256

    def entry_path(self, version: int) -> Path:
        return self.dir / f"{version:06d}.npz"

    def versions(self) -> list[int]:
        """The versions logged, ascending; InputError when one is missing in between."""
        if not self.dir.is_dir():
            return []
        found = sorted(int(m.group(1)) for p in self.dir.iterdir() if (m := _ENTRY.match(p.name)))
        if found != list(range(1, len(found) + 1)):
            missing = sorted(set(range(1, max(found) + 1)) - set(found))
            raise InputError(f"{self.dir}: update log has a gap (missing version {missing[0]})")
        return found

    def append(self, version: int, changes: CellChanges) -> Path:
        """Write entry ``version`` (durable when this returns); InputError if it exists already."""
        path = self.entry_path(version)
        if path.exists():
            raise InputError(f"{path}: update log entry exists already (the log is append-only)")
        arrays = {name: np.asarray(getattr(changes, name)) for name in _ARRAYS}
        arrays.update(
            schema=np.array(SCHEMA),
            version=np.array(version, dtype=np.int64),
            base_sha256=np.array(self.base_sha256),
            floor_z=np.array(np.nan if changes.floor_z is None else changes.floor_z, dtype=np.float64),
        )
        self.dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            tmp.write_bytes(npz_bytes(arrays))
        _fsync_dir(self.dir)
        return path

    def read(self, version: int) -> CellChanges:
        """Entry ``version`` as the change it logged; InputError naming the file when it is not this log's."""
        path = self.entry_path(version)
        data = read_npz(path, required=("schema", "version", "base_sha256", "floor_z", *_ARRAYS))
        if str(data["schema"]) != SCHEMA:
            raise InputError(f"{path}: schema is {str(data['schema'])!r}, expected {SCHEMA!r}")
        if int(data["version"]) != version:
            raise InputError(f"{path}: holds version {int(data['version'])}, expected {version}")
        if str(data["base_sha256"]) != self.base_sha256:
            raise InputError(
                f"{path}: update log was made on another map.npz (move {self.dir} away to serve the map as it is)"
            )
        floor_z = float(data["floor_z"])
        return CellChanges(
            data["set_ijk"].astype(np.int32).reshape(-1, 3),
            data["set_mean"].astype(np.float32).reshape(-1, 3),
            data["set_cov"].astype(np.float32).reshape(-1, 6),
            data["set_count"].astype(np.uint32).reshape(-1),
            data["set_semantic"].astype(np.uint16).reshape(-1),
            data["set_instance"].astype(np.uint32).reshape(-1),
            data["removed_ijk"].astype(np.int32).reshape(-1, 3),
            None if np.isnan(floor_z) else floor_z,
        )
