"""Wall extraction (Algorithm 1) on rooms with known walls, artifacts, the stage, and real ScanNet scans."""

from __future__ import annotations

import numpy as np
import pytest
from rooms import Box, box_room

from projscore.config import Config, WallsConfig
from projscore.errors import SceneError
from projscore.io import write_json_atomic
from projscore.io.maps import save_voxel_map
from projscore.io.walls import load_walls, save_walls
from projscore.ndt import build_voxel_map
from projscore.pipeline.engine import run_stage
from projscore.pipeline.graph import run_pipeline
from projscore.pipeline.stages import find_scene_tasks
from projscore.pipeline.stages import walls as walls_stage
from projscore.types import NYU40_WALL, LabelledPoints
from projscore.walls import extract_walls

CFG = WallsConfig()


def rotated(points: LabelledPoints, angle_rad: float, shift=(0.0, 0.0)) -> LabelledPoints:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    xyz = points.xyz.astype(np.float64).copy()
    x, y = xyz[:, 0].copy(), xyz[:, 1].copy()
    xyz[:, 0], xyz[:, 1] = c * x - s * y + shift[0], s * x + c * y + shift[1]
    return LabelledPoints(xyz.astype(np.float32), points.semantic, points.instance, points.scene_id, "test")


def true_walls(size=(5.0, 4.0), angle_rad=0.0, shift=(0.0, 0.0)) -> list[tuple[np.ndarray, np.ndarray]]:
    """End points of the four walls of box_room, rotated like :func:`rotated`."""
    length, width = size
    corners = np.array([[0, 0], [length, 0], [length, width], [0, width]], float)
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    corners = corners @ np.array([[c, s], [-s, c]]) + np.asarray(shift)
    return [(corners[i], corners[(i + 1) % 4]) for i in range(4)]


def match(wall, p0, p1) -> tuple[float, float, float]:
    """Angle error (deg), offset of the true midpoint from the found line (m), covered fraction of the true wall."""
    d_true = (p1 - p0) / np.linalg.norm(p1 - p0)
    d = (wall.p1 - wall.p0) / wall.length_m
    angle = np.degrees(np.arccos(min(1.0, abs(float(d @ d_true)))))
    mid = 0.5 * (p0 + p1)
    offset = abs(float((mid - wall.p0) @ wall.normal))
    u = sorted(((q - p0) @ d_true) for q in (wall.p0, wall.p1))
    covered = max(0.0, min(u[1], np.linalg.norm(p1 - p0)) - max(u[0], 0.0)) / np.linalg.norm(p1 - p0)
    return angle, offset, covered


def found(ws, truth, max_deg, max_off) -> list[bool]:
    out = []
    for p0, p1 in truth:
        out.append(
            any(
                (m := match(w, p0, p1))[0] < max_deg and m[1] < max_off and m[2] > 0.5 and w.length_m >= 1.0
                for w in ws.walls
            )
        )
    return out


def false_segments(ws, truth, max_deg=2.0, max_off=0.1) -> list[int]:
    """Ids of found walls of >= 1 m that match no true wall."""
    bad = []
    for i, w in enumerate(ws.walls):
        if w.length_m < 1.0:
            continue
        if not any((m := match(w, p0, p1))[0] < max_deg and m[1] < max_off and m[2] > 0 for p0, p1 in truth):
            bad.append(i)
    return bad


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, 63.0])
def test_noise_free_rooms_find_every_wall_precisely(angle_deg):
    a = np.radians(angle_deg)
    pts = rotated(box_room(), a, shift=(1.3, -0.7))
    vmap = build_voxel_map(pts)
    ws = extract_walls(vmap, CFG, alpha_m=0.1, seed=0)
    truth = true_walls(angle_rad=a, shift=(1.3, -0.7))
    assert all(found(ws, truth, max_deg=1.0, max_off=0.05)), [
        [np.round(match(w, *t), 3) for w in ws.walls] for t in truth
    ]
    assert false_segments(ws, truth) == []
    room_centre = np.mean([t[0] for t in truth], axis=0)
    for w in ws.walls:  # inward normal points to the room centre; the room is on the left of p0 -> p1
        mid = 0.5 * (w.p0 + w.p1)
        assert (room_centre - mid) @ w.normal > 0
        d = w.p1 - w.p0
        assert d[0] * w.normal[1] - d[1] * w.normal[0] > 0
        assert set(map(tuple, w.thin_ijk)) <= set(map(tuple, w.thick_ijk))
        assert w.inliers == len(w.thin_ijk) >= CFG.min_wall_size_cells


