"""Projector, pan-tilt unit and mount: from a chosen pose to pan, tilt and an undistorted warp.

Paper section 3.2: the projector on the pan-tilt unit (PTU) is pointed at the
selected surface, the four rectangle corners are back-projected into the
projector image with its intrinsics, and the media are warped with OpenCV so
that they fill exactly the rectangle on the wall.

Frames (all right-handed, metres, radians; 4x4 homogeneous transforms named
``<child>_to_<parent>`` map points of the child frame into the parent frame)
----------------------------------------------------------------------------
``map``
    The world frame of the scene: +z up, floor at ``floor_z``.
``base``
    The robot base on the floor: origin at the robot's (x, y) on the floor,
    +x = robot heading (forward), +y = left, +z = up.  ``base_to_map`` is a
    rotation by the robot heading about z plus the translation (x, y, floor_z).
``ptu``
    The PTU head after pan and tilt: origin on the tilt axis, ``height_m``
    above the floor straight above the base origin; +x = along the optical
    axis, +y = left, +z = up of the head.  Pan turns about the base z axis
    (positive = counter-clockwise seen from above, i.e. to the left), then tilt
    turns about the panned y (left) axis (positive = optical axis up).
``projector``
    The projector's optical frame, OpenCV convention: +x = image right,
    +y = image down, +z = forward along the optical axis.  Its origin, the
    optical centre, sits at ``optical_offset_m`` (forward, left, up) from the
    tilt axis in the ``ptu`` frame (zero by default, so the optical centre is
    ``height_m`` above the floor, as the scorer assumes).

Headings: the base pose ``(x, y, yaw)`` of projscore (ARCHITECTURE.md,
Conventions) names the projector's pan heading in the world.  The robot's own
heading is a separate value: by default it equals ``yaw`` (the robot faces
where it projects, pan ~ 0 up to the small correction that centres the
rectangle); pass ``robot_heading_rad`` to turn the body elsewhere (for example
toward a user) and let the PTU pan.  Always
``projector heading in map = robot heading + pan``; the pan limits apply to
``pan`` (relative to the robot heading), the tilt limits to ``tilt``.

Pixels: OpenCV convention, integer coordinates are pixel centres, so an image
of ``W x H`` pixels covers ``[-0.5, W - 0.5] x [-0.5, H - 0.5]``.  The
intrinsics are ``fx = fy = throw_ratio * width_px``, the principal point at the
image centre horizontally (``width_px / 2`` from the left image edge, i.e.
``cx = (width_px - 1) / 2`` in these pixel coordinates) and
``cy = (height_px - 1) / 2 + lens_offset * height_px / 2``: a positive vertical
lens offset puts the optical axis below the image centre, so the image is
thrown upward (the image edges then lie exactly at
:attr:`ProjectorConfig.hfov_rad` and :attr:`ProjectorConfig.vfov_bounds_rad`).

Robot message (:func:`robot_message`, ``robot.json`` / ``robot.yaml``)
----------------------------------------------------------------------
``goal.pose`` is the base goal for the navigation stack in ``goal.frame_id``
(``map``): ``x``, ``y`` in metres and ``yaw`` = robot heading in radians,
counter-clockwise from +x (also as the quaternion ``orientation_xyzw`` about
+z).  ``ptu.pan`` is relative to the robot heading (positive = left) and
``ptu.tilt`` positive = up, radians (degrees beside them).  ``homography`` is
the row-major 3x3 map from content pixels to projector pixels; the frame to
show is ``cv2.warpPerspective(content, H, (width_px, height_px))``.
``projector.projector_to_map`` is the resulting optical frame (x right,
y down, z forward) in the map, ``projector.k_matrix`` its intrinsics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from scipy.optimize import minimize

from .config import ProjectorConfig
from .errors import ProjscoreError


class UnreachableProjection(ProjscoreError):
    """The rectangle cannot be fully inside the projector image at any allowed pan and tilt."""


# ------------------------------------------------------------------ transforms


def wrap_angle(angle_rad: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(angle_rad) + math.pi) % (2.0 * math.pi) - math.pi


def rot_z(angle_rad: float) -> np.ndarray:
    """(3, 3) rotation about +z by ``angle_rad``."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(angle_rad: float) -> np.ndarray:
    """(3, 3) rotation about +y by ``angle_rad`` (right-hand rule: +x turns toward -z)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """(4, 4) transform from a (3, 3) rotation and a (3,) translation."""
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = translation
    return out


# Projector optical axes (x right, y down, z forward) expressed in the ptu head frame (fwd, left, up).
_OPTICAL_IN_PTU = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def base_to_map(x: float, y: float, heading_rad: float, floor_z: float = 0.0) -> np.ndarray:
    """(4, 4) robot base frame in the map: robot at (x, y) on the floor facing ``heading_rad``."""
    return homogeneous(rot_z(heading_rad), np.array([x, y, floor_z], dtype=np.float64))


def ptu_to_base(pan_rad: float, tilt_rad: float, cfg: ProjectorConfig) -> np.ndarray:
    """(4, 4) PTU head frame in the base frame: pan about base z, then tilt (up > 0) about the panned y."""
    rotation = rot_z(pan_rad) @ rot_y(-tilt_rad)
    return homogeneous(rotation, np.array([0.0, 0.0, cfg.height_m]))


def projector_to_ptu(cfg: ProjectorConfig) -> np.ndarray:
    """(4, 4) projector optical frame in the PTU head frame (offset of the optical centre)."""
    return homogeneous(_OPTICAL_IN_PTU, np.asarray(cfg.optical_offset_m, dtype=np.float64))


def projector_to_map(
    robot_pose: tuple[float, float, float],
    pan_rad: float,
    tilt_rad: float,
    cfg: ProjectorConfig,
    floor_z: float = 0.0,
) -> np.ndarray:
    """(4, 4) projector optical frame in the map for a robot at ``(x, y, robot_heading_rad)``."""
    x, y, heading = robot_pose
    return base_to_map(x, y, heading, floor_z) @ ptu_to_base(pan_rad, tilt_rad, cfg) @ projector_to_ptu(cfg)


def invert_transform(transform: np.ndarray) -> np.ndarray:
    """Inverse of a rigid (4, 4) transform."""
    rotation = transform[:3, :3]
    return homogeneous(rotation.T, -rotation.T @ transform[:3, 3])


def intrinsics(cfg: ProjectorConfig) -> np.ndarray:
    """(3, 3) camera matrix K of the projector (see the module doc for cx, cy)."""
    fx = cfg.fx_px
    # The exact image centre in integer-centre pixel coordinates is (W - 1) / 2; the field of
    # view then matches ProjectorConfig.hfov_rad / vfov_bounds_rad to the half pixel.
    cx = 0.5 * (cfg.width_px - 1)
    cy = 0.5 * (cfg.height_px - 1) + 0.5 * cfg.height_px * cfg.lens_offset
    return np.array([[fx, 0.0, cx], [0.0, fx, cy], [0.0, 0.0, 1.0]])


def project_points(
    points_map: np.ndarray, proj_to_map: np.ndarray, k_matrix: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) and depths (N,) along the optical axis of map points (N, 3).

    Points with depth <= 0 are behind the projector; their pixels are NaN.
    """
    pts = np.asarray(points_map, dtype=np.float64).reshape(-1, 3)
    map_to_proj = invert_transform(proj_to_map)
    cam = pts @ map_to_proj[:3, :3].T + map_to_proj[:3, 3]
    depth = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uvw = cam @ k_matrix.T
        px = uvw[:, :2] / uvw[:, 2:3]
    px[depth <= 0] = np.nan
    return px, depth


