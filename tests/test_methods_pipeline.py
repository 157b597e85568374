"""Scoring methods in a run: ``projscore score --method``, the method sub-folders and their freshness."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner
from helpers.morphia_scene import write_morphia_scene

from projscore.cli import cli
from projscore.errors import ConfigError
from projscore.io.scene_folder import METHOD_ARTIFACTS, SceneFolder, method_file
from projscore.pipeline.stage import get_stage

SMALL = ("--step", "0.5", "--angles", "4")
FILES = ("walls.json", "walls.npz", "scores.npz", "surfaces.parquet", "heatmap.png")


def _invoke(*args: str, code: int = 0):
    res = CliRunner().invoke(cli, list(args))
    assert res.exit_code == code, res.output
    return res


@pytest.fixture
def scored(tmp_path: Path) -> Path:
    """A run with one box-room scene scored by ``paper``."""
    write_morphia_scene(tmp_path / "homes", "room")
    run = tmp_path / "run"
    _invoke("build-maps", "--dataset", "morphia", "--root", str(tmp_path / "homes"), "--out", str(run))
    _invoke("score", "--run", str(run), *SMALL)
    return run


def _bytes(folder: Path) -> dict[str, bytes]:
    return {name: (folder / name).read_bytes() for name in FILES}


def test_method_stages_have_their_own_names_outputs_and_needs():
    stage = get_stage("score/2d-map")
    assert stage.name == "score/2d-map"
    assert stage.needs == ("walls/2d-map", "reach")
    assert "2d-map/scores.npz" in stage.outputs and "2d-map/walls.json" in stage.inputs
    assert "reach" in stage.inputs and "map2d" in stage.config_sections
    assert get_stage("walls/no-angle").outputs == ("no-angle/walls.json", "no-angle/walls.npz")
    assert get_stage("score/paper") is get_stage("score")
    with pytest.raises(ConfigError, match="unknown scoring method 'nope'"):
        get_stage("score/nope")
    with pytest.raises(ConfigError, match="does not run per scoring method"):
        get_stage("reach/2d-map")
    assert method_file("scores", "paper") == "scores.npz" and method_file("reach", "2d-map") == "reach.npz"
    assert set(METHOD_ARTIFACTS) == {
        "walls",
        "walls_cells",
        "wall_merges",
        "scores",
        "surfaces",
        "heatmap",
        "timing",
    }


def test_methods_write_side_by_side_and_leave_paper_untouched(scored: Path):
    scene = SceneFolder.at(scored / "morphia" / "room")
    paper = _bytes(scene.dir)
    for method in ("no-occlusion", "2d-map", "no-angle"):
        out = _invoke("score", "--run", str(scored), *SMALL, "--scoring", method).output
        assert f"score/{method}: 1 done" in out
        assert _bytes(scene.dir) == paper  # paper's artifacts are not rewritten
    occ = SceneFolder.at(scene.dir, "no-occlusion")
    assert occ.path("scores") == scene.dir / "no-occlusion" / "scores.npz"
    got = _bytes(occ.method_dir)
    # A score switch: the walls are the paper's byte for byte, the scores are not.
    assert got["walls.json"] == paper["walls.json"] and got["walls.npz"] == paper["walls.npz"]
    assert got["scores.npz"] != paper["scores.npz"]
    no_angle, with_angle = SceneFolder.at(scene.dir, "no-angle").load_surfaces(), scene.load_surfaces()
    assert (no_angle.score.to_numpy() >= with_angle.score.to_numpy() - 1e-12).all()  # the same poses score
    assert no_angle.score.sum() > with_angle.score.sum() * 1.001
    m2d = SceneFolder.at(scene.dir, "2d-map")
    assert m2d.load_walls().walls and _bytes(m2d.method_dir)["walls.json"] != paper["walls.json"]
    timing = json.loads(m2d.path("timing").read_text())
    assert timing["poses"] > 0 and timing["walls"] == len(m2d.load_walls().walls)
    # Each method is fresh by itself: rerunning any of them does nothing.
    for method in ("paper", "no-occlusion", "2d-map"):
        out = _invoke("score", "--run", str(scored), *SMALL, "--scoring", method).output
        name = "score" if method == "paper" else f"score/{method}"
        assert f"{name}: 0 done, 0 failed, 1 skipped" in out
    # A method's own config section decides its freshness and no other's.
    cfg = scored.parent / "lower.yaml"
    cfg.write_text("map2d:\n  nominal_height_m: 2.0\n")
    for method, runs in (("2d-map", True), ("no-occlusion", False), ("paper", False)):
        out = _invoke("score", "--run", str(scored), *SMALL, "--scoring", method, "--config", str(cfg)).output
        name = "score" if method == "paper" else f"score/{method}"
        assert (f"{name}: 1 done" in out) == runs, out
    assert _bytes(scene.dir) == paper


def test_unknown_method_is_one_line_error(scored: Path):
    res = _invoke("score", "--run", str(scored), "--scoring", "nope", code=1)
    assert "unknown scoring method 'nope'" in res.output


def _query(run: Path, *extra: str, code: int = 0):
    args = (
        "query",
        "--run",
        str(run),
        "--scene",
        "morphia/room",
        "--near",
        "1.5,1.5",
        "--radius",
        "3",
        "--json",
    )
    return CliRunner().invoke(cli, [*args, *extra]), code


def test_query_answers_with_the_methods_walls_and_scores_and_refuses_missing_ones(scored: Path):
    from projscore.io.scene_folder import SceneFolder
    from projscore.query import best_pose_grid

    res, _ = _query(scored, "--scoring", "2d-map")
    assert res.exit_code == 1 and res.output.count("\n") == 1
    assert f"run projscore score --run {scored} --scoring 2d-map first" in res.output
    _invoke("score", "--run", str(scored), *SMALL, "--scoring", "2d-map")
    for method in ("paper", "2d-map"):
        res, _ = _query(scored, "--scoring", method)
        assert res.exit_code == 0, res.output
        got = json.loads(res.output)
        folder = SceneFolder.at(scored / "morphia" / "room", method)
        from projscore.config import Config

        cfg = Config()
        want = best_pose_grid(
            folder.load_scores(), folder.load_surfaces(), (1.5, 1.5), 3.0, folder.load_reach(), None, cfg.query,
            cfg.projector,
        )  # fmt: skip
        assert got["score"] == pytest.approx(want.score, abs=0, rel=0) and got["wall_id"] == want.wall_id
    paper, _ = _query(scored, "--scoring", "paper")
    other, _ = _query(scored, "--scoring", "2d-map")
    assert json.loads(paper.output) != json.loads(other.output)  # another method's walls, another answer
    # The old spellings still work, with a one-line notice on stderr.
    old = CliRunner().invoke(cli, ["query", "--run", str(scored), "--scene", "morphia/room", "--near", "1.5,1.5",
                                   "--method", "grid", "--json"])  # fmt: skip
    assert old.exit_code == 0 and "notice: --method is now --search" in old.output
    out = _invoke("score", "--run", str(scored), *SMALL, "--method", "2d-map").output
    assert "notice: --method is now --scoring" in out and "score/2d-map: 0 done, 0 failed, 1 skipped" in out


def test_a_grid_query_imports_neither_numba_nor_open3d(scored: Path):
    """The grid search only looks up scores.npz and one surfaces row: the scorer's kernels, Open3D, pandas and
    scipy stay unloaded (PSO loads numba)."""
    import subprocess
    import sys

    def heavy(search: str) -> str:
        code = (
            "import sys\n"
            "from projscore.cli import cli\n"
            "try:\n"
            f"    cli.main(['query', '--run', {str(scored)!r}, '--scene', 'morphia/room', '--near', '1.5,1.5',"
            f" '--search', {search!r}, '--max-evals', '20'], prog_name='projscore')\n"
            "except SystemExit as e:\n"
            "    assert not e.code, e.code\n"
            "print('heavy:', sorted(m for m in ('numba', 'open3d', 'pandas', 'scipy') if m in sys.modules))\n"
        )
        return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout

    assert heavy("grid").strip().endswith("heavy: []")
    assert "'numba'" in heavy("pso")


def test_query_answers_with_whole_walls_where_the_run_scored_it_and_paper_where_not(scored: Path):
    """The default answer of query/warp/view: whole-walls where scored; paper, with one notice line, where not."""

    def answer(res) -> tuple:
        doc = json.loads(res.stdout)
        return (
            doc["scoring"],
            doc["x_m"],
            doc["y_m"],
            doc["yaw_rad"],
            doc["score"],
            doc["wall_id"],
            doc["corners_m"],
        )

    unscored, _ = _query(scored)
    assert unscored.exit_code == 0
    assert unscored.stderr.count("\n") == 1 and "notice: query uses paper: whole-walls" in unscored.stderr
    assert f"projscore score --run {scored} --scoring whole-walls" in unscored.stderr
    paper, _ = _query(scored, "--scoring", "paper")
    assert answer(unscored) == answer(paper) and answer(paper)[0] == "paper"
    _invoke("score", "--run", str(scored), *SMALL, "--scoring", "whole-walls")
    default, _ = _query(scored)
    whole, _ = _query(scored, "--scoring", "whole-walls")
    assert default.exit_code == 0 and default.stderr == ""
    assert answer(default) == answer(whole) and answer(whole)[0] == "whole-walls"
    assert answer(default)[1:] != answer(paper)[1:]  # whole walls, another answer in this room
