"""Report smoke test on a tiny hand-built run folder written per docs/artifacts.md."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner
from helpers.report_run import ROOM_X, ROOM_Y, make_tiny_run, write_scene

from projscore.cli import cli
from projscore.config import Config, StudyConfig
from projscore.environment import collect_environment
from projscore.io.environment import read_environment
from projscore.report.environment import environment_markdown
from projscore.report.render import write_report
from projscore.studies.loader import load_run
from projscore.studies.run_studies import compute_studies
from projscore.studies.timing import ms_per_pose


@pytest.fixture
def tiny_run(tmp_path: Path) -> Path:
    return make_tiny_run(tmp_path)


def test_loader_reads_the_contract(tiny_run: Path):
    run = load_run(tiny_run)
    assert [s.key for s in run.scenes] == [
        "synth-morphia/home_a",
        "synth-morphia/home_b",
        "synth-scannet/scene_a",
    ]
    assert run.config.study == StudyConfig(samples_per_radius=20, radius_max_m=2.0) and run.config.seed == 3
    sc = run.scenes[0]
    assert sc.scores.score.shape == (11, 16, 4) and sc.ground_truth.walls[0].mask.shape == (250, 300)
    assert ms_per_pose(sc.timing) == 4.0 and ms_per_pose({"seconds": 2.0, "poses": 1000}) == 2.0
    assert sc.wall_lines.shape == (1, 2, 2)


def test_report_end_to_end(tiny_run: Path, tmp_path: Path):
    out = tmp_path / "results" / "tiny"
    result = CliRunner().invoke(cli, ["report", "--run", str(tiny_run), "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("fig3a_success", "fig3b_distance", "pr", "gallery"):
        assert (out / f"{name}.png").stat().st_size > 1000 and (out / f"{name}.pdf").stat().st_size > 1000
    succ = pd.read_csv(out / "fig3a_success.csv")
    assert len(succ) == 2 * 2 * 10  # datasets x metrics x radii 0.2..2.0
    # Every grid point inside the reachable square scores; from any start cell the nearest is <= 0.15 m away.
    assert (succ[succ.dataset == "synth-morphia"].success_pct == 100.0).all()
    assert (succ[succ.dataset == "synth-scannet"].success_pct == 0.0).all()  # 0.5 m diagonals only
    assert (succ.n == 20).all()
    dist = pd.read_csv(out / "fig3b_distance.csv")
    # The score grows with x, so at r = 2 m the selected pose is at x = 2.6 m unless farther than 2 m.
    assert (dist.mean_distance_m <= 2.0 + 1e-9).all() and (dist.n_found == 20).all()
    pr = pd.read_csv(out / "pr_datasets.csv").set_index("dataset")
    # One merged surface per scene, on free wall left of the door (TP); the right region is missed (FN).
    assert list(pr.loc["synth-morphia", ["tp", "fp", "fn"]]) == [2, 0, 2]
    assert pr.loc["synth-morphia", "precision_pct"] == 100.0 and pr.loc["synth-morphia", "recall_pct"] == 50.0
    timing = pd.read_csv(out / "timing.csv").set_index("dataset")
    assert timing.loc["synth-scannet", "s_per_pose"] == pytest.approx(0.010)
    text = (out / "report.md").read_text()
    for needle in ("79.2", "73.6", "76.3", "0.015", "just below 90 %", "1.3 m", "4.2 m", "fig3a_success.png"):
        assert needle in text
    assert "0123456789abcdef" in text
    # The environment that made it: environment.json and the report's last section.
    assert read_environment(out) == collect_environment()
    assert text.endswith("\n".join(environment_markdown(collect_environment())) + "\n")

    # Same artifacts + config -> same bytes.
    out2 = tmp_path / "again"
    assert CliRunner().invoke(cli, ["report", "--run", str(tiny_run), "--out", str(out2)]).exit_code == 0
    for p in sorted(out.iterdir()):
        assert p.read_bytes() == (out2 / p.name).read_bytes(), p.name


def test_report_errors_are_one_line(tmp_path: Path):
    result = CliRunner().invoke(
        cli, ["report", "--run", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]
    )
    assert (
        result.exit_code == 1 and "run folder not found" in result.output and "Traceback" not in result.output
    )
    bad = tmp_path / "bad"
    write_scene(bad / "d" / "s", "morphia", 1.0, gt=False)
    (bad / "d" / "s" / "surfaces.parquet").write_bytes(b"not parquet")
    result = CliRunner().invoke(cli, ["report", "--run", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 1 and "no scene" in result.output


def test_config_defaults_match_the_paper():
    st = Config().study
    assert st.samples_per_radius == 100 and st.radius_max_m == 10.0
    assert json.dumps(st.success_diagonal_m)[:5] == "0.767"


def test_studies_are_data_and_the_report_renders_them_without_the_run(tiny_run: Path, tmp_path: Path):
    res = compute_studies(load_run(tiny_run))
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.pr = []  # type: ignore[misc]
    assert res.config_label == "config hash: 0123456789abcdef"
    assert res.profiles == {"synth-morphia": "morphia", "synth-scannet": "scannet"}
    pr = res.pr_datasets.set_index("dataset")
    assert list(pr.loc["synth-morphia", ["tp", "fp", "fn"]]) == [2, 0, 2]
    assert list(res.pr_surfaces.columns[:2]) == ["dataset", "scene_id"]
    assert sorted(set(zip(res.pr_surfaces.dataset, res.pr_surfaces.scene_id))) == [
        ("synth-morphia", "home_a"),
        ("synth-morphia", "home_b"),
        ("synth-scannet", "scene_a"),
    ]
    # Rendering reads nothing of the run: the results are enough.
    shutil.rmtree(tiny_run)
    out = tmp_path / "rendered"
    paths = write_report(res, out)
    assert paths[-1] == out / "report.md" and len(set(paths)) == len(paths)
    assert sorted(p.name for p in paths) == sorted(p.name for p in out.iterdir())
    assert {p.suffix for p in paths} == {".csv", ".png", ".pdf", ".md"} and len(paths) == 17
    again = write_report(res, tmp_path / "again")
    for p, q in zip(paths, again):
        assert p.read_bytes() == q.read_bytes(), p.name


def test_report_points_gives_real_scans_precision_recall(tiny_run: Path, tmp_path: Path, monkeypatch):
    """``--points DATASET=ROOT``: the scene's ground truth comes from the adapter's labelled points."""
    from rooms import Box, box_room

    import projscore.studies.dataset_points as dataset_points
    from projscore.studies.surfaces_pr import evaluate_surfaces
    from projscore.studies.truth_walls import real_scan_truth

    write_scene(tiny_run / "real" / "room", "scannet", 1.0, gt=False)
    # A picture hangs in front of every rectangle (u 0.5-1.37 m, z 1.0-1.49 m on the wall y = 0).
    scan = box_room(size=(ROOM_X, ROOM_Y, 2.5), objects=[Box((0.4, 0.0, 0.9, 1.5, 0.05, 1.6), 11, 9)])
    loads = []

    class Adapter:
        def load(self, root, scene_id, cfg):
            loads.append((root, scene_id))
            return scan

    monkeypatch.setattr(dataset_points, "get_adapter", lambda name: Adapter())
    out = tmp_path / "out"
    res = CliRunner().invoke(
        cli, ["report", "--run", str(tiny_run), "--out", str(out), "--points", f"real={tmp_path}"]
    )
    assert res.exit_code == 0, res.output
    assert loads == [(tmp_path, "room")]  # only the scene without synthetic ground truth
    row = pd.read_csv(out / "pr_datasets.csv").set_index("dataset").loc["real"]
    assert (row.tp, row.fp) == (0, 1)  # the one merged surface is covered by the picture
    run = load_run(tiny_run)
    (scene,) = [sc for sc in run.scenes if sc.key == "real/room"]
    want = evaluate_surfaces(scene.surfaces, real_scan_truth(scan), run.config.study)
    assert (row.tp, row.fp, row.fn) == (want.tp, want.fp, want.fn)
    bad = CliRunner().invoke(cli, ["report", "--run", str(tiny_run), "--out", str(out), "--points", "real"])
    assert bad.exit_code == 2 and "DATASET=ROOT" in bad.output


def test_report_shows_how_each_method_finds_the_walls(tmp_path: Path):
    from helpers.viewer_scene import write_scored_room

    folder = write_scored_room(tmp_path / "run")
    res = compute_studies(load_run(folder.run_dir))
    paths = write_report(res, tmp_path / "out")
    table = pd.read_csv(tmp_path / "out" / "wall_finding.csv")
    # A clean box room: Algorithm 1 finds each of its four walls whole, one segment each.
    row = table.set_index(["dataset", "method"]).loc[("test", "paper")]
    assert row["source"] == "run" and row["scenes"] == 1 and row["instances"] == 4
    assert row["instances_covered_share"] == 1.0 and row["one_segment_recall"] == 1.0
    assert row["segments_per_instance"] == 1.0 and row["union_coverage"] > 0.9
    scenes = pd.read_csv(tmp_path / "out" / "wall_finding_scenes.csv")
    assert list(scenes["scene_id"]) == ["room"]
    text = paths[-1].read_text()
    assert "## Wall finding" in text and "| test | paper | 1 | 4 |" in text


def test_a_broken_scene_stops_the_report_unless_told_to_skip_it(tiny_run: Path, tmp_path: Path):
    scores = tiny_run / "synth-morphia" / "home_b" / "scores.npz"
    scores.write_bytes(scores.read_bytes()[:200])
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["report", "--run", str(tiny_run), "--out", str(out)])
    assert result.exit_code == 1 and not out.exists()
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "1 scene(s) of" in lines[0] and "first synth-morphia/home_b:" in lines[0]
    assert "--skip-broken reports the others" in lines[0]
    result = CliRunner().invoke(cli, ["report", "--run", str(tiny_run), "--out", str(out), "--skip-broken"])
    assert result.exit_code == 0, result.output
    assert "report: skipping synth-morphia/home_b: " in result.stderr
    assert "synth-morphia/home_b" in (out / "report.md").read_text()
