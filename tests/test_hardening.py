"""Bad values and bad paths: validated types, readers that name the file, commands that check first."""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from helpers.viewer_scene import SCENE, write_scored_room

from projscore.cli import cli
from projscore.config import load_config
from projscore.errors import ConfigError, InputError, ProjscoreError
from projscore.io import read_npz, write_npz_atomic
from projscore.io.dataset_files import load_npy
from projscore.io.images import read_image
from projscore.io.reach import load_reach
from projscore.io.scores import load_score_grid
from projscore.io.walls import load_walls
from projscore.types import Grid2D, ScoreGrid, Wall, WallSet


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    return write_scored_room(tmp_path_factory.mktemp("hardening") / "run")


def _wall(**changes) -> Wall:
    fields = dict(
        p0=np.array([0.0, 0.0]),
        p1=np.array([2.0, 0.0]),
        normal=np.array([0.0, 1.0]),
        z_min=0.0,
        z_max=2.5,
        thin_ijk=np.zeros((3, 3), np.int32),
        thick_ijk=np.zeros((4, 3), np.int32),
        rms_m=0.01,
        inliers=3,
    )
    fields.update(changes)
    return Wall(**fields)


# ------------------------------------------------------------------ types


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"p0": np.array([np.nan, 1.0])}, "p0 must be 2 finite numbers"),
        ({"p1": np.array([1.0])}, "p1 must be 2 finite numbers"),
        ({"normal": np.array([0.0, 0.0])}, "normal must be a unit vector"),
        ({"z_min": 3.0}, "z_min_m <= z_max_m"),
        ({"thin_ijk": np.zeros((3, 2), np.int32)}, "thin_ijk must be"),
        ({"rms_m": float("nan")}, "rms_m must be finite"),
    ],
)
def test_a_wall_refuses_impossible_values(changes, message) -> None:
    _wall()  # the unchanged record is valid
    with pytest.raises(ProjscoreError, match=message):
        _wall(**changes)


def test_score_grid_and_wall_set_refuse_nan_and_nonpositive_steps() -> None:
    ok = dict(origin_xy=np.zeros(2), step_m=0.2, yaw_rad=np.zeros(2), score=np.zeros((2, 3, 2), np.float32))
    ScoreGrid(**ok)
    for changes, message in [
        ({"step_m": 0.0}, "step_m must be finite and > 0"),
        ({"origin_xy": np.array([np.nan, 0.0])}, "origin_xy must be 2 finite numbers"),
        ({"score": np.full((2, 3, 2), np.nan, np.float32)}, "score must be finite"),
        ({"score": np.full((2, 3, 2), -1.0, np.float32)}, "score must be finite and in"),
        ({"score": np.full((2, 3, 2), 1e30, np.float32)}, r"score must be finite and in \[0, 10000\] m\^2"),
        ({"score": np.zeros((2, 3, 5), np.float32)}, "score must be"),
    ]:
        with pytest.raises(ProjscoreError, match=message):
            ScoreGrid(**{**ok, **changes})
    with pytest.raises(ProjscoreError, match="voxel_size must be finite and > 0"):
        WallSet((), np.zeros((0, 3), np.int32), 0.0, np.zeros(3), 0.0)
    with pytest.raises(ProjscoreError, match="resolution must be finite and > 0"):
        Grid2D(np.zeros(2), float("nan"), (2, 2))


# ------------------------------------------------------------------ readers


