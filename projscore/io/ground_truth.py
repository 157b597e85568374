"""``ground_truth.json`` + ``ground_truth_masks.npz``: free projection regions per wall (schema ``ground_truth/1``).

A synthetic scene's dataset folder holds the pair (``projscore synth`` writes
it), ``build-maps`` copies it into the run's scene folder, and the studies read
it as a :class:`GroundTruth`.  :func:`read_ground_truth_document` is the one
reader of the files: it checks the schema tag, every wall entry (``p0``,
``p1``, ``normal`` two floats each, ``z_min_m`` not above ``z_max_m``, a
``mask_key``, an optional ``blocked`` list of ``{reason, u0_m, u1_m, z0_m,
z1_m}`` rectangles) and that every wall's mask exists and is 2-D.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from . import check_schema, read_json, read_npz, write_json_atomic, write_npz_atomic
from .artifact_names import ARTIFACTS

SCHEMA = "ground_truth"
VERSION = 1


@dataclass(frozen=True)
class BlockedRect:
    """A rectangle of a wall face that is not free, and why (a synthetic scene's ``blocked`` entry)."""

    reason: str
    """Opening kind (``door``, ``doorway``, ``window``), scan defect (``unscanned_wall``, ``wall_cut``)
    or the name of the object in front of the face (``picture``, ``wardrobe``...)."""
    u0_m: float
    """Start along the wall (p0 -> p1), metres."""
    u1_m: float
    z0_m: float
    """Bottom, metres (absolute height, like ``z_min_m``)."""
    z1_m: float


@dataclass(frozen=True)
class GroundTruthWall:
    """One ground-truth wall and its free-projection mask (the ``ground_truth/1`` structure)."""

    wall_id: int
    p0: np.ndarray
    """(2,) float64 wall start on the floor plane, metres; u runs p0 -> p1."""
    p1: np.ndarray
    """(2,) float64 wall end, metres."""
    normal: np.ndarray
    """(2,) float64 unit normal pointing into the room."""
    z_min_m: float
    z_max_m: float
    resolution_m: float
    """Mask cell edge, metres."""
    mask: np.ndarray
    """(n_v, n_u) bool: cell [iv, iu] covers u in [iu, iu+1)*res, z in z_min + [iv, iv+1)*res; True = free."""
    blocked: tuple[BlockedRect, ...] = ()
    """Why cells are not free (synthetic ground truth); empty when unknown."""
    obstruction: np.ndarray | None = None
    """(n_v, n_u) uint16 NYU40 class of the points obstructing each cell, 0 = none (real scans); or None."""
    suitable: np.ndarray | None = None
    """(n_v, n_u) bool: True where the wall's finish suits a projected image (painted synthetic walls,
    the ``appearance`` mask); None when the finish is unknown."""

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))

    @property
    def direction(self) -> np.ndarray:
        """(2,) unit vector p0 -> p1."""
        d = self.p1 - self.p0
        return d / max(float(np.linalg.norm(d)), 1e-12)


@dataclass(frozen=True)
class GroundTruth:
    """Ground truth of one scene: the free projection regions of every real wall."""

    scene_id: str
    walls: tuple[GroundTruthWall, ...]


def ground_truth_paths(folder: str | Path) -> tuple[Path, Path]:
    """``(ground_truth.json, ground_truth_masks.npz)`` of a scene folder."""
    folder = Path(folder)
    return folder / ARTIFACTS["ground_truth"], folder / ARTIFACTS["ground_truth_masks"]


def has_ground_truth(folder: str | Path) -> bool:
    """True when both ground-truth files exist in ``folder``."""
    return all(p.is_file() for p in ground_truth_paths(folder))


def save_ground_truth(folder: str | Path, doc: dict[str, Any], masks: dict[str, np.ndarray]) -> None:
    """Write the masks, then the JSON document (each atomically) into ``folder``."""
    json_path, masks_path = ground_truth_paths(folder)
    write_npz_atomic(masks_path, masks)
    write_json_atomic(json_path, doc)


def _floats(json_path: Path, i: int, entry: dict, key: str, n: int) -> list[float]:
    try:
        values = [float(v) for v in entry[key]]
    except KeyError:
        raise InputError(f"{json_path}: wall {i} lacks '{key}'") from None
    except (TypeError, ValueError):
        raise InputError(f"{json_path}: wall {i} '{key}' must be {n} numbers") from None
    if len(values) != n or not np.isfinite(values).all():
        raise InputError(f"{json_path}: wall {i} '{key}' must be {n} finite numbers, got {entry[key]!r}")
    return values