def test_scannet_like_noise_at_alpha_0p3():
    hits, totals, bad = 0, 0, []
    for k, angle_deg in enumerate([0.0, 17.0, 45.0]):
        a = np.radians(angle_deg)
        pts = rotated(box_room(size=(5.0 + k, 4.0, 2.6), noise_m=0.03, seed=k), a)
        ws = extract_walls(build_voxel_map(pts), CFG, alpha_m=0.3, seed=k)
        truth = true_walls(size=(5.0 + k, 4.0), angle_rad=a)
        ok = found(ws, truth, max_deg=2.0, max_off=0.1)
        hits, totals = hits + sum(ok), totals + len(ok)
        bad += false_segments(ws, truth)
    assert hits >= 0.9 * totals, f"{hits}/{totals}"
    assert bad == []


def test_wall_above_a_low_sofa_starts_above_it():
    sofa_top = 0.8
    sofa = Box((1.0, 0.0, 0.0, 3.0, 0.9, sofa_top), label=6, instance=10)
    vmap = build_voxel_map(box_room(objects=[sofa]))
    ws = extract_walls(vmap, CFG, alpha_m=0.1, seed=0)
    wall = [w for w in ws.walls if abs(w.p0[1]) < 0.05 and abs(w.p1[1]) < 0.05]
    assert len(wall) == 1 and wall[0].length_m > 4.5  # one segment: the part above the sofa is >= 0.5 m tall
    thin = wall[0].thin_ijk
    x_c = (thin[:, 0] + 0.5) * vmap.voxel_size
    behind = (x_c > 1.0) & (x_c < 3.0)
    assert behind.sum() >= 20 * 15  # 20 columns of wall between 0.8 and 2.6 m
    assert (thin[behind, 2] * vmap.voxel_size >= sofa_top - 1e-6).all()
    sofa_cells = vmap.ijk[vmap.semantic == 6]
    assert set(map(tuple, sofa_cells)) <= set(map(tuple, ws.other_ijk))


def test_picture_is_a_hole_in_the_thin_set_and_in_b_other():
    picture = Box((2.0, 3.97, 1.0, 3.0, 4.0, 1.6), label=11, instance=11)
    vmap = build_voxel_map(box_room(objects=[picture]))
    ws = extract_walls(vmap, CFG, alpha_m=0.1, seed=0)
    pic_cells = set(map(tuple, vmap.ijk[vmap.semantic == 11]))
    assert pic_cells and pic_cells <= set(map(tuple, ws.other_ijk))
    wall = [w for w in ws.walls if abs(w.p0[1] - 4.0) < 0.05 and abs(w.p1[1] - 4.0) < 0.05]
    assert len(wall) == 1
    thin = wall[0].thin_ijk
    assert not (set(map(tuple, thin)) & pic_cells)
    centre = (thin + 0.5) * vmap.voxel_size
    inside = (centre[:, 0] > 2.1) & (centre[:, 0] < 2.9) & (centre[:, 2] > 1.1) & (centre[:, 2] < 1.5)
    assert not inside.any()
    # the wall around the picture is still there
    left = (centre[:, 0] < 1.9) & (centre[:, 2] > 1.1) & (centre[:, 2] < 1.5)
    assert left.any()


