"""``projscore view``: the scene content, the camera and click geometry, and the viewer in a real browser.

The browser tests start ``projscore view`` on a small scored room, open it in
headless Chromium (software WebGL) through :mod:`projscore.viewer.browser`
(the code that makes the README screenshots) and check what the page shows.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from helpers.viewer_scene import SCENE, room_config, write_scored_room
from scipy.spatial import cKDTree

from projscore.cli import cli
from projscore.io.scene_folder import SceneFolder
from projscore.viewer.app import CameraView, floor_point, top_view
from projscore.viewer.content import load_scene_content

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def room_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("viewer") / "run"
    write_scored_room(run)
    return run


@pytest.fixture(scope="module")
def room_content(room_run):
    return load_scene_content(SceneFolder(room_run, "test", "room"), room_config())


# ------------------------------------------------------------------ geometry and content


def test_floor_point_is_where_the_ray_meets_the_floor() -> None:
    d = np.array([0.3, -0.4, -1.2])
    origin = np.array([1.0, 2.0, 3.0])
    # 3 - 1.2 t = 0.6 -> t = 2: (1.6, 1.2)
    assert floor_point(origin, d, 0.6) == (1.6, 1.2)
    assert floor_point(origin, -d, 0.6) is None
    assert floor_point(origin, [1.0, 0.0, 0.0], 0.6) is None


def test_camera_pixel_of_a_top_view_by_hand() -> None:
    cam = CameraView((1.0, 2.0, 10.0), (1.0, 2.0, 0.0), (0.0, 1.0, 0.0), math.radians(60.0))
    focal = 300.0 / math.tan(math.radians(30.0))  # 600 px high canvas
    assert cam.pixel_of(np.array([1.0, 2.0, 0.0]), 800, 600) == pytest.approx((400.0, 300.0))
    # +x to the right, +y up the screen, 10 m below the camera
    assert cam.pixel_of(np.array([2.0, 2.0, 0.0]), 800, 600) == pytest.approx((400.0 + focal / 10, 300.0))
    assert cam.pixel_of(np.array([1.0, 4.0, 0.0]), 800, 600) == pytest.approx((400.0, 300.0 - 2 * focal / 10))


def test_heat_layer_has_one_pixel_per_grid_point(room_content) -> None:
    c = room_content
    grid = c.scores
    layer = c.heat_layer()
    h, w = grid.score.shape[:2]
    assert layer.rgba.shape == (h, w, 4)
    assert layer.x_min_m == pytest.approx(grid.origin_xy[0] - grid.step_m / 2)
    assert layer.width_m == pytest.approx(w * grid.step_m) and layer.height_m == pytest.approx(
        h * grid.step_m
    )
    best = grid.score.max(axis=2)
    # Row 0 of the image is the largest y.
    np.testing.assert_array_equal(layer.rgba[::-1, :, 3] == 255, best > 0)
    iy, ix = np.unravel_index(np.argmax(best), best.shape)
    assert tuple(layer.rgba[h - 1 - iy, ix, :3]) == (253, 231, 37)  # viridis at its top
    one = c.heat_layer(3).rgba[::-1, :, 3] == 255
    np.testing.assert_array_equal(one, grid.score[:, :, 3] > 0)


def test_ground_truth_judges_the_found_surfaces(room_content) -> None:
    judged = room_content.surface_judgement
    assert judged is not None and len(judged) > 0
    assert set(judged["label"]) <= {"TP", "FP"}
    # A surface over the picture is a false positive; one well away from it on a bare wall is a true one.
    corners = judged[[f"c{i}{a}" for i in range(4) for a in "xyz"]].to_numpy().reshape(-1, 4, 3)
    centre = corners.mean(axis=1)
    on_picture = (
        (np.abs(centre[:, 0] - 5.0) < 0.2)
        & (np.abs(centre[:, 1] - 1.6) < 0.4)
        & (np.abs(centre[:, 2] - 1.4) < 0.4)
    )
    assert (judged["label"].to_numpy()[on_picture] == "FP").all()
    assert (judged["label"] == "TP").any()


def test_view_rejects_a_bad_run_or_scene_in_one_line(tmp_path: Path, room_run: Path) -> None:
    for args, words in (
        (["--run", str(tmp_path / "nope"), "--scene", SCENE], "run folder not found"),
        (["--run", str(room_run), "--scene", "test/nope"], "scene folder not found"),
        (["--run", str(room_run), "--scene", "test"], "expected DATASET/SCENE"),
    ):
        res = CliRunner().invoke(cli, ["view", *args, "--port", "0"])
        assert res.exit_code == 1, res.output
        assert words in res.output and len(res.output.strip().splitlines()) == 1, res.output
    half = tmp_path / "half"
    folder = SceneFolder(half, "test", "room")
    folder.dir.mkdir(parents=True)
    folder.path("map").write_bytes((room_run / "test" / "room" / "map.npz").read_bytes())
    res = CliRunner().invoke(cli, ["view", "--run", str(half), "--scene", SCENE, "--port", "0"])
    assert res.exit_code == 1 and len(res.output.strip().splitlines()) == 1, res.output
    assert (
        f"score artifacts are not current (no finished score stage recorded for this scene); run projscore score --run {half} first"
        in res.output
    )
    res = CliRunner().invoke(
        cli, ["view", "--run", str(half), "--scene", SCENE, "--port", "0", "--scoring", "whole-walls"]
    )
    assert (
        res.exit_code == 1 and f"run projscore score --run {half} --scoring whole-walls first" in res.output
    )


# ------------------------------------------------------------------ in a real browser


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def browser_ok() -> None:
    """Skip where Chromium cannot start (no /usr/bin/chromium, no playwright, a sandbox that forbids it)."""
    from projscore.viewer.browser import BrowserUnavailable, probe

    try:
        probe()
    except BrowserUnavailable as err:
        pytest.skip(f"headless Chromium is unavailable: {err}")


@pytest.fixture(scope="module")
def viewer(room_run, browser_ok):
    """``projscore view`` on the room, on 127.0.0.1 and a free port; yields (process, url)."""
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "projscore",
            "view",
            "--run",
            str(room_run),
            "--scene",
            SCENE,
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    deadline, url = time.monotonic() + 60, None
    while url is None and time.monotonic() < deadline and proc.poll() is None:
        line = proc.stdout.readline()
        if "viewer at http" in line:
            url = line.split("viewer at ")[1].split()[0]
    if url is None:
        proc.kill()
        pytest.fail(f"projscore view did not print its URL: {proc.stderr.read()}")
    yield proc, url
    if proc.poll() is None:
        proc.kill()
        proc.wait(10)


def _near_fraction(image: np.ndarray, colours: np.ndarray, tol: float = 12.0) -> float:
    dist, _ = cKDTree(colours.astype(np.float64)).query(image.reshape(-1, 3).astype(np.float64))
    return float(np.mean(dist <= tol))


@pytest.mark.browser
@pytest.mark.slow
def test_viewer_in_a_browser_shows_the_heat_map_and_the_pose_of_a_click(
    viewer, room_run, room_content
) -> None:
    from projscore.viewer import browser

    proc, url = viewer
    assert url.startswith("http://127.0.0.1:")
    c = room_content
    heat = c.heat_layer().rgba
    heat_colours = np.unique(heat[heat[..., 3] == 255][:, :3], axis=0)
    with browser.open_page(url, viewport=(800, 500)) as page:
        browser.press(page, "Top view")
        shot = browser.canvas_screenshot(page)
        assert browser.distinct_colours(shot) > 50
        with_heat = _near_fraction(shot, heat_colours)
        browser.toggle(page, "Heat map")
        without_heat = _near_fraction(browser.canvas_screenshot(page), heat_colours)
        browser.toggle(page, "Heat map")
        # The heat map covers a good part of the floor in the top view, and its colours go with it.
        assert with_heat > 0.05 and without_heat < 0.2 * with_heat, (with_heat, without_heat)

        target = (1.5, 2.0)  # left of the GUI panel
        browser.click_floor(page, top_view(c), target, c.floor_z)
        shown = browser.shown_pose(page)
        assert math.dist((shown["nx"], shown["ny"]), target) < 0.05, shown
        res = CliRunner().invoke(
            cli,
            [
                "query",
                "--run",
                str(room_run),
                "--scene",
                SCENE,
                "--near",
                f"{shown['nx']},{shown['ny']}",
                "--radius",
                str(shown["r"]),
                "--json",
            ],
        )
        assert res.exit_code == 0, res.output
        want = json.loads(res.stdout)
        assert shown["method"] == "grid"
        assert shown["x"] == pytest.approx(round(want["x_m"], 3), abs=1e-9)
        assert shown["y"] == pytest.approx(round(want["y_m"], 3), abs=1e-9)
        assert shown["yaw"] == pytest.approx(round(want["yaw_deg"], 1), abs=1e-9)
        assert shown["score"] == pytest.approx(round(want["score"], 3), abs=1e-9)
        assert int(shown["wall"]) == want["wall_id"]
        assert page.errors == []
    # Ctrl-C stops it cleanly.
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(20)
    err = proc.stderr.read()
    assert rc in (0, 130) and "Traceback" not in err, err


def test_viewer_answers_grid_and_pso_queries_in_process(room_content) -> None:
    """The GUI's query path without a browser: grid = the query's optimum, PSO re-scores to what it shows."""
    from projscore.query import best_pose_grid
    from projscore.score import PoseScorer
    from projscore.viewer.app import SceneViewer, start_server

    c = room_content
    server = start_server("127.0.0.1", 0)
    try:
        viewer = SceneViewer(server, c)
        viewer.x_in.value, viewer.y_in.value, viewer.r_in.value = 2.5, 2.0, 1.5
        grid_view = viewer.query("grid")
        want = best_pose_grid(c.scores, c.surfaces, (2.5, 2.0), 1.5, reach=c.reach)
        assert grid_view is not None and (grid_view.result.x, grid_view.result.y) == (want.x, want.y)
        assert grid_view.result.score == want.score and "Best pose** grid" in viewer.pose_md.content
        pso_view = viewer.query("pso")
        assert pso_view is not None and "Best pose** pso" in viewer.pose_md.content
        r = pso_view.result
        assert math.hypot(r.x - 2.5, r.y - 2.0) <= 1.5 + 1e-9
        rescored = PoseScorer(c.walls, c.reach, c.config.score, c.config.projector).score_pose(
            r.x, r.y, r.yaw_rad
        )
        assert rescored.score == pytest.approx(r.score)
        assert r.score >= 0.9 * want.score
        # A point with nothing reachable around it is reported, not raised.
        viewer.x_in.value, viewer.y_in.value, viewer.r_in.value = 50.0, 50.0, 0.5
        assert viewer.query("grid") is None and "no reachable grid pose" in viewer.pose_md.content
        # The yaw slider redraws the heat map for one yaw.
        viewer.yaw.value = 3
        viewer._redraw_heat()
        assert viewer.yaw_md.content == f"yaw {math.degrees(c.scores.yaw_rad[3]):.1f} deg"
    finally:
        server.stop()
