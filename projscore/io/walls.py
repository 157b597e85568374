"""``walls.json`` + ``walls.npz``: the WallSet artifact (schema ``walls/1``).

``walls.json`` is the human-readable half (one entry per wall: end points,
inward normal, height range, residual, inlier count, length); ``walls.npz``
holds the cell sets: ``thin_<i>`` and ``thick_<i>`` (n, 3) int32 voxel indices
per wall ``i`` and ``other`` (B_other), plus the grid (``voxel_size``,
``origin``); with ``walls.store_colours`` also ``thin_rgb_<i>`` (n, 3) float32,
the mean colour of each thin cell.  A segment that is not a wall (a door, a
furniture face: ``walls.surface_classes``) has ``surface_class`` in its JSON entry.  Both carry the schema tag and the same ``config_hash``; the
reader refuses a pair whose hashes differ (one half rewritten without the
other).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..types import Wall, WallSet
from . import check_schema, read_json, read_npz, validated, write_json_atomic, write_npz_atomic
from .artifact_names import ARTIFACTS

SCHEMA = "walls"
VERSION = 1


def _r(v: float) -> float:
    return round(float(v), 6)


def walls_json(walls: WallSet, config_hash: str = "", extra: dict | None = None) -> dict:
    """The JSON document of ``walls`` (floats rounded to the micrometre for stable text)."""
    doc = {
        "schema": f"{SCHEMA}/{VERSION}",
        "config_hash": config_hash,
        "voxel_size_m": _r(walls.voxel_size),
        "origin_m": [_r(v) for v in walls.origin],
        "floor_z_m": _r(walls.floor_z) if np.isfinite(walls.floor_z) else None,
        "other_cells": int(len(walls.other_ijk)),
        "walls": [
            {
                "id": i,
                "p0": [_r(v) for v in w.p0],
                "p1": [_r(v) for v in w.p1],
                "normal": [_r(v) for v in w.normal],
                "z_min_m": _r(w.z_min),
                "z_max_m": _r(w.z_max),
                "length_m": _r(w.length_m),
                "rms_m": _r(w.rms_m),
                "inliers": int(w.inliers),
                "thick_cells": int(len(w.thick_ijk)),
                **({} if w.surface_class == "wall" else {"surface_class": w.surface_class}),
            }
            for i, w in enumerate(walls.walls)
        ],
    }
    if extra:
        doc.update(extra)
    return doc


def save_walls(folder: str | Path, walls: WallSet, config_hash: str = "", extra: dict | None = None) -> None:
    """Write ``folder/walls.npz`` then ``folder/walls.json`` (each atomically)."""
    folder = Path(folder)
    arrays: dict[str, np.ndarray] = {
        "schema": np.array(f"{SCHEMA}/{VERSION}"),
        "config_hash": np.array(config_hash),
        "voxel_size": np.array(walls.voxel_size, dtype=np.float64),
        "origin": np.asarray(walls.origin, dtype=np.float64),
        "other": np.asarray(walls.other_ijk, dtype=np.int32).reshape(-1, 3),
    }
    for i, w in enumerate(walls.walls):
        arrays[f"thin_{i}"] = np.asarray(w.thin_ijk, dtype=np.int32).reshape(-1, 3)
        arrays[f"thick_{i}"] = np.asarray(w.thick_ijk, dtype=np.int32).reshape(-1, 3)
        if w.thin_rgb is not None:
            arrays[f"thin_rgb_{i}"] = np.asarray(w.thin_rgb, dtype=np.float32).reshape(-1, 3)
    write_npz_atomic(folder / ARTIFACTS["walls_cells"], arrays)
    write_json_atomic(folder / ARTIFACTS["walls"], walls_json(walls, config_hash, extra))


def walls_config_hash(folder: str | Path) -> str | None:
    """The ``config_hash`` recorded in ``folder/walls.json``, or None if absent or unreadable."""
    path = Path(folder) / ARTIFACTS["walls"]
    if not path.is_file():
        return None
    try:
        return str(read_json(path).get("config_hash", ""))
    except (InputError, AttributeError):
        return None


def _walls_document(jpath: Path) -> dict:
    doc = read_json(jpath)
    if not isinstance(doc, dict):
        raise InputError(f"{jpath}: expected a JSON object")
    check_schema(jpath, doc.get("schema"), SCHEMA, VERSION)
    if not isinstance(doc.get("walls"), list):
        raise InputError(f"{jpath}: expected a 'walls' list")
    return doc


def load_wall_lines(folder: str | Path) -> np.ndarray:
    """(n, 2, 2) float64 ``(p0, p1)`` of every wall in ``folder/walls.json``, metres (for drawing).

    Reads only the JSON half (schema-checked): figures need the lines, not the cell sets.
    """
    jpath = Path(folder) / ARTIFACTS["walls"]
    doc = _walls_document(jpath)
    try:
        lines = np.array([[w["p0"], w["p1"]] for w in doc["walls"]], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        lines = None
    if lines is None or (lines.size and lines.shape[1:] != (2, 2)):
        raise InputError(f"{jpath}: walls need p0 and p1 (2 floats each)")
    return lines.reshape(-1, 2, 2)


def load_walls(folder: str | Path) -> WallSet:
    """Read ``folder/walls.json`` + ``walls.npz`` back into a :class:`WallSet`."""
    folder = Path(folder)
    jpath, npath = folder / ARTIFACTS["walls"], folder / ARTIFACTS["walls_cells"]
    doc = _walls_document(jpath)
    data = read_npz(npath, required=("schema", "voxel_size", "origin", "other"))
    check_schema(npath, data["schema"], SCHEMA, VERSION)
    if str(data.get("config_hash", "")) != str(doc.get("config_hash", "")):
        raise InputError(f"{npath}: config hash differs from {jpath.name}; rerun the walls stage")
    walls = []
    try:
        for i, entry in enumerate(doc["walls"]):
            if entry.get("id", i) != i or isinstance(entry.get("id", i), bool):
                raise InputError(
                    f"{jpath}: wall {i} has id {entry.get('id')!r}; ids must be 0, 1, 2 ... in order"
                )
            thin, thick = data.get(f"thin_{i}"), data.get(f"thick_{i}")
            if thin is None or thick is None:
                raise InputError(f"{npath}: missing cell arrays of wall {i}")
            rgb = data.get(f"thin_rgb_{i}")
            if rgb is not None and rgb.shape != (thin.reshape(-1, 3).shape[0], 3):
                raise InputError(f"{npath}: thin_rgb_{i} has shape {rgb.shape}, not one colour per thin cell")
            with validated(jpath):
                wall = Wall(
                    p0=np.asarray(entry["p0"], dtype=np.float64),
                    p1=np.asarray(entry["p1"], dtype=np.float64),
                    normal=np.asarray(entry["normal"], dtype=np.float64),
                    z_min=float(entry["z_min_m"]),
                    z_max=float(entry["z_max_m"]),
                    thin_ijk=thin.astype(np.int32).reshape(-1, 3),
                    thick_ijk=thick.astype(np.int32).reshape(-1, 3),
                    rms_m=float(entry["rms_m"]),
                    inliers=int(entry["inliers"]),
                    surface_class=str(entry.get("surface_class", "wall")),
                    thin_rgb=None if rgb is None else rgb.astype(np.float32),
                )
            walls.append(wall)
    except (KeyError, TypeError, ValueError) as err:
        raise InputError(f"{jpath}: malformed wall entry ({err!r})") from None
    floor = doc.get("floor_z_m")
    with validated(npath):
        return WallSet(
            walls=tuple(walls),
            other_ijk=data["other"].astype(np.int32).reshape(-1, 3),
            voxel_size=float(data["voxel_size"]),
            origin=data["origin"].astype(np.float64),
            floor_z=float("nan") if floor is None else float(floor),
        )


MERGES_SCHEMA = "wall_merges"
MERGES_VERSION = 1


def save_wall_merges(folder: str | Path, walls: list[dict]) -> None:
    """Write ``folder/wall_merges.json``: per wall its ``pieces`` ([x0, y0, x1, y1] each, metres) and its
    ``gaps`` (``a``, ``b`` floor-plane ends, ``bridged``, ``reason``), for a method that merges pieces."""
    doc = {"schema": f"{MERGES_SCHEMA}/{MERGES_VERSION}", "walls": walls}
    write_json_atomic(Path(folder) / ARTIFACTS["wall_merges"], doc)


def load_wall_merges(folder: str | Path) -> list[dict] | None:
    """The ``walls`` list of ``folder/wall_merges.json``, or None where the method writes none."""
    path = Path(folder) / ARTIFACTS["wall_merges"]
    if not path.is_file():
        return None
    doc = read_json(path)
    check_schema(path, doc.get("schema") if isinstance(doc, dict) else None, MERGES_SCHEMA, MERGES_VERSION)
    walls = doc.get("walls")
    if not isinstance(walls, list) or not all(
        isinstance(w, dict) and isinstance(w.get("pieces"), list) and isinstance(w.get("gaps"), list)
        for w in walls
    ):
        raise InputError(f"{path}: 'walls' must be a list of objects with 'pieces' and 'gaps' lists")
    return walls
