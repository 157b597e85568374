"""Ground-truth walls of a real scan, fitted from its wall-labelled points alone.

A real scan's precision/recall needs ground-truth walls that do not come from
any method's wall extraction: a wall a method misses must count as a false
negative, and methods with different walls must be judged on the same walls.
:func:`fit_truth_walls` fits them from the full-resolution points labelled
wall (NYU40 1):

1. **Planes**: walls are vertical, so a vertical plane is a line in the floor
   plane.  Repeatedly, a seeded RANSAC line fit on the pool of remaining wall
   points' (x, y) (``iterations`` hypotheses of two points each, inliers
   within ``distance_m``) takes the line with the most inliers and refits it
   by total least squares to them.  The pool's points within ``absorb_m`` of
   the line leave it (the noise and thickness of a real wall would otherwise
   make a second, parallel plane a few centimetres beside it), but the wall
   is built from all wall points within ``distance_m`` of the line, so that a
   wall fitted later still reaches the corner it shares with an earlier one.
   The loop stops when fewer than ``min_points`` points remain, the best line
   holds fewer than ``min_points`` or ``max_planes`` lines are fitted.
   (open3d's ``segment_plane`` draws its hypotheses in parallel threads, so
   its planes differ from run to run even with a fixed seed; this fit is the
   same for the same seed.)
2. **Stretches**: a line's points, sorted along it, split wherever
   consecutive points are more than ``gap_m`` apart (doors and windows with
   wall above them do not split a wall; a stretch of missing wall does).  A
   stretch is kept when it is at least ``min_length_m`` long, has at least
   ``min_points`` points and is near-vertical: the normal of its points' 3D
   plane (their smallest principal axis) within ``max_tilt_deg`` of the floor
   plane (a mislabelled floor, ceiling or sloped patch is not a wall).
3. **Extent**: p0, p1 at the stretch's first and last point along the line,
   z from the lowest to the highest of its points.
4. **Into the room**: the normal points to the side of the stretch with more
   floor points within ``room_band_m`` of it over its extent (the floor lies
   in the room: a scan sees a wall from inside); on a tie (no floor there) the
   side with more other labelled non-wall, non-ceiling points (furniture...);
   on a tie again, towards the centroid of all points.  p0 -> p1 then runs so that the normal is its
   left (as the synthetic ground truth's faces).

:func:`real_scan_truth` builds the scan's :class:`GroundTruth` on these walls
with :func:`projscore.studies.surfaces_pr.ground_truth_from_points`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..types import NYU40_CEILING, NYU40_FLOOR, NYU40_WALL, LabelledPoints, Wall
from .loader import GroundTruth
from .surfaces_pr import ground_truth_from_points


@dataclass(frozen=True)
class TruthWallOptions:
    """The choices of :func:`fit_truth_walls` (module doc)."""

    distance_m: float = 0.05
    """Inlier distance to the plane, metres."""
    iterations: int = 500
    """RANSAC hypotheses per plane."""
    max_tilt_deg: float = 10.0
    """How far the plane's normal may tilt out of the floor plane, degrees."""
    min_points: int = 50
    """Fewest points of a plane and of a stretch."""
    gap_m: float = 1.0
    """A gap along the wall wider than this splits it into stretches, metres."""
    min_length_m: float = 0.3
    """Shortest stretch kept, metres."""
    absorb_m: float = 0.1
    """Wall points this close to a fitted plane leave the pool of later fits, metres
    (the wall band of the ground truth)."""
    room_band_m: float = 1.0
    """How far from the wall the points that decide its room side may lie, metres."""
    max_planes: int = 60
    """At most this many planes are fitted."""
    seed: int = 0


def _ransac_line(xy: np.ndarray, options: TruthWallOptions, rng: np.random.Generator) -> np.ndarray:
    """Inlier mask of the two-point line with the most points within ``distance_m``."""
    n = len(xy)
    pairs = rng.integers(0, n, size=(options.iterations, 2))
    d = xy[pairs[:, 1]] - xy[pairs[:, 0]]
    norm = np.hypot(d[:, 0], d[:, 1])
    ok = norm > 1e-6
    normals = np.stack([-d[ok, 1], d[ok, 0]], 1) / norm[ok, None]
    offsets = np.einsum("ij,ij->i", normals, xy[pairs[ok, 0]])
    best, best_count = np.zeros(n, dtype=bool), -1
    for start in range(0, len(normals), 64):
        dist = np.abs(xy @ normals[start : start + 64].T - offsets[start : start + 64])
        counts = (dist <= options.distance_m).sum(0)
        k = int(np.argmax(counts))
        if counts[k] > best_count:
            best, best_count = dist[:, k] <= options.distance_m, int(counts[k])
    return best


