"""Ground-truth walls fitted from wall-labelled points: a hand-built L-shaped room, then real ScanNet scans."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from rooms import plane_lattice
from scipy import ndimage

from projscore.config import StudyConfig
from projscore.studies.loader import SURFACE_CORNER_COLUMNS, GroundTruthWall
from projscore.studies.surfaces_pr import (
    evaluate_surfaces,
    free_regions,
    ground_truth_from_points,
    min_rectangle_m,
)
from projscore.studies.truth_walls import TruthWallOptions, fit_truth_walls, real_scan_truth
from projscore.types import NYU40_CEILING, NYU40_FLOOR, NYU40_WALL, LabelledPoints

HEIGHT = 2.6
# The L-shaped room's wall stretches (p0, p1), counter-clockwise: the room is on their left.
# The wall y = 0 has no points for x in 2.0-3.5 m (1.5 m: more than the 1 m gap): two stretches.
L_WALLS = [
    ((0.0, 0.0), (2.0, 0.0)),
    ((3.5, 0.0), (6.0, 0.0)),
    ((6.0, 0.0), (6.0, 3.0)),
    ((6.0, 3.0), (3.0, 3.0)),
    ((3.0, 3.0), (3.0, 5.0)),
    ((3.0, 5.0), (0.0, 5.0)),
    ((0.0, 5.0), (0.0, 0.0)),
]


def _wall_points(p0, p1, spacing: float) -> np.ndarray:
    p0, p1 = np.asarray(p0), np.asarray(p1)
    length = float(np.linalg.norm(p1 - p0))
    u, z = plane_lattice(0.0, length, 0.0, HEIGHT, spacing)
    xy = p0 + np.outer(u / length, p1 - p0)
    return np.column_stack([xy, z])


def l_room(
    spacing: float = 0.03,
    noise_m: float = 0.005,
    extra: list[tuple[np.ndarray, int]] = (),
    floor: bool = True,
) -> LabelledPoints:
    """Wall, floor and ceiling points of the L-shaped room [0, 6] x [0, 5] less [3, 6] x [3, 5]."""
    parts = [(_wall_points(a, b, spacing), NYU40_WALL) for a, b in L_WALLS]
    x, y = plane_lattice(0.0, 6.0, 0.0, 5.0, spacing)
    inside = ~((x > 3.0) & (y > 3.0))
    x, y = x[inside], y[inside]
    if floor:
        parts.append((np.column_stack([x, y, np.zeros_like(x)]), NYU40_FLOOR))
        parts.append((np.column_stack([x, y, np.full_like(x, HEIGHT)]), NYU40_CEILING))
    parts += list(extra)
    xyz = np.concatenate([p for p, _ in parts])
    sem = np.concatenate([np.full(len(p), lab) for p, lab in parts])
    xyz = xyz + np.random.default_rng(1).normal(0.0, noise_m, xyz.shape)
    return LabelledPoints(xyz.astype(np.float32), sem, np.zeros(len(sem), np.uint32), "l_room", "test")


def _match(walls, p0, p1):
    """The fitted wall on the known stretch p0 -> p1: parallel within 1 degree, offsets within 2 cm."""
    p0, p1 = np.asarray(p0), np.asarray(p1)
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    n = np.array([-d[1], d[0]])
    found = []
    for w in walls:
        wd = (w.p1 - w.p0) / w.length_m
        mid_u = float(((w.p0 + w.p1) / 2 - p0) @ d)
        if abs(wd[0] * d[1] - wd[1] * d[0]) > math.sin(math.radians(1.0)):
            continue
        if max(abs(float((w.p0 - p0) @ n)), abs(float((w.p1 - p0) @ n))) > 0.02:
            continue
        if 0.0 < mid_u < np.linalg.norm(p1 - p0):
            found.append(w)
    return found


def test_l_room_walls_match_the_known_planes_and_face_inward():
    pts = l_room()
    walls = fit_truth_walls(pts.xyz, pts.semantic)
    assert len(walls) == len(L_WALLS)
    for p0, p1 in L_WALLS:
        (w,) = _match(walls, p0, p1)
        d = np.subtract(p1, p0) / np.linalg.norm(np.subtract(p1, p0))
        inward = np.array([-d[1], d[0]])
        assert w.normal @ inward > math.cos(math.radians(1.0))  # into the room
        # p0 -> p1 runs with the room on its left, ends within the 3 cm lattice spacing.
        assert np.linalg.norm(w.p0 - p0) < 0.03 and np.linalg.norm(w.p1 - p1) < 0.03
        assert abs(w.z_min) < 0.03 and abs(w.z_max - HEIGHT) < 0.03
        assert w.rms_m < 0.01
    again = fit_truth_walls(pts.xyz, pts.semantic)
    assert all(
        np.array_equal(a.p0, b.p0) and np.array_equal(a.normal, b.normal) for a, b in zip(walls, again)
    )


def _normal_of(walls, p0, p1) -> np.ndarray:
    (w,) = _match(walls, p0, p1)
    return np.round(w.normal, 2)


def test_room_side_floor_first_then_other_points_then_the_centroid():
    a, b = plane_lattice(0.3, 2.7, 0.0, 1.0, 0.03)
    outside = np.column_stack([6.1 + 0.8 * b, a, 0.5 + 0 * a])  # a pile of points beyond the wall x = 6
    walls = fit_truth_walls(*_xyz_sem(l_room(extra=[(outside, 38)])))
    assert list(_normal_of(walls, (6.0, 0.0), (6.0, 3.0))) == [-1.0, 0.0]  # the floor decides: inward
    walls = fit_truth_walls(*_xyz_sem(l_room(extra=[(outside, 38)], floor=False)))
    assert list(_normal_of(walls, (6.0, 3.0), (6.0, 0.0))) == [1.0, 0.0]  # no floor: the pile decides
    walls = fit_truth_walls(*_xyz_sem(l_room(floor=False)))  # nothing but walls: towards the centroid
    for p0, p1 in L_WALLS:
        d = np.subtract(p1, p0) / np.linalg.norm(np.subtract(p1, p0))
        assert list(_normal_of(walls, p0, p1)) == [-d[1], d[0]]


def _xyz_sem(pts: LabelledPoints) -> tuple[np.ndarray, np.ndarray]:
    return pts.xyz, pts.semantic


def test_gap_and_minimum_length_options():
    pts = l_room()
    # A gap limit above the 1.5 m hole joins the two stretches of the wall y = 0 into one 6 m wall.
    walls = fit_truth_walls(pts.xyz, pts.semantic, TruthWallOptions(gap_m=2.0))
    assert len(walls) == len(L_WALLS) - 1
    (w,) = _match(walls, (0.0, 0.0), (6.0, 0.0))
    assert w.length_m == pytest.approx(6.0, abs=0.03)
    # Stretches shorter than 2.1 m go: the two 2 m walls (x 0-2 m on y = 0, y 3-5 m on x = 3).
    walls = fit_truth_walls(pts.xyz, pts.semantic, TruthWallOptions(min_length_m=2.1))
    assert sorted(round(w.length_m, 1) for w in walls) == [2.5, 3.0, 3.0, 3.0, 5.0]


def test_sloped_wall_labelled_points_make_no_wall():
    a, b = plane_lattice(1.0, 2.0, 1.0, 2.0, 0.03)
    ramp = np.column_stack([a, b, 1.0 + (b - 1.0)])  # 45 degrees: no vertical plane
    pts = l_room(extra=[(ramp, NYU40_WALL)])
    walls = fit_truth_walls(pts.xyz, pts.semantic)
    assert len(walls) == len(L_WALLS)
    for w in walls:
        mid = (w.p0 + w.p1) / 2
        assert not (0.9 < mid[0] < 2.1 and 0.9 < mid[1] < 2.1)


def test_real_scan_truth_of_the_l_room():
    gt = real_scan_truth(l_room(), resolution_m=0.05)
    assert len(gt.walls) == len(L_WALLS)
    for w in gt.walls:  # bare walls: all free but the cells the sampling leaves empty at the border
        assert w.mask[1:-1, 1:-1].all()
        assert (w.obstruction == 0).all()


# ----------------------------------------------------------------- real ScanNet scans


def _scannet(root, scene_id: str) -> LabelledPoints:
    from projscore.config import Config
    from projscore.datasets import get_adapter

    return get_adapter("scannet-export").load(root, scene_id, Config())


def _covered(xyz: np.ndarray, walls, band_m: float = 0.1) -> np.ndarray:
    """Points within ``band_m`` of some wall's rectangle."""
    out = np.zeros(len(xyz), dtype=bool)
    for w in walls:
        d = (w.p1 - w.p0) / w.length_m
        rel = xyz[:, :2] - w.p0
        u = rel @ d
        z = xyz[:, 2]
        out |= (
            (np.abs(rel @ w.normal) <= band_m)
            & (u >= 0)
            & (u <= w.length_m)
            & (z >= w.z_min)
            & (z <= w.z_max)
        )
    return out


