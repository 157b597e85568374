"""A slow, obviously correct pose scorer: the oracle the fast drivers are checked against.

Same definitions (docs/scoring.md), none of the speed-ups: numpy slab tests against every obstacle box
and an exhaustive search of every block; no culling, no ray-casting library.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from ..config import ProjectorConfig, ScoreConfig
from ..rectangle import FACTOR_TIE_REL
from ..types import ReachMap, WallSet
from ..visibility import END_GAP_M
from .cells import wall_grid
from .scorer import PoseScore


def segments_hit_boxes(
    origin: np.ndarray, targets: np.ndarray, lo: np.ndarray, hi: np.ndarray, chunk: int = 256
) -> np.ndarray:
    """(N, M) bool: segment ``origin -> targets[n]`` (minus END_GAP_M at the end) meets box ``[lo[m], hi[m]]``."""
    origin = np.asarray(origin, dtype=np.float64)
    targets = np.asarray(targets, dtype=np.float64)
    n, m = targets.shape[0], lo.shape[0]
    out = np.zeros((n, m), dtype=bool)
    if n == 0 or m == 0:
        return out
    for a in range(0, n, chunk):
        d = targets[a : a + chunk] - origin  # (c, 3)
        length = np.linalg.norm(d, axis=1)
        t_end = np.clip(1.0 - END_GAP_M / np.maximum(length, 1e-12), 0.0, 1.0)
        t_min = np.zeros((d.shape[0], m))
        t_max = np.broadcast_to(t_end[:, None], (d.shape[0], m)).copy()
        for ax in range(3):
            da = d[:, ax][:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                t1 = (lo[None, :, ax] - origin[ax]) / da
                t2 = (hi[None, :, ax] - origin[ax]) / da
            par = da == 0.0
            inside = (origin[ax] >= lo[:, ax]) & (origin[ax] <= hi[:, ax])
            near = np.where(par, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
            far = np.where(par, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
            t_min = np.maximum(t_min, near)
            t_max = np.minimum(t_max, far)
        out[a : a + chunk] = t_min <= t_max
    return out


def tilt_interval(
    points: np.ndarray, eye: np.ndarray, yaw_rad: float, cfg: ProjectorConfig
) -> tuple[float, float]:
    """(lowest, highest) tilt, radians, that puts all ``points (N, 3)`` inside the projector image.

    The pan heads the optical axis along ``yaw_rad``; ``lowest > highest`` when no tilt in the PTU range
    (clipped to [-pi/2, pi/2]) does.  Per point, in the panned frame (forward f, left l, up v) and after a
    tilt t: optical depth ``z = f cos t + v sin t = r cos(phi - t)``, image up ``r sin(phi - t)``, image
    right ``-l``, with ``r = hypot(f, v)``, ``phi = atan2(v, f)``.  The image spans image-up / depth in
    ``[tan_lo, tan_hi]`` (:attr:`ProjectorConfig.vfov_bounds_rad`) and |right| / depth up to
    ``width_px / 2 / fx``, so ``phi - t`` must lie in ``[atan(tan_lo), atan(tan_hi)]`` and
    ``cos(phi - t) >= |l| / (tan_h r)``.
    """
    t_lo, t_hi = tilt_intervals(np.asarray(points, dtype=np.float64)[None], eye, yaw_rad, cfg)
    return float(t_lo[0]), float(t_hi[0])


def tilt_intervals(
    points: np.ndarray, eye: np.ndarray, yaw_rad: float, cfg: ProjectorConfig
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`tilt_interval` of each of ``points (B, N, 3)``: arrays (B,) of lowest and highest tilt."""
    d = np.asarray(points, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    f = d[..., 0] * math.cos(yaw_rad) + d[..., 1] * math.sin(yaw_rad)
    left = d[..., 1] * math.cos(yaw_rad) - d[..., 0] * math.sin(yaw_rad)
    v = d[..., 2]
    tan_h = 0.5 * cfg.width_px / cfg.fx_px
    lo_b, hi_b = cfg.vfov_bounds_rad  # atan of the lower and upper image edges
    r = np.sqrt(f * f + v * v)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.abs(left) / (tan_h * r)
    bad = ~(r > 0.0) | ~(q <= 1.0)
    half = np.arccos(np.where(bad, 0.0, q))
    phi = np.arctan2(v, f)
    t_lo = np.maximum(
        max(-math.pi / 2, math.radians(cfg.tilt_min_deg)), (phi - np.minimum(hi_b, half)).max(axis=-1)
    )
    t_hi = np.minimum(
        min(math.pi / 2, math.radians(cfg.tilt_max_deg)), (phi - np.maximum(lo_b, -half)).min(axis=-1)
    )
    empty = bad.any(axis=-1)
    return np.where(empty, 1.0, t_lo), np.where(empty, 0.0, t_hi)


class ReferenceScorer:
    """The reference: same output as :class:`projscore.score.PoseScorer`, orders of magnitude slower."""

    def __init__(
        self, walls: WallSet, reach: ReachMap, score_cfg: ScoreConfig, projector_cfg: ProjectorConfig
    ) -> None:
        self.walls, self.reach = walls, reach
        pc, sc = projector_cfg, score_cfg
        vs = float(walls.voxel_size)
        self.vs = vs
        floor_z = float(walls.floor_z) if math.isfinite(float(walls.floor_z)) else float(reach.floor_z)
        self.zo = floor_z + pc.height_m
        vlo, vhi = pc.vfov_bounds_rad
        self.projector = pc
        self.el_lo = math.radians(pc.tilt_min_deg) + vlo
        self.el_hi = math.radians(pc.tilt_max_deg) + vhi
        self.sc = sc
        origin = np.asarray(walls.origin, dtype=np.float64)
        self.grids = [wall_grid(w, origin, vs) for w in walls.walls]
        ijk = [np.asarray(walls.other_ijk).reshape(-1, 3)] + [
            np.asarray(w.thick_ijk).reshape(-1, 3) for w in walls.walls
        ]
        self.box_owner = np.concatenate([np.full(len(b), i - 1) for i, b in enumerate(ijk)])
        cells = np.concatenate(ijk).astype(np.float64)
        self.box_lo = origin + cells * vs
        self.box_hi = origin + (cells + 1) * vs

    def _reachable(self, x: float, y: float) -> bool:
        g = self.reach.grid
        col = math.floor((x - g.origin_xy[0]) / g.resolution)
        row = math.floor((y - g.origin_xy[1]) / g.resolution)
        h, w = self.reach.cost_m.shape
        return 0 <= row < h and 0 <= col < w and math.isfinite(float(self.reach.cost_m[row, col]))

    def _blocks(self, nv: int, nu: int) -> list[tuple[float, int, int]]:
        """(image width in cells, rows, cols) of every minimal block, largest image first."""
        aw, ah = self.sc.aspect_w, self.sc.aspect_h
        out = set()
        for h in range(1, nv + 1):
            for w in range(1, nu + 1):
                img = min(float(w), aw * h / ah)
                if math.ceil(img - 1e-12) == w and math.ceil(img * ah / aw - 1e-12) == h:
                    out.add((img, h, w))
        return sorted(out, key=lambda b: (-b[0], b[1], b[2]))

    def _factor(self, g, uc: float, zc: float, x: float, y: float) -> tuple[float, float, float]:
        """(angle factor, distance factor, 3D distance) for an image centred at (uc, zc)."""
        c = g.p0 + g.tangent * uc
        pose_angle = math.atan2(c[1] - y, c[0] - x)
        wall_angle = math.atan2(g.tangent[1], g.tangent[0])
        angle_f = abs(math.sin(wall_angle - pose_angle)) if self.sc.angle_term else 1.0
        d = math.sqrt((c[0] - x) ** 2 + (c[1] - y) ** 2 + (zc - self.zo) ** 2)
        dist_f = 1.0 if self.sc.autofocus else 1.0 - min(1.0, abs(d - self.sc.d_opt_m) / self.sc.d_tol_m)
        return angle_f, dist_f, d

    def wall_usable(self, i: int, x: float, y: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(usable without FOV window (nv, nu), elevation (nv, nu), azimuth (nu,)) of wall ``i``."""
        g = self.grids[i]
        nv, nu = g.thin.shape
        cx = g.p0[0] + g.tangent[0] * g.col_u
        cy = g.p0[1] + g.tangent[1] * g.col_u
        rho = np.hypot(cx - x, cy - y)
        el = np.arctan2(g.row_z[:, None] - self.zo, rho[None, :])
        az = np.arctan2(cy - y, cx - x)
        lit = float((np.array([x, y]) - g.p0) @ g.normal) > 0
        usable = g.thin & lit & (el >= self.el_lo) & (el <= self.el_hi)
        if usable.any() and self.sc.occlusion:
            rr, cc = np.nonzero(usable)
            targets = np.column_stack([cx[cc], cy[cc], g.row_z[rr]])
            others = self.box_owner != i
            hits = segments_hit_boxes(
                np.array([x, y, self.zo]), targets, self.box_lo[others], self.box_hi[others]
            )
            usable[rr, cc] = ~hits.any(axis=1)
        return usable, el, az

    def score_position(self, x: float, y: float, yaw_rad: np.ndarray) -> list[PoseScore]:
        yaws = np.asarray(yaw_rad, dtype=np.float64).reshape(-1)
        empty = PoseScore(0.0, -1, np.full((4, 3), np.nan), 0.0, 0.0, math.nan, math.nan)
        if not self._reachable(x, y):
            return [empty] * yaws.size
        per_wall = [self.wall_usable(i, x, y) for i in range(len(self.grids))]
        out = []
        for yaw in yaws:
            best = empty
            for i, (usable0, el, az) in enumerate(per_wall):
                pose = self._wall_best(i, usable0, el, az, float(yaw), x, y)
                if pose is not None and pose.score > best.score:
                    best = pose
            out.append(best)
        return out

    def score_pose(self, x: float, y: float, yaw_rad: float) -> PoseScore:
        return self.score_position(x, y, np.array([yaw_rad]))[0]

    def _wall_best(self, i, usable0, el, az, yaw, x, y) -> PoseScore | None:
        g = self.grids[i]
        usable = usable0
        nv, nu = usable.shape
        eye = np.array([x, y, self.zo])
        if not usable.any():
            return None
        for img, h, w in self._blocks(nv, nu):
            full = sliding_window_view(usable, (h, w)).all(axis=(2, 3))
            cands = []
            half_w = 0.5 * img * self.vs
            half_h = half_w * self.sc.aspect_h / self.sc.aspect_w
            rr, cc = np.nonzero(full)
            if rr.size == 0:
                continue
            uc_all = 0.5 * (g.col_u[cc] + g.col_u[cc + w - 1])
            zc_all = 0.5 * (g.row_z[rr] + g.row_z[rr + h - 1])
            # Each image's four outer corners, as 3D points on the wall plane.
            corners = np.empty((rr.size, 4, 3))
            for j, (du, dz) in enumerate(((-1, -1), (1, -1), (-1, 1), (1, 1))):
                u = uc_all + du * half_w
                corners[:, j, 0] = g.p0[0] + g.tangent[0] * u
                corners[:, j, 1] = g.p0[1] + g.tangent[1] * u
                corners[:, j, 2] = zc_all + dz * half_h
            t_lo, t_hi = tilt_intervals(corners, eye, yaw, self.projector)
            for r0, c0, uc, zc in zip(
                rr[t_lo <= t_hi], cc[t_lo <= t_hi], uc_all[t_lo <= t_hi], zc_all[t_lo <= t_hi]
            ):
                angle_f, dist_f, d = self._factor(g, float(uc), float(zc), x, y)
                if dist_f <= 0:
                    continue
                cands.append((angle_f * dist_f, int(r0), int(c0), uc, zc, d, angle_f))
            if not cands:
                continue
            top = max(c[0] for c in cands)
            f, r0, c0, uc, zc, d, angle_f = min(
                (c for c in cands if c[0] >= top * (1 - FACTOR_TIE_REL)), key=lambda c: (c[1], c[2])
            )
            width = img * self.vs
            height = width * self.sc.aspect_h / self.sc.aspect_w
            right = np.array([-g.normal[1], g.normal[0]])
            sgn = 1.0 if g.tangent @ right > 0 else -1.0
            ul, ur = uc - sgn * width / 2, uc + sgn * width / 2
            zb, zt = zc - height / 2, zc + height / 2
            corners = np.array(
                [[*(g.p0 + g.tangent * u), z] for u, z in ((ul, zb), (ur, zb), (ur, zt), (ul, zt))]
            )
            area = width * height
            return PoseScore(
                score=area * f,
                wall_id=i,
                corners=corners,
                area_m2=area,
                diagonal_m=math.hypot(width, height),
                distance_m=d,
                incidence_rad=math.acos(min(1.0, angle_f)),
            )
        return None
