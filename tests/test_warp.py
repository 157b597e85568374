"""The plan library (projscore.plan) behind ``query`` and ``warp``, and the warp command's option rules."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from helpers.scored_room import CFG, write_run

from projscore.cli import cli
from projscore.errors import InputError, SceneError
from projscore.plan.best_pose import best_pose_near
from projscore.plan.outputs import WARP_FILES, write_warp_outputs
from projscore.plan.scene import load_walls_reach, scene_folder, split_scene_key
from projscore.plan.warp import warp_for_pose, warp_near
from projscore.query import best_pose_grid, best_pose_pso
from projscore.score import PoseScorer


def files_under(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in sorted(folder.rglob("*"))}


def test_scene_keys_and_missing_folders(tmp_path: Path, scored_room) -> None:  # noqa: F811
    assert split_scene_key("scannet/scene0000_00") == ("scannet", "scene0000_00")
    assert split_scene_key("/hypersim/ai_001_001/cam_00/") == ("hypersim", "ai_001_001/cam_00")
    for bad in ("room", "/room", "scannet/", ""):
        with pytest.raises(ValueError, match="DATASET/SCENE"):
            split_scene_key(bad)
    run = write_run(tmp_path, scored_room)
    folder = scene_folder(run, "test/room")
    assert folder.dir == run / "test" / "room" and folder.key == "test/room"
    with pytest.raises(InputError, match=r"test/nope: scene folder not found"):
        scene_folder(run, "test/nope")
    with pytest.raises(InputError, match="DATASET/SCENE"):
        scene_folder(run, "room")
    bad = CliRunner().invoke(cli, ["query", "--run", str(run), "--scene", "room", "--near", "1,1"])
    assert bad.exit_code == 2 and "DATASET/SCENE" in bad.output


def test_best_pose_near_reads_the_scene_folder(tmp_path: Path, scored_room) -> None:  # noqa: F811
    walls, reach, scorer, grid, surfaces = scored_room
    folder = scene_folder(write_run(tmp_path, scored_room), "test/room")
    got = best_pose_near(folder, CFG, (2.5, 2.0), radius_m=2.0, method="grid", user_xy=(1.0, 1.0))
    want = best_pose_grid(grid, surfaces, (2.5, 2.0), 2.0, reach, (1.0, 1.0), CFG.query, CFG.projector)
    assert got.found and (got.x, got.y, got.yaw_rad, got.score) == (want.x, want.y, want.yaw_rad, want.score)
    np.testing.assert_array_equal(got.corners, want.corners)
    pso = best_pose_near(folder, CFG, (2.5, 2.0), radius_m=1.5, method="pso", max_evaluations=300)
    # PSO scores live from walls.json (rounded to 1 um), seeded by the config: the same as by hand.
    live = PoseScorer(*load_walls_reach(folder), CFG.score, CFG.projector)
    ref = best_pose_pso(live, (2.5, 2.0), 1.5, CFG.query, CFG.projector, CFG.seed, max_evaluations=300)
    assert pso.method == "pso" and pso.evaluations <= 300
    assert (pso.x, pso.y, pso.yaw_rad, pso.score) == (ref.x, ref.y, ref.yaw_rad, ref.score)
    assert math.hypot(pso.x - 2.5, pso.y - 2.0) <= 1.5 + 1e-9
    assert scorer.score_pose(pso.x, pso.y, pso.yaw_rad).score == pytest.approx(pso.score, abs=1e-3)
    # The grid method needs scores.npz; PSO needs only walls and reach.
    folder.path("scores").unlink()
    with pytest.raises(InputError, match=r"scores.npz: not found \(run `projscore score` first"):
        best_pose_near(folder, CFG, (2.5, 2.0), method="grid")
    assert best_pose_near(folder, CFG, (2.5, 2.0), radius_m=1.5, method="pso", max_evaluations=300).found


def test_warp_for_pose_plans_the_scorers_rectangle_and_writes_nothing(tmp_path: Path, scored_room) -> None:  # noqa: F811
    scorer = scored_room[2]
    run = write_run(tmp_path, scored_room)
    before = files_under(tmp_path)
    res = warp_for_pose(scene_folder(run, "test/room"), CFG, (3.5, 2.0, math.pi))
    assert files_under(tmp_path) == before
    want = scorer.score_pose(3.5, 2.0, math.pi)
    assert res.score == pytest.approx(want.score) and res.wall_id == want.wall_id and res.query is None
    np.testing.assert_allclose(res.plan.surface_corners_m, want.corners, atol=1e-5)  # walls.json: 1 um
    assert res.warped.shape == (CFG.projector.height_px, CFG.projector.width_px, 3)
    assert res.warped.dtype == np.uint8 and res.content_name == "test pattern"
    doc = res.warp_document()
    assert doc["schema"] == "warp/1" and doc["scene"] == "test/room"
    assert doc["base_pose"] == {"x_m": 3.5, "y_m": 2.0, "yaw_rad": math.pi, "yaw_deg": 180.0}
    assert res.robot_document()["goal"]["pose"]["x"] == 3.5
    with pytest.raises(SceneError, match=r"test/room: pose \(20.00, 20.00, 0.0 deg\) lights no surface"):
        warp_for_pose(scene_folder(run, "test/room"), CFG, (20.0, 20.0, 0.0))


def test_warp_near_takes_the_query_pose_and_the_user_heading(tmp_path: Path, scored_room) -> None:  # noqa: F811
    _, reach, _, grid, surfaces = scored_room
    folder = scene_folder(write_run(tmp_path, scored_room), "test/room")
    want = best_pose_grid(grid, surfaces, (2.5, 2.0), 2.0, reach, (1.0, 1.0), CFG.query, CFG.projector)
    res = warp_near(folder, CFG, (2.5, 2.0), radius_m=2.0, method="grid", user_xy=(1.0, 1.0))
    assert res.base_pose == (want.x, want.y, want.yaw_rad) and res.query.score == want.score
    # The robot faces the user as the query's rule says; the PTU pans the rest.
    assert res.plan.robot_pose[2] == pytest.approx(want.robot_heading_rad)
    assert res.plan.projector_heading_rad == pytest.approx(want.yaw_rad, abs=0.05)
    turned = warp_near(folder, CFG, (2.5, 2.0), radius_m=2.0, user_xy=(1.0, 1.0), robot_heading_rad=0.25)
    assert turned.plan.robot_pose[2] == pytest.approx(0.25)
    with pytest.raises(SceneError, match="test/room: no reachable grid pose within 0.5 m"):
        warp_near(folder, CFG, (40.0, 40.0), radius_m=0.5)


def test_write_warp_outputs_writes_the_five_files_of_the_result(tmp_path: Path, scored_room) -> None:  # noqa: F811
    folder = scene_folder(write_run(tmp_path, scored_room), "test/room")
    content = np.zeros((90, 160, 3), np.uint8)
    content[:, 80:] = (0, 200, 0)
    res = warp_near(folder, CFG, (2.5, 2.0), radius_m=2.0, content=content, content_name="half.png")
    out = tmp_path / "out" / "warp"
    paths = write_warp_outputs(res, out)
    assert [p.name for p in paths] == list(WARP_FILES) and sorted(files_under(out)) == sorted(WARP_FILES)
    doc = json.loads((out / "warp.json").read_text())
    assert doc == json.loads(json.dumps(res.warp_document(), default=lambda a: np.asarray(a).tolist()))
    assert doc["content"] == "half.png" and doc["content_size_px"] == [160, 90]
    np.testing.assert_array_equal(cv2.imread(str(out / "warped.png"), cv2.IMREAD_COLOR), res.warped)
    colours = {tuple(c) for c in np.unique(res.warped.reshape(-1, 3), axis=0).tolist()}
    assert {(0, 0, 0), (0, 200, 0)} <= colours  # the content, not the test pattern (no red border)
    assert not any(r > 0 for _, _, r in colours)
    robot = json.loads((out / "robot.json").read_text())
    assert yaml.safe_load((out / "robot.yaml").read_text()) == robot
    assert robot["homography"] == doc["homography"] and robot["scene"] == "test/room"
    assert cv2.imread(str(out / "preview.png")).shape[1] == 960  # 9.6 in at 100 dpi


@pytest.mark.parametrize(
    ("extra", "named"),
    [
        (["--user", "1,1"], "--user"),
        (["--radius", "2"], "--radius"),
        (["--search", "pso"], "--search"),
        (["--method", "pso"], "--search"),  # the old spelling of --search
        (["--search", "grid", "--radius", "1"], "--radius and --search"),
    ],
)
def test_warp_pose_refuses_the_options_of_near(tmp_path: Path, scored_room, extra, named) -> None:  # noqa: F811
    run = write_run(tmp_path, scored_room)
    out = tmp_path / "w"
    args = ["warp", "--run", str(run), "--scene", "test/room", "--pose", "3.5,2,180", "--out", str(out)]
    bad = CliRunner().invoke(cli, [*args, *extra])
    assert bad.exit_code == 2, bad.output
    assert f"{named} only apply with --near" in bad.output and not out.exists()
    both = CliRunner().invoke(cli, [*args, "--near", "2.5,2"])
    assert both.exit_code == 2 and "exactly one of --pose" in both.output
    ok = CliRunner().invoke(cli, args)
    assert ok.exit_code == 0, ok.output
    assert sorted(p.name for p in out.iterdir()) == sorted(WARP_FILES)