@pytest.mark.realdata
def test_fitted_walls_cover_the_wall_points_of_real_scans(realdata_scannet):
    """Measured: 0.98-1.00 of the wall-labelled points within the 10 cm wall band of a fitted wall
    (scene0004_00, 726 wall points on a low, tilted strip under its windows, has no wall)."""
    from projscore.datasets import get_adapter

    scenes = get_adapter("scannet-export").list_scenes(realdata_scannet)
    assert len(scenes) == 11
    fractions = {}
    for sid in scenes:
        pts = _scannet(realdata_scannet, sid)
        wall = pts.xyz[pts.semantic == NYU40_WALL].astype(np.float64)
        if len(wall) < 5000:
            continue
        fractions[sid] = _covered(wall, fit_truth_walls(pts.xyz, pts.semantic)).mean()
    assert len(fractions) == 10
    assert min(fractions.values()) > 0.97, fractions


def _region_rectangle(w: GroundTruthWall, labels: np.ndarray, region: int, wall_id: int) -> dict:
    """A surfaces row: the minimum 16:9 rectangle fully inside one free region of ``w``."""
    mw, mh = min_rectangle_m(StudyConfig().pr_min_diagonal_m)
    hc, wc = int(math.ceil(mh / w.resolution_m)), int(math.ceil(mw / w.resolution_m))
    inside = (labels == region).astype(float)
    win = ndimage.uniform_filter(inside, size=(hc, wc), mode="constant", origin=(-(hc // 2), -(wc // 2)))
    iv0, iu0 = np.argwhere(win > 1 - 1e-9)[0]
    u0, z0 = iu0 * w.resolution_m + 0.01, w.z_min_m + iv0 * w.resolution_m + 0.01
    u1, z1 = u0 + mw - 0.02, z0 + mh - 0.02
    a, b = w.p0 + u0 * w.direction, w.p0 + u1 * w.direction
    row = dict(zip(SURFACE_CORNER_COLUMNS, np.ravel([(*b, z0), (*a, z0), (*a, z1), (*b, z1)])))
    row.update(ix=0, iy=0, k=0, wall_id=wall_id, score=1.0, area_m2=(u1 - u0) * (z1 - z0), diagonal_m=0.0)
    return row


def _sin(a: np.ndarray, b: np.ndarray) -> float:
    """|sin| of the angle between two 2D unit vectors."""
    return abs(float(a[0] * b[1] - a[1] * b[0]))


@pytest.mark.realdata
def test_a_missed_wall_is_a_false_negative(realdata_scannet):
    """scene0000_00: a method that finds one real wall less loses recall on the fitted truth; on truth
    built from its own walls that wall would not exist, so missing it could never cost recall."""
    walls_mod = pytest.importorskip("projscore.walls")
    from projscore.config import NdtConfig, WallsConfig
    from projscore.ndt import build_voxel_map

    pts = _scannet(realdata_scannet, "scene0000_00")
    gt = real_scan_truth(pts)
    mw, mh = min_rectangle_m(StudyConfig().pr_min_diagonal_m)
    rows, regions_of = [], {}
    for i, w in enumerate(gt.walls):
        labels, good = free_regions(w, mw, mh)
        regions_of[i] = len(good)
        rows += [_region_rectangle(w, labels, g, i) for g in good]
    rows += [dict(rows[0], score=0.5, wall_id=-1)] * (
        len(rows) + 1
    )  # below the median: the rest are candidates
    surfaces = pd.DataFrame(rows)
    study = StudyConfig()
    full = evaluate_surfaces(surfaces, gt, study)
    assert full.fn == 0 and full.fp == 0 and full.found == sum(regions_of.values())

    cfg = WallsConfig()
    extracted = walls_mod.extract_walls(
        build_voxel_map(pts, NdtConfig()), cfg, cfg.alpha_for("scannet"), seed=0
    )
    # The fitted wall with the most free regions, and the extracted walls on its plane.
    g = max(regions_of, key=lambda i: (regions_of[i], -i))
    tw = gt.walls[g]
    on_plane = [
        e for e in extracted.walls
        if _sin((e.p1 - e.p0) / e.length_m, tw.direction) < math.sin(math.radians(10))
        and abs(float(((e.p0 + e.p1) / 2 - tw.p0) @ tw.normal)) < 0.15
    ]  # fmt: skip
    assert on_plane, "Algorithm 1 finds the scene's best wall too"
    missed = surfaces[surfaces.wall_id != g]
    r = evaluate_surfaces(missed, gt, study)
    assert r.fn == regions_of[g] >= 1 and r.found == full.found - regions_of[g]
    assert r.regions.loc[~r.regions.covered, "gt_wall"].eq(tw.wall_id).all()
    # Truth from the extracted walls less the missed ones holds no wall on that plane: nothing to miss.
    others = [e for e in extracted.walls if not any(e is o for o in on_plane)]
    old = ground_truth_from_points(pts.xyz, pts.semantic, others)
    for w in old.walls:
        parallel = _sin(w.direction, tw.direction) < math.sin(math.radians(10))
        near = abs(float(((w.p0 + w.p1) / 2 - tw.p0) @ tw.normal)) < 0.15
        u = sorted(float((p - tw.p0) @ tw.direction) for p in (w.p0, w.p1))
        assert not (parallel and near and u[1] > 0 and u[0] < tw.length_m)
