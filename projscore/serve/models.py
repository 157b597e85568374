"""Request and response models of the pose service (pydantic; no numpy, no scorer: the client uses them).

Every float of a request must be finite (``NaN`` and ``Infinity`` are refused with a 422); answers carry
the ``map_version`` they were computed on and use ROS message layouts (``docs/serve.md``): a pose is a
``geometry_msgs/PoseStamped``, the pan-tilt a ``sensor_msgs/JointState``, the homography row-major 3x3.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

MAX_RADIUS_M = 50.0
"""Largest query radius the service accepts, metres."""
MAX_EVALUATIONS = 5000
"""Largest PSO budget the service accepts (score evaluations)."""
PTU_JOINTS = ("ptu_pan", "ptu_tilt")
"""JointState names of the pan-tilt unit's joints."""
MAP_FRAME = "map"

Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class Point2(_Strict):
    """A point on the floor plane of the map, metres."""

    x: Finite
    y: Finite


class BasePose(_Strict):
    """A base pose: position on the floor plane (m) and projector heading ``yaw`` (rad, from +x, CCW)."""

    x: Finite
    y: Finite
    yaw: Finite


class BestPoseRequest(_Strict):
    """``POST /scenes/{scene}/best-pose``."""

    near: Point2
    """Query point."""
    radius_m: Annotated[float, Field(gt=0, le=MAX_RADIUS_M, allow_inf_nan=False)] | None = None
    """Search radius around ``near``, metres (default: the run config's ``query.radius_m``)."""
    user: Point2 | None = None
    """A user to keep in the robot camera's view."""
    search: Literal["grid", "pso"] | None = None
    """``grid``: the live score grid; ``pso``: particle swarm on the live scorer (default: ``query.method``)."""
    method: str | None = None
    """Scoring method (any of ``GET /scenes`` ``methods``; each is loaded as a live scene on first use).
    Default: the scene's ``answer_method`` (``whole-walls`` where the run has scored it for the scene,
    ``paper`` where not), as ``projscore query`` answers."""
    max_evaluations: Annotated[int, Field(ge=1, le=MAX_EVALUATIONS)] = 1000
    """PSO budget, score evaluations."""


class PlanRequest(_Strict):
    """``POST /scenes/{scene}/plan``."""

    pose: BasePose
    robot_heading_rad: Finite | None = None
    """Heading of the robot body (default: ``pose.yaw``)."""
    min_scale: Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)] = 1.0
    """Smallest shrink of a rectangle that overhangs the projector image."""
    method: str | None = None
    """Scoring method (default: the scene's ``answer_method``, as for ``best-pose``)."""
    warped_png: bool = False
    """Also return the warped test pattern (the projector frame) as a base64 PNG."""


Cell = tuple[int, int, int]
Vec3 = tuple[Finite, Finite, Finite]
Cov6 = tuple[Finite, Finite, Finite, Finite, Finite, Finite]


class CellUpdateRequest(_Strict):
    """``POST /scenes/{scene}/updates`` with ``application/json``: the cell changes of one map update.

    Cell indices are those of the scene's voxel grid; ``set_*`` lists have one entry per written cell
    (``set_cov`` defaults to zeros, ``set_count`` to 1, ``set_instance`` to 0).
    """

    set_ijk: list[Cell] = []
    set_mean: list[Vec3] = []
    set_semantic: list[Annotated[int, Field(ge=0, le=65535)]] = []
    set_cov: list[Cov6] | None = None
    set_count: list[Annotated[int, Field(ge=0)]] | None = None
    set_instance: list[Annotated[int, Field(ge=0)]] | None = None
    removed_ijk: list[Cell] = []
    floor_z: Finite | None = None
    """Floor height after the change, metres (default: estimated from the floor cells)."""

    @model_validator(mode="after")
    def _one_entry_per_cell(self) -> CellUpdateRequest:
        n = len(self.set_ijk)
        for name in ("set_mean", "set_semantic", "set_cov", "set_count", "set_instance"):
            value = getattr(self, name)
            if value is not None and len(value) != n:
                raise ValueError(f"{name} has {len(value)} entries for {n} cells of set_ijk")
        return self


