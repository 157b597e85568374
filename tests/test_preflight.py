"""Settings checked before the work: score grid estimates, steps larger than the map, stored settings, ports."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from projscore.cli._common import stored_settings_note
from projscore.config import Config, dump_config, load_config
from projscore.errors import ConfigError, ProjscoreError
from projscore.io.scene_folder import SceneFolder
from projscore.pipeline.preflight import (
    BYTES_PER_POSE,
    SCORE_GRID_BUDGET_BYTES,
    check_score_grids,
    estimate_grid,
)
from projscore.pipeline.stage import SceneTask


def _home(tmp_path: Path, width_m: float, depth_m: float) -> SceneTask:
    folder = SceneFolder(tmp_path / "run", "test", "home")
    folder.dir.mkdir(parents=True)
    folder.save_summary(
        {"extent_min_m": [-1.0, 2.0, 0.0], "extent_max_m": [-1.0 + width_m, 2.0 + depth_m, 2.5]}
    )
    return SceneTask("test", "home", folder.dir)


def test_estimate_counts_the_grid_points_over_the_map(tmp_path: Path) -> None:
    task = _home(tmp_path, 8.0, 7.25)  # 58 m^2
    e = estimate_grid(task, 0.25, 36)
    assert (e.positions, e.yaws) == ((32 + 1) * (29 + 1), 36)
    assert e.bytes == e.positions * 36 * BYTES_PER_POSE


def test_a_58_m2_home_at_1_cm_is_refused_unless_confirmed(tmp_path: Path) -> None:
    task = _home(tmp_path, 8.0, 7.25)
    positions = 801 * 726
    assert positions * 36 * BYTES_PER_POSE > SCORE_GRID_BUDGET_BYTES
    with pytest.raises(
        ConfigError, match=r"test/home: score step 0.01 m makes 581,526 positions x 36 yaws, about 3\.5 GiB"
    ):
        check_score_grids([task], 0.01, 36, confirmed=False)
    check_score_grids([task], 0.01, 36, confirmed=True)
    check_score_grids([task], 0.2, 36, confirmed=False)


def test_a_step_larger_than_the_map_is_refused_even_when_confirmed(tmp_path: Path) -> None:
    task = _home(tmp_path, 4.0, 3.0)
    with pytest.raises(ConfigError, match=r"score step 5 m is larger than the map \(4.00 x 3.00 m\)"):
        check_score_grids([task], 5.0, 36, confirmed=True)
    check_score_grids([task], 3.5, 36, confirmed=False)


def test_a_scene_without_a_readable_summary_is_left_to_the_stage(tmp_path: Path) -> None:
    folder = SceneFolder(tmp_path / "run", "test", "bad")
    folder.dir.mkdir(parents=True)
    (folder.dir / "summary.json").write_text("{")
    assert estimate_grid(SceneTask("test", "bad", folder.dir), 0.01, 36) is None


def test_stored_settings_note_names_what_differs_from_the_defaults(tmp_path: Path) -> None:
    path = tmp_path / "config.yaml"
    path.write_text(dump_config(Config()))
    assert stored_settings_note(path, {}) is None
    path.write_text("score:\n  step_m: 0.01\n  angles: 8\n")
    assert stored_settings_note(path, {}) == (
        f"using the settings stored in {path}: score.step_m=0.01 (default 0.2), score.angles=8 (default 36)"
    )
    # A flag given on the command line wins, so it is not reported as reused.
    assert "step_m" not in stored_settings_note(path, {"score.step_m": 0.3, "score.angles": None})
    assert load_config(path).score.step_m == 0.01


def test_view_refuses_a_taken_port_instead_of_moving_on() -> None:
    from projscore.viewer.app import start_server

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ProjscoreError, match=f"cannot serve on 127.0.0.1:{port}: the port is taken"):
            start_server("127.0.0.1", port)