def _blocked(json_path: Path, i: int, entry: dict) -> tuple[BlockedRect, ...]:
    """The wall's optional ``blocked`` rectangles, checked."""
    items = entry.get("blocked", [])
    if not isinstance(items, list):
        raise InputError(f"{json_path}: wall {i} 'blocked' must be a list")
    out = []
    for j, b in enumerate(items):
        if not isinstance(b, dict) or not isinstance(b.get("reason"), str):
            raise InputError(f"{json_path}: wall {i} blocked entry {j} needs a 'reason' string")
        try:
            box = [float(b[k]) for k in ("u0_m", "u1_m", "z0_m", "z1_m")]
        except (KeyError, TypeError, ValueError):
            raise InputError(
                f"{json_path}: wall {i} blocked entry {j} needs numbers u0_m u1_m z0_m z1_m"
            ) from None
        if not np.isfinite(box).all():
            raise InputError(f"{json_path}: wall {i} blocked entry {j} holds a NaN or infinite bound")
        out.append(BlockedRect(b["reason"], *box))
    return tuple(out)


def _check_wall(json_path: Path, masks_path: Path, i: int, entry: Any, masks: dict[str, np.ndarray]) -> None:
    if not isinstance(entry, dict):
        raise InputError(f"{json_path}: wall {i} is not an object")
    for key in ("p0", "p1", "normal"):
        _floats(json_path, i, entry, key, 2)
    try:
        z_min, z_max = float(entry["z_min_m"]), float(entry["z_max_m"])
        int(entry.get("id", i))
    except KeyError as err:
        raise InputError(f"{json_path}: wall {i} lacks {err}") from None
    except (TypeError, ValueError):
        raise InputError(f"{json_path}: wall {i} 'id', 'z_min_m' and 'z_max_m' must be numbers") from None
    if z_min > z_max:
        raise InputError(f"{json_path}: wall {i} has z_min_m {z_min} above z_max_m {z_max}")
    key = entry.get("mask_key")
    if not isinstance(key, str):
        raise InputError(f"{json_path}: wall {i} lacks 'mask_key'")
    if key not in masks:
        raise InputError(f"{masks_path}: no mask {key!r} (wall {i} of {json_path.name})")
    if masks[key].ndim != 2:
        raise InputError(f"{masks_path}: mask {key} must be 2-D (n_v, n_u), got shape {masks[key].shape}")
    _blocked(json_path, i, entry)


def read_ground_truth_document(folder: str | Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The checked JSON document and the mask arrays of a scene folder's ground truth."""
    json_path, masks_path = ground_truth_paths(folder)
    doc = read_json(json_path)
    if not isinstance(doc, dict) or not isinstance(doc.get("walls"), list):
        raise InputError(f"{json_path}: expected an object with a 'walls' list")
    check_schema(json_path, doc.get("schema"), SCHEMA, VERSION)
    try:
        resolution = float(doc["resolution_m"])
    except (KeyError, TypeError, ValueError):
        raise InputError(f"{json_path}: 'resolution_m' must be a number") from None
    if not resolution > 0:
        raise InputError(f"{json_path}: 'resolution_m' must be positive, got {resolution}")
    masks = read_npz(masks_path)
    for i, entry in enumerate(doc["walls"]):
        _check_wall(json_path, masks_path, i, entry, masks)
    return doc, masks


def _suitable(json_path: Path, i: int, w: dict, masks: dict[str, np.ndarray]) -> np.ndarray | None:
    """Wall ``i``'s finish suitability mask (``appearance.mask_key``), None without one."""
    app = w.get("appearance")
    if app is None:
        return None
    key = app.get("mask_key") if isinstance(app, dict) else None
    if key not in masks or masks[key].shape != masks[w["mask_key"]].shape:
        raise InputError(
            f"{json_path}: wall {i}: appearance mask {key!r} missing or not the shape of its free mask"
        )
    return masks[key].astype(bool)


def load_ground_truth(folder: str | Path) -> GroundTruth:
    """The ground truth of a scene folder as a :class:`GroundTruth`."""
    doc, masks = read_ground_truth_document(folder)
    json_path = ground_truth_paths(folder)[0]
    res = float(doc["resolution_m"])
    walls = tuple(
        GroundTruthWall(
            wall_id=int(w.get("id", i)),
            p0=np.asarray(w["p0"], dtype=np.float64).reshape(2),
            p1=np.asarray(w["p1"], dtype=np.float64).reshape(2),
            normal=np.asarray(w["normal"], dtype=np.float64).reshape(2),
            z_min_m=float(w["z_min_m"]),
            z_max_m=float(w["z_max_m"]),
            resolution_m=res,
            mask=masks[w["mask_key"]].astype(bool),
            blocked=_blocked(json_path, i, w),
            suitable=_suitable(json_path, i, w, masks),
        )
        for i, w in enumerate(doc["walls"])
    )
    return GroundTruth(scene_id=str(doc.get("scene_id", "")), walls=walls)
