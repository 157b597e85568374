"""The cell-change record of a voxel map: cells written (added or with new content) and cells removed.

A change is what an NDT mapper reports between two states of its map: cells that appeared, cells whose
statistics or labels changed (relabelled), and cells that disappeared.  :func:`diff_maps` finds the change
between two maps of the same grid, :func:`apply_changes` applies one; ``apply_changes(a, diff_maps(a, b))``
equals ``b`` array for array.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import NdtConfig
from ..errors import InputError
from ..ndt import estimate_floor_z
from ..types import VoxelMap

_FIELDS = ("mean", "cov", "count", "semantic", "instance")


def cell_keys(ijk: np.ndarray) -> np.ndarray:
    s = np.asarray(ijk, dtype=np.int64).reshape(-1, 3) + (1 << 20)
    return (s[:, 0] << 42) | (s[:, 1] << 21) | s[:, 2]


@dataclass(frozen=True)
class CellChanges:
    """Cells written and removed in one map update (cell indices of the map's grid)."""

    set_ijk: np.ndarray
    """(a, 3) int32 cells added or whose content changed."""
    set_mean: np.ndarray
    """(a, 3) float32 their NDT means, metres."""
    set_cov: np.ndarray
    """(a, 6) float32 their covariances (xx xy xz yy yz zz), m^2."""
    set_count: np.ndarray
    """(a,) uint32 their point counts."""
    set_semantic: np.ndarray
    """(a,) uint16 their NYU40 labels."""
    set_instance: np.ndarray
    """(a,) uint32 their instance ids."""
    removed_ijk: np.ndarray
    """(r, 3) int32 cells removed (absent cells are ignored)."""
    floor_z: float | None = None
    """Floor height of the map after the change, metres; None: estimated from its floor cells (ndt rule)."""

    def __post_init__(self) -> None:
        a = np.asarray(self.set_ijk).reshape(-1, 3).shape[0]
        for name, width in (("set_mean", 3), ("set_cov", 6)):
            if np.asarray(getattr(self, name)).reshape(-1, width).shape[0] != a:
                raise InputError(f"cell changes: {name} must have {a} rows")
        for name in ("set_count", "set_semantic", "set_instance"):
            if np.asarray(getattr(self, name)).reshape(-1).shape[0] != a:
                raise InputError(f"cell changes: {name} must have {a} entries")

    @property
    def n_cells(self) -> int:
        """Cells written plus cells removed."""
        return int(len(self.set_ijk) + len(self.removed_ijk))

    def touched_ijk(self) -> np.ndarray:
        """(n, 3) int64 every cell the change names (written or removed), unique."""
        both = np.concatenate(
            [np.asarray(self.set_ijk).reshape(-1, 3), np.asarray(self.removed_ijk).reshape(-1, 3)]
        )
        return np.unique(both.astype(np.int64), axis=0)

    @staticmethod
    def cells(
        ijk: np.ndarray, mean: np.ndarray, semantic, instance=0, count=1, cov=None, removed=None, floor_z=None
    ) -> CellChanges:
        """Cells written with the given means and labels (scalars broadcast); ``removed`` (r, 3) cells go."""
        ijk = np.asarray(ijk, dtype=np.int32).reshape(-1, 3)
        n = ijk.shape[0]
        cov = np.zeros((n, 6), np.float32) if cov is None else np.asarray(cov, np.float32).reshape(n, 6)
        return CellChanges(
            ijk,
            np.asarray(mean, np.float32).reshape(n, 3),
            cov,
            np.broadcast_to(np.asarray(count, np.uint32), (n,)).copy(),
            np.broadcast_to(np.asarray(semantic, np.uint16), (n,)).copy(),
            np.broadcast_to(np.asarray(instance, np.uint32), (n,)).copy(),
            np.zeros((0, 3), np.int32) if removed is None else np.asarray(removed, np.int32).reshape(-1, 3),
            floor_z,
        )

    @staticmethod
    def removal(ijk: np.ndarray, floor_z: float | None = None) -> CellChanges:
        """Only cells removed."""
        return CellChanges.cells(np.zeros((0, 3)), np.zeros((0, 3)), 0, removed=ijk, floor_z=floor_z)


def _same_grid(a: VoxelMap, b: VoxelMap) -> None:
    if not (
        math.isclose(a.voxel_size, b.voxel_size, rel_tol=0, abs_tol=0) and np.array_equal(a.origin, b.origin)
    ):
        raise InputError(
            f"map {b.scene_id or '?'}: voxel size {b.voxel_size} / origin {np.asarray(b.origin).tolist()} differ from "
            f"the live map's {a.voxel_size} / {np.asarray(a.origin).tolist()}"
        )


def diff_maps(old: VoxelMap, new: VoxelMap) -> CellChanges:
    """The change that turns ``old`` into ``new`` (same voxel size and origin, else :class:`InputError`)."""
    _same_grid(old, new)
    ko, kn = cell_keys(old.ijk), cell_keys(new.ijk)
    common, io, inew = np.intersect1d(ko, kn, assume_unique=True, return_indices=True)
    differs = np.zeros(len(common), dtype=bool)
    for name in _FIELDS:
        a, b = getattr(old, name)[io], getattr(new, name)[inew]
        differs |= (a != b).reshape(len(common), -1).any(axis=1)
    added = np.ones(len(kn), dtype=bool)
    added[inew] = False
    write = np.flatnonzero(added)
    write = np.sort(np.concatenate([write, inew[differs]]))
    gone = np.ones(len(ko), dtype=bool)
    gone[io] = False
    return CellChanges(
        new.ijk[write].astype(np.int32),
        new.mean[write],
        new.cov[write],
        new.count[write],
        new.semantic[write],
        new.instance[write],
        old.ijk[gone].astype(np.int32),
        float(new.floor_z),
    )


def apply_changes(vmap: VoxelMap, changes: CellChanges, ndt_cfg: NdtConfig | None = None) -> VoxelMap:
    """``vmap`` with ``changes`` applied (removals first, then writes); cells stay sorted and unique.

    The floor height is ``changes.floor_z`` when given, else estimated from the floor cells as
    :func:`projscore.ndt.build_voxel_map` does (``ndt_cfg``, defaults when None).
    """
    set_keys = cell_keys(changes.set_ijk)
    if np.unique(set_keys).size != set_keys.size:
        raise InputError("cell changes: a cell is written twice")
    keys = cell_keys(vmap.ijk)
    drop = np.isin(keys, cell_keys(changes.removed_ijk)) | np.isin(keys, set_keys)
    keep = np.flatnonzero(~drop)
    parts = {
        "ijk": (vmap.ijk[keep], np.asarray(changes.set_ijk, np.int32).reshape(-1, 3)),
        "mean": (vmap.mean[keep], np.asarray(changes.set_mean, np.float32).reshape(-1, 3)),
        "cov": (vmap.cov[keep], np.asarray(changes.set_cov, np.float32).reshape(-1, 6)),
        "count": (vmap.count[keep], np.asarray(changes.set_count, np.uint32)),
        "semantic": (vmap.semantic[keep], np.asarray(changes.set_semantic, np.uint16)),
        "instance": (vmap.instance[keep], np.asarray(changes.set_instance, np.uint32)),
    }
    merged = {name: np.concatenate(p) for name, p in parts.items()}
    order = np.argsort(cell_keys(merged["ijk"]), kind="stable")
    merged = {name: arr[order] for name, arr in merged.items()}
    rgb = None
    if vmap.rgb_mean is not None:  # written cells have no colour: grey
        grey = np.full((len(changes.set_ijk), 3), 128.0, np.float32)
        rgb = np.concatenate([vmap.rgb_mean[keep], grey])[order]
    if changes.floor_z is not None:
        floor_z = float(changes.floor_z)
    else:
        floor_z = estimate_floor_z(merged["mean"][:, 2], merged["semantic"], ndt_cfg or NdtConfig())
    return VoxelMap(
        voxel_size=vmap.voxel_size,
        origin=vmap.origin,
        floor_z=floor_z,
        scene_id=vmap.scene_id,
        source=vmap.source,
        label_set=vmap.label_set,
        rgb_mean=rgb,
        **merged,
    )


def box_shell(
    origin: np.ndarray,
    voxel_size: float,
    lo_xyz,
    hi_xyz,
    semantic: int,
    instance: int = 0,
    bottom: bool = False,
) -> CellChanges:
    """The cells a scan of an axis-aligned box ``[lo, hi]`` (metres) fills: its side and top faces (and its
    bottom with ``bottom``), one cell per voxel the surface crosses, the mean at the surface point nearest
    the cell centre.  For edits in tests and benchmarks (an obstacle put down, a wall piece added)."""
    vs = float(voxel_size)
    o = np.asarray(origin, dtype=np.float64)
    lo = np.asarray(lo_xyz, dtype=np.float64)
    hi = np.asarray(hi_xyz, dtype=np.float64)
    a = np.floor((lo - o) / vs + 1e-9).astype(np.int64)
    b = np.ceil((hi - o) / vs - 1e-9).astype(np.int64) - 1
    grid = np.stack(np.meshgrid(*(np.arange(a[d], b[d] + 1) for d in range(3)), indexing="ij"), -1).reshape(
        -1, 3
    )
    shell = (grid[:, 0] == a[0]) | (grid[:, 0] == b[0]) | (grid[:, 1] == a[1]) | (grid[:, 1] == b[1])
    shell |= grid[:, 2] == b[2]
    if bottom:
        shell |= grid[:, 2] == a[2]
    ijk = grid[shell]
    centre = o + (ijk + 0.5) * vs
    mean = np.clip(centre, lo, hi)
    ijk = ijk[np.lexsort((ijk[:, 2], ijk[:, 1], ijk[:, 0]))]
    centre = o + (ijk + 0.5) * vs
    mean = np.clip(centre, lo, hi)
    return CellChanges.cells(ijk, mean, semantic, instance, count=10)
