"""A stage never skips artifacts that another stage has rewritten since, and presentation-only
parameters (a progress bar) never force a redo."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner
from helpers.morphia_scene import write_morphia_scene

from projscore.cli import cli
from projscore.pipeline.manifest import params_hash


def _run(*args: str):
    res = CliRunner().invoke(cli, list(args))
    assert res.exit_code == 0, res.output
    return res


def test_walls_redone_after_score_rewrote_them_with_another_config(tmp_path: Path) -> None:
    homes = tmp_path / "homes"
    write_morphia_scene(homes, "room")
    run = tmp_path / "run"
    _run("build-maps", "--dataset", "morphia", "--root", str(homes), "--out", str(run))
    _run("walls", "--run", str(run), "--config", str(Path(__file__).parents[1] / "configs" / "default.yaml"))
    walls_json = run / "morphia" / "room" / "walls.json"
    assert json.loads(walls_json.read_text())["alpha_m"] == 0.3
    other = tmp_path / "other.yaml"
    other.write_text("walls:\n  alpha_m: 0.15\nscore:\n  step_m: 0.5\n  angles: 4\n")
    _run("score", "--run", str(run), "--config", str(other))
    assert json.loads(walls_json.read_text())["alpha_m"] == 0.15  # score made the walls it needed
    res = _run(
        "walls", "--run", str(run), "--config", str(Path(__file__).parents[1] / "configs" / "default.yaml")
    )
    assert "1 done" in res.output and "skipped" in res.output and "1 skipped" not in res.output
    assert json.loads(walls_json.read_text())["alpha_m"] == 0.3
    # ... and the scores made from the 0.15 m walls are now stale too.
    res = _run("score", "--run", str(run), "--config", str(other))
    assert "1 done" in res.output


def test_presentation_params_do_not_change_the_resume_hash() -> None:
    assert params_hash([("root", "/x"), ("_progress", True)]) == params_hash(
        [("root", "/x"), ("_progress", False)]
    )
    assert params_hash([("root", "/x")]) != params_hash([("root", "/y")])
