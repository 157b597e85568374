"""Core data types that flow between the stages.

All are frozen dataclasses holding numpy arrays; shapes, dtypes and units are
in the field docs.  Constructors validate shapes so that a wrong array fails
where it is made, not three stages later.  Conventions: metres, radians, +z up,
NYU40 semantic ids.

Grid conventions
----------------
* 3D voxels: cell ``ijk`` covers ``origin + ijk * voxel_size`` to
  ``origin + (ijk + 1) * voxel_size``; its centre is ``origin + (ijk + 0.5) * voxel_size``.
* 2D grids (:class:`Grid2D`): array index ``[row, col]``; row runs along +y,
  col along +x; cell ``[r, c]`` covers ``x in [x0 + c*res, x0 + (c+1)*res)``,
  ``y in [y0 + r*res, y0 + (r+1)*res)`` where ``(x0, y0) = origin_xy`` is the
  lower-left corner of cell ``[0, 0]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ProjscoreError

# NYU40 ids used across the code base.
NYU40_WALL = 1
NYU40_FLOOR = 2
NYU40_CEILING = 22
NYU40_NAMES: dict[int, str] = {
    0: "unlabelled",
    1: "wall",
    2: "floor",
    3: "cabinet",
    4: "bed",
    5: "chair",
    6: "sofa",
    7: "table",
    8: "door",
    9: "window",
    10: "bookshelf",
    11: "picture",
    12: "counter",
    13: "blinds",
    14: "desk",
    15: "shelves",
    16: "curtain",
    17: "dresser",
    18: "pillow",
    19: "mirror",
    20: "floor mat",
    21: "clothes",
    22: "ceiling",
    23: "books",
    24: "refrigerator",
    25: "television",
    26: "paper",
    27: "towel",
    28: "shower curtain",
    29: "box",
    30: "whiteboard",
    31: "person",
    32: "night stand",
    33: "toilet",
    34: "sink",
    35: "lamp",
    36: "bathtub",
    37: "bag",
    38: "otherstructure",
    39: "otherfurniture",
    40: "otherprop",
}
NYU40_IDS_BY_NAME: dict[str, int] = {v: k for k, v in NYU40_NAMES.items()}

SURFACE_CLASS_LABELS: dict[str, tuple[int, ...]] = {
    "wall": (1,),
    "door": (8,),
    "cabinet": (3,),
    "bookshelf": (10,),
    "dresser": (17,),
    "refrigerator": (24,),
    "otherfurniture": (39,),
}
"""Kinds of projection surface (``walls.surface_classes``) -> their NYU40 ids (``wall``: the config's
``walls.surface_labels``).  Wardrobes are cabinets (3) in NYU40."""
FURNITURE_CLASSES: tuple[str, ...] = ("cabinet", "bookshelf", "dresser", "refrigerator", "otherfurniture")
"""The surface kinds that are the vertical faces of furniture (found on vertical cells only)."""
UNSUITABLE_CLASSES: tuple[str, ...] = ("window", "picture", "mirror", "television", "whiteboard")
"""Flat surfaces that are never projection surfaces (glass, images, displays, boards)."""


def _check(cond: bool, what: str) -> None:
    if not cond:
        raise ProjscoreError(what)


def _shape_msg(name: str, arr: np.ndarray, want: str) -> str:
    return f"{name} must be {want}, got shape {arr.shape} dtype {arr.dtype}"


MAX_SCORE_M2 = 1e4
"""Largest pose score a score grid may hold, m^2: an image area no projector reaches (100 m x 100 m)."""
UNIT_TOLERANCE = 1e-3
"""How far from 1 the length of a stored unit vector (a wall normal) may be."""


def _check_vector(name: str, value: np.ndarray, n: int) -> None:
    arr = np.asarray(value)
    _check(
        arr.shape == (n,) and np.issubdtype(arr.dtype, np.number) and bool(np.isfinite(arr).all()),
        f"{name} must be {n} finite numbers, got {arr.tolist() if arr.size <= 6 else arr.shape}",
    )


def _check_positive(name: str, value: float) -> None:
    _check(math.isfinite(value) and value > 0, f"{name} must be finite and > 0, got {value}")


@dataclass(frozen=True)
class LabelledPoints:
    """A labelled point scan of one scene, in metres, +z up."""

    xyz: np.ndarray
    """(N, 3) float32 point coordinates, metres."""
    semantic: np.ndarray
    """(N,) uint16 NYU40 id per point (0 = unlabelled)."""
    instance: np.ndarray
    """(N,) uint32 instance id per point (0 = none)."""
    scene_id: str
    """Scene name, e.g. ``scene0000_00``."""
    source: str
    """Adapter name that produced the points, e.g. ``scannet``."""
    rgb: np.ndarray | None = None
    """Optional (N, 3) uint8 colour per point."""

    def __post_init__(self) -> None:
        xyz = np.ascontiguousarray(self.xyz, dtype=np.float32)
        _check(xyz.ndim == 2 and xyz.shape[1] == 3, _shape_msg("xyz", xyz, "(N, 3)"))
        n = xyz.shape[0]
        sem = np.ascontiguousarray(self.semantic, dtype=np.uint16)
        ins = np.ascontiguousarray(self.instance, dtype=np.uint32)
        _check(sem.shape == (n,), _shape_msg("semantic", sem, f"({n},)"))
        _check(ins.shape == (n,), _shape_msg("instance", ins, f"({n},)"))
        object.__setattr__(self, "xyz", xyz)
        object.__setattr__(self, "semantic", sem)
        object.__setattr__(self, "instance", ins)
        if self.rgb is not None:
            rgb = np.ascontiguousarray(self.rgb, dtype=np.uint8)
            _check(rgb.shape == (n, 3), _shape_msg("rgb", rgb, f"({n}, 3)"))
            object.__setattr__(self, "rgb", rgb)

    def __len__(self) -> int:
        return int(self.xyz.shape[0])


@dataclass(frozen=True)
class VoxelMap:
    """A sparse, PanopticNDT-like map: one normal distribution per occupied cell."""

    voxel_size: float
    """Cell edge length, metres."""
    origin: np.ndarray
    """(3,) float64 world position of the corner of cell (0, 0, 0), metres."""
    ijk: np.ndarray
    """(M, 3) int32 integer cell coordinates, sorted lexicographically, unique."""
    mean: np.ndarray
    """(M, 3) float32 mean of the points in the cell, metres."""
    cov: np.ndarray
    """(M, 6) float32 covariance (xx, xy, xz, yy, yz, zz), m^2 (population, 1/n)."""
    count: np.ndarray
    """(M,) uint32 number of points in the cell."""
    semantic: np.ndarray
    """(M,) uint16 majority NYU40 label (ties: smallest id)."""
    instance: np.ndarray
    """(M,) uint32 majority instance id (ties: smallest id)."""
    floor_z: float
    """Estimated floor height, metres (NaN if the map has no floor cells)."""
    scene_id: str = ""
    source: str = ""
    label_set: str = "nyu40"
    rgb_mean: np.ndarray | None = None
    """Optional (M, 3) float32 mean colour, 0-255."""

    def __post_init__(self) -> None:
        m = self.ijk.shape[0] if self.ijk.ndim == 2 else -1
        _check(self.ijk.ndim == 2 and self.ijk.shape[1] == 3, _shape_msg("ijk", self.ijk, "(M, 3)"))
        _check(self.mean.shape == (m, 3), _shape_msg("mean", self.mean, f"({m}, 3)"))
        _check(self.cov.shape == (m, 6), _shape_msg("cov", self.cov, f"({m}, 6)"))
        for name in ("count", "semantic", "instance"):
            arr = getattr(self, name)
            _check(arr.shape == (m,), _shape_msg(name, arr, f"({m},)"))
        if self.rgb_mean is not None:
            _check(self.rgb_mean.shape == (m, 3), _shape_msg("rgb_mean", self.rgb_mean, f"({m}, 3)"))
        _check(self.voxel_size > 0, f"voxel_size must be > 0, got {self.voxel_size}")
        _check_vector("origin", self.origin, 3)
        for name in ("mean", "cov"):
            _check(bool(np.isfinite(getattr(self, name)).all()), f"{name} holds NaN or infinite values")

    def __len__(self) -> int:
        return int(self.ijk.shape[0])

    def centers(self, ijk: np.ndarray | None = None) -> np.ndarray:
        """(M, 3) float64 cell centres, metres (of ``ijk`` if given)."""
        ijk = self.ijk if ijk is None else ijk
        return self.origin + (ijk.astype(np.float64) + 0.5) * self.voxel_size


@dataclass(frozen=True)
class Wall:
    """One vertical wall segment found by Algorithm 1."""

    p0: np.ndarray
    """(2,) float64 segment start on the floor plane (x, y), metres."""
    p1: np.ndarray
    """(2,) float64 segment end, metres; u runs from p0 to p1."""
    normal: np.ndarray
    """(2,) float64 unit normal pointing into the room (to the floor and robot)."""
    z_min: float
    """Lowest z of the thin surface cells' lower faces, metres."""
    z_max: float
    """Highest z of the thin surface cells' upper faces, metres."""
    thin_ijk: np.ndarray
    """(n, 3) int32 surface cells (C_thin): where an image may be projected."""
    thick_ijk: np.ndarray
    """(m, 3) int32 occluding cells of this wall (B_thick), a superset of thin."""
    rms_m: float
    """RMS distance of the thin cells' NDT means to the fitted line, metres."""
    inliers: int
    """Number of thin inlier cells."""
    surface_class: str = "wall"
    """Kind of surface (:data:`SURFACE_CLASS_LABELS`): ``wall``, or a door or furniture face."""
    thin_rgb: np.ndarray | None = None
    """Optional (n, 3) float32 mean colour (0-255) of each thin cell, in ``thin_ijk`` order
    (``walls.store_colours``); the appearance factor of the score reads it."""

    def __post_init__(self) -> None:
        for name in ("p0", "p1", "normal"):
            _check_vector(name, getattr(self, name), 2)
        _check(
            abs(float(np.hypot(*self.normal)) - 1.0) <= UNIT_TOLERANCE,
            f"normal must be a unit vector, got {np.asarray(self.normal).tolist()}",
        )
        _check(
            math.isfinite(self.z_min) and math.isfinite(self.z_max) and self.z_min <= self.z_max,
            f"z_min_m <= z_max_m must be finite and ordered, got {self.z_min} and {self.z_max}",
        )
        for name in ("thin_ijk", "thick_ijk"):
            arr = np.asarray(getattr(self, name))
            _check(arr.ndim == 2 and arr.shape[1] == 3, _shape_msg(name, arr, "(n, 3)"))
        _check(
            math.isfinite(self.rms_m) and self.rms_m >= 0, f"rms_m must be finite and >= 0, got {self.rms_m}"
        )
        if self.thin_rgb is not None:
            n = int(np.asarray(self.thin_ijk).reshape(-1, 3).shape[0])
            rgb = np.ascontiguousarray(self.thin_rgb, dtype=np.float32)
            _check(rgb.shape == (n, 3), _shape_msg("thin_rgb", rgb, f"({n}, 3)"))
            object.__setattr__(self, "thin_rgb", rgb)

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.asarray(self.p1) - np.asarray(self.p0)))

    @property
    def angle_rad(self) -> float:
        """Direction of p0 -> p1 in the world, radians."""
        d = np.asarray(self.p1) - np.asarray(self.p0)
        return float(np.arctan2(d[1], d[0]))