def _line_distance(xyz: np.ndarray, centre: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Distance of points to the vertical plane through ``centre`` along ``direction``, metres."""
    return np.abs((xyz[:, :2] - centre) @ np.array([-direction[1], direction[0]]))


def _refit(xy: np.ndarray, inliers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre, unit direction, distance of every point) of the total-least-squares line of the inliers."""
    centre = xy[inliers].mean(0)
    direction = np.linalg.svd(xy[inliers] - centre, full_matrices=False)[2][0]
    return centre, direction, _line_distance(xy, centre, direction)


def _is_vertical(xyz: np.ndarray, max_tilt_deg: float) -> bool:
    """True when the points' plane (smallest principal axis as normal) is within the tilt of vertical."""
    normal = np.linalg.svd(xyz - xyz.mean(0), full_matrices=False)[2][-1]
    return abs(float(normal[2])) <= math.sin(math.radians(max_tilt_deg))


def _stretches(u: np.ndarray, gap_m: float) -> list[np.ndarray]:
    """Index arrays of runs of ``u`` (sorted) without a gap wider than ``gap_m``."""
    order = np.argsort(u, kind="stable")
    breaks = np.flatnonzero(np.diff(u[order]) > gap_m) + 1
    return np.split(order, breaks)


def _sides(
    xy: np.ndarray,
    centre: np.ndarray,
    direction: np.ndarray,
    extent: tuple[float, float],
    options: TruthWallOptions,
) -> tuple[int, int]:
    """(ahead, behind): points within ``room_band_m`` on the left / right of the line over its extent."""
    rel = xy - centre
    u, s = rel @ direction, rel @ np.array([-direction[1], direction[0]])
    near = (
        (u >= extent[0])
        & (u <= extent[1])
        & (np.abs(s) > options.distance_m)
        & (np.abs(s) <= options.room_band_m)
    )
    return int((near & (s > 0)).sum()), int((near & (s < 0)).sum())


def _room_side(
    centre: np.ndarray,
    direction: np.ndarray,
    extent: tuple[float, float],
    evidence: tuple[np.ndarray, ...],
    options: TruthWallOptions,
) -> np.ndarray:
    """The unit normal of the line into the room (module doc, step 4): the side with more points of the
    first of ``evidence[:-1]`` (floor points, other non-wall points) that tells the sides apart, else
    the side of ``evidence[-1]`` (the scan's centroid)."""
    normal = np.array([-direction[1], direction[0]])
    for xy in evidence[:-1]:
        ahead, behind = _sides(xy, centre, direction, extent, options)
        if ahead != behind:
            return normal if ahead > behind else -normal
    return normal if float((evidence[-1][0] - centre) @ normal) >= 0 else -normal


def _stretch_wall(
    xyz: np.ndarray,
    centre: np.ndarray,
    direction: np.ndarray,
    evidence: tuple[np.ndarray, ...],
    options: TruthWallOptions,
) -> Wall:
    """The wall of one stretch's points: extent along the line, z range, normal into the room."""
    u = (xyz[:, :2] - centre) @ direction
    extent = (float(u.min()), float(u.max()))
    normal = _room_side(centre, direction, extent, evidence, options)
    ends = [centre + extent[0] * direction, centre + extent[1] * direction]
    d = np.array([normal[1], -normal[0]])  # normal = left of p0 -> p1
    p0, p1 = sorted(ends, key=lambda p: float(p @ d))
    rms = float(np.sqrt(np.mean(((xyz[:, :2] - centre) @ normal) ** 2)))
    empty = np.zeros((0, 3), dtype=np.int32)
    return Wall(p0, p1, normal, float(xyz[:, 2].min()), float(xyz[:, 2].max()), empty, empty, rms, len(xyz))


def fit_truth_walls(
    xyz: np.ndarray, semantic: np.ndarray, options: TruthWallOptions = TruthWallOptions()
) -> tuple[Wall, ...]:
    """Ground-truth walls from wall-labelled points (module doc), in the order they were fitted.

    Returned as :class:`Wall` with no cells: ``rms_m`` is the RMS point distance
    to the plane, ``inliers`` the number of points of the stretch.
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    semantic = np.asarray(semantic)
    wall_points = xyz[semantic == NYU40_WALL]
    pool = wall_points
    floor = xyz[semantic == NYU40_FLOOR, :2]
    others = xyz[~np.isin(semantic, (0, NYU40_WALL, NYU40_FLOOR, NYU40_CEILING)), :2]
    evidence = (floor, others, xyz[:, :2].mean(0, keepdims=True) if len(xyz) else np.zeros((1, 2)))
    rng = np.random.default_rng(options.seed)
    walls: list[Wall] = []
    for _ in range(options.max_planes):
        if len(pool) < max(options.min_points, 2):
            break
        inliers = _ransac_line(pool[:, :2], options, rng)
        if inliers.sum() < options.min_points:
            break
        centre, direction, dist = _refit(pool[:, :2], inliers)
        pool = pool[dist > max(options.absorb_m, options.distance_m)]
        plane = wall_points[_line_distance(wall_points, centre, direction) <= options.distance_m]
        for idx in _stretches((plane[:, :2] - centre) @ direction, options.gap_m):
            w = _stretch_wall(plane[idx], centre, direction, evidence, options)
            big = len(idx) >= options.min_points and w.length_m >= options.min_length_m
            if big and _is_vertical(plane[idx], options.max_tilt_deg):
                walls.append(w)
    return tuple(walls)


def real_scan_truth(
    points: LabelledPoints, options: TruthWallOptions = TruthWallOptions(), **ground_truth_options: float
) -> GroundTruth:
    """The ground truth of a real scan on walls fitted from its own wall points (:func:`fit_truth_walls`);
    ``ground_truth_options`` go to :func:`projscore.studies.surfaces_pr.ground_truth_from_points`."""
    walls = fit_truth_walls(points.xyz, points.semantic, options)
    return ground_truth_from_points(
        points.xyz, points.semantic, walls, scene_id=points.scene_id, **ground_truth_options
    )