class Header(BaseModel):
    """``std_msgs/Header``: ``stamp`` is left zero (the forwarding node stamps it, or 0 = latest)."""

    frame_id: str = MAP_FRAME
    stamp: dict[str, int] = {"sec": 0, "nanosec": 0}


class Position(BaseModel):
    x: float
    y: float
    z: float


class Quaternion(BaseModel):
    x: float
    y: float
    z: float
    w: float


class Pose(BaseModel):
    position: Position
    orientation: Quaternion


class PoseStamped(BaseModel):
    """``geometry_msgs/PoseStamped``: the robot base goal in ``map`` (z = 0, heading about +z)."""

    header: Header = Header()
    pose: Pose


class JointState(BaseModel):
    """``sensor_msgs/JointState``: pan (relative to the robot heading, + = left) and tilt (+ = up), rad."""

    header: Header = Header(frame_id="")
    name: list[str] = list(PTU_JOINTS)
    position: list[float]
    velocity: list[float] = []
    effort: list[float] = []


def pose_stamped(x: float, y: float, heading_rad: float) -> PoseStamped:
    """The base goal at ``(x, y)`` facing ``heading_rad`` (a rotation about +z)."""
    half = 0.5 * heading_rad
    return PoseStamped(
        pose=Pose(
            position=Position(x=x, y=y, z=0.0),
            orientation=Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half)),
        )
    )


class QueryAnswer(BaseModel):
    """The fields of an in-process query result (``QueryResult.to_dict``); NaN is sent as null."""

    found: bool
    x_m: float
    y_m: float
    yaw_rad: float
    yaw_deg: float
    robot_heading_rad: float
    score: float
    wall_id: int
    corners_m: list[list[float]] | None
    area_m2: float | None
    diagonal_m: float | None
    diagonal_in: float | None
    distance_m: float | None
    method: str
    evaluations: int
    seconds: float
    near_xy: list[float]
    radius_m: float
    user_xy: list[float] | None
    user_distance_m: float | None
    message: str


class BestPoseResponse(BaseModel):
    scene: str
    map_version: int
    """Updates applied to the scene's ``map.npz`` when the answer was computed (0: none)."""
    method: str
    """Scoring method."""
    search: str
    pose: PoseStamped | None
    """The base goal (robot heading), None when nothing within the radius scores."""
    projector_yaw_rad: float | None
    result: QueryAnswer


class PlanResponse(BaseModel):
    scene: str
    map_version: int
    method: str
    base_pose: BasePose
    score: float
    """Pose score, m^2."""
    wall_id: int
    pose: PoseStamped
    """Robot base goal (robot heading)."""
    joint_state: JointState
    homography: list[float]
    """Content pixels -> projector pixels, row-major 3x3 (9 numbers), H[2][2] = 1."""
    content_size_px: list[int]
    projector_size_px: list[int]
    rect_corners_m: list[list[float]]
    plan: dict[str, Any]
    """The whole projection plan (the body of ``warp.json`` without the scene context)."""
    warped_png_base64: str | None = None


class UpdateResponse(BaseModel):
    scene: str
    map_version: int
    """The version the update made (answers from now on carry it)."""
    report: dict[str, Any]
    """What the live scene did (``projscore.live.scene.UpdateReport``; the scene's answer method's where it is
    loaded)."""


class SceneInfo(BaseModel):
    scene: str
    """``DATASET/SCENE`` key (the id to put in the URL)."""
    loaded: bool
    map_version: int | None
    """None until the scene is loaded."""
    answer_method: str
    """The scoring method a request that names none is answered with: ``whole-walls`` where the run has
    scored it for the scene, ``paper`` where not (as ``projscore query``)."""


class ScenesResponse(BaseModel):
    scenes: list[SceneInfo]
    methods: list[str]
    """Scoring methods the service answers with."""


class HealthResponse(BaseModel):
    status: Literal["ok"] = "ok"
    scenes: int
    scenes_loaded: int
    uptime_s: float


class ErrorResponse(BaseModel):
    error: str
    """One line: what was wrong."""
