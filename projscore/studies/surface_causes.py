"""What a judged surface overlaps in the ground truth: the ``cause`` of a false positive.

Every merged surface of :func:`projscore.studies.surfaces_pr.evaluate_surfaces`
gets one ``cause``:

* ``free wall``: a true positive;
* ``no wall``: a false positive that matches no ground-truth wall;
* otherwise the category covering the largest share of the surface's non-free
  area (its mask cells that are not free, plus its cells beyond the wall's
  mask, which count as ``no wall``):

  - ``picture``: wall-mounted things (picture, poster, whiteboard, television,
    mirror, curtain, blinds, wall shelf, wall cabinet, radiator; NYU40 11, 13,
    15, 16, 19, 25, 30);
  - ``door``: door, doorway, open door leaf, door frame (NYU40 8);
  - ``window``: window, sill (NYU40 9);
  - ``furniture``: any other object standing in front of the wall (the
    synthetic homes' floor-standing ``shelves`` too, while a real scan's NYU40
    15 ``shelves`` count as wall-mounted: in ScanNet they are mostly shelves
    on the wall, the standing ones being ``bookshelf``, 10);
  - ``unscanned``: synthetic scans' ``unscanned_wall`` stretches and
    ``wall_cut`` tops; on a real scan the non-free cells without obstructing
    points (no wall points there either: the scan did not see that wall).

Synthetic ground truth names the reason of each blocked rectangle
(:class:`projscore.io.ground_truth.BlockedRect`); rectangles may overlap, and
a cell counts for every category that covers it.  A real scan's ground truth
keeps per cell the NYU40 class of the obstructing points.  Non-free cells that
no rectangle or class explains count as ``unscanned`` (on a ground truth that
records neither, all of them).  Ties go to the
category first in :data:`FP_CAUSES`.  An unknown synthetic reason is an error,
never silently ``furniture``.  :func:`projscore.studies.surfaces_pr.fp_causes`
counts the false positives of a set of scenes by cause.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .loader import GroundTruth, GroundTruthWall

FREE_WALL = "free wall"
NO_WALL = "no wall"
FP_CAUSES = ("door", "window", "picture", "furniture", "unscanned", NO_WALL)
"""The causes of a false positive, in tie-breaking order."""

_MOUNTED = ("picture", "poster", "whiteboard", "television", "mirror", "curtain", "blinds")
_STANDING = (
    "sofa", "sideboard", "cabinet", "dresser", "bed", "desk", "wardrobe", "bookshelf", "shelves",
    "night stand", "counter", "refrigerator", "armchair", "table", "coffee table", "chair", "plant",
    "lamp", "box", "bag", "stack", "tall stack", "shelving unit", "standing lamp", "tall plant",
)  # fmt: skip
REASON_CAUSES: dict[str, str] = {
    **dict.fromkeys(("door", "doorway", "door (open)", "door frame"), "door"),
    **dict.fromkeys(("window", "sill"), "window"),
    **dict.fromkeys((*_MOUNTED, "wall shelf", "wall cabinet", "radiator"), "picture"),
    **dict.fromkeys(("unscanned_wall", "wall_cut"), "unscanned"),
    **dict.fromkeys(_STANDING, "furniture"),
}
"""Synthetic ``blocked`` reason (opening kind, scan defect kind, object name) -> cause."""

NYU40_CAUSES: dict[int, str] = {
    8: "door",
    9: "window",
    **dict.fromkeys((11, 13, 15, 16, 19, 25, 30), "picture"),
}
"""NYU40 class of a real scan's obstructing points -> cause; every other class is ``furniture``."""


def reason_cause(reason: str) -> str:
    """The cause of a synthetic ``blocked`` reason (:class:`InputError` for an unknown one)."""
    try:
        return REASON_CAUSES[reason]
    except KeyError:
        raise InputError(f"ground truth: unknown blocked reason {reason!r} (no cause category)") from None


def check_reasons(gt: GroundTruth) -> None:
    """Raise :class:`InputError` naming the scene and wall of any blocked reason without a cause."""
    for w in gt.walls:
        for b in w.blocked:
            if b.reason not in REASON_CAUSES:
                raise InputError(
                    f"ground truth {gt.scene_id} wall {w.wall_id}: unknown blocked reason {b.reason!r}"
                )


def _centre_cells(lo: float, hi: float, res: float) -> tuple[int, int]:
    """Cells whose centres (i + 0.5) * res lie in [lo, hi) (the synthetic masks' rule)."""
    return int(np.ceil(lo / res - 0.5 - 1e-9)), int(np.ceil(hi / res - 0.5 - 1e-9))