def _edit_walls(folder: Path, tmp: Path, edit) -> Path:
    """A copy of the scene folder whose walls.json went through ``edit(doc)``."""
    out = tmp / "scene"
    out.mkdir()
    for name in ("walls.json", "walls.npz"):
        (out / name).write_bytes((folder / name).read_bytes())
    doc = json.loads((out / "walls.json").read_text())
    edit(doc)
    (out / "walls.json").write_text(json.dumps(doc))
    return out


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["walls"][0].update(p0=[1.0]), r"walls\.json: .*p0 must be 2 finite numbers"),
        (lambda d: d["walls"][0].update(p0=[float("nan"), 1.0]), r"walls\.json: .*p0 must be 2 finite"),
        (lambda d: d["walls"][0].update(normal=[0, 0]), r"walls\.json: .*normal must be a unit vector"),
        (lambda d: d["walls"][0].update(z_min_m=9.0), r"walls\.json: .*z_min_m <= z_max_m"),
        (lambda d: d["walls"][0].update(id="a"), r"walls\.json: wall 0 has id 'a'"),
        (lambda d: d["walls"][1].update(id=0), r"walls\.json: wall 1 has id 0"),
    ],
)
def test_damaged_walls_are_refused_naming_the_file(room, tmp_path, edit, message) -> None:
    assert len(load_walls(room.dir).walls) >= 2
    with pytest.raises(InputError, match=message):
        load_walls(_edit_walls(room.dir, tmp_path, edit))


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("score", np.nan, "score must be finite"),
        ("step_m", -0.2, "step_m must be finite and > 0"),
        ("origin_xy", np.nan, "origin_xy must be 2 finite numbers"),
    ],
)
def test_damaged_scores_are_refused_naming_the_file(room, tmp_path, key, value, message) -> None:
    arrays = read_npz(room.dir / "scores.npz")
    arr = arrays[key].copy()
    arr.reshape(-1)[0] = value
    arrays[key] = arr
    write_npz_atomic(tmp_path / "scores.npz", arrays)
    with pytest.raises(InputError, match=rf"scores\.npz: {message}"):
        load_score_grid(tmp_path / "scores.npz")


def test_damaged_reach_is_refused_naming_the_file(room, tmp_path) -> None:
    arrays = read_npz(room.dir / "reach.npz")
    arrays["cost_m"] = np.full_like(arrays["cost_m"], np.nan)
    write_npz_atomic(tmp_path / "reach.npz", arrays)
    with pytest.raises(InputError, match=r"reach\.npz: cost_m must be >= 0 or inf"):
        load_reach(tmp_path / "reach.npz")


def test_npy_header_larger_than_the_file_is_refused_before_allocating(tmp_path) -> None:
    path = tmp_path / "scene_vert.npy"
    with open(path, "wb") as fh:
        np.lib.format.write_array_header_1_0(
            fh, {"descr": "<f4", "fortran_order": False, "shape": (2_000_000_000, 6)}
        )
        fh.write(b"\0" * 96)
    with pytest.raises(InputError, match=r"scene_vert\.npy: truncated \.npy file .*48000000000 bytes"):
        load_npy(path, "vertices")
    np.save(tmp_path / "ok.npy", np.arange(6, dtype=np.float32).reshape(1, 6))
    assert load_npy(tmp_path / "ok.npy", "vertices").shape == (1, 6)


