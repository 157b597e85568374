"""Pose scoring: hand-built cases with known answers and the fast scorer against the reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers.hand_room import ROOM, VS, hand_reach, hand_walls
from rooms import Box, box_room, check_reference_module

from projscore.config import Config, ProjectorConfig, ScoreConfig
from projscore.ndt import build_voxel_map
from projscore.score import PoseScorer, grid_spec, score_grid
from projscore.score.reference import ReferenceScorer
from projscore.types import NYU40_WALL, Wall, WallSet


def fov_limited_rectangle(dist: float, cfg: Config, room_h: float = ROOM[2]) -> tuple[int, int]:
    """Rows and columns of the largest head-on block, computed from the FOV by direct trigonometry."""
    pc = cfg.projector
    zo = pc.height_m
    half = pc.hfov_rad / 2
    # Column centres at +-(0.05 + 0.1 j) around the foot: |atan(u / dist)| <= hfov / 2.
    n_side = sum(1 for j in range(100) if math.atan((0.05 + 0.1 * j) / dist) <= half)
    cols = 2 * n_side
    lo, hi = pc.vfov_bounds_rad
    rows = 0
    zs = [0.05 + 0.1 * r for r in range(int(room_h / 0.1))]
    for a in range(len(zs)):
        for b in range(a, len(zs)):
            span = math.atan((zs[b] - zo) / dist) - math.atan((zs[a] - zo) / dist)
            if span <= hi - lo:
                rows = max(rows, b - a + 1)
    return rows, cols


def area_of(rows: int, cols: int, aw: int = 16, ah: int = 9) -> float:
    width_cells = min(cols, aw * rows / ah)
    return (width_cells * VS) ** 2 * ah / aw


@pytest.fixture(scope="module")
def bare():
    walls = hand_walls()
    return walls, hand_reach()


def test_bare_wall_head_on_at_3m(bare):
    walls, reach = bare
    cfg = Config()
    pose = PoseScorer(walls, reach, cfg.score, cfg.projector).score_pose(2.5, 3.0, -math.pi / 2)
    rows, cols = fov_limited_rectangle(3.0, cfg)
    assert pose.wall_id == 2  # the y = 0 wall
    assert pose.distance_m == pytest.approx(3.0, abs=0.051)
    assert pose.area_m2 == pytest.approx(area_of(rows, cols), rel=1e-9)
    # Head-on: angle factor 1; at 3 m = d_opt the distance factor is 1 (the centre is within half a cell).
    d_f = 1 - abs(pose.distance_m - 3.0) / 5.0
    assert pose.score == pytest.approx(pose.area_m2 * d_f, rel=1e-9)
    assert pose.incidence_rad == pytest.approx(0.0, abs=1e-9)
    # Corners: on the wall plane y = 0, BL at larger x (a viewer facing -y has +x on the left).
    c = pose.corners
    assert np.allclose(c[:, 1], 0.0)
    assert c[0, 0] > c[1, 0] and c[0, 2] < c[3, 2]
    width, height = c[0, 0] - c[1, 0], c[3, 2] - c[0, 2]
    assert width / height == pytest.approx(16 / 9)
    assert width * height == pytest.approx(pose.area_m2)
    # The pinhole fit by hand: head-on at tilt 0 every corner has depth 3 m, image right = its offset along
    # the wall from the foot (x = 2.5) and image up = z - 1.2 m; the image is 2.4 x 1.35 m centred on the
    # foot at z = 1.2, inside tan_h = 960 / 2304 and half_v = 540 / 2304.  The next larger image (14 rows,
    # 25 columns: 2.489 x 1.4 m) centres on a column centre, 0.05 m beside the foot, so its far edge needs
    # (0.05 + 1.2444) / 3 = 0.431 > tan_h at tilt 0 and, as depth r cos(phi - t) <= hypot(3, 0.7) = 3.08 m,
    # 1.2944 / 3.08 = 0.420 > tan_h = 0.4167 at every tilt: the centre-based count above is exact here.
    pc = cfg.projector
    assert abs(c[:, 0] - 2.5).max() / 3.0 <= 0.5 * pc.width_px / pc.fx_px
    assert abs(c[:, 2] - pc.height_m).max() / 3.0 <= 0.5 * pc.height_px / pc.fx_px
    assert (0.05 + 24.89 * VS / 2) / math.hypot(3.0, 0.7) > 0.5 * pc.width_px / pc.fx_px


def test_wider_fov_is_limited_by_the_wall(bare):
    walls, reach = bare
    proj = ProjectorConfig(throw_ratio=0.3, tilt_min_deg=-60, tilt_max_deg=60)
    cfg = Config(projector=proj)
    pose = PoseScorer(walls, reach, cfg.score, cfg.projector).score_pose(2.5, 3.5, -math.pi / 2)
    assert pose.wall_id == 2
    assert pose.area_m2 > area_of(*fov_limited_rectangle(3.0, Config()))


def test_45_degrees_scales_by_sin45(bare):
    walls, reach = bare
    # Only a 1.2 m piece (y in [1.4, 2.6]) of the x = 0 wall: the largest image spans its full width,
    # so its centre is at (0, 2.0); from (1.5, 0.5) that is exactly 45 degrees off the normal.
    w0 = walls.walls[0]
    y_mid = walls.origin[1] + (w0.thin_ijk[:, 1] + 0.5) * VS
    keep = (y_mid > 1.4) & (y_mid < 2.6)
    piece = Wall(w0.p0, w0.p1, w0.normal, w0.z_min, w0.z_max, w0.thin_ijk[keep], w0.thin_ijk[keep], 0.0, 0)
    one = WallSet((piece,), np.zeros((0, 3), np.int32), walls.voxel_size, walls.origin, walls.floor_z)
    cfg = Config(score=ScoreConfig(autofocus=True))
    x, y = 1.5, 0.5
    pose = PoseScorer(one, reach, cfg.score, cfg.projector).score_pose(x, y, math.atan2(2.0 - y, -x))
    assert pose.wall_id == 0
    centre = pose.corners.mean(axis=0)
    assert centre[:2] == pytest.approx([0.0, 2.0], abs=1e-9)
    width = abs(pose.corners[0, 1] - pose.corners[1, 1])
    assert width == pytest.approx(1.2, abs=1e-9)
    assert pose.area_m2 == pytest.approx(1.2 * 1.2 * 9 / 16, rel=1e-9)
    assert pose.score == pytest.approx(pose.area_m2 * math.sin(math.pi / 4), rel=1e-9)
    assert pose.incidence_rad == pytest.approx(math.pi / 4, abs=1e-9)
    # With focus: the distance factor scales it further.
    cfg_f = Config()
    pose_f = PoseScorer(one, reach, cfg_f.score, cfg_f.projector).score_pose(x, y, math.atan2(2.0 - y, -x))
    d_f = 1 - abs(pose_f.distance_m - 3.0) / 5.0
    assert pose_f.score == pytest.approx(pose_f.area_m2 * math.sin(math.pi / 4) * d_f, rel=1e-9)


def test_unreachable_scores_zero(bare):
    walls, reach = bare
    scorer = PoseScorer(walls, reach, Config().score, Config().projector)
    for x, y in ((0.1, 2.0), (2.5, 0.1), (-3.0, 1.0), (40.0, 40.0)):
        pose = scorer.score_pose(x, y, 0.0)
        assert pose.score == 0.0 and pose.wall_id == -1 and np.isnan(pose.corners).all()
    assert scorer.score_pose(2.5, 2.0, 0.0).score > 0


def test_picture_moves_the_rectangle_beside_it():
    # A picture in the middle of the y = 0 wall, 1.0 m wide, 0.6 m to 1.6 m high.
    pic = Box((2.0, 0.0, 0.6, 3.0, 0.02, 1.6), label=11, instance=20)
    walls = hand_walls(objects=[pic])
    scorer = PoseScorer(walls, hand_reach(), Config().score, Config().projector)
    pose = scorer.score_pose(2.5, 3.0, -math.pi / 2)
    assert pose.wall_id == 2
    xs = pose.corners[:, 0]
    zs = pose.corners[:, 2]
    overlaps_x = (xs.max() > 2.0) and (xs.min() < 3.0)
    overlaps_z = (zs.max() > 0.6) and (zs.min() < 1.6)
    assert not (overlaps_x and overlaps_z)
    bare_pose = PoseScorer(hand_walls(), hand_reach(), Config().score, Config().projector).score_pose(
        2.5, 3.0, -math.pi / 2
    )
    assert pose.area_m2 < bare_pose.area_m2


def _hits_any_box(o, targets, lo, hi):
    """Per target: the segment from o (without its last 0.1 mm) meets one of the boxes [lo, hi]."""
    d = targets - o  # (n, 3)
    t0 = np.zeros((len(d), len(lo)))
    t1 = np.repeat((1.0 - 1e-4 / np.linalg.norm(d, axis=1))[:, None], len(lo), 1)
    for a in range(3):
        u = (lo[None, :, a] - o[a]) / d[:, a, None]
        v = (hi[None, :, a] - o[a]) / d[:, a, None]
        t0 = np.maximum(t0, np.minimum(u, v))
        t1 = np.minimum(t1, np.maximum(u, v))
    return (t0 <= t1).any(axis=1)


def test_cabinet_shadows_exactly_the_predicted_cells():
    cab = Box((2.0, 1.0, 0.0, 3.0, 1.5, 1.0), label=3, instance=21)
    walls_cab = hand_walls(objects=[cab])
    walls = hand_walls()
    reach = hand_reach()
    x, y = 2.45, 3.2
    s_cab = PoseScorer(walls_cab, reach, Config().score, Config().projector)
    s_bare = PoseScorer(walls, reach, Config().score, Config().projector)
    cand = np.array([2])
    vis_cab = s_cab.usable_cells(x, y, cand)
    vis_bare = s_bare.usable_cells(x, y, cand)
    shadow = vis_bare & ~vis_cab
    # Prediction: segments that cross one of the cabinet's own voxels (a closed shell of boxes).
    vmap = build_voxel_map(box_room(ROOM, spacing=0.02, objects=[cab]))
    cells = vmap.ijk[vmap.instance == 21]
    o = np.array([x, y, s_cab.optical_z])
    idx = np.flatnonzero(vis_bare)
    targets = np.column_stack([s_cab.cells.cell_xy[idx], s_cab.cells.cell_z[idx]])
    predicted = _hits_any_box(o, targets, vmap.origin + cells * VS, vmap.origin + (cells + 1) * VS)
    assert predicted.sum() > 50
    assert np.array_equal(shadow[idx], predicted)
    assert not (vis_cab & ~vis_bare).any()


def _scenes():
    yield "bare", hand_walls(), hand_reach()
    objs = [
        Box((2.0, 0.0, 0.6, 3.0, 0.02, 1.6), label=11, instance=20),
        Box((1.0, 2.5, 0.0, 1.8, 3.1, 0.9), label=3, instance=21),
        Box((3.5, 1.0, 0.0, 4.2, 1.4, 1.9), label=10, instance=22),
    ]
    yield (
        "furnished",
        hand_walls(objects=objs),
        hand_reach(blocked=[(0.8, 2.3, 2.0, 3.3), (3.3, 0.8, 4.4, 1.6)]),
    )
    yield "small", hand_walls(size=(3.0, 2.6, 2.4)), hand_reach(size=(3.0, 2.6, 2.4))


@pytest.mark.parametrize("autofocus", [False, True])
def test_fast_equals_reference_on_random_poses(autofocus):
    rng = np.random.default_rng(7)
    n_poses = 0
    cfg = Config(score=ScoreConfig(autofocus=autofocus, d_opt_m=2.5, d_tol_m=2.0))
    for _name, walls, reach in _scenes():
        fast = PoseScorer(walls, reach, cfg.score, cfg.projector)
        ref = ReferenceScorer(walls, reach, cfg.score, cfg.projector)
        lo = reach.grid.origin_xy
        hi = lo + np.array(reach.grid.shape[::-1]) * reach.grid.resolution
        for _ in range(4):
            x, y = rng.uniform(lo, hi)
            yaws = rng.uniform(-math.pi, math.pi, 12)
            a = fast.score_position(x, y, yaws)
            b = ref.score_position(x, y, yaws)
            for pa, pb in zip(a, b):
                n_poses += 1
                assert pa.wall_id == pb.wall_id
                assert pa.score == pytest.approx(pb.score, rel=1e-5, abs=1e-12)
                if pa.wall_id >= 0:
                    assert np.allclose(pa.corners, pb.corners, atol=1e-9)
                    assert pa.distance_m == pytest.approx(pb.distance_m, rel=1e-9)
                    assert pa.incidence_rad == pytest.approx(pb.incidence_rad, abs=1e-7)
    assert n_poses >= 144


def test_score_grid_matches_score_position(bare):
    walls, reach = bare
    cfg = Config(score=ScoreConfig(step_m=0.5, angles=8))
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    grid, table = score_grid(scorer, cfg.score)
    origin, shape = grid_spec(reach, 0.5)
    assert grid.score.shape == (*shape, 8)
    assert np.allclose(np.round(origin / 0.5), origin / 0.5)
    xs, ys = grid.positions()
    iy, ix = 3, 4
    poses = scorer.score_position(xs[iy, ix], ys[iy, ix], grid.yaw_rad)
    assert np.allclose(grid.score[iy, ix], [p.score for p in poses], rtol=1e-6)
    assert len(table) == int((grid.score > 0).sum())
    assert list(table[["iy", "ix", "k"]].itertuples(index=False)) == sorted(
        table[["iy", "ix", "k"]].itertuples(index=False)
    )
    row = table[(table.iy == iy) & (table.ix == ix) & (table.k == 0)].iloc[0]
    assert row.c0x == pytest.approx(poses[0].corners[0, 0])
    # Rows chunks combine to the whole grid.
    top, t1 = score_grid(scorer, cfg.score, rows=slice(0, 5))
    bottom, t2 = score_grid(scorer, cfg.score, rows=slice(5, None))
    assert np.array_equal(np.maximum(top.score, bottom.score), grid.score)
    assert len(t1) + len(t2) == len(table)


def _run_folder(tmp_path, points, scene="room"):
    import json

    from projscore.io.maps import save_voxel_map

    d = tmp_path / "run" / "synthetic" / scene
    d.mkdir(parents=True)
    save_voxel_map(d / "map.npz", build_voxel_map(points))
    (d / "summary.json").write_text(
        json.dumps({"scene_id": scene, "dataset": "synthetic", "profile": "scannet"})
    )
    return tmp_path / "run", d


def test_cli_score_writes_artifacts_deterministically(tmp_path):
    import json

    from click.testing import CliRunner

    from projscore.cli import cli
    from projscore.io.scores import load_score_grid, load_surfaces

    run, d = _run_folder(tmp_path, box_room((4.0, 3.0, 2.5), spacing=0.03))
    args = ["score", "--run", str(run), "--step", "0.4", "--angles", "8"]
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    grid = load_score_grid(d / "scores.npz")
    table = load_surfaces(d / "surfaces.parquet")
    assert grid.score.shape[2] == 8 and grid.score.max() > 1.0
    assert len(table) == int((grid.score > 0).sum())
    assert np.allclose(np.sort(table.score.to_numpy()), np.sort(grid.score[grid.score > 0]), rtol=1e-6)
    timing = json.loads((d / "timing.json").read_text())
    assert timing["poses"] == grid.score.size and timing["ms_per_pose"] > 0
    first = {n: (d / n).read_bytes() for n in ("scores.npz", "surfaces.parquet", "heatmap.png")}
    res = CliRunner().invoke(cli, [*args, "--force"])
    assert res.exit_code == 0, res.output
    assert [n for n, b in first.items() if (d / n).read_bytes() != b] == []


def test_scene_without_walls_scores_zero_with_a_message(tmp_path):
    import json

    from projscore.pipeline.graph import run_pipeline
    from projscore.pipeline.stage import SceneTask

    pts = box_room((4.0, 3.0, 2.5), spacing=0.04)
    sem = pts.semantic.copy()
    sem[sem == NYU40_WALL] = 38  # no wall-labelled cell at all
    pts = type(pts)(pts.xyz, sem, pts.instance, pts.scene_id, pts.source)
    run, d = _run_folder(tmp_path, pts)
    cfg = Config(score=ScoreConfig(step_m=0.5, angles=4))
    report = run_pipeline(["score"], [SceneTask("synthetic", "room", d)], cfg, progress=False)[-1]
    info = report.done["synthetic/room"]
    timing = json.loads((d / "timing.json").read_text())
    assert timing["message"] and info["best_score_m2"] == 0.0
    assert (d / "scores.npz").is_file() and (d / "heatmap.png").is_file()


def _assert_agree(res):
    assert res["poses"] > 0
    assert res["mismatches"] == [] and res["agree"] == res["poses"]


@pytest.mark.parametrize(
    "profile", [pytest.param(p, marks=pytest.mark.slow) for p in ("hypersim", "morphia")] + ["scannet"]
)
def test_fast_equals_reference_on_synthetic_homes(profile):
    # A seeded synthetic home of each profile through the real pipeline; one position x 24 random yaws
    # (benchmarks/check_reference.py runs 540+ poses).
    mod = check_reference_module()
    cfg = Config(score=ScoreConfig(raycast_threads=1))
    walls, reach = mod.prepare(mod.synthetic_points(profile, 0, 11), cfg, profile)
    res = mod.compare_scene(walls, reach, cfg, 1, 24, np.random.default_rng(5))
    _assert_agree(res)
    assert res["scored"] > 0


def test_fast_equals_reference_on_a_real_scan(realdata_scannet):
    mod = check_reference_module()
    cfg = Config(score=ScoreConfig(raycast_threads=1))
    walls, reach = mod.prepare(mod.real_points(realdata_scannet, "scene0000_00"), cfg, "scannet")
    res = mod.compare_scene(walls, reach, cfg, 2, 24, np.random.default_rng(6))
    _assert_agree(res)


def test_plan_check_changes_nothing_but_the_ray_count():
    # Rooms behind a full-height partition: the floor-plan test skips their rays, results stay identical.
    objs = [Box((2.4, 0.0, 0.0, 2.6, 2.6, 2.6), label=1, instance=30)]  # a partition wall with a gap
    walls = hand_walls(objects=objs)
    reach = hand_reach(blocked=[(2.2, -1.0, 2.8, 2.8)])
    cfg = Config()
    on = PoseScorer(walls, reach, cfg.score, cfg.projector)
    off = PoseScorer(walls, reach, cfg.score, cfg.projector, plan_check=False)
    yaws = np.linspace(0, 2 * math.pi, 36, endpoint=False)
    fewer = 0
    for x, y in ((1.0, 1.0), (4.0, 1.2), (1.2, 3.5), (3.8, 3.4)):
        cand = on.candidate_walls(x, y)
        assert np.array_equal(on.usable_cells(x, y, cand), off.usable_cells(x, y, cand))
        fewer += len(on.candidate_cells(x, y, cand)[0]) < len(off.candidate_cells(x, y, cand)[0])
        a, b = on.best_per_yaw(x, y, yaws), off.best_per_yaw(x, y, yaws)
        assert all(np.array_equal(u, v) for u, v in zip(a, b))
    assert fewer >= 2


@pytest.mark.parametrize("lens_offset", [0.0, 0.6])
def test_every_rectangle_fits_the_projector_unshrunk(lens_offset):
    # Random poses in a furnished box room: plan_projection (the pinhole model with pan and tilt) must take
    # every rectangle the scorer returns at scale 1.0 (no shrink).
    from projscore.projector import UnreachableProjection, plan_projection

    _, walls, reach = list(_scenes())[1]
    proj = ProjectorConfig(throw_ratio=0.9, lens_offset=lens_offset, tilt_min_deg=-30, tilt_max_deg=50)
    cfg = Config(projector=proj, score=ScoreConfig(d_opt_m=2.5, d_tol_m=2.0))
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    rng = np.random.default_rng(11)
    lo = reach.grid.origin_xy
    hi = lo + np.array(reach.grid.shape[::-1]) * reach.grid.resolution
    checked = 0
    while checked < 40:
        x, y = rng.uniform(lo, hi)
        yaws = rng.uniform(-math.pi, math.pi, 4)
        for yaw, pose in zip(yaws, scorer.score_position(x, y, yaws)):
            if pose.wall_id < 0:
                continue
            checked += 1
            try:
                plan = plan_projection((x, y, yaw), pose.corners, proj, floor_z=float(walls.floor_z))
            except UnreachableProjection:
                # Numeric slack only: a rectangle on the border of the frame may need a 1e-6 shrink.
                plan = plan_projection(
                    (x, y, yaw), pose.corners, proj, floor_z=float(walls.floor_z), min_scale=1.0 - 1e-6
                )
            assert plan.rect_scale >= 1.0 - 1e-6
            assert plan.image_margin_px >= 0.0