def pixel_rays(
    pixels: np.ndarray, proj_to_map: np.ndarray, k_matrix: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Ray origin (3,) and unit directions (N, 3) in the map of projector pixels (N, 2), through K^-1."""
    px = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    homog = np.column_stack([px, np.ones(len(px))])
    dirs_cam = homog @ np.linalg.inv(k_matrix).T
    dirs = dirs_cam @ proj_to_map[:3, :3].T
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    return proj_to_map[:3, 3].copy(), dirs


def intersect_plane(
    origin: np.ndarray, dirs: np.ndarray, plane_point: np.ndarray, plane_normal: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 3) where rays hit a plane and a (N,) bool mask of rays that hit it in front."""
    normal = np.asarray(plane_normal, dtype=np.float64)
    denom = dirs @ normal
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((np.asarray(plane_point) - origin) @ normal) / denom
    hit = np.isfinite(t) & (t > 0)
    points = origin + np.where(hit, t, np.nan)[:, None] * dirs
    return points, hit


# ------------------------------------------------------------------ planning


@dataclass(frozen=True)
class ProjectionPlan:
    """Everything the robot needs to project content undistorted onto a wall rectangle."""

    pan_rad: float
    """PTU pan relative to the robot heading (positive = left), radians."""
    tilt_rad: float
    """PTU tilt (positive = up), radians."""
    robot_pose: tuple[float, float, float]
    """Goal of the robot base in the map: (x m, y m, robot heading rad)."""
    projector_heading_rad: float
    """robot heading + pan: where the projector points in the map, radians."""
    projector_to_map: np.ndarray
    """(4, 4) projector optical frame (OpenCV: x right, y down, z forward) in the map."""
    k_matrix: np.ndarray
    """(3, 3) projector intrinsics."""
    projector_size_px: tuple[int, int]
    """(width, height) of the projector frame, pixels."""
    rect_corners_m: np.ndarray
    """(4, 3) wall rectangle in the map: bottom-left, bottom-right, top-right, top-left facing the wall."""
    rect_corners_px: np.ndarray
    """(4, 2) the rectangle's corners in projector pixels (same order)."""
    surface_corners_m: np.ndarray
    """(4, 3) the rectangle as given; ``rect_corners_m`` is it scaled by ``rect_scale`` about its centre."""
    rect_scale: float
    """1.0, or the shrink factor that made the given rectangle fit the projector image."""
    content_size_px: tuple[int, int]
    """(width, height) of the content image, pixels."""
    content_corners_m: np.ndarray
    """(4, 3) where the content lands on the wall (letterboxed into the rectangle), same order."""
    content_corners_px: np.ndarray
    """(4, 2) the content's corners in projector pixels, same order."""
    homography: np.ndarray
    """(3, 3) content pixels -> projector pixels (cv2.getPerspectiveTransform), H[2, 2] = 1."""
    mm_per_px: float
    """Mean size of one projector pixel on the wall inside the content, mm (sqrt of area ratio)."""
    mm_per_px_min: float
    """Smallest pixel footprint over the content's corners, mm."""
    mm_per_px_max: float
    """Largest pixel footprint over the content's corners, mm."""
    image_margin_px: float
    """Smallest distance of a rectangle corner to the image border, pixels (>= 0)."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the ``warp.json`` body)."""
        return {
            "pan_rad": self.pan_rad,
            "tilt_rad": self.tilt_rad,
            "pan_deg": math.degrees(self.pan_rad),
            "tilt_deg": math.degrees(self.tilt_rad),
            "robot_pose": {
                "x_m": self.robot_pose[0],
                "y_m": self.robot_pose[1],
                "heading_rad": self.robot_pose[2],
                "heading_deg": math.degrees(self.robot_pose[2]),
            },
            "projector_heading_rad": self.projector_heading_rad,
            "projector_to_map": self.projector_to_map.tolist(),
            "k_matrix": self.k_matrix.tolist(),
            "projector_size_px": list(self.projector_size_px),
            "rect_corners_m": self.rect_corners_m.tolist(),
            "rect_corners_px": self.rect_corners_px.tolist(),
            "surface_corners_m": self.surface_corners_m.tolist(),
            "rect_scale": self.rect_scale,
            "content_size_px": list(self.content_size_px),
            "content_corners_m": self.content_corners_m.tolist(),
            "content_corners_px": self.content_corners_px.tolist(),
            "homography": self.homography.tolist(),
            "mm_per_px": self.mm_per_px,
            "mm_per_px_min": self.mm_per_px_min,
            "mm_per_px_max": self.mm_per_px_max,
            "image_margin_px": self.image_margin_px,
        }


def _pan_is_free(cfg: ProjectorConfig) -> bool:
    return cfg.pan_max_deg - cfg.pan_min_deg >= 360.0 - 1e-9


def _image_margin(px: np.ndarray, depth: np.ndarray, cfg: ProjectorConfig) -> float:
    """Smallest signed distance (pixels) of projected points to the image border; < 0 = outside."""
    if np.any(depth <= 0) or not np.all(np.isfinite(px)):
        return -1e9
    w, h = cfg.width_px, cfg.height_px
    m = np.concatenate([px[:, 0] + 0.5, w - 0.5 - px[:, 0], px[:, 1] + 0.5, h - 0.5 - px[:, 1]])
    return float(m.min())


def _bbox_offset(px: np.ndarray, cfg: ProjectorConfig) -> np.ndarray:
    """Centre of the pixel bounding box minus the image centre, pixels."""
    centre = 0.5 * (px.min(axis=0) + px.max(axis=0))
    return centre - np.array([(cfg.width_px - 1) / 2.0, (cfg.height_px - 1) / 2.0])


def _letterbox(corners: np.ndarray, content_size: tuple[int, int]) -> np.ndarray:
    """(4, 3) corners of the largest content-aspect rectangle centred in the wall rectangle."""
    bl, br, _, tl = corners
    e_u, e_v = br - bl, tl - bl
    width_m, height_m = float(np.linalg.norm(e_u)), float(np.linalg.norm(e_v))
    aspect = content_size[0] / content_size[1]
    if width_m / height_m > aspect:
        cw, ch = height_m * aspect, height_m
    else:
        cw, ch = width_m, width_m / aspect
    u_hat, v_hat = e_u / width_m, e_v / height_m
    origin = bl + 0.5 * (width_m - cw) * u_hat + 0.5 * (height_m - ch) * v_hat
    return np.array([origin, origin + cw * u_hat, origin + cw * u_hat + ch * v_hat, origin + ch * v_hat])


def _check_rectangle(corners: np.ndarray) -> None:
    if corners.shape != (4, 3) or not np.all(np.isfinite(corners)):
        raise ProjscoreError(f"rectangle corners must be a finite (4, 3) array, got shape {corners.shape}")
    e_u, e_v = corners[1] - corners[0], corners[3] - corners[0]
    nu, nv = np.linalg.norm(e_u), np.linalg.norm(e_v)
    closing = np.linalg.norm(corners[2] - (corners[0] + e_u + e_v))
    if nu < 1e-6 or nv < 1e-6 or abs(e_u @ e_v) > 1e-6 * nu * nv + 1e-9 or closing > 1e-6 * max(nu, nv):
        raise ProjscoreError("rectangle corners are not a non-degenerate rectangle (BL, BR, TR, TL)")


def _pixel_footprint_mm(
    px: np.ndarray, proj_to_map: np.ndarray, k_matrix: np.ndarray, plane_point: np.ndarray, normal: np.ndarray
) -> np.ndarray:
    """Square root of the wall area covered by one projector pixel at each of the pixels (N, 2), mm."""
    px = np.asarray(px, dtype=np.float64)
    stacked = np.concatenate([px, px + [1.0, 0.0], px + [0.0, 1.0]])
    origin, dirs = pixel_rays(stacked, proj_to_map, k_matrix)
    pts, _ = intersect_plane(origin, dirs, plane_point, normal)
    n = len(px)
    du, dv = pts[n : 2 * n] - pts[:n], pts[2 * n :] - pts[:n]
    return 1000.0 * np.sqrt(np.linalg.norm(np.cross(du, dv), axis=1))


def _polygon_area(px: np.ndarray) -> float:
    x, y = px[:, 0], px[:, 1]
    return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


class _Aim:
    """Pan and tilt for one base pose: centre a rectangle's pixel bounding box, else keep it farthest inside."""

    def __init__(self, x: float, y: float, heading: float, cfg: ProjectorConfig, floor_z: float) -> None:
        self.x, self.y, self.heading, self.cfg, self.floor_z = x, y, heading, cfg, floor_z
        self.k_matrix = intrinsics(cfg)
        self.tilt_lo, self.tilt_hi = math.radians(cfg.tilt_min_deg), math.radians(cfg.tilt_max_deg)
        self.pan_free = _pan_is_free(cfg)
        self.pan_lo, self.pan_hi = math.radians(cfg.pan_min_deg), math.radians(cfg.pan_max_deg)
        self.eye = np.array([x, y, floor_z + cfg.height_m])
        self.corners = np.zeros((4, 3))
        """The (4, 3) rectangle being aimed at, metres."""

    def pose_of(self, pan: float, tilt: float) -> np.ndarray:
        return projector_to_map((self.x, self.y, self.heading), pan, tilt, self.cfg, self.floor_z)

    def project(self, pan: float, tilt: float) -> tuple[np.ndarray, np.ndarray]:
        return project_points(self.corners, self.pose_of(pan, tilt), self.k_matrix)

    def offset(self, pan: float, tilt: float) -> np.ndarray:
        px, depth = self.project(pan, tilt)
        if np.any(depth <= 0):
            return np.array([np.nan, np.nan])
        return _bbox_offset(px, self.cfg)

    def solve(self, pan: float, tilt: float, free: tuple[bool, bool]) -> tuple[float, float]:
        """Gauss-Newton on the bounding-box offset over the free angles (pixels -> 0)."""
        step = 1e-5
        for _ in range(30):
            r = self.offset(pan, tilt)
            if not np.all(np.isfinite(r)) or np.max(np.abs(r)) < 1e-6:
                break
            cols = []
            if free[0]:
                cols.append((self.offset(pan + step, tilt) - r) / step)
            if free[1]:
                cols.append((self.offset(pan, tilt + step) - r) / step)
            jac = np.column_stack(cols)
            if not np.all(np.isfinite(jac)):
                break
            delta = np.linalg.lstsq(jac, -r, rcond=None)[0]
            delta = np.clip(delta, -0.3, 0.3)
            i = 0
            if free[0]:
                pan = float(wrap_angle(pan + delta[i]))
                i += 1
            if free[1]:
                tilt = float(tilt + delta[i])
        return pan, tilt

    def pan_ok(self, p: float) -> bool:
        return self.pan_free or self.pan_lo - 1e-12 <= p <= self.pan_hi + 1e-12

    def clamp_pan(self, p: float) -> float:
        if self.pan_free:
            return p
        return float(np.clip(p, self.pan_lo, self.pan_hi))

    def clamp_tilt(self, t: float) -> float:
        return float(np.clip(t, self.tilt_lo, self.tilt_hi))

    def fit(self, rect: np.ndarray) -> tuple[float, float, float, np.ndarray, float, float]:
        """Pan, tilt, image margin, corner pixels and the unconstrained centring angles for ``rect``."""
        cfg = self.cfg
        self.corners = rect
        # Initial guess: the optical axis toward the rectangle centre, corrected for the
        # image centre sitting above the axis by the lens offset.
        d = rect.mean(axis=0) - self.eye
        pan = float(wrap_angle(math.atan2(d[1], d[0]) - self.heading))
        centre_elev = math.atan2(-(0.5 * (cfg.height_px - 1) - self.k_matrix[1, 2]), cfg.fx_px)
        tilt = math.atan2(d[2], math.hypot(d[0], d[1])) - centre_elev
        pan, tilt = self.solve(pan, tilt, (True, True))
        ideal_pan, ideal_tilt = pan, tilt
        if not (self.tilt_lo <= tilt <= self.tilt_hi and self.pan_ok(pan)):
            tilt_c, pan_c = self.clamp_tilt(tilt), self.clamp_pan(pan)
            free = (pan_c == pan, tilt_c == tilt)
            pan, tilt = self.solve(pan_c, tilt_c, free) if any(free) else (pan_c, tilt_c)
            pan, tilt = self.clamp_pan(pan), self.clamp_tilt(tilt)
        px, depth = self.project(pan, tilt)
        margin = _image_margin(px, depth, cfg)
        if margin < 0:
            pan, tilt, margin = self._widest_margin(ideal_pan, ideal_tilt, (pan, tilt, margin))
            px, depth = self.project(pan, tilt)
        return pan, tilt, margin, px, ideal_pan, ideal_tilt

    def _widest_margin(
        self, ideal_pan: float, ideal_tilt: float, best: tuple[float, float, float]
    ) -> tuple[float, float, float]:
        """Fallback: the allowed (pan, tilt, margin) that keeps the corners farthest inside the image."""
        tilt_lo, tilt_hi = self.tilt_lo, self.tilt_hi

        def neg_margin(v: np.ndarray) -> float:
            p, t = float(v[0]), float(v[1])
            if not self.pan_ok(p) or not tilt_lo <= t <= tilt_hi:
                return 1e12
            q, dq = self.project(p, t)
            return -_image_margin(q, dq, self.cfg)

        pan0 = self.clamp_pan(ideal_pan)
        for p0, t0 in ((pan0, self.clamp_tilt(ideal_tilt)), (pan0, tilt_lo), (pan0, tilt_hi)):
            simplex = np.array([[p0, t0], [p0 + 0.05, t0], [p0, t0 + 0.05 if t0 < tilt_hi else t0 - 0.05]])
            res = minimize(
                neg_margin,
                np.array([p0, t0]),
                method="Nelder-Mead",
                options={"xatol": 1e-7, "fatol": 1e-6, "maxiter": 400, "initial_simplex": simplex},
            )
            if -res.fun > best[2]:
                best = (float(res.x[0]), float(res.x[1]), float(-res.fun))
        return best


def _shrink_to_fit(aim: _Aim, corners: np.ndarray, min_scale: float):
    """The largest scale in ``[min_scale, 1)`` about the centre at which ``corners`` fit, bisected to 1e-5,
    with the rectangle and its :meth:`_Aim.fit`; None when even ``min_scale`` does not fit."""
    centre = corners.mean(axis=0)
    lo_s, hi_s = min_scale, 1.0
    if aim.fit(centre + min_scale * (corners - centre))[2] < 0:
        return None
    found = min_scale
    for _ in range(30):
        mid = 0.5 * (lo_s + hi_s)
        if aim.fit(centre + mid * (corners - centre))[2] >= 0:
            lo_s, found = mid, mid
        else:
            hi_s = mid
        if hi_s - lo_s < 1e-5:
            break
    used = centre + found * (corners - centre)
    return found, used, aim.fit(used)


def plan_projection(
    base_pose: tuple[float, float, float],
    corners: np.ndarray,
    cfg: ProjectorConfig,
    floor_z: float = 0.0,
    content_size: tuple[int, int] = (1920, 1080),
    robot_heading_rad: float | None = None,
    min_scale: float = 1.0,
) -> ProjectionPlan:
    """Pan, tilt and the content-to-projector homography that fill the wall rectangle.

    ``base_pose`` is ``(x, y, yaw)`` with yaw the projector heading (used as the
    robot heading unless ``robot_heading_rad`` is given).  ``corners`` is the
    (4, 3) rectangle in the map (bottom-left, bottom-right, top-right, top-left
    as seen facing the wall).  Pan and tilt centre the rectangle's pixel
    bounding box in the projector image; if a limit stops that, the other
    angle is re-centred and, failing a fit, the pan/tilt inside the limits that
    keeps the rectangle farthest inside the image is used.  If no allowed
    pan/tilt puts all four corners inside the image, :class:`UnreachableProjection`.
    The content keeps its aspect ratio (letterboxed, centred in the rectangle).

    ``min_scale < 1`` allows shrinking a rectangle that does not fit about its
    centre (keeping its aspect ratio) to the largest scale >= ``min_scale``
    that fits (the scorer's rectangles fit exactly at pan = yaw, but a rectangle from elsewhere, or a
    pose with an optical offset or pan limits, may not); the plan records
    the scale in ``rect_scale`` and the given rectangle in ``surface_corners_m``.
    """
    corners = np.asarray(corners, dtype=np.float64)
    _check_rectangle(corners)
    if content_size[0] <= 0 or content_size[1] <= 0:
        raise ProjscoreError(f"content size must be positive, got {content_size}")
    x, y, yaw = (float(v) for v in base_pose)
    heading = yaw if robot_heading_rad is None else float(robot_heading_rad)
    aim = _Aim(x, y, heading, cfg, floor_z)
    pan, tilt, margin, px, ideal_pan, ideal_tilt = aim.fit(corners)
    scale, used = 1.0, corners
    if margin < 0 and min_scale < 1.0:
        shrunk = _shrink_to_fit(aim, corners, min_scale)
        if shrunk is not None:
            scale, used, (pan, tilt, margin, px, _, _) = shrunk
    if margin < 0:
        aim.corners = corners
        raise UnreachableProjection(
            _unreachable_message(corners, ideal_pan, ideal_tilt, cfg, aim.k_matrix, aim.eye)
        )
    return _plan(aim, pan, tilt, margin, px, corners, used, scale, content_size)


def _plan(aim: _Aim, pan, tilt, margin, px, corners, used, scale, content_size) -> ProjectionPlan:
    """The :class:`ProjectionPlan` of an aim that fits ``used`` (``corners`` scaled by ``scale``)."""
    k_matrix = aim.k_matrix
    proj_to_map = aim.pose_of(pan, tilt)
    content_m = _letterbox(used, content_size)
    content_px, _ = project_points(content_m, proj_to_map, k_matrix)
    cw, ch = content_size
    # Content corners in pixel-edge terms (pixel centres are integers), in BL, BR, TR, TL order.
    src = np.array([[-0.5, ch - 0.5], [cw - 0.5, ch - 0.5], [cw - 0.5, -0.5], [-0.5, -0.5]], dtype=np.float32)
    homography = cv2.getPerspectiveTransform(src, content_px.astype(np.float32)).astype(np.float64)
    homography /= homography[2, 2]

    normal = np.cross(corners[1] - corners[0], corners[3] - corners[0])
    normal /= np.linalg.norm(normal)
    area_m2 = float(np.linalg.norm(content_m[1] - content_m[0]) * np.linalg.norm(content_m[3] - content_m[0]))
    mm_mean = 1000.0 * math.sqrt(area_m2 / _polygon_area(content_px))
    foot = _pixel_footprint_mm(content_px, proj_to_map, k_matrix, corners[0], normal)
    return ProjectionPlan(
        pan_rad=float(pan),
        tilt_rad=float(tilt),
        robot_pose=(aim.x, aim.y, float(wrap_angle(aim.heading))),
        projector_heading_rad=float(wrap_angle(aim.heading + pan)),
        projector_to_map=proj_to_map,
        k_matrix=k_matrix,
        projector_size_px=(aim.cfg.width_px, aim.cfg.height_px),
        rect_corners_m=used.copy(),
        surface_corners_m=corners.copy(),
        rect_scale=float(scale),
        rect_corners_px=px,
        content_size_px=(int(cw), int(ch)),
        content_corners_m=content_m,
        content_corners_px=content_px,
        homography=homography,
        mm_per_px=mm_mean,
        mm_per_px_min=float(foot.min()),
        mm_per_px_max=float(foot.max()),
        image_margin_px=float(margin),
    )


def _unreachable_message(
    corners: np.ndarray,
    pan: float,
    tilt: float,
    cfg: ProjectorConfig,
    k_matrix: np.ndarray,
    eye: np.ndarray,
) -> str:
    """Say why the rectangle does not fit: a limit, or a rectangle larger than the image."""
    reasons = []
    if math.degrees(tilt) > cfg.tilt_max_deg + 1e-9 or math.degrees(tilt) < cfg.tilt_min_deg - 1e-9:
        reasons.append(
            f"centring needs tilt {math.degrees(tilt):.1f} deg, limits [{cfg.tilt_min_deg:.1f}, {cfg.tilt_max_deg:.1f}]"
        )
    if not _pan_is_free(cfg) and not cfg.pan_min_deg - 1e-9 <= math.degrees(pan) <= cfg.pan_max_deg + 1e-9:
        reasons.append(
            f"centring needs pan {math.degrees(pan):.1f} deg, limits [{cfg.pan_min_deg:.1f}, {cfg.pan_max_deg:.1f}]"
        )
    if not reasons:
        reasons.append("the rectangle is larger than the projector image from this position")
    centre = corners.mean(axis=0)
    return (
        f"rectangle centred at ({centre[0]:.2f}, {centre[1]:.2f}, {centre[2]:.2f}) m cannot be projected "
        f"from ({eye[0]:.2f}, {eye[1]:.2f}) m: " + "; ".join(reasons)
    )


# ------------------------------------------------------------------ content and warp


def test_pattern(
    width_px: int = 1920, height_px: int = 1080, squares_x: int = 16, border_px: int = 0
) -> np.ndarray:
    """(H, W, 3) uint8 checkerboard with a red border: square cells of equal size, centred.

    The border is ``border_px`` wide (default: 1/54 of the height); the
    checkerboard of ``squares_x`` columns and as many rows as fit fills the
    inside, centred, so every square has the same pixel size.
    """
    border = border_px if border_px > 0 else max(2, height_px // 54)
    img = np.full((height_px, width_px, 3), 255, np.uint8)
    img[:border], img[-border:], img[:, :border], img[:, -border:] = (
        (0, 0, 220),
        (0, 0, 220),
        (0, 0, 220),
        (0, 0, 220),
    )
    inner_w, inner_h = width_px - 2 * border, height_px - 2 * border
    side = inner_w // squares_x
    rows = inner_h // side
    x0 = border + (inner_w - side * squares_x) // 2
    y0 = border + (inner_h - side * rows) // 2
    jj, ii = np.meshgrid(np.arange(squares_x * side), np.arange(rows * side))
    black = ((ii // side + jj // side) % 2) == 0
    patch = np.where(black[..., None], np.uint8(0), np.uint8(255)).repeat(3, axis=2)
    img[y0 : y0 + rows * side, x0 : x0 + squares_x * side] = patch
    return img


test_pattern.__test__ = False  # not a pytest test despite the name


def warp_content(
    image: np.ndarray, plan: ProjectionPlan, interpolation: int = cv2.INTER_LINEAR
) -> np.ndarray:
    """The projector frame (projector-sized, black outside the content) for a content image."""
    h, w = image.shape[:2]
    if (w, h) != plan.content_size_px:
        raise ProjscoreError(f"content image is {w}x{h} px but the plan was made for {plan.content_size_px}")
    return cv2.warpPerspective(
        image,
        plan.homography,
        plan.projector_size_px,
        flags=interpolation,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=0,
    )


def robot_message(
    plan: ProjectionPlan, frame_id: str = "map", extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The robot-facing goal: navigation goal, PTU angles, homography and frame conventions.

    ``goal.pose`` is the base_link goal for the navigation stack in ``frame_id``
    (x, y in metres, yaw = robot heading in radians, counter-clockwise from +x;
    quaternion about +z given too).  ``ptu.pan`` is relative to the robot
    heading (positive = left), ``ptu.tilt`` positive = up.  ``homography``
    maps content pixels to projector pixels (row-major 3x3, pixel centres at
    integer coordinates); the frame to show is ``cv2.warpPerspective(content,
    H, (width, height))``.
    """
    x, y, heading = plan.robot_pose
    msg: dict[str, Any] = {
        "schema": "projscore_goal/1",
        "goal": {
            "frame_id": frame_id,
            "pose": {
                "x": x,
                "y": y,
                "yaw": heading,
                "orientation_xyzw": [0.0, 0.0, math.sin(heading / 2.0), math.cos(heading / 2.0)],
            },
        },
        "ptu": {
            "pan": plan.pan_rad,
            "tilt": plan.tilt_rad,
            "pan_deg": math.degrees(plan.pan_rad),
            "tilt_deg": math.degrees(plan.tilt_rad),
        },
        "projector": {
            "width_px": plan.projector_size_px[0],
            "height_px": plan.projector_size_px[1],
            "k_matrix": plan.k_matrix.tolist(),
            "projector_to_map": plan.projector_to_map.tolist(),
            "optical_frame": "x right, y down, z forward (OpenCV)",
        },
        "content": {"width_px": plan.content_size_px[0], "height_px": plan.content_size_px[1]},
        "homography": plan.homography.tolist(),
        "surface": {
            "corners_m": plan.rect_corners_m.tolist(),
            "corner_order": "bottom-left, bottom-right, top-right, top-left (facing the wall)",
            "mm_per_px": plan.mm_per_px,
        },
    }
    if extra:
        msg.update(extra)
    return msg