def test_same_seed_same_bytes(tmp_path):
    vmap = build_voxel_map(box_room(noise_m=0.02, seed=3))
    for name in ("a", "b"):
        save_walls(tmp_path / name, extract_walls(vmap, CFG, alpha_m=0.3, seed=7), config_hash="x")
    for f in ("walls.json", "walls.npz"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()
    back = load_walls(tmp_path / "a")
    ref = extract_walls(vmap, CFG, alpha_m=0.3, seed=7)
    assert len(back.walls) == len(ref.walls)
    for w, r in zip(back.walls, ref.walls):
        np.testing.assert_allclose(w.p0, r.p0, atol=1e-6)
        np.testing.assert_array_equal(w.thin_ijk, r.thin_ijk)
        np.testing.assert_array_equal(w.thick_ijk, r.thick_ijk)
    np.testing.assert_array_equal(back.other_ijk, ref.other_ijk)


def test_no_wall_cells_is_a_scene_error_and_the_batch_goes_on(tmp_path):
    room = box_room()
    no_wall = room.semantic != NYU40_WALL
    bad = LabelledPoints(room.xyz[no_wall], room.semantic[no_wall], room.instance[no_wall], "bare", "test")
    with pytest.raises(SceneError, match="bare: no cells labelled as a wall"):
        extract_walls(build_voxel_map(bad), CFG, alpha_m=0.1, seed=0)
    run = tmp_path / "run"
    save_voxel_map(run / "scannet" / "bare" / "map.npz", build_voxel_map(bad))
    save_voxel_map(run / "scannet" / "room" / "map.npz", build_voxel_map(room))
    write_json_atomic(run / "scannet" / "room" / "summary.json", {"profile": "hypersim"})
    tasks = find_scene_tasks(run)
    assert [t.key for t in tasks] == ["scannet/bare", "scannet/room"]
    report = run_stage(walls_stage.STAGE, tasks, Config(), progress=False)
    assert list(report.failed) == ["scannet/bare"] and "no cells labelled" in report.failed["scannet/bare"]
    assert report.done["scannet/room"]["walls"] == 4
    assert report.done["scannet/room"]["alpha_m"] == 0.1  # the profile in summary.json selects alpha
    for f in walls_stage.STAGE.output_files():
        assert (run / "scannet" / "room" / f).is_file()
    assert find_scene_tasks(run, ["room"])[0].key == "scannet/room"


def test_reach_runs_the_walls_first_then_reuses_both(tmp_path):
    run = tmp_path / "run"
    scene = run / "scannet" / "room"
    save_voxel_map(scene / "map.npz", build_voxel_map(box_room()))
    write_json_atomic(scene / "summary.json", {"profile": "scannet"})  # as build-maps writes it

    def reach_run(config: Config):
        return run_pipeline(["reach"], find_scene_tasks(run), config, run_dir=run, progress=False)

    walls_report, reach_report = reach_run(Config())
    assert (
        walls_report.done["scannet/room"]["walls"] == 4
        and reach_report.done["scannet/room"]["reachable_m2"] > 0
    )
    stamp = (scene / "walls.json").stat().st_mtime_ns, (scene / "reach.npz").stat().st_mtime_ns
    walls_report, reach_report = reach_run(Config())  # up to date: nothing is redone
    assert list(walls_report.skipped) == ["scannet/room"] and list(reach_report.skipped) == ["scannet/room"]
    assert stamp == ((scene / "walls.json").stat().st_mtime_ns, (scene / "reach.npz").stat().st_mtime_ns)
    walls_report, _ = reach_run(Config(seed=5))  # other seed: walls are recomputed
    assert list(walls_report.done) == ["scannet/room"]
    assert (scene / "walls.json").stat().st_mtime_ns != stamp[0]


# ----------------------------------------------------------------- real scans

SCANS = [("scene0000_00", "_all"), ("scene0001_00", ""), ("scene0002_00", ""), ("scene0003_00", "")]


def load_scan(root, scene: str, suffix: str) -> tuple[LabelledPoints, np.ndarray]:
    v = np.load(root / f"{scene}_vert{suffix}.npy")
    sem = np.load(root / f"{scene}_sem_label{suffix}.npy").astype(np.uint16)
    ins = np.load(root / f"{scene}_ins_label{suffix}.npy").astype(np.uint32)
    return LabelledPoints(v[:, :3], sem, ins, scene, "scannet"), v[:, :3].astype(np.float64)


def distance_to_wall(xyz: np.ndarray, wall) -> np.ndarray:
    """3D distance of points to the vertical rectangle segment x [z_min, z_max]."""
    d = (wall.p1 - wall.p0) / wall.length_m
    rel = xyz[:, :2] - wall.p0
    u = np.clip(rel @ d, 0.0, wall.length_m)
    horiz = np.linalg.norm(rel - u[:, None] * d, axis=1)
    dz = np.maximum(0.0, np.maximum(wall.z_min - xyz[:, 2], xyz[:, 2] - wall.z_max))
    return np.hypot(horiz, dz)


def wall_instance_table(points: LabelledPoints, xyz: np.ndarray, ws) -> list[tuple[int, int, float, int]]:
    """Per wall instance: id, points, best fraction within 0.1 m of one segment, that segment's id."""
    rows = []
    for inst in np.unique(points.instance):
        sel = points.instance == inst
        if inst == 0 or np.mean(points.semantic[sel] == NYU40_WALL) <= 0.5:
            continue
        fr = [float(np.mean(distance_to_wall(xyz[sel], w) <= 0.1)) for w in ws.walls] or [0.0]
        best = int(np.argmax(fr))
        rows.append((int(inst), int(sel.sum()), fr[best], best))
    return rows


@pytest.mark.realdata
def test_real_scannet_walls_match_instances(realdata_scannet):
    total = hit = 0
    for scene, suffix in SCANS:
        points, xyz = load_scan(realdata_scannet, scene, suffix)
        vmap = build_voxel_map(points)
        ws = extract_walls(vmap, CFG, alpha_m=WallsConfig().alpha_for("scannet"), seed=0)
        assert ws.walls, scene
        for w in ws.walls:  # segments sit on the wall points they were fitted to
            assert w.rms_m < 0.05 and w.length_m > 0.2
        rows = wall_instance_table(points, xyz, ws)
        total += len(rows)
        hit += sum(fr >= 0.7 for _, _, fr, _ in rows)
        assert any(fr >= 0.7 for _, _, fr, _ in rows), scene
    # Measured 10 of 21 with the default config; guard against regressions.
    assert hit >= 9, f"{hit}/{total}"