def _blocked_layers(wall: GroundTruthWall, sv: slice, su: slice) -> dict[str, np.ndarray]:
    """Cause -> cells of the window [sv, su] covered by the wall's blocked rectangles of that cause."""
    shape = (sv.stop - sv.start, su.stop - su.start)
    layers: dict[str, np.ndarray] = {}
    res = wall.resolution_m
    for b in wall.blocked:
        iu0, iu1 = _centre_cells(b.u0_m, b.u1_m, res)
        iv0, iv1 = _centre_cells(b.z0_m - wall.z_min_m, b.z1_m - wall.z_min_m, res)
        layer = layers.setdefault(reason_cause(b.reason), np.zeros(shape, dtype=bool))
        r0, r1 = max(iv0 - sv.start, 0), min(iv1 - sv.start, shape[0])
        c0, c1 = max(iu0 - su.start, 0), min(iu1 - su.start, shape[1])
        if r1 > r0 and c1 > c0:
            layer[r0:r1, c0:c1] = True
    return layers


def _label_layers(wall: GroundTruthWall, sv: slice, su: slice) -> dict[str, np.ndarray]:
    """Cause -> cells of the window whose obstructing points' NYU40 class maps to that cause."""
    labels = wall.obstruction[sv, su]
    layers: dict[str, np.ndarray] = {}
    for value in np.unique(labels[labels > 0]).tolist():
        cause = NYU40_CAUSES.get(value, "furniture")
        layers[cause] = layers.get(cause, np.zeros(labels.shape, dtype=bool)) | (labels == value)
    return layers


def obstructed_cause(wall: GroundTruthWall, sv: slice, su: slice, outside_cells: int) -> str:
    """The cause of a matched false positive over the mask window [sv, su] (module doc).

    ``outside_cells`` is the number of its cells beyond the wall's mask (``no wall``).
    """
    nonfree = ~wall.mask[sv, su]
    layers = _label_layers(wall, sv, su) if wall.obstruction is not None else _blocked_layers(wall, sv, su)
    covered = np.zeros(nonfree.shape, dtype=bool)
    counts = dict.fromkeys(FP_CAUSES, 0)
    for cause, layer in layers.items():
        counts[cause] += int((layer & nonfree).sum())
        covered |= layer
    counts["unscanned"] += int((nonfree & ~covered).sum())
    counts[NO_WALL] += outside_cells
    return max(FP_CAUSES, key=lambda c: (counts[c], -FP_CAUSES.index(c)))


def cause_tables(wall: GroundTruthWall) -> dict[str, np.ndarray]:
    """Cause -> (n_v + 1, n_u + 1) summed-area table of the wall's non-free cells counted for that cause
    (:func:`obstructed_cause` over the whole wall, ``no wall`` aside), so that any window's counts are
    four look-ups."""
    n_v, n_u = wall.mask.shape
    sv, su = slice(0, n_v), slice(0, n_u)
    nonfree = ~wall.mask
    layers = _label_layers(wall, sv, su) if wall.obstruction is not None else _blocked_layers(wall, sv, su)
    covered = np.zeros(nonfree.shape, dtype=bool)
    counts: dict[str, np.ndarray] = {}
    for cause, layer in layers.items():
        cells = layer & nonfree
        counts[cause] = counts[cause] | cells if cause in counts else cells
        covered |= layer
    counts["unscanned"] = (
        counts["unscanned"] | (nonfree & ~covered) if "unscanned" in counts else nonfree & ~covered
    )
    tables = {}
    for cause, cells in counts.items():
        sat = np.zeros((n_v + 1, n_u + 1), dtype=np.int64)
        sat[1:, 1:] = cells.astype(np.int32).cumsum(0, dtype=np.int64).cumsum(1)
        tables[cause] = sat
    return tables


def window_sum(table: np.ndarray, sv: slice, su: slice) -> int:
    """The sum over the window [sv, su] of the array whose summed-area table is ``table``."""
    return int(
        table[sv.stop, su.stop]
        - table[sv.start, su.stop]
        - table[sv.stop, su.start]
        + table[sv.start, su.start]
    )


def tabled_cause(tables: dict[str, np.ndarray], sv: slice, su: slice, outside_cells: int) -> str:
    """:func:`obstructed_cause` from the wall's :func:`cause_tables` (the same counts, the same answer)."""
    counts = dict.fromkeys(FP_CAUSES, 0)
    for cause, table in tables.items():
        counts[cause] += window_sum(table, sv, su)
    counts[NO_WALL] += outside_cells
    return max(FP_CAUSES, key=lambda c: (counts[c], -FP_CAUSES.index(c)))
