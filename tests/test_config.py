"""Config: defaults < file < flags, unknown keys rejected, hash stable, shipped YAMLs load."""

from __future__ import annotations

from pathlib import Path

import pytest

from projscore.config import Config, config_hash, dump_config, load_config
from projscore.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]


def test_precedence_defaults_file_flags(tmp_path: Path) -> None:
    assert load_config().score.step_m == 0.2
    f = tmp_path / "c.yaml"
    f.write_text("score:\n  step_m: 0.5\n  angles: 12\nseed: 3\n")
    from_file = load_config(f)
    assert (from_file.score.step_m, from_file.score.angles, from_file.seed) == (0.5, 12, 3)
    flags = load_config(f, {"score.step_m": 0.3, "score.angles": None})
    assert flags.score.step_m == 0.3  # flag beats file
    assert flags.score.angles == 12  # flag not given: file value stays
    assert flags.score.d_opt_m == Config().score.d_opt_m  # untouched default


def test_unknown_keys_are_named(tmp_path: Path) -> None:
    f = tmp_path / "c.yaml"
    f.write_text("score:\n  stepp_m: 0.5\n")
    with pytest.raises(ConfigError, match=r"score\.stepp_m"):
        load_config(f)
    with pytest.raises(ConfigError, match="'bogus'"):
        load_config(None, {"bogus": 1})


def test_bad_values_and_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="score.angles"):
        load_config(None, {"score.angles": 2.5})
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("- a list\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_config(bad)


def test_round_trip_and_hash(tmp_path: Path) -> None:
    cfg = load_config(None, {"walls.surface_labels": [1, 30], "seed": 7})
    f = tmp_path / "resolved.yaml"
    f.write_text(dump_config(cfg))
    again = load_config(f)
    assert again == cfg
    assert config_hash(again) == config_hash(cfg)
    assert config_hash(load_config(None, {"seed": 8})) != config_hash(cfg)
    assert cfg.walls.surface_labels == (1, 30)


@pytest.mark.parametrize("name", ["default.yaml", "paper.yaml"])
def test_shipped_configs_load(name: str) -> None:
    cfg = load_config(REPO / "configs" / name)
    assert cfg.walls.alpha_for("hypersim") == 0.1
    assert cfg.walls.alpha_for("scannet") == 0.3
    assert cfg.projector.height_m == 1.2


def test_default_yaml_matches_code() -> None:
    assert load_config(REPO / "configs" / "default.yaml") == Config()


@pytest.mark.parametrize(
    ("key", "value", "words"),
    [
        ("score.step_m", 0, "> 0"),
        ("reach.resolution_m", -0.1, "> 0"),
        ("score.angles", 0, "> 0"),
        ("query.method", "foo", "grid or pso"),
        ("reach.slice_min_m", 2.0, "slice_max_m"),
        ("ndt.voxel_size_m", 0.0, "> 0"),
    ],
)
def test_out_of_range_values_are_refused(key: str, value, words: str) -> None:
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")) as err:
        load_config(None, {key: value})
    assert words in str(err.value)
