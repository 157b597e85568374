"""``projscore export-scene``: the .glb read back with trimesh matches the run's artifacts."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from helpers.viewer_scene import SCENE, write_scored_room

from projscore.cli import cli
from projscore.io.scene_folder import SceneFolder
from projscore.types import NYU40_CEILING, NYU40_FLOOR


@pytest.fixture(scope="module")
def room(tmp_path_factory) -> SceneFolder:
    return write_scored_room(tmp_path_factory.mktemp("export") / "run")


def _export(folder: SceneFolder, out: Path, *extra: str) -> str:
    res = CliRunner().invoke(
        cli, ["export-scene", "--run", str(folder.run_dir), "--scene", SCENE, "--out", str(out), *extra]
    )
    assert res.exit_code == 0, res.output
    return res.output


def test_glb_holds_the_run_s_cells_walls_heat_map_and_pose(room: SceneFolder, tmp_path: Path) -> None:
    out = tmp_path / "room.glb"
    t0 = time.perf_counter()
    _export(room, out, "--near", "2.5,2", "--radius", "2")
    assert time.perf_counter() - t0 < 20
    scene = trimesh.load(out, force="scene")
    vmap, walls, grid = room.load_map(), room.load_walls(), room.load_scores()
    n_walls = len(walls.walls)
    want = {"map/cells", "map/ceiling", "walls/other", "floor/occupancy", "floor/heatmap"}
    want |= {f"walls/wall_{i:03d}" for i in range(n_walls)}
    want |= {"pose/robot", "pose/frustum", "pose/rectangle", "pose/content"}
    assert set(scene.geometry) == want
    assert set(scene.graph.nodes_geometry) == want

    # One cube (8 vertices, 12 triangles) per map cell; floor cells are left to the floor layers.
    sem = vmap.semantic
    body = (sem != NYU40_FLOOR) & (sem != NYU40_CEILING)
    cells = scene.geometry["map/cells"]
    assert len(cells.vertices) == 8 * int(body.sum()) and len(cells.faces) == 12 * int(body.sum())
    assert len(scene.geometry["map/ceiling"].vertices) == 8 * int((sem == NYU40_CEILING).sum())
    # The cubes' centres are the cells' centres.
    centres = cells.vertices.reshape(-1, 8, 3).mean(axis=1)
    np.testing.assert_allclose(np.sort(centres, axis=0), np.sort(vmap.centers()[body], axis=0), atol=1e-5)

    # Each wall box spans its segment and its height.
    for i, wall in enumerate(walls.walls):
        v = scene.geometry[f"walls/wall_{i:03d}"].vertices
        d = (wall.p1 - wall.p0) / wall.length_m
        along = (v[:, :2] - wall.p0) @ d
        assert along.min() == pytest.approx(0.0, abs=1e-5) and along.max() == pytest.approx(
            wall.length_m, abs=1e-5
        )
        assert v[:, 2].min() == pytest.approx(wall.z_min, abs=1e-5)
        assert v[:, 2].max() == pytest.approx(wall.z_max, abs=1e-5)

    # The heat map covers the score grid, one cell per grid point.
    heat = scene.geometry["floor/heatmap"].vertices
    step = grid.step_m
    h, w = grid.score.shape[:2]
    assert heat[:, 0].min() == pytest.approx(grid.origin_xy[0] - step / 2, abs=1e-6)
    assert heat[:, 0].max() == pytest.approx(grid.origin_xy[0] + (w - 0.5) * step, abs=1e-6)
    assert heat[:, 1].max() == pytest.approx(grid.origin_xy[1] + (h - 0.5) * step, abs=1e-6)

    # The rectangle is the surfaces.parquet row of the pose `projscore query` answers.
    res = CliRunner().invoke(
        cli,
        ["query", "--run", str(room.run_dir), "--scene", SCENE, "--near", "2.5,2", "--radius", "2", "--json"],
    )
    pose = json.loads(res.stdout)
    surfaces = room.load_surfaces()
    ix = int(round((pose["x_m"] - grid.origin_xy[0]) / step))
    iy = int(round((pose["y_m"] - grid.origin_xy[1]) / step))
    k = int(np.argmin(np.abs(np.angle(np.exp(1j * (grid.yaw_rad - pose["yaw_rad"]))))))
    row = surfaces[(surfaces["ix"] == ix) & (surfaces["iy"] == iy) & (surfaces["k"] == k)]
    assert len(row) == 1
    corners = row[[f"c{i}{a}" for i in range(4) for a in "xyz"]].to_numpy(np.float64).reshape(4, 3)
    rect = scene.geometry["pose/rectangle"].vertices
    assert len(rect) == 8  # four segments
    np.testing.assert_allclose(
        np.unique(rect.round(6), axis=0), np.unique(corners.round(6), axis=0), atol=1e-6
    )
    np.testing.assert_allclose(np.asarray(pose["corners_m"]), corners, atol=1e-9)
    # The 16:9 test pattern fills the 16:9 rectangle, drawn 1.5 voxels in front of it (into the room).
    content = scene.geometry["pose/content"]
    normal = np.r_[walls.walls[pose["wall_id"]].normal, 0.0]
    np.testing.assert_allclose(content.vertices, corners + 1.5 * vmap.voxel_size * normal, atol=1e-6)
    assert content.visual.material.baseColorTexture.size == (1920, 1080)
    # The robot stands at the pose; the frustum starts at the projector's height above it.
    robot = scene.geometry["pose/robot"].vertices
    assert math.dist(robot[:, :2].mean(axis=0), (pose["x_m"], pose["y_m"])) < 0.15
    frustum = scene.geometry["pose/frustum"].vertices
    eye = np.array([pose["x_m"], pose["y_m"], walls.floor_z + 1.2])
    assert np.linalg.norm(frustum - eye, axis=1).min() < 0.1


def test_glb_without_a_pose_or_ceiling_and_bad_input(room: SceneFolder, tmp_path: Path) -> None:
    out = tmp_path / "bare.glb"
    text = _export(room, out, "--no-ceiling")
    assert "wrote" in text and f"({out.stat().st_size / 1e6:.2f} MB)" in text
    names = set(trimesh.load(out, force="scene").geometry)
    assert "map/ceiling" not in names and not any(n.startswith("pose/") for n in names)
    res = CliRunner().invoke(
        cli,
        [
            "export-scene",
            "--run",
            str(room.run_dir),
            "--scene",
            "test/none",
            "--out",
            str(tmp_path / "x.glb"),
        ],
    )
    assert res.exit_code == 1 and "scene folder not found" in res.output
    assert not (tmp_path / "x.glb").exists()
