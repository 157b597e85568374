"""The pose a view shows: the best pose near a floor point, its pan/tilt plan and the lit geometry."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SceneError
from ..projector import (
    ProjectionPlan,
    UnreachableProjection,
    intersect_plane,
    pixel_rays,
    plan_projection,
    test_pattern,
    warp_content,
)
from ..query import QueryResult, best_pose_grid, best_pose_pso
from ..score import PoseScorer
from .content import SceneContent

METHODS = ("grid", "pso")


@dataclass(frozen=True)
class PoseView:
    """A found pose, the projection plan for it and the content shown on the wall."""

    result: QueryResult
    plan: ProjectionPlan
    content: np.ndarray
    """(h, w, 3) uint8 RGB image shown in the rectangle (the test pattern unless given)."""
    frame: np.ndarray
    """(H, W, 3) uint8 RGB projector frame (the content warped by the plan's homography)."""
    image_corners_m: np.ndarray
    """(4, 3) where the projector image's corners land on the rectangle's plane, metres."""

    def summary(self) -> str:
        """One line: method, position, yaw, score and wall (the numbers ``projscore query`` prints)."""
        r = self.result
        return (
            f"{r.method}: x {r.x:.3f} m, y {r.y:.3f} m, yaw {np.degrees(r.yaw_rad):.1f} deg, "
            f"score {r.score:.3f} m^2, wall {r.wall_id}"
        )


def find_pose(
    content: SceneContent,
    near_xy: tuple[float, float],
    radius_m: float,
    method: str = "grid",
    scorer: PoseScorer | None = None,
    max_evaluations: int = 1000,
) -> QueryResult:
    """The best pose within ``radius_m`` of ``near_xy``: ``grid`` from scores.npz, ``pso`` scored live."""
    cfg = content.config
    if method == "grid":
        return best_pose_grid(
            content.scores,
            content.surfaces,
            near_xy,
            radius_m,
            reach=content.reach,
            query_cfg=cfg.query,
            projector_cfg=cfg.projector,
        )
    if method != "pso":
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    scorer = scorer or PoseScorer(content.walls, content.reach, cfg.score, cfg.projector)
    return best_pose_pso(
        scorer, near_xy, radius_m, cfg.query, cfg.projector, seed=cfg.seed, max_evaluations=max_evaluations
    )


def lit_quad(plan: ProjectionPlan) -> np.ndarray:
    """(4, 3) corners of the whole projector image on the rectangle's plane (top-left, top-right,
    bottom-right, bottom-left in projector pixels)."""
    w, h = plan.projector_size_px
    pixels = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
    origin, dirs = pixel_rays(pixels, plan.projector_to_map, plan.k_matrix)
    corners = plan.rect_corners_m
    normal = np.cross(corners[1] - corners[0], corners[3] - corners[0])
    points, hit = intersect_plane(origin, dirs, corners[0], normal)
    if not hit.all():
        raise SceneError("the projector image does not meet the rectangle's plane")
    return points


def pose_view(content: SceneContent, result: QueryResult, image_rgb: np.ndarray | None = None) -> PoseView:
    """Plan pan/tilt for a found pose and warp the content (default: the test pattern) for it."""
    if not result.found:
        raise SceneError(f"{content.key}: {result.message}")
    if result.corners is None:
        raise SceneError(f"{content.key}: the pose has no rectangle in surfaces.parquet")
    pc = content.config.projector
    image = test_pattern(pc.width_px, pc.height_px)[..., ::-1] if image_rgb is None else image_rgb
    image = np.ascontiguousarray(image)
    size = (int(image.shape[1]), int(image.shape[0]))
    try:
        plan = plan_projection(
            (result.x, result.y, result.yaw_rad),
            result.corners,
            pc,
            content.floor_z,
            size,
            robot_heading_rad=result.robot_heading_rad,
        )
    except UnreachableProjection as err:
        raise SceneError(f"{content.key}: {err}") from None
    frame = warp_content(image, plan)
    return PoseView(result, plan, image, frame, lit_quad(plan))
