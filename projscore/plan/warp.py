"""The projector plan for one scene: pan, tilt and the warped frame for a pose, or for the best pose near a point.

:func:`warp_for_pose` scores the given pose live; :func:`warp_near` first asks
:func:`~projscore.plan.best_pose.best_pose_near` for the pose.  Both return a
:class:`WarpResult` that holds the plan, the warped projector frame and the
documents of ``warp.json`` and ``robot.json``; :mod:`.outputs` writes them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Config
from ..errors import SceneError
from ..io.scene_folder import SceneFolder
from ..projector import ProjectionPlan, plan_projection, robot_message, test_pattern, warp_content
from ..query import QueryResult
from ..types import ReachMap, WallSet
from .best_pose import PSO_EVALUATIONS, best_pose_near
from .scene import load_walls_reach

WARP_SCHEMA = "warp/1"


@dataclass(frozen=True)
class WarpResult:
    """The plan for one pose of a scene and what the robot and the projector need of it."""

    scene: str
    """``DATASET/SCENE`` key of the scene in the run."""
    base_pose: tuple[float, float, float]
    """(x m, y m, yaw rad): the base position and the projector heading the plan is made for."""
    score: float
    """Score of that pose, m^2."""
    wall_id: int
    """Index of the wall lit."""
    floor_z_m: float
    content_name: str
    """What is shown: the content image's path, or ``test pattern``."""
    plan: ProjectionPlan
    warped: np.ndarray
    """(H, W, 3) uint8 BGR projector frame to show (``cv2.warpPerspective`` of the content)."""
    walls: WallSet
    """The scene's walls (the preview draws them)."""
    query: QueryResult | None = None
    """The query that chose the pose (:func:`warp_near`), None for a given pose."""

    def warp_document(self) -> dict[str, Any]:
        """The body of ``warp.json``: the plan with the scene, pose and score it was made for."""
        x, y, yaw = self.base_pose
        context = {
            "scene": self.scene,
            "base_pose": {"x_m": x, "y_m": y, "yaw_rad": yaw, "yaw_deg": math.degrees(yaw)},
            "score": self.score,
            "wall_id": self.wall_id,
            "floor_z_m": self.floor_z_m,
            "content": self.content_name,
        }
        return {"schema": WARP_SCHEMA, **context, **self.plan.to_dict()}

    def robot_document(self) -> dict[str, Any]:
        """The robot-facing goal message (:func:`projscore.projector.robot_message`)."""
        return robot_message(
            self.plan, extra={"scene": self.scene, "score": self.score, "wall_id": self.wall_id}
        )


def _floor_z(walls: WallSet, reach: ReachMap) -> float:
    return float(walls.floor_z) if math.isfinite(float(walls.floor_z)) else float(reach.floor_z)


def _content(cfg: Config, content: np.ndarray | None, content_name: str | None) -> tuple[np.ndarray, str]:
    if content is None:
        return test_pattern(cfg.projector.width_px, cfg.projector.height_px), content_name or "test pattern"
    return np.asarray(content), content_name or "image"


def _plan(
    folder: SceneFolder,
    cfg: Config,
    walls: WallSet,
    reach: ReachMap,
    pose: tuple[float, float, float],
    corners: np.ndarray,
    score: float,
    wall_id: int,
    *,
    robot_heading_rad: float | None,
    content: np.ndarray | None,
    content_name: str | None,
    min_scale: float,
    query: QueryResult | None = None,
) -> WarpResult:
    image, name = _content(cfg, content, content_name)
    floor_z = _floor_z(walls, reach)
    size = (int(image.shape[1]), int(image.shape[0]))
    plan = plan_projection(
        pose, corners, cfg.projector, floor_z, size, robot_heading_rad=robot_heading_rad, min_scale=min_scale
    )
    return WarpResult(
        scene=folder.key,
        base_pose=pose,
        score=score,
        wall_id=wall_id,
        floor_z_m=floor_z,
        content_name=name,
        plan=plan,
        warped=warp_content(image, plan),
        walls=walls,
        query=query,
    )


def warp_for_pose(
    folder: SceneFolder,
    cfg: Config,
    pose: tuple[float, float, float],
    *,
    robot_heading_rad: float | None = None,
    content: np.ndarray | None = None,
    content_name: str | None = None,
    min_scale: float = 1.0,
) -> WarpResult:
    """The plan for base pose ``(x m, y m, yaw rad)``, scored live; SceneError if it lights no surface.

    ``content`` is the (H, W, 3) image to show (default: a test pattern of the
    projector's size); ``robot_heading_rad`` defaults to the pose's yaw; a
    rectangle that overhangs the projector image may shrink down to
    ``min_scale`` (:func:`projscore.projector.plan_projection`).
    """
    from ..score import PoseScorer

    walls, reach = load_walls_reach(folder)
    x, y, yaw = (float(v) for v in pose)
    ps = PoseScorer(walls, reach, cfg.score, cfg.projector).score_pose(x, y, yaw)
    if ps.score <= 0 or ps.wall_id < 0:
        raise SceneError(
            f"{folder.key}: pose ({x:.2f}, {y:.2f}, {math.degrees(yaw):.1f} deg) lights no surface (score 0)"
        )
    corners = np.asarray(ps.corners, dtype=np.float64)
    return _plan(
        folder, cfg, walls, reach, (x, y, yaw), corners, float(ps.score), int(ps.wall_id),
        robot_heading_rad=robot_heading_rad, content=content, content_name=content_name, min_scale=min_scale,
    )  # fmt: skip


def warp_near(
    folder: SceneFolder,
    cfg: Config,
    near_xy: tuple[float, float],
    *,
    radius_m: float | None = None,
    method: str | None = None,
    user_xy: tuple[float, float] | None = None,
    robot_heading_rad: float | None = None,
    content: np.ndarray | None = None,
    content_name: str | None = None,
    min_scale: float = 1.0,
) -> WarpResult:
    """The plan for the best pose near ``near_xy`` (:func:`~projscore.plan.best_pose.best_pose_near`).

    SceneError when no pose within the radius scores.  With ``user_xy`` and no
    ``robot_heading_rad`` the robot faces the user as the query's user rule says.
    """
    from ..score import PoseScorer

    walls, reach = load_walls_reach(folder)
    method = cfg.query.method if method is None else method
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector) if method == "pso" else None
    res = best_pose_near(
        folder, cfg, near_xy, radius_m=radius_m, method=method, user_xy=user_xy,
        max_evaluations=PSO_EVALUATIONS, scorer=scorer,
    )  # fmt: skip
    if not res.found:
        raise SceneError(f"{folder.key}: {res.message}")
    corners = res.corners
    if corners is None:
        corners = np.asarray(
            PoseScorer(walls, reach, cfg.score, cfg.projector).score_pose(res.x, res.y, res.yaw_rad).corners,
            np.float64,
        )
    if robot_heading_rad is None and user_xy is not None:
        robot_heading_rad = res.robot_heading_rad
    return _plan(
        folder, cfg, walls, reach, (res.x, res.y, res.yaw_rad), corners, res.score, res.wall_id,
        robot_heading_rad=robot_heading_rad, content=content, content_name=content_name, min_scale=min_scale,
        query=res,
    )  # fmt: skip
