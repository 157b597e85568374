"""Surface precision/recall on hand-built surfaces and ground truth with known overlap."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from rooms import Box, box_room
from scipy import ndimage

from projscore.config import StudyConfig
from projscore.studies.loader import SURFACE_CORNER_COLUMNS, GroundTruth, GroundTruthWall
from projscore.studies.surfaces_pr import (
    candidate_surfaces,
    evaluate_surfaces,
    free_fraction,
    free_regions,
    ground_truth_from_points,
    merge_surfaces,
    min_rectangle_m,
    pr_tables,
    prf_pct,
    run_real_scan_pr,
)
from projscore.types import Wall

RES = 0.01


def gt_scene() -> GroundTruth:
    """Wall 0 along y = 0 (x 0..4 m, z 0..2.5 m) with a cabinet and a door; a 0.5 m wall 1 (too small)."""
    mask = np.ones((250, 400), bool)
    mask[:100, 100:200] = False  # cabinet: u 1.0-2.0 m, z 0-1.0 m
    mask[:, 200:280] = False  # door: u 2.0-2.8 m, full height -> two free regions
    w0 = GroundTruthWall(
        0, np.array([0.0, 0.0]), np.array([4.0, 0.0]), np.array([0.0, 1.0]), 0.0, 2.5, RES, mask
    )
    w1 = GroundTruthWall(
        1,
        np.array([0.0, 1.0]),
        np.array([0.0, 0.5]),
        np.array([1.0, 0.0]),
        0.0,
        2.5,
        RES,
        np.ones((250, 50), bool),
    )
    return GroundTruth("scene", (w0, w1))


def rect_row(
    u0: float, u1: float, z0: float, z1: float, score: float, wall_id: int = 0, y: float = 0.0
) -> dict:
    """A surfaces.parquet row for a rectangle on the plane y = const, seen from +y (bottom-left = larger x)."""
    corners = [(u1, y, z0), (u0, y, z0), (u0, y, z1), (u1, y, z1)]
    row = dict(zip(SURFACE_CORNER_COLUMNS, np.ravel(corners)))
    w, h = u1 - u0, z1 - z0
    row.update(ix=0, iy=0, k=0, wall_id=wall_id, score=score, area_m2=w * h, diagonal_m=math.hypot(w, h))
    return row


def surfaces(extra: list[dict] = ()) -> pd.DataFrame:
    rows = [
        rect_row(0.2, 1.0, 1.2, 1.65, 10.0),  # A: free, left region -> TP
        rect_row(0.25, 1.05, 1.2, 1.65, 9.0),  # B: IoU with A = 0.75 / 0.85 -> merged into A
        rect_row(1.2, 1.9, 0.3, 0.7, 8.0),  # C: on the cabinet -> FP
        rect_row(2.5, 3.3, 1.0, 1.45, 7.0),  # D: 0.3 of 0.8 m on the door (37.5 %) -> FP
        rect_row(0.5, 1.3, 1.0, 1.45, 6.0, wall_id=5, y=1.0),  # E: 1 m in front of every wall -> FP
        *extra,
    ]
    rows += [rect_row(2.1, 2.7, 0.5, 0.9, 1.0) for _ in range(7)]  # below the median: ignored
    return pd.DataFrame(rows)


def test_candidates_are_above_the_median():
    df = surfaces()
    # 12 scores: seven 1s and 6..10 -> median 1 -> the five scores above it.
    assert sorted(candidate_surfaces(df).score) == [6.0, 7.0, 8.0, 9.0, 10.0]


def test_merge_keeps_the_best_of_overlapping_rectangles():
    merged = merge_surfaces(candidate_surfaces(surfaces()), 0.5)
    assert list(merged.score) == [10.0, 8.0, 7.0, 6.0]
    assert list(merged.n_merged) == [2, 1, 1, 1]
    # Below the IoU threshold nothing merges: 0.88 IoU of A and B is not > 0.9.
    assert len(merge_surfaces(candidate_surfaces(surfaces()), 0.9)) == 5


def test_obstructed_fraction_by_hand():
    gt = gt_scene()
    d = pd.DataFrame([rect_row(2.5, 3.3, 1.0, 1.45, 1.0)])
    corners = d[list(SURFACE_CORNER_COLUMNS)].to_numpy().reshape(4, 3)
    assert free_fraction(corners, gt.walls[0]) == pytest.approx(0.5 / 0.8)
    # Half of a rectangle beyond the wall's end is "not real wall".
    d = pd.DataFrame([rect_row(3.6, 4.4, 1.0, 1.45, 1.0)])
    corners = d[list(SURFACE_CORNER_COLUMNS)].to_numpy().reshape(4, 3)
    assert free_fraction(corners, gt.walls[0]) == pytest.approx(0.5)


def test_free_regions_need_room_for_the_minimum_rectangle():
    w, h = min_rectangle_m(0.76708)
    assert w == pytest.approx(0.6686, abs=1e-4) and h == pytest.approx(0.3761, abs=1e-4)
    gt = gt_scene()
    labels, good = free_regions(gt.walls[0], w, h)
    assert len(good) == 2 and labels.max() == 2
    assert free_regions(gt.walls[1], w, h)[1] == []  # 0.5 m wide: too narrow


def test_pr_counts_by_hand():
    study = StudyConfig()
    r = evaluate_surfaces(surfaces(), gt_scene(), study)
    assert (r.tp, r.fp, r.fn) == (1, 3, 1)  # A; C, D, E; the region right of the door
    assert list(r.surfaces.label) == ["TP", "FP", "FP", "FP"]
    assert list(r.surfaces.gt_wall) == [0, 0, 0, -1]
    assert r.found == 1
    p, rc, f = prf_pct(r.tp, r.fp, r.fn, r.found)
    assert (p, rc) == (25.0, 50.0) and f == pytest.approx(100 / 3)

    # F: 0.08 of its 0.8 m width on the door (10 % <= 15 %) -> TP, and it covers the right region.
    r2 = evaluate_surfaces(surfaces([rect_row(2.72, 3.52, 1.5, 1.95, 11.0)]), gt_scene(), study)
    assert (r2.tp, r2.fp, r2.fn) == (2, 3, 0)
    assert r2.surfaces.free_fraction.iloc[0] == pytest.approx(0.9)
    # A stricter threshold turns F into a false positive and the right region back into a miss.
    strict = StudyConfig(pr_obstructed_fraction=0.05)
    r3 = evaluate_surfaces(surfaces([rect_row(2.72, 3.52, 1.5, 1.95, 11.0)]), gt_scene(), strict)
    assert (r3.tp, r3.fp, r3.fn) == (1, 4, 1)

    scenes, per_ds = pr_tables([("d", r), ("d", r2)])
    assert list(per_ds[["tp", "fp", "fn"]].iloc[0]) == [3, 6, 1]
    assert per_ds.precision_pct.iloc[0] == pytest.approx(100 * 3 / 9)
    assert per_ds.recall_pct.iloc[0] == pytest.approx(75.0)
    assert (scenes.paper_precision_pct == 79.2).all() and (per_ds.paper_f1_pct == 76.3).all()


def test_ground_truth_from_points_and_real_scan_pr():
    cabinet = Box((1.0, 0.0, 0.0, 2.0, 0.5, 1.0), label=3, instance=10)
    pts = box_room(size=(5.0, 4.0, 2.6), spacing=0.02, objects=[cabinet])
    wall = Wall(
        p0=np.array([0.0, 0.0]),
        p1=np.array([5.0, 0.0]),
        normal=np.array([0.0, 1.0]),
        z_min=0.0,
        z_max=2.6,
        thin_ijk=np.zeros((0, 3), np.int32),
        thick_ijk=np.zeros((0, 3), np.int32),
        rms_m=0.0,
        inliers=0,
    )
    gt = ground_truth_from_points(pts.xyz, pts.semantic, [wall], resolution_m=0.05)
    m = gt.walls[0].mask
    assert m.shape == (52, 100)
    assert not m[2:18, 22:38].any()  # u 1.1-1.9 m, z 0.1-0.9 m: the cabinet is in front
    assert m[10:40, 60:90].all()  # u 3.0-4.5 m, z 0.5-2.0 m: bare wall
    assert m[25:50, 22:38].all()  # above the cabinet
    free = m.mean()
    assert 0.75 < free < 0.95

    rows = [rect_row(3.0, 4.0, 1.0, 1.5625, 5.0), rect_row(1.1, 1.9, 0.2, 0.65, 4.0)]
    df = pd.DataFrame(rows + [rect_row(0, 1, 0, 1, 0.5)] * 2)  # median 2.25: the first two are candidates
    r = run_real_scan_pr(pts, [wall], df, StudyConfig(), resolution_m=0.05)
    assert (r.tp, r.fp, r.fn) == (1, 1, 0)


@pytest.mark.realdata
def test_real_scan_ground_truth_and_pr(realdata_scannet):
    """Real ScanNet scene0000_00: walls from Algorithm 1, ground truth from the full-resolution labels."""
    walls_mod = pytest.importorskip("projscore.walls")
    from projscore.config import NdtConfig, WallsConfig
    from projscore.ndt import build_voxel_map
    from projscore.types import LabelledPoints

    vert = np.load(realdata_scannet / "scene0000_00_vert_all.npy")
    sem = np.load(realdata_scannet / "scene0000_00_sem_label_all.npy").astype(np.uint16)
    pts = LabelledPoints(
        vert[:, :3], sem, np.zeros(len(sem), np.uint32), scene_id="scene0000_00", source="scannet"
    )
    cfg = WallsConfig()
    walls = walls_mod.extract_walls(build_voxel_map(pts, NdtConfig()), cfg, cfg.alpha_for("scannet"), seed=0)
    assert len(walls.walls) >= 2
    gt = ground_truth_from_points(pts.xyz, pts.semantic, walls, scene_id="scene0000_00")
    free = np.array([w.mask.mean() for w in gt.walls])
    assert 0.05 < free.mean() < 0.95  # real walls: partly free, partly cut off or behind furniture
    # Cells holding door / window points within the wall band are never free.
    for w in gt.walls:
        rel = pts.xyz[:, :2].astype(np.float64) - w.p0
        u, s = rel @ w.direction, rel @ w.normal
        iu = np.floor(u / w.resolution_m).astype(int)
        iv = np.floor((pts.xyz[:, 2] - w.z_min_m) / w.resolution_m).astype(int)
        n_v, n_u = w.mask.shape
        sel = (
            np.isin(pts.semantic, [8, 9])
            & (np.abs(s) < 0.1)
            & (iu >= 0)
            & (iu < n_u)
            & (iv >= 0)
            & (iv < n_v)
        )
        assert not w.mask[iv[sel], iu[sel]].any()
    # A rectangle on a fully free window of the most free wall is a TP (the second row is below the median).
    wi = int(np.argmax(free))
    w = gt.walls[wi]
    mw, mh = min_rectangle_m(0.76708)
    labels, good = free_regions(w, mw, mh)
    assert good, "the most free wall should hold a 30.2 in image"
    hc, wc = int(math.ceil(mh / w.resolution_m)), int(math.ceil(mw / w.resolution_m))
    win = ndimage.uniform_filter(
        w.mask.astype(float), size=(hc, wc), mode="constant", origin=(-(hc // 2), -(wc // 2))
    )
    iv0, iu0 = np.argwhere(win > 1 - 1e-9)[0]
    u0, z0 = iu0 * w.resolution_m, w.z_min_m + iv0 * w.resolution_m

    def on_wall(u0, u1, z0, z1, score):
        a, b = w.p0 + u0 * w.direction, w.p0 + u1 * w.direction
        corners = [(*b, z0), (*a, z0), (*a, z1), (*b, z1)]
        row = dict(zip(SURFACE_CORNER_COLUMNS, np.ravel(corners)))
        row.update(ix=0, iy=0, k=0, wall_id=wi, score=score, area_m2=(u1 - u0) * (z1 - z0), diagonal_m=0.0)
        return row

    rows = [on_wall(u0 + 0.01, u0 + mw - 0.01, z0 + 0.01, z0 + mh - 0.01, 5.0), on_wall(0, 0.5, 0, 0.3, 0.1)]
    r = run_real_scan_pr(pts, walls, pd.DataFrame(rows), StudyConfig())
    assert r.tp == 1 and r.fp == 0 and r.fn == sum(len(free_regions(g, mw, mh)[1]) for g in gt.walls) - 1


def test_recall_counts_regions_not_surfaces():
    # Two true positives side by side on the left free region (IoU 0: not merged) find one region.
    extra = [rect_row(0.1, 0.9, 1.8, 2.25, 12.0)]
    r = evaluate_surfaces(surfaces(extra), gt_scene(), StudyConfig())
    assert (r.tp, r.fp, r.found, r.fn) == (2, 3, 1, 1)
    p, rc, f = prf_pct(r.tp, r.fp, r.fn, r.found)
    assert (p, rc) == (40.0, 50.0) and f == pytest.approx(2 * 40 * 50 / 90)
    assert prf_pct(0, 0, 0, 0)[1] != prf_pct(0, 0, 0, 0)[1]  # no regions: recall undefined (NaN)