def _png_header_only(path: Path, width: int, height: int) -> None:
    """A PNG whose header declares ``width`` x ``height`` RGB pixels, with no pixel data."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b""))


def test_huge_images_are_refused_from_their_header(tmp_path) -> None:
    _png_header_only(tmp_path / "huge.png", 20000, 20000)
    with pytest.raises(
        InputError, match=r"huge\.png: image of 20000 x 20000 pixels is larger than the 40 MP"
    ):
        read_image(tmp_path / "huge.png")
    small = np.arange(4 * 5 * 3, dtype=np.uint8).reshape(4, 5, 3)
    import cv2

    cv2.imwrite(str(tmp_path / "small.png"), small)
    np.testing.assert_array_equal(read_image(tmp_path / "small.png", max_pixels=20), small)
    with pytest.raises(InputError, match="4 pixels is larger than the 0 MP"):
        read_image(tmp_path / "small.png", max_pixels=19)


def test_config_refuses_seeds_and_settings_that_can_only_give_nothing() -> None:
    for overrides, key in [
        ({"seed": -1}, "seed"),
        ({"walls.ransac_iterations": 0}, "walls.ransac_iterations"),
        ({"walls.max_walls": -5}, "walls.max_walls"),
    ]:
        with pytest.raises(ConfigError, match=rf"config key '{key}'"):
            load_config(None, overrides)


# ------------------------------------------------------------------ commands


def _run(args: list[str]):
    return CliRunner().invoke(cli, args, catch_exceptions=False)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["query", "--near", "nan,1"], "expected X,Y in metres as finite numbers"),
        (["query", "--near", "1,1", "--user", "nan,nan"], "--user"),
        (["query", "--near", "1,1", "--radius", "1e308"], "must be at most 1000"),
        (["query", "--near", "1,1", "--radius", "nan"], "must be a finite number"),
        (["query", "--near", "1,1", "--radius", "-1"], "must be > 0"),
        (["query", "--near", "1,1", "--search", "pso", "--max-evals", "100000000"], "--max-evals"),
        (["query", "--near", "1,1", "--seed", "-1"], "--seed"),
        (["warp", "--pose", "nan,1,0", "--out", "OUT"], "expected X,Y,YAW (m, m, deg) as finite numbers"),
        (["warp", "--pose", "1,1,0", "--robot-heading", "inf", "--out", "OUT"], "must be a finite number"),
    ],
)
def test_nan_and_out_of_range_values_are_usage_errors(room, tmp_path, args, message) -> None:
    full = [args[0], "--run", str(room.run_dir), "--scene", SCENE, *args[1:]]
    full = [str(tmp_path / "out") if a == "OUT" else a for a in full]
    result = _run(full)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output


def test_unwritable_outputs_are_refused_before_any_work(room, tmp_path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    cases = [
        ["export-scene", "--run", str(room.run_dir), "--scene", SCENE, "--out", str(blocker / "x.glb")],
        ["warp", "--run", str(room.run_dir), "--scene", SCENE, "--pose", "1,1,0", "--out", str(blocker)],
        ["realism", "--run", str(room.run_dir), "--out", str(blocker / "t.csv")],
        ["report", "--run", str(room.run_dir), "--out", str(blocker / "sub")],
    ]
    for args in cases:
        result = _run(args)
        assert result.exit_code == 2, (args, result.output)
        assert "a_file" in result.output and "Traceback" not in result.output
    assert blocker.read_text() == "x"


def test_status_of_an_unknown_stage_and_an_empty_method_fail(room) -> None:
    result = CliRunner().invoke(cli, ["status", "--run", str(room.run_dir), "--stage", "bogus"])
    assert result.exit_code == 1 and "no stage 'bogus' in the run manifest (stages: " in result.output
    result = CliRunner().invoke(cli, ["score", "--run", str(room.run_dir), "--method", ""])
    assert result.exit_code == 1 and "unknown scoring method ''" in result.output


@pytest.mark.parametrize("with_faces", [False, True])
def test_a_ply_header_that_declares_fewer_vertices_than_the_file_holds_is_refused(
    tmp_path, with_faces
) -> None:
    from projscore.io.ply import ply_bytes, read_ply

    xyz = np.arange(3000 * 3, dtype=np.float32).reshape(3000, 3)
    faces = np.arange(30, dtype=np.int32).reshape(10, 3) if with_faces else None
    data = ply_bytes({"vertex": {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}}, faces=faces)
    (tmp_path / "ok.ply").write_bytes(data)
    assert len(read_ply(tmp_path / "ok.ply")["vertex"]["x"]) == 3000
    (tmp_path / "short.ply").write_bytes(data.replace(b"element vertex 3000", b"element vertex 2000", 1))
    # Faces then start inside the vertex data: their list lengths no longer agree.
    refused = (
        r"short\.ply: PLY element 'face' has lists of mixed"
        if with_faces
        else r"short\.ply: corrupt PLY file"
    )
    with pytest.raises(InputError, match=refused):
        read_ply(tmp_path / "short.ply")


def test_live_refuses_a_text_snapshot_and_a_snapshot_of_another_scene(tmp_path) -> None:
    from rooms import box_room

    from projscore.io.maps import save_voxel_map
    from projscore.ndt import build_voxel_map

    snaps = tmp_path / "snaps"
    snaps.mkdir()
    (snaps / "000.npz").write_text("not a map")
    result = CliRunner().invoke(cli, ["live", "--snapshots", str(snaps), "--near", "1,1"])
    assert (
        result.exit_code == 1
        and "000.npz: not a readable .npz archive (no zip archive inside)" in result.output
    )
    save_voxel_map(snaps / "000.npz", build_voxel_map(box_room(spacing=0.05)))
    save_voxel_map(snaps / "001.npz", build_voxel_map(box_room(spacing=0.05, scene_id="other")))
    result = CliRunner().invoke(cli, ["live", "--snapshots", str(snaps), "--near", "1,1"])
    assert result.exit_code == 1, result.output
    assert "001.npz: scene 'other', but the replay is of 'room'" in result.output
