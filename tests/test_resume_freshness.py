"""A stage never skips artifacts that another stage has rewritten since, and presentation-only
parameters (a progress bar) never force a redo."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from click.testing import CliRunner
from helpers.morphia_scene import write_morphia_scene

from projscore.cli import cli
from projscore.config import HASH_VERSION, Config, WallsConfig, config_hash, provenance_hash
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


# ------------------------------------------------------------------ the hash covers every key, versioned


def _walls_run(tmp_path: Path) -> tuple[Path, list]:
    from projscore.pipeline.stages import find_scene_tasks

    homes = tmp_path / "homes"
    write_morphia_scene(homes, "room")
    run = tmp_path / "run"
    _run("build-maps", "--dataset", "morphia", "--root", str(homes), "--out", str(run))
    return run, find_scene_tasks(run)


def _walls(run: Path, tasks: list, config):
    from projscore.pipeline.engine import run_stage
    from projscore.pipeline.stage import get_stage

    return run_stage(get_stage("walls"), tasks, config, run_dir=run, progress=False)


@dataclasses.dataclass(frozen=True)
class _WallsConfigLater(WallsConfig):
    """WallsConfig as it would be after a release that turned the thin-set refit off by default."""

    thin_refit: bool = dataclasses.field(
        default=False, metadata=WallsConfig.__dataclass_fields__["thin_refit"].metadata
    )


def test_a_changed_default_makes_artifacts_stale(tmp_path: Path) -> None:
    before, after = Config(), dataclasses.replace(Config(), walls=_WallsConfigLater())
    # The tag inside the artifacts keeps its first form, which cannot see the new default ...
    assert provenance_hash(before.walls) == provenance_hash(after.walls)
    # ... the manifest's hash does.
    assert config_hash(before.walls) != config_hash(after.walls)
    run, tasks = _walls_run(tmp_path)
    assert list(_walls(run, tasks, before).done) == ["morphia/room"]
    again = _walls(run, tasks, after)
    assert list(again.done) == ["morphia/room"] and not again.skipped
    assert again.stale == {"morphia/room": "made with other walls, seed settings than the current config"}
    assert "1 redone: made with other walls, seed settings" in again.summary()


def test_an_entry_of_the_old_hash_version_is_stale_with_its_reason(tmp_path: Path) -> None:
    cfg = Config()
    run, tasks = _walls_run(tmp_path)
    _walls(run, tasks, cfg)
    assert list(_walls(run, tasks, cfg).skipped) == ["morphia/room"]  # unchanged config: fresh
    walls_json = (run / "morphia" / "room" / "walls.json").read_bytes()
    # The entry as a version-1 manifest holds it: no hash_version, the old hash form.
    path = run / "manifest.json"
    doc = json.loads(path.read_text())
    entry = doc["scenes"]["morphia/room"]["walls"]
    assert entry["hash_version"] == HASH_VERSION == 2
    del entry["hash_version"]
    entry["config_hash"] = provenance_hash(
        {"stage": "walls", "sections": {"walls": cfg.walls, "seed": cfg.seed}}
    )
    path.write_text(json.dumps(doc))
    status = _run("status", "--run", str(run))
    assert (
        "1 finished entries recorded under config hash version 1 (now 2, which hashes every key)"
        in status.output
    )
    report = _walls(run, tasks, cfg)
    assert list(report.done) == ["morphia/room"]
    assert report.stale == {
        "morphia/room": "recorded under config hash version 1 (now 2, which hashes every key)"
    }
    assert "1 redone: recorded under config hash version 1" in report.summary()
    # Redone under the new version: the same bytes, now fresh, and status has nothing to say.
    assert (run / "morphia" / "room" / "walls.json").read_bytes() == walls_json
    assert list(_walls(run, tasks, cfg).skipped) == ["morphia/room"]
    assert "hash version" not in _run("status", "--run", str(run)).output
