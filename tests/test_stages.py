"""Stages as declarations: one freshness rule, needed stages run as their own steps, the run-folder lock,
the empty-root message and per-trajectory Hypersim scenes in the run layout."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner
from helpers.hypersim_room import render
from helpers.morphia_scene import write_morphia_scene

from projscore.cli import cli
from projscore.config import load_config
from projscore.errors import ConfigError
from projscore.io.scene_folder import SceneFolder, folder_name, scene_id_of
from projscore.pipeline.graph import stage_order
from projscore.pipeline.stage import STAGES, Stage, get_stage, stage_config_hash
from projscore.pipeline.stages import find_scene_tasks

SMALL_SCORE = ("--step", "0.5", "--angles", "4")


def _invoke(*args: str, code: int = 0):
    res = CliRunner().invoke(cli, list(args))
    assert res.exit_code == code, res.output
    return res


def _manifest(run: Path) -> dict:
    return json.loads((run / "manifest.json").read_text())["scenes"]


@pytest.fixture
def mapped(tmp_path: Path) -> Path:
    """A run folder with one box-room scene mapped, nothing else."""
    write_morphia_scene(tmp_path / "homes", "room")
    run = tmp_path / "run"
    _invoke("build-maps", "--dataset", "morphia", "--root", str(tmp_path / "homes"), "--out", str(run))
    return run


def test_score_runs_walls_and_reach_as_their_own_recorded_steps(mapped: Path) -> None:
    res = _invoke("score", "--run", str(mapped), *SMALL_SCORE)
    lines = [line for line in res.output.splitlines() if ": 1 done" in line]
    assert [line.split(":")[0] for line in lines] == ["walls", "reach", "score"]
    entries = _manifest(mapped)["morphia/room"]
    assert {name: e["status"] for name, e in entries.items()} == {
        "build-maps": "done",
        "walls": "done",
        "reach": "done",
        "score": "done",
    }
    assert entries["walls"]["outputs"] == ["walls.json", "walls.npz"]
    assert entries["reach"]["outputs"] == ["reach.npz", "occupancy.pgm", "occupancy.yaml", "walls.png"]
    # Each stage records the hash of its own sections: walls' is not score's.
    cfg = load_config(overrides={"score.step_m": 0.5, "score.angles": 4})
    assert entries["walls"]["config_hash"] == stage_config_hash(get_stage("walls"), cfg)
    assert entries["score"]["config_hash"] == stage_config_hash(get_stage("score"), cfg)
    assert entries["walls"]["config_hash"] != entries["score"]["config_hash"]


def test_score_step_then_walls_skips_the_walls(mapped: Path) -> None:
    _invoke("score", "--run", str(mapped), "--step", "0.1", "--angles", "4")
    walls_json = mapped / "morphia" / "room" / "walls.json"
    made = walls_json.stat().st_mtime_ns
    res = _invoke("walls", "--run", str(mapped))
    assert "walls: 0 done, 0 failed, 1 skipped" in res.output
    assert walls_json.stat().st_mtime_ns == made
    assert _manifest(mapped)["morphia/room"]["walls"]["status"] == "skipped"
    # Another score setting leaves the walls and reach alone and redoes only the scores.
    res = _invoke("score", "--run", str(mapped), *SMALL_SCORE)
    assert "walls: 0 done, 0 failed, 1 skipped" in res.output
    assert "reach: 0 done, 0 failed, 1 skipped" in res.output
    assert "score: 1 done" in res.output
    # A walls setting redoes the walls, then the reach stage (its figure shows them) and the scores.
    res = _invoke("walls", "--run", str(mapped), "--alpha", "0.2")
    assert "walls: 1 done" in res.output and json.loads(walls_json.read_text())["alpha_m"] == 0.2
    res = _invoke("score", "--run", str(mapped), *SMALL_SCORE)
    assert "walls: 0 done, 0 failed, 1 skipped" in res.output  # the run's config.yaml now has alpha 0.2
    assert "reach: 1 done" in res.output and "score: 1 done" in res.output


def test_a_scene_whose_walls_fail_scores_zero_and_reach_does_not_run(tmp_path: Path) -> None:
    homes = tmp_path / "homes"
    write_morphia_scene(homes, "bare")
    (homes / "bare" / "label_map.tsv").write_text(
        "id\tname\tnyu40\n1\totherprop\t\n2\tfloor\t\n22\tceiling\t\n"
    )
    run = tmp_path / "run"
    _invoke("build-maps", "--dataset", "morphia", "--root", str(homes), "--out", str(run))
    res = _invoke("score", "--run", str(run), *SMALL_SCORE)  # the scene has a result: exit 0
    entries = _manifest(run)["morphia/bare"]
    walls_error = entries["walls"]["error"]
    assert entries["walls"]["status"] == "failed" and "no cells labelled as a wall" in walls_error
    assert entries["walls"]["error_type"] == "SceneError"
    assert (
        entries["reach"]["status"] == "failed"
        and entries["reach"]["error"] == f"not run: walls failed ({walls_error})"
    )
    assert entries["score"]["status"] == "done"
    timing = json.loads((run / "morphia" / "bare" / "timing.json").read_text())
    assert timing["message"] == f"walls/reach could not be built ({walls_error}): every score is 0"
    assert not (run / "morphia" / "bare" / "reach.npz").exists()
    assert not (run / "morphia" / "bare" / "walls.png").exists()
    assert "score: 1 done" in res.output


def test_empty_root_names_the_layout_and_the_folder_to_use(tmp_path: Path) -> None:
    out = tmp_path / "synthetic"
    write_morphia_scene(out / "morphia", "apartment_01")
    (out / "scannet").mkdir()
    res = _invoke(
        "build-maps", "--dataset", "morphia", "--root", str(out), "--out", str(tmp_path / "run"), code=1
    )
    lines = res.output.strip().splitlines()
    assert len(lines) == 1, res.output
    assert str(out.resolve()) in lines[0] and "no morphia scenes here" in lines[0]
    assert "<scene>/<scene>.ply" in lines[0]
    assert lines[0].endswith(f"did you mean --root {(out / 'morphia').resolve()}")
    # Nothing anywhere below: the layout, and no guess.
    res = _invoke(
        "build-maps",
        "--dataset",
        "scannet",
        "--root",
        str(out / "scannet"),
        "--out",
        str(tmp_path / "r"),
        code=1,
    )
    assert "no scannet scenes here" in res.output and "did you mean" not in res.output
    assert not (tmp_path / "r").exists()


def test_second_process_on_a_run_folder_is_refused_naming_the_first(mapped: Path) -> None:
    code = (
        "import sys, time\n"
        "from projscore.pipeline.lock import run_lock\n"
        "with run_lock(sys.argv[1]):\n"
        "    print('locked', flush=True)\n"
        "    time.sleep(60)\n"
    )
    holder = subprocess.Popen([sys.executable, "-c", code, str(mapped)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        t0 = time.monotonic()
        res = _invoke("walls", "--run", str(mapped), code=1)
        assert time.monotonic() - t0 < 10  # refused at once, not after waiting
        lines = res.output.strip().splitlines()
        assert len(lines) == 1 and f"another projscore process (pid {holder.pid})" in lines[0], res.output
        assert str(mapped) in lines[0]
        assert "walls" not in _manifest(mapped)["morphia/room"]  # the second process did nothing
    finally:
        holder.kill()
        holder.wait()
    # The kernel dropped the lock with the process: the next command runs.
    assert "walls: 1 done" in _invoke("walls", "--run", str(mapped)).output


def test_per_trajectory_hypersim_scenes_have_their_own_run_folders(tmp_path: Path) -> None:
    root = render(tmp_path / "hypersim", 0.0254).parent
    run = tmp_path / "run"
    res = _invoke(
        "build-maps", "--dataset", "hypersim", "--per-trajectory", "--root", str(root), "--out", str(run)
    )
    assert "build-maps: 2 done" in res.output
    assert sorted(p.name for p in (run / "hypersim").iterdir()) == [
        "ai_001_001%2Fcam_00",
        "ai_001_001%2Fcam_01",
    ]
    keys = [t.key for t in find_scene_tasks(run)]
    assert keys == ["hypersim/ai_001_001/cam_00", "hypersim/ai_001_001/cam_01"]
    assert sorted(_manifest(run)) == keys  # one key per scene across the stages
    res = _invoke("walls", "--run", str(run), "--scenes", "ai_001_001/cam_01")
    assert "walls: 1 done" in res.output
    assert SceneFolder(run, "hypersim", "ai_001_001/cam_01").has("walls", "walls_cells")
    assert not SceneFolder(run, "hypersim", "ai_001_001/cam_00").has("walls")
    usage = CliRunner().invoke(
        cli,
        ["build-maps", "--dataset", "morphia", "--per-trajectory", "--root", str(root), "--out", str(run)],
    )
    assert usage.exit_code == 2 and "--per-trajectory applies to --dataset hypersim only" in usage.output


def test_scene_folder_names_map_back_exactly() -> None:
    for scene_id in ("scene0000_00", "ai_001_001/cam_00", "a%2Fb", "%", "50%/x"):
        assert "/" not in folder_name(scene_id)
        assert scene_id_of(folder_name(scene_id)) == scene_id
    assert folder_name("ai_001_001/cam_00") == "ai_001_001%2Fcam_00"
    assert folder_name("scene0000_00") == "scene0000_00"


def test_stage_order_and_registry() -> None:
    assert [s.name for s in stage_order(["score"])] == ["walls", "reach", "score"]
    assert [s.name for s in stage_order(["reach", "walls"])] == ["walls", "reach"]
    assert set(STAGES) == {"synth", "build-maps", "walls", "reach", "score"}
    for name in STAGES:
        stage = get_stage(name)
        assert stage.name == name
        assert all(hasattr(load_config(), section) for section in stage.config_sections)
    with pytest.raises(ConfigError, match="unknown stage 'scroe'"):
        get_stage("scroe")
    with pytest.raises(ValueError, match="come together"):
        Stage("half", lambda t, c: {}, outputs=(), chunks=lambda t, c: [])
    cyclic = Stage("self", lambda t, c: {}, outputs=(), needs=("self",))
    STAGES["self"] = "test_stages:CYCLIC"
    globals()["CYCLIC"] = cyclic
    try:
        with pytest.raises(ConfigError, match="cycle: self -> self"):
            stage_order([cyclic])
    finally:
        del STAGES["self"]


def test_config_sections_decide_the_stage_hash() -> None:
    walls = get_stage("walls")
    base = load_config()
    assert stage_config_hash(walls, base) == stage_config_hash(
        walls, load_config(overrides={"score.step_m": 0.1})
    )
    assert stage_config_hash(walls, base) != stage_config_hash(walls, load_config(overrides={"seed": 3}))
    assert stage_config_hash(walls, base) != stage_config_hash(
        walls, load_config(overrides={"walls.ransac_iterations": 10})
    )
    bad = Stage("bad", lambda t, c: {}, outputs=(), config_sections=("nope",))
    with pytest.raises(ConfigError, match="unknown config section"):
        stage_config_hash(bad, base)


def test_grid_answers_refuse_scores_of_another_score_config(mapped: Path, tmp_path: Path) -> None:
    _invoke("score", "--run", str(mapped), *SMALL_SCORE)
    query = ("query", "--run", str(mapped), "--scene", "morphia/room", "--near", "2,1.5", "--radius", "3")
    assert "score" in _invoke(*query).output
    other = tmp_path / "other.yaml"
    other.write_text("score:\n  step_m: 0.25\n")
    for args in (query, ("warp", *query[1:], "--out", str(tmp_path / "warp"))):
        res = _invoke(*args, "--config", str(other), code=1)
        assert "the score artifacts are not current (made with other" in res.output, res.output
        assert len(res.output.strip().splitlines()) == 1
    assert not (tmp_path / "warp").exists()
    # PSO scores live from walls and reach, so it still answers under the other config.
    _invoke(*query, "--search", "pso", "--config", str(other))
    # Inputs rewritten after scoring (here: the reach map) make the grid stale as well.
    reach = mapped / "morphia" / "room" / "reach.npz"
    reach.write_bytes(reach.read_bytes())  # same bytes: still current
    _invoke(*query)
    walls = mapped / "morphia" / "room" / "walls.json"
    walls.write_text(walls.read_text().replace('"inliers"', '"inliers" ', 1))
    out = _invoke(*query, code=1).output  # walls.json no longer has the digest the walls stage recorded
    assert (
        f"{walls}: changed since it was written" in out
        and f"projscore score --run {mapped} rebuilds it" in out
    )
