"""``reach.npz`` (schema ``reach/1``) and the ROS map_server pair ``occupancy.pgm`` + ``occupancy.yaml``.

map_server reads a PGM whose first row is the *top* of the map (largest y)
and a YAML whose ``origin`` is the world pose of the *lower-left* pixel.  With
``negate: 0`` a pixel value v means occupancy probability (255 - v) / 255, so
0 (black) is occupied (> 0.65), 254 is free (< 0.196) and 205 (= 0.196, neither
threshold) is unknown.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..types import FREE, OCCUPIED, UNKNOWN, Grid2D, ReachMap
from . import atomic_path, check_schema, read_npz, validated, write_npz_atomic, write_text_atomic

SCHEMA = "reach"
VERSION = 1
PGM_OCCUPIED = 0
PGM_FREE = 254
PGM_UNKNOWN = 205
_REQUIRED = (
    "schema",
    "origin_xy",
    "resolution_m",
    "occupancy",
    "traversable",
    "cost_m",
    "start_xy",
    "floor_z_m",
    "robot_radius_m",
)


def save_reach(path: str | Path, reach: ReachMap, config_hash: str = "") -> None:
    arrays = {
        "schema": np.array(f"{SCHEMA}/{VERSION}"),
        "config_hash": np.array(config_hash),
        "origin_xy": np.asarray(reach.grid.origin_xy, dtype=np.float64),
        "resolution_m": np.array(reach.grid.resolution, dtype=np.float64),
        "occupancy": np.asarray(reach.occupancy, dtype=np.int8),
        "traversable": np.asarray(reach.traversable, dtype=bool),
        "cost_m": np.asarray(reach.cost_m, dtype=np.float32),
        "start_xy": np.asarray(reach.start_xy, dtype=np.float64),
        "floor_z_m": np.array(reach.floor_z, dtype=np.float64),
        "robot_radius_m": np.array(reach.robot_radius_m, dtype=np.float64),
    }
    write_npz_atomic(path, arrays)


def reach_config_hash(path: str | Path) -> str | None:
    """The ``config_hash`` stored in a ``reach.npz``, or None if absent or unreadable."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        return str(read_npz(path).get("config_hash", ""))
    except InputError:
        return None


def load_reach(path: str | Path) -> ReachMap:
    path = Path(path)
    data = read_npz(path, required=_REQUIRED)
    check_schema(path, data["schema"], SCHEMA, VERSION)
    occ = data["occupancy"]
    if occ.ndim != 2 or data["traversable"].shape != occ.shape or data["cost_m"].shape != occ.shape:
        raise InputError(f"{path}: occupancy, traversable and cost_m must be (H, W) arrays of one shape")
    if not np.isin(occ, (FREE, OCCUPIED, UNKNOWN)).all():
        raise InputError(f"{path}: occupancy holds values other than 0, 100 and -1")
    if data["origin_xy"].shape != (2,) or data["start_xy"].shape != (2,):
        raise InputError(f"{path}: origin_xy and start_xy must be (2,) arrays")
    if data["resolution_m"].shape != () or not float(data["resolution_m"]) > 0:
        raise InputError(f"{path}: resolution_m must be a positive scalar")
    with validated(path):
        grid = Grid2D(
            origin_xy=data["origin_xy"].astype(np.float64),
            resolution=float(data["resolution_m"]),
            shape=(int(occ.shape[0]), int(occ.shape[1])),
        )
    with validated(path):
        return ReachMap(
            grid=grid,
            occupancy=occ.astype(np.int8),
            traversable=data["traversable"].astype(bool),
            cost_m=data["cost_m"].astype(np.float32),
            start_xy=data["start_xy"].astype(np.float64),
            floor_z=float(data["floor_z_m"]),
            robot_radius_m=float(data["robot_radius_m"]),
        )


def map_server_image(occupancy: np.ndarray) -> np.ndarray:
    """(H, W) uint8 PGM pixels of an occupancy grid, top row = largest y."""
    img = np.full(occupancy.shape, PGM_UNKNOWN, dtype=np.uint8)
    img[occupancy == FREE] = PGM_FREE
    img[occupancy == OCCUPIED] = PGM_OCCUPIED
    return np.ascontiguousarray(img[::-1])


def write_map_server(path_stem: str | Path, reach: ReachMap) -> tuple[Path, Path]:
    """Write ``<stem>.pgm`` (binary P5) and ``<stem>.yaml``; return both paths."""
    stem = Path(path_stem)
    pgm, yml = stem.with_name(stem.name + ".pgm"), stem.with_name(stem.name + ".yaml")
    img = map_server_image(reach.occupancy)
    h, w = img.shape
    with atomic_path(pgm) as tmp:
        tmp.write_bytes(f"P5\n{w} {h}\n255\n".encode("ascii") + img.tobytes())
    x0, y0 = (float(v) for v in reach.grid.origin_xy)
    text = (
        f"image: {pgm.name}\n"
        f"resolution: {float(reach.grid.resolution):.6g}\n"
        f"origin: [{x0:.6f}, {y0:.6f}, 0.0]\n"
        "negate: 0\n"
        "occupied_thresh: 0.65\n"
        "free_thresh: 0.196\n"
    )
    write_text_atomic(yml, text)
    return pgm, yml


def read_pgm(path: str | Path) -> np.ndarray:
    """(H, W) uint8 pixels of a binary (P5, maxval 255) PGM file."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    tokens: list[bytes] = []
    pos = 0
    while len(tokens) < 4:
        while pos < len(data) and data[pos : pos + 1].isspace():
            pos += 1
        if data[pos : pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while end < len(data) and not data[end : end + 1].isspace():
            end += 1
        if end == pos:
            raise InputError(f"{path}: truncated PGM header")
        tokens.append(data[pos:end])
        pos = end
    magic, w, h, maxval = tokens[0], int(tokens[1]), int(tokens[2]), int(tokens[3])
    if magic != b"P5" or maxval != 255:
        raise InputError(f"{path}: not a binary 8-bit PGM (magic {magic!r}, maxval {maxval})")
    pixels = data[pos + 1 : pos + 1 + w * h]
    if len(pixels) != w * h:
        raise InputError(f"{path}: PGM has {len(pixels)} pixel bytes, expected {w * h}")
    return np.frombuffer(pixels, dtype=np.uint8).reshape(h, w)
