"""The report's vectorised studies against the straightforward loops they replaced, on constructed cases.

Each reference below is the loop the study used before (one start, one
surface, one window at a time); the fast code must give the same answers,
exactly, on random scenes with ties, overlaps and blocked cells.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from projscore.config import StudyConfig
from projscore.io.ground_truth import BlockedRect
from projscore.studies.loader import SURFACE_CORNER_COLUMNS, GroundTruth, GroundTruthWall
from projscore.studies.search_radius import (
    RadiusScene,
    SharedStarts,
    dataset_selections,
    radii_m,
    sample_starts,
    select_poses,
    select_prefix,
    start_distances,
)
from projscore.studies.surface_causes import cause_tables, obstructed_cause, tabled_cause
from projscore.studies.surfaces_pr import (
    box_iou,
    clip_window,
    evaluate_surfaces,
    free_fraction,
    free_fractions,
    match_gt_wall,
    match_gt_walls,
    merge_surfaces,
    rect_cells,
    surface_cause,
    truth_walls,
    uz_boxes,
)
from projscore.studies.ties import IOU_TOL, tied_scores
from projscore.types import Grid2D, ReachMap

RES = 0.2


# ----------------------------------------------------------------- search radius


def random_scene(rng: np.random.Generator, name: str, shape=(9, 12)) -> RadiusScene:
    """Reach cells = grid points (0, 0) + index * RES; walls of blocked cells; scores with many exact ties."""
    trav = rng.random(shape) > 0.2
    cost = np.where(trav & (rng.random(shape) > 0.1), 0.0, np.inf).astype(np.float32)
    reach = ReachMap(
        grid=Grid2D(origin_xy=np.array([-RES / 2, -RES / 2]), resolution=RES, shape=shape),
        occupancy=np.where(trav, 0, 100).astype(np.int8),
        traversable=trav,
        cost_m=cost,
        start_xy=np.zeros(2),
        floor_z=0.0,
        robot_radius_m=0.25,
    )
    ys, xs = np.mgrid[0 : shape[0], 0 : shape[1]] * RES
    n = xs.size
    score = np.where(rng.random(n) < 0.85, 0.0, rng.integers(1, 5, n) * 0.5)  # few values: ties everywhere
    diag = np.where(score > 0, rng.choice([0.5, 0.76708, 0.9, 1.2], n), 0.0)
    return RadiusScene(
        name,
        np.stack([xs.ravel(), ys.ravel()], 1),
        score,
        diag,
        rng.integers(0, 4, n).astype(np.int64),
        reach,
    )


def reference_select_poses(scenes, starts, radii, success_diagonal_m, metrics, radius_index=None):
    """One start and metric at a time (:func:`select_prefix`), one frame each, as the study used to."""
    records = []
    for si in sorted({int(s) for s in starts[:, 0]}):
        scene = scenes[si]
        rows = np.flatnonzero(starts[:, 0] == si)
        dist = start_distances(scene, rows, starts[rows, 1:], radii, metrics)
        for metric in metrics:
            dm = dist.euclidean_m if metric == "euclidean" else dist.geodesic_m
            for j, row in enumerate(rows):
                rad = radii if radius_index is None else radii[[radius_index[row]]]
                picks = select_prefix(dm[j], scene.best_score, rad)
                found = picks >= 0
                p = np.where(found, picks, 0)
                de = np.where(found, dist.euclidean_m[j][p], np.nan)
                dg = np.where(found, dist.geodesic_m[j][p], np.nan) if "geodesic" in metrics else np.nan * de
                diag = np.where(found, scene.best_diagonal_m[p], 0.0)
                records.append(
                    pd.DataFrame(
                        {
                            "metric": metric, "radius_m": rad, "start": int(row), "scene_id": scene.scene_id,
                            "start_x": dist.start_xy[j, 0], "start_y": dist.start_xy[j, 1], "found": found,
                            "x": np.where(found, scene.points_xy[p, 0], np.nan),
                            "y": np.where(found, scene.points_xy[p, 1], np.nan),
                            "k": np.where(found, scene.best_yaw_index[p], -1),
                            "score": np.where(found, scene.best_score[p], 0.0), "diagonal_m": diag,
                            "success": found & (diag >= success_diagonal_m - 1e-9),
                            "distance_euclidean_m": de, "distance_geodesic_m": dg,
                            "distance_m": de if metric == "euclidean" else dg,
                        }
                    )
                )  # fmt: skip
    out = pd.concat(records, ignore_index=True)
    return out.sort_values(["metric", "radius_m", "start"], kind="stable").reset_index(drop=True)


@pytest.mark.parametrize("metrics", [("euclidean", "geodesic"), ("euclidean",)])
@pytest.mark.parametrize("resample", [False, True])
def test_selection_of_all_starts_at_once_equals_one_start_at_a_time(metrics, resample):
    rng = np.random.default_rng(3)
    scenes = [random_scene(rng, "a"), random_scene(rng, "b", (5, 7)), random_scene(rng, "c", (11, 4))]
    radii = np.round(np.arange(1, 16) * 0.2, 9)
    starts = sample_starts(scenes, 45 if resample else 30, rng)
    radius_index = rng.integers(0, radii.size, len(starts)) if resample else None
    fast = select_poses(scenes, starts, radii, 0.767, metrics, radius_index)
    slow = reference_select_poses(scenes, starts, radii, 0.767, metrics, radius_index)
    pd.testing.assert_frame_equal(fast, slow, check_exact=True)
    assert fast["found"].any() and fast["success"].any() and (resample or (~fast["found"]).any())


def test_shared_starts_give_the_selections_of_a_fresh_draw_and_notice_another_reach():
    rng = np.random.default_rng(5)
    scenes = [random_scene(rng, "a"), random_scene(rng, "b")]
    study = StudyConfig(radius_min_m=0.2, radius_max_m=2.0, radius_step_m=0.2, samples_per_radius=25)
    shared = SharedStarts()
    first = dataset_selections("d", scenes, study, 7, shared=shared)
    # Another method: other scores on the same reach maps and positions -> the same starts, measured once.
    other = [
        RadiusScene(
            s.scene_id, s.points_xy, s.best_score[::-1].copy(), s.best_diagonal_m, s.best_yaw_index, s.reach
        )
        for s in scenes
    ]
    again = dataset_selections("d", other, study, 7, shared=shared)
    pd.testing.assert_frame_equal(again, dataset_selections("d", other, study, 7), check_exact=True)
    assert len(shared._entries) == 1
    pd.testing.assert_frame_equal(first, dataset_selections("d", scenes, study, 7), check_exact=True)
    # A euclidean-only call served from the entry has no geodesic distances, as a fresh one.
    euc = dataset_selections("d", scenes, study, 7, metrics=("euclidean",), shared=shared)
    pd.testing.assert_frame_equal(
        euc, dataset_selections("d", scenes, study, 7, metrics=("euclidean",)), check_exact=True
    )
    # Another reach map (one cell blocked) is not served from the entry.
    trav = scenes[0].reach.traversable.copy()
    trav[np.argwhere(trav)[0][0], np.argwhere(trav)[0][1]] = False
    moved = [
        RadiusScene(**{**scenes[0].__dict__, "reach": _with_traversable(scenes[0].reach, trav)}),
        scenes[1],
    ]
    dataset_selections("d", moved, study, 7, shared=shared)
    assert len(shared._entries) == 2
    assert radii_m(study).size == 10


def _with_traversable(reach: ReachMap, trav: np.ndarray) -> ReachMap:
    return ReachMap(
        reach.grid, reach.occupancy, trav, reach.cost_m, reach.start_xy, reach.floor_z, reach.robot_radius_m
    )


# ----------------------------------------------------------------- surfaces


def reference_merge(candidates: pd.DataFrame, iou_threshold: float) -> pd.DataFrame:
    """Greedy non-maximum suppression per wall, one pandas row at a time (the study's former loop, with
    its tie rules: scores tied up to SCORE_RTOL in table order, IoU above the threshold by IOU_TOL)."""
    cols = ["wall_id", "score", "n_merged", "area_m2", "diagonal_m", *SURFACE_CORNER_COLUMNS]
    out = []
    for wall_id, grp in candidates.groupby("wall_id", sort=True):
        grp = grp.assign(_rank=tied_scores(grp["score"].to_numpy())).sort_values(
            "_rank", ascending=False, kind="stable"
        )
        corners = grp[list(SURFACE_CORNER_COLUMNS)].to_numpy(np.float64).reshape(-1, 4, 3)
        d = corners[0, 1, :2] - corners[0, 0, :2]
        norm = float(np.hypot(*d))
        dir_xy = d / norm if norm > 1e-9 else np.array([1.0, 0.0])
        boxes = uz_boxes(corners, corners[0, 0, :2], dir_xy)
        alive = np.ones(len(grp), dtype=bool)
        scores = grp["score"].to_numpy(np.float64)
        for i in range(len(grp)):
            if not alive[i]:
                continue
            rest = np.flatnonzero(alive)
            absorb = np.union1d(rest[box_iou(boxes[i], boxes[rest]) > iou_threshold + IOU_TOL], [i])
            alive[absorb] = False
            row = {"wall_id": int(wall_id), "score": scores[i], "n_merged": int(absorb.size)}
            row["area_m2"] = float(grp["area_m2"].iloc[i])
            row["diagonal_m"] = float(grp["diagonal_m"].iloc[i])
            row.update(dict(zip(SURFACE_CORNER_COLUMNS, corners[i].ravel())))
            out.append(row)
    df = pd.DataFrame(out, columns=cols).assign(_rank=lambda d: tied_scores(d["score"].to_numpy()))
    df = df.sort_values(["_rank", "wall_id"], ascending=[False, True], kind="stable")
    return df.drop(columns="_rank").reset_index(drop=True)


def wall_rect(
    wall: GroundTruthWall, u0: float, u1: float, z0: float, z1: float, off: float = 0.0
) -> np.ndarray:
    """(4, 3) corners of a rectangle [u0, u1] x [z0, z1] on ``wall``, ``off`` metres in front of it."""
    p = lambda u: wall.p0 + u * wall.direction + off * wall.normal  # noqa: E731
    return np.array([[*p(u1), z0], [*p(u0), z0], [*p(u0), z1], [*p(u1), z1]])


def truth(rng: np.random.Generator, labels: bool = False) -> GroundTruth:
    """Three walls of a room (one slanted), 5 cm cells, random blocked rectangles or obstruction labels."""
    ends = [((0.0, 0.0), (4.0, 0.0)), ((4.0, 0.0), (4.0, 3.0)), ((4.0, 3.0), (0.5, 2.2))]
    walls = []
    for i, (a, b) in enumerate(ends):
        p0, p1 = np.array(a), np.array(b)
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        n_u, n_v = int(math.ceil(np.linalg.norm(p1 - p0) / 0.05)), 50
        mask = np.ones((n_v, n_u), bool)
        blocked, obstruction = [], np.zeros((n_v, n_u), np.uint16)
        for _ in range(4):
            u0, v0 = rng.integers(0, n_u - 10), rng.integers(0, n_v - 10)
            du, dv = rng.integers(3, 20), rng.integers(3, 30)
            mask[v0 : v0 + dv, u0 : u0 + du] = False
            reason = str(rng.choice(["door", "window", "picture", "sofa", "unscanned_wall"]))
            blocked.append(BlockedRect(reason, u0 * 0.05, (u0 + du) * 0.05, v0 * 0.05, (v0 + dv) * 0.05))
            obstruction[v0 : v0 + dv, u0 : u0 + du] = rng.choice([8, 9, 11, 5, 3])
        walls.append(
            GroundTruthWall(
                i, p0, p1, np.array([-d[1], d[0]]), 0.0, 2.5, 0.05, mask,
                blocked=() if labels else tuple(blocked), obstruction=obstruction if labels else None,
            )
        )  # fmt: skip
    return GroundTruth("room", tuple(walls))


def random_surfaces(rng: np.random.Generator, gt: GroundTruth, n: int = 300) -> pd.DataFrame:
    """Rectangles on the walls (some off them, some beyond their ends), on a 5 cm lattice: exact ties."""
    rows = []
    for j in range(n):
        wi = int(rng.integers(0, len(gt.walls)))
        w = gt.walls[wi]
        u0 = float(rng.integers(-4, int(w.length_m / 0.05))) * 0.05
        z0 = float(rng.integers(0, 40)) * 0.05
        width = float(rng.integers(4, 24)) * 0.05
        corners = wall_rect(
            w, u0, u0 + width, z0, z0 + width * 9 / 16, off=float(rng.choice([0.0, 0.05, 0.4]))
        )
        row = dict(zip(SURFACE_CORNER_COLUMNS, corners.ravel()))
        row.update(
            ix=j % 7, iy=j // 7, k=0, wall_id=wi, score=float(rng.integers(1, 30)),
            area_m2=width * width * 9 / 16, diagonal_m=width * math.hypot(16, 9) / 16,
        )  # fmt: skip
        rows.append(row)
    return pd.DataFrame(rows)


@pytest.mark.parametrize("iou", [0.1, 0.5, 0.9])
def test_merge_equals_the_row_by_row_loop(iou):
    rng = np.random.default_rng(11)
    cands = random_surfaces(rng, truth(rng), 400)
    fast, slow = merge_surfaces(cands, iou), reference_merge(cands, iou)
    pd.testing.assert_frame_equal(fast, slow, check_exact=True)
    assert (fast["n_merged"] > 1).any()


def matched_rectangles(seed: int, labels: bool):
    """(ground truth, its walls, (500, 4, 3) random rectangles, each one's matched wall) of a random room."""
    rng = np.random.default_rng(seed)
    gt = truth(rng, labels)
    corners = random_surfaces(rng, gt, 500)[list(SURFACE_CORNER_COLUMNS)].to_numpy().reshape(-1, 4, 3)
    walls = truth_walls(gt, StudyConfig())
    return gt, walls, corners, match_gt_walls(corners, walls)


@pytest.mark.parametrize("labels", [False, True])
def test_walls_fractions_and_causes_of_many_rectangles_equal_one_at_a_time(labels):
    gt, walls, corners, wi = matched_rectangles(13, labels)
    np.testing.assert_array_equal(wi, [match_gt_wall(c, gt) for c in corners])
    assert (wi >= 0).any() and (wi < 0).any()
    fracs = free_fractions(corners, walls, wi)
    slow = [free_fraction(c, gt.walls[w]) if w >= 0 else 0.0 for c, w in zip(corners, wi)]
    np.testing.assert_array_equal(fracs, slow)
    assert ((fracs > 0) & (fracs < 1)).any()
    causes = set()
    for c, w in zip(corners, wi):
        if w < 0:
            continue
        sv, su, total = clip_window(gt.walls[w], rect_cells(c, gt.walls[w]))
        outside = total - (sv.stop - sv.start) * (su.stop - su.start)
        want = obstructed_cause(gt.walls[w], sv, su, outside)
        assert tabled_cause(cause_tables(gt.walls[w]), sv, su, outside) == want
        assert walls.cause(int(w), sv, su, outside) == want == surface_cause(c, gt, int(w), False)
        causes.add(want)
    assert len(causes) >= 3


def test_judgement_with_shared_merge_and_regions_equals_a_fresh_one():
    rng = np.random.default_rng(17)
    gt = truth(rng)
    surf = random_surfaces(rng, gt, 300)
    study = StudyConfig()
    fresh = evaluate_surfaces(surf, gt, study)
    from projscore.studies.surfaces_pr import Judge

    judge = Judge(study)
    shared = judge.evaluate(surf, gt)
    again = judge.evaluate(surf, gt)
    for r in (shared, again):
        pd.testing.assert_frame_equal(r.surfaces, fresh.surfaces, check_exact=True)
        pd.testing.assert_frame_equal(r.regions, fresh.regions, check_exact=True)
    assert fresh.tp and fresh.fp and len(fresh.regions)


def test_unsuitable_fractions_of_many_rectangles_equal_one_at_a_time():
    from projscore.studies.surface_settings import unsuitable_fraction, unsuitable_fractions

    rng = np.random.default_rng(19)
    gt = truth(rng)
    faces = []
    for w in gt.walls:  # (p0, direction, normal, z_min, mask), a random finish mask per wall
        faces.append((w.p0, w.direction, w.normal, w.z_min_m, rng.random(w.mask.shape) > 0.3))
    corners = random_surfaces(rng, gt, 400)[list(SURFACE_CORNER_COLUMNS)].to_numpy().reshape(-1, 4, 3)
    fast = unsuitable_fractions(corners, faces, 0.05)
    slow = np.array([unsuitable_fraction(c, faces, 0.05) for c in corners])
    np.testing.assert_array_equal(fast, slow)
    assert np.isfinite(fast).any() and np.isnan(fast).any()


# ----------------------------------------------------------------- distance to wall segments


def test_segment_distance_equals_one_point_and_segment_at_a_time():
    from projscore.studies.realism import segment_distance
    from projscore.types import Wall, WallSet

    rng = np.random.default_rng(3)
    segs = rng.uniform(0.0, 6.0, (7, 2, 2))
    segs[3, 1] = segs[3, 0]  # a segment of length 0: every point's nearest point is its end
    empty = np.zeros((0, 3), np.int32)
    walls = WallSet(
        tuple(
            Wall(p0=s[0], p1=s[1], normal=np.array([0.0, 1.0]), z_min=0.0, z_max=2.5, thin_ijk=empty,
                 thick_ijk=empty, rms_m=0.0, inliers=0)
            for s in segs
        ),
        empty, 0.1, np.zeros(3), 0.0,
    )  # fmt: skip
    xy = rng.uniform(-1.0, 7.0, (300, 2))
    dist, t = segment_distance(xy, walls)
    for i, (x, y) in enumerate(xy):
        for j, (a, b) in enumerate(segs):
            abx, aby = b[0] - a[0], b[1] - a[1]
            tt = ((x - a[0]) * abx + (y - a[1]) * aby) / max(abx * abx + aby * aby, 1e-12)
            tt = min(max(tt, 0.0), 1.0)
            dx, dy = x - (a[0] + tt * abx), y - (a[1] + tt * aby)
            assert t[i, j] == tt and dist[i, j] == math.sqrt(dx * dx + dy * dy)


@pytest.mark.parametrize("labels", [False, True])
def test_causes_and_covered_regions_of_many_surfaces_equal_one_surface_at_a_time(labels):
    from projscore.studies.surface_causes import FREE_WALL, NO_WALL
    from projscore.studies.surfaces_pr import clipped_windows, covered_regions, rect_windows, surface_causes

    gt, walls, corners, wi = matched_rectangles(23, labels)
    is_tp = (wi >= 0) & ((1.0 - free_fractions(corners, walls, wi)) <= 0.3)
    windows = clipped_windows(walls, wi, rect_windows(corners, walls, wi))
    want_causes, want_covered = [], [set() for _ in gt.walls]
    for c, w, tp in zip(corners, wi, is_tp):  # the former loop, one surface at a time
        if tp:
            want_causes.append(FREE_WALL)
        elif w < 0:
            want_causes.append(NO_WALL)
        else:
            sv, su, total = clip_window(gt.walls[w], rect_cells(c, gt.walls[w]))
            want_causes.append(
                walls.cause(int(w), sv, su, total - (sv.stop - sv.start) * (su.stop - su.start))
            )
        if tp and walls.qualifying[w]:
            sv, su, total = clip_window(gt.walls[w], rect_cells(c, gt.walls[w]))
            counts = np.bincount(walls.region_labels[w][sv, su].ravel(), minlength=1)
            want_covered[w] |= {
                g for g in walls.qualifying[w] if g < counts.size and counts[g] >= 0.5 * total
            }
    got = surface_causes(walls, wi, is_tp, windows)
    assert got.dtype == object and list(got) == want_causes
    assert covered_regions(walls, wi, is_tp, windows, 0.5) == want_covered
    assert len(set(want_causes)) >= 4 and is_tp.any() and any(want_covered)
    for w in range(len(gt.walls)):
        for g in walls.qualifying[w]:
            assert walls.region_cells(w, g) == int((walls.region_labels[w] == g).sum())
