"""Batches that mix good scenes with corrupt ones, through the CLI: the good ones finish, the bad ones
get a one-line reason in the manifest, nothing ends in a traceback."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from helpers.hypersim_room import known_room, trajectories
from helpers.morphia_scene import write_morphia_scene
from rooms import box_room

from projscore.cli import cli
from projscore.synth.hypersim_writer import write_hypersim_scene


def _invoke(*args: str):
    result = CliRunner().invoke(cli, list(args))
    assert "Traceback" not in result.output, result.output
    assert not isinstance(result.exception, Exception) or isinstance(result.exception, SystemExit), (
        result.output
    )
    return result


def _manifest(run: Path) -> dict:
    return json.loads((run / "manifest.json").read_text())["scenes"]


def _votenet_scene(root: Path, name: str, sem_dtype=np.uint32) -> None:
    pts = box_room(size=(3.0, 2.5, 2.4), spacing=0.05)
    vert = np.concatenate([pts.xyz, np.full((len(pts), 3), 128, np.float32)], 1).astype(np.float32)
    np.save(root / f"{name}_vert.npy", vert)
    np.save(root / f"{name}_sem_label.npy", pts.semantic.astype(sem_dtype))  # integral floats are accepted
    np.save(root / f"{name}_ins_label.npy", pts.instance.astype(np.uint32))


@pytest.fixture(scope="module")
def bad_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("bad")
    run = base / "run"
    # morphia: good, truncated PLY, zero-byte PLY, no walls, and a folder with unexpected extra files.
    homes = base / "homes"
    for name in ("good", "truncated", "empty", "nowalls", "extras"):
        write_morphia_scene(homes, name)
    ply = homes / "truncated" / "truncated.ply"
    ply.write_bytes(ply.read_bytes()[: len(ply.read_bytes()) // 2])
    (homes / "empty" / "empty.ply").write_bytes(b"")
    (homes / "nowalls" / "label_map.tsv").write_text(
        "id\tname\tnyu40\n1\totherprop\t\n2\tfloor\t\n22\tceiling\t\n"
    )
    (homes / "extras" / "notes.txt").write_text("scanned on a Tuesday\n")
    (homes / "extras" / ".DS_Store").write_bytes(b"\x00\x01junk")
    (homes / "extras" / "thumbs").mkdir()
    # votenet export: good, and a semantic label file of the wrong dtype.
    export = base / "export"
    export.mkdir()
    _votenet_scene(export, "scene0100_00")
    _votenet_scene(export, "scene0101_00", sem_dtype="<U4")  # labels stored as text: the wrong dtype
    # hypersim: good, a frame file missing its dataset, all-NaN depth.
    hyper = base / "hypersim"
    mesh, sem, inst = known_room()
    pos, yaws = trajectories()
    for name in ("ai_001_001", "ai_001_002", "ai_001_003"):
        write_hypersim_scene(
            hyper / name, mesh, sem, inst, pos, yaws, 64, 48, meters_per_asset_unit=0.5, seed=1
        )
    for frame in (hyper / "ai_001_002" / "images").glob("*/frame.*.semantic.hdf5"):
        with h5py.File(frame, "w") as fh:
            fh.create_dataset("not_dataset", data=np.zeros((48, 64), np.int16))
    for depth in (hyper / "ai_001_003" / "images").glob("*/frame.*.depth_meters.hdf5"):
        with h5py.File(depth, "w") as fh:
            fh.create_dataset("dataset", data=np.full((48, 64), np.nan, np.float32))

    results = {
        "morphia": _invoke("build-maps", "--dataset", "morphia", "--root", str(homes), "--out", str(run)),
        "export": _invoke(
            "build-maps", "--dataset", "scannet-export", "--root", str(export), "--out", str(run)
        ),
        "hypersim": _invoke("build-maps", "--dataset", "hypersim", "--root", str(hyper), "--out", str(run)),
        "score": _invoke("score", "--run", str(run), "--step", "0.5", "--angles", "8"),
    }
    (run / "results.json").write_text(json.dumps({k: [r.exit_code, r.output] for k, r in results.items()}))
    return run


def test_build_maps_isolates_every_bad_scene(bad_run: Path) -> None:
    results = json.loads((bad_run / "results.json").read_text())
    for stage in ("morphia", "export", "hypersim"):
        assert results[stage][0] == 1, results[stage][1]  # some scene failed: non-zero exit
    scenes = _manifest(bad_run)
    expect_failed = {
        "morphia/truncated": "truncated.ply",
        "morphia/empty": "empty.ply",
        "scannet-export/scene0101_00": "scene0101_00_sem_label.npy",
        "hypersim/ai_001_002": "dataset",
        "hypersim/ai_001_003": "no valid depth",
    }
    for key, words in expect_failed.items():
        entry = scenes[key]["build-maps"]
        assert entry["status"] == "failed", key
        assert words in entry["error"] and "\n" not in entry["error"], entry["error"]
    for key in (
        "morphia/good",
        "morphia/nowalls",
        "morphia/extras",
        "scannet-export/scene0100_00",
        "hypersim/ai_001_001",
    ):
        assert scenes[key]["build-maps"]["status"] == "done", key
        assert (bad_run / key / "map.npz").is_file()
    for key in expect_failed:
        assert not (bad_run / key / "map.npz").exists()
    assert not list(bad_run.rglob("*.tmp-*"))


def test_scene_without_walls_scores_zero_with_a_message(bad_run: Path) -> None:
    results = json.loads((bad_run / "results.json").read_text())
    assert results["score"][0] == 0, results["score"][1]
    scores = np.load(bad_run / "morphia" / "nowalls" / "scores.npz")["score"]
    assert scores.size and not scores.any()
    timing = json.loads((bad_run / "morphia" / "nowalls" / "timing.json").read_text())
    assert "wall" in timing["message"]
    good = np.load(bad_run / "morphia" / "good" / "scores.npz")["score"]
    assert good.max() > 0.5  # a 3 x 2.5 x 2.4 m room has room for a real image
