"""``map.npz``: the VoxelMap artifact (schema ``voxelmap/1``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..types import VoxelMap
from . import check_schema, npz_bytes, read_npz, write_bytes_atomic

SCHEMA = "voxelmap"
VERSION = 1
_ARRAYS = ("ijk", "mean", "cov", "count", "semantic", "instance")


def voxel_map_arrays(vmap: VoxelMap) -> dict[str, np.ndarray]:
    arrays = {name: getattr(vmap, name) for name in _ARRAYS}
    arrays.update(
        schema=np.array(f"{SCHEMA}/{VERSION}"),
        voxel_size=np.array(vmap.voxel_size, dtype=np.float64),
        origin=np.asarray(vmap.origin, dtype=np.float64),
        floor_z=np.array(vmap.floor_z, dtype=np.float64),
        scene_id=np.array(vmap.scene_id),
        source=np.array(vmap.source),
        label_set=np.array(vmap.label_set),
    )
    if vmap.rgb_mean is not None:
        arrays["rgb_mean"] = vmap.rgb_mean
    return arrays


def save_voxel_map(path: str | Path, vmap: VoxelMap) -> None:
    write_bytes_atomic(path, npz_bytes(voxel_map_arrays(vmap)))


def load_voxel_map(path: str | Path) -> VoxelMap:
    path = Path(path)
    data = read_npz(path, required=("schema", "voxel_size", "origin", "floor_z", *_ARRAYS))
    check_schema(path, data["schema"], SCHEMA, VERSION)
    try:
        return VoxelMap(
            voxel_size=float(data["voxel_size"]),
            origin=data["origin"].astype(np.float64),
            ijk=data["ijk"].astype(np.int32),
            mean=data["mean"].astype(np.float32),
            cov=data["cov"].astype(np.float32),
            count=data["count"].astype(np.uint32),
            semantic=data["semantic"].astype(np.uint16),
            instance=data["instance"].astype(np.uint32),
            floor_z=float(data["floor_z"]),
            scene_id=str(data.get("scene_id", "")),
            source=str(data.get("source", "")),
            label_set=str(data.get("label_set", "nyu40")),
            rgb_mean=data["rgb_mean"].astype(np.float32) if "rgb_mean" in data else None,
        )
    except InputError:
        raise
    except Exception as err:  # a shape check in VoxelMap
        raise InputError(f"{path}: inconsistent VoxelMap arrays ({err})") from None
