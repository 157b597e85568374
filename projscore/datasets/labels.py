"""Label sets -> NYU40: the ScanNet label table, S3DIS classes and NYU40 names.

* :func:`read_scannet_label_map` reads ScanNet's ``scannetv2-labels.combined.tsv``
  (tab-separated; columns ``id``, ``raw_category``, ``nyu40id`` among others) into
  raw category -> NYU40 and ScanNet label id -> NYU40 lookups.
* :data:`S3DIS_TO_NYU40` maps the 13 S3DIS classes (plus ``stairs``, which some
  Area_2 rooms use) to NYU40, as fixed in ARCHITECTURE.md.
* :func:`nyu40_id` looks up an NYU40 class by name (case, ``_``/``-`` and
  surrounding spaces ignored).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

from ..errors import input_error
from ..io.dataset_files import read_text, text_rows
from ..types import NYU40_IDS_BY_NAME, NYU40_NAMES

NYU40_MAX_ID = 40
"""Largest NYU40 id (0 = unlabelled, 1..40 classes)."""

S3DIS_TO_NYU40: dict[str, int] = {
    "ceiling": 22,
    "floor": 2,
    "wall": 1,
    "beam": 38,
    "column": 38,
    "window": 9,
    "door": 8,
    "table": 7,
    "chair": 5,
    "sofa": 6,
    "bookcase": 10,
    "board": 30,
    "clutter": 40,
    "stairs": 38,  # not one of the 13 evaluation classes, but present in Area_2 annotations
}
"""S3DIS class name (as in ``Annotations/<class>_<k>.txt``) -> NYU40 id."""

_ALIASES: dict[str, str] = {
    "unlabeled": "unlabelled",
    "bookcase": "bookshelf",
    "nightstand": "night stand",
    "floormat": "floor mat",
    "showercurtain": "shower curtain",
    "other structure": "otherstructure",
    "other furniture": "otherfurniture",
    "other prop": "otherprop",
    "tv": "television",
}


def _normalise(name: str) -> str:
    return " ".join(name.strip().lower().replace("_", " ").replace("-", " ").split())


def nyu40_id(name: str) -> int | None:
    """NYU40 id of a class name (``"Wall"``, ``"night_stand"``), or None if it is not one."""
    key = _normalise(name)
    key = _ALIASES.get(key, key)
    if key in NYU40_IDS_BY_NAME:
        return NYU40_IDS_BY_NAME[key]
    squashed = _ALIASES.get(key.replace(" ", ""), key.replace(" ", "")).replace(" ", "")
    for known, idx in NYU40_IDS_BY_NAME.items():
        if known.replace(" ", "") == squashed:
            return idx
    return None


def nyu40_name(label: int) -> str:
    """Name of an NYU40 id (``"unknown"`` outside 0..40)."""
    return NYU40_NAMES.get(int(label), "unknown")


@dataclass(frozen=True)
class ScannetLabelMap:
    """The two lookups of ``scannetv2-labels.combined.tsv``."""

    raw_to_nyu40: dict[str, int]
    """ScanNet raw category (the ``label`` of an aggregation segGroup) -> NYU40 id."""
    id_to_nyu40: dict[int, int]
    """ScanNet label id (``id`` column) -> NYU40 id."""
    path: Path


def read_scannet_label_map(path: str | Path) -> ScannetLabelMap:
    """Read ScanNet's label table; columns ``raw_category`` and ``nyu40id`` are required."""
    path = Path(path)
    text = read_text(path, unreadable="cannot read the label table")
    rows = text_rows(text, "\t")
    if not rows:
        raise input_error(path, "empty label table")
    header = [h.strip() for h in rows[0]]
    for col in ("raw_category", "nyu40id"):
        if col not in header:
            raise input_error(path, f"label table has no '{col}' column")
    i_raw, i_nyu = header.index("raw_category"), header.index("nyu40id")
    i_id = header.index("id") if "id" in header else None
    raw_to: dict[str, int] = {}
    id_to: dict[int, int] = {}
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or not "".join(row).strip():
            continue
        if len(row) <= max(i_raw, i_nyu):
            raise input_error(path, f"line {lineno}: too few columns")
        try:
            nyu = int(row[i_nyu])
        except ValueError:
            raise input_error(path, f"line {lineno}: nyu40id {row[i_nyu]!r} is not an integer") from None
        if not 0 <= nyu <= NYU40_MAX_ID:
            raise input_error(path, f"line {lineno}: nyu40id {nyu} is outside 0..40")
        raw_to[row[i_raw]] = nyu
        if i_id is not None and len(row) > i_id and row[i_id].strip():
            try:
                id_to[int(row[i_id])] = nyu
            except ValueError:
                raise input_error(path, f"line {lineno}: id {row[i_id]!r} is not an integer") from None
    return ScannetLabelMap(raw_to_nyu40=raw_to, id_to_nyu40=id_to, path=path)