@dataclass(frozen=True)
class WallSet:
    """All walls of a scene plus the other occupied cells (B_other)."""

    walls: tuple[Wall, ...]
    other_ijk: np.ndarray
    """(k, 3) int32 occupied cells that belong to no wall's thick set."""
    voxel_size: float
    origin: np.ndarray
    """(3,) float64, the VoxelMap origin."""
    floor_z: float
    """Floor height, metres (NaN if the map has no floor cells, as in :attr:`VoxelMap.floor_z`)."""

    def __post_init__(self) -> None:
        other = np.asarray(self.other_ijk)
        _check(other.ndim == 2 and other.shape[1] == 3, _shape_msg("other_ijk", other, "(k, 3)"))
        _check_positive("voxel_size", self.voxel_size)
        _check_vector("origin", self.origin, 3)
        # NaN as in VoxelMap.floor_z: the map has no floor cell (the reach stage refuses such a map).
        _check(not math.isinf(self.floor_z), f"floor_z must be finite or NaN, got {self.floor_z}")


@dataclass(frozen=True)
class Grid2D:
    """A regular 2D grid on the floor plane (see module doc for conventions)."""

    origin_xy: np.ndarray
    """(2,) float64 lower-left corner of cell [0, 0], metres."""
    resolution: float
    """Cell edge, metres."""
    shape: tuple[int, int]
    """(H, W): rows along +y, columns along +x."""

    def __post_init__(self) -> None:
        _check_vector("origin_xy", self.origin_xy, 2)
        _check_positive("resolution", self.resolution)
        _check(
            len(self.shape) == 2 and all(int(n) >= 0 for n in self.shape),
            f"shape must be two sizes >= 0, got {self.shape}",
        )

    def cell_centers(self) -> tuple[np.ndarray, np.ndarray]:
        """(H, W) float64 x and y of every cell centre."""
        h, w = self.shape
        xs = self.origin_xy[0] + (np.arange(w) + 0.5) * self.resolution
        ys = self.origin_xy[1] + (np.arange(h) + 0.5) * self.resolution
        return np.meshgrid(xs, ys)

    def to_cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row and column index of world points (..., 2); may be out of range."""
        xy = np.asarray(xy, dtype=np.float64)
        col = np.floor((xy[..., 0] - self.origin_xy[0]) / self.resolution).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin_xy[1]) / self.resolution).astype(np.int64)
        return row, col

    def contains(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        h, w = self.shape
        return (row >= 0) & (row < h) & (col >= 0) & (col < w)


# ROS map_server style occupancy values.
FREE = 0
OCCUPIED = 100
UNKNOWN = -1


@dataclass(frozen=True)
class ReachMap:
    """Occupancy and reachability of a scene on a 2D grid."""

    grid: Grid2D
    occupancy: np.ndarray
    """(H, W) int8: FREE (0), OCCUPIED (100) or UNKNOWN (-1), before inflation."""
    traversable: np.ndarray
    """(H, W) bool: free and at least robot radius from obstacles and unknown."""
    cost_m: np.ndarray
    """(H, W) float32 geodesic metres from the start; inf = unreachable."""
    start_xy: np.ndarray
    """(2,) float64 start position, metres (a traversable cell centre)."""
    floor_z: float
    robot_radius_m: float

    def __post_init__(self) -> None:
        shape = tuple(self.grid.shape)
        for name in ("occupancy", "traversable", "cost_m"):
            arr = np.asarray(getattr(self, name))
            _check(arr.shape == shape, _shape_msg(name, arr, str(shape)))
        cost = np.asarray(self.cost_m)
        _check(not np.isnan(cost).any() and not (cost < 0).any(), "cost_m must be >= 0 or inf, never NaN")
        _check_vector("start_xy", self.start_xy, 2)
        _check(math.isfinite(self.floor_z), f"floor_z must be finite, got {self.floor_z}")
        _check(
            math.isfinite(self.robot_radius_m) and self.robot_radius_m >= 0,
            f"robot_radius_m must be finite and >= 0, got {self.robot_radius_m}",
        )

    def reachable(self) -> np.ndarray:
        """(H, W) bool: cells with finite geodesic cost."""
        return np.isfinite(self.cost_m)

    def reachable_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """(...) bool: the points (x, y) whose cell (:meth:`Grid2D.to_cell`) has a finite geodesic cost."""
        row, col = self.grid.to_cell(np.stack([np.asarray(x, float), np.asarray(y, float)], axis=-1))
        inside = self.grid.contains(row, col)
        out = np.zeros(np.shape(row), dtype=bool)
        out[inside] = np.isfinite(self.cost_m[row[inside], col[inside]])
        return out

    def reachable_point(self, x: float, y: float) -> bool:
        """:meth:`reachable_at` of one point (the same floats, without the arrays: PSO asks it per pose)."""
        x, y = float(x), float(y)
        if not (math.isfinite(x) and math.isfinite(y)):
            return False
        res = float(self.grid.resolution)
        u = (x - float(self.grid.origin_xy[0])) / res
        v = (y - float(self.grid.origin_xy[1])) / res
        if not (math.isfinite(u) and math.isfinite(v)):  # past the float range: far outside the grid
            return False
        col, row = math.floor(u), math.floor(v)
        h, w = self.grid.shape
        return 0 <= row < h and 0 <= col < w and math.isfinite(self.cost_m[row, col])

    def middle_reachable_xy(self) -> tuple[float, float] | None:
        """The centre of the middle reachable cell in row-major order (a reachable probe point); None if none."""
        free = np.argwhere(self.reachable())
        if not len(free):
            return None
        row, col = free[len(free) // 2]
        x, y = self.grid.origin_xy + (np.array([col, row]) + 0.5) * self.grid.resolution
        return float(x), float(y)


@dataclass(frozen=True)
class ScoreGrid:
    """Brute-force pose scores of one scene.

    Position ``[iy, ix]`` is the point ``(x0 + ix * step_m, y0 + iy * step_m)``
    with ``(x0, y0) = origin_xy`` (points, not cells); yaw ``k`` is ``yaw_rad[k]``.
    """

    origin_xy: np.ndarray
    """(2,) float64 position of grid point [0, 0], metres."""
    step_m: float
    yaw_rad: np.ndarray
    """(K,) float64 projector headings, radians."""
    score: np.ndarray
    """(H, W, K) float32 score, m^2 (0 where unreachable or nothing scores)."""
    wall_id: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0), np.int16))
    """(H, W, K) int16 index of the best wall, -1 where the score is 0."""

    def __post_init__(self) -> None:
        _check_vector("origin_xy", self.origin_xy, 2)
        _check_positive("step_m", self.step_m)
        yaw = np.asarray(self.yaw_rad)
        _check(yaw.ndim == 1 and np.isfinite(yaw).all(), "yaw_rad must be (K,) finite radians")
        score = np.asarray(self.score)
        _check(score.ndim == 3 and score.shape[2] == yaw.shape[0], _shape_msg("score", score, "(H, W, K)"))
        _check(
            bool(np.isfinite(score).all()) and not (score < 0).any() and not (score > MAX_SCORE_M2).any(),
            f"score must be finite and in [0, {MAX_SCORE_M2:g}] m^2",
        )
        wall_id = np.asarray(self.wall_id)
        _check(
            wall_id.size == 0 or wall_id.shape == score.shape,
            _shape_msg("wall_id", wall_id, str(score.shape)),
        )

    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        """(H, W) float64 x and y of every grid point."""
        h, w = self.score.shape[:2]
        xs = self.origin_xy[0] + np.arange(w) * self.step_m
        ys = self.origin_xy[1] + np.arange(h) * self.step_m
        return np.meshgrid(xs, ys)
