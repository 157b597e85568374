"""build-maps through the CLI: real scans, a batch mixing good and corrupt scenes, no-floor scenes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from helpers.morphia_scene import write_morphia_scene

from projscore.cli import cli
from projscore.io.maps import load_voxel_map


def test_batch_goes_on_past_bad_scenes(tmp_path: Path) -> None:
    root = tmp_path / "homes"
    write_morphia_scene(root, "good")
    write_morphia_scene(root, "nofloor", floor=False)
    write_morphia_scene(root, "truncated")
    ply = root / "truncated" / "truncated.ply"
    ply.write_bytes(ply.read_bytes()[:-500])
    run = tmp_path / "run"
    result = CliRunner().invoke(
        cli, ["build-maps", "--dataset", "morphia", "--root", str(root), "--out", str(run)]
    )
    assert result.exit_code == 1, result.output
    assert "morphia/nofloor" in result.output and "no floor" in result.output
    assert "truncated.ply" in result.output
    assert "Traceback" not in result.output
    vmap = load_voxel_map(run / "morphia" / "good" / "map.npz")
    assert vmap.floor_z == pytest.approx(0.0, abs=1e-6)
    summary = json.loads((run / "morphia" / "good" / "summary.json").read_text())
    assert summary["profile"] == "morphia" and summary["classes"]["wall"] > 0
    assert not (run / "morphia" / "truncated" / "map.npz").exists()
    assert (run / "config.yaml").read_text().startswith("# config hash: ")


def test_unknown_scene_and_root_are_one_line_errors(tmp_path: Path) -> None:
    root = tmp_path / "homes"
    write_morphia_scene(root, "good")
    runner = CliRunner()
    res = runner.invoke(
        cli,
        [
            "build-maps",
            "--dataset",
            "morphia",
            "--root",
            str(root),
            "--out",
            str(tmp_path / "r"),
            "--scenes",
            "nope",
        ],
    )
    assert res.exit_code == 1 and "no scene(s) nope" in res.output
    res = runner.invoke(
        cli,
        [
            "build-maps",
            "--dataset",
            "morphia",
            "--root",
            str(tmp_path / "missing"),
            "--out",
            str(tmp_path / "r"),
        ],
    )
    assert res.exit_code == 1 and "missing" in res.output and len(res.output.strip().splitlines()) == 1


def test_real_scannet_exports_build(realdata_scannet: Path, tmp_path: Path) -> None:
    run = tmp_path / "run"
    res = CliRunner().invoke(
        cli, ["build-maps", "--dataset", "scannet-export", "--root", str(realdata_scannet), "--out", str(run)]
    )
    assert res.exit_code == 0, res.output
    for scene in ("scene0000_00", "scene0001_00", "scene0002_00", "scene0003_00"):
        summary = json.loads((run / "scannet-export" / scene / "summary.json").read_text())
        assert summary["cells"] > 3000 and summary["classes"]["wall"] > 500
