"""Config: defaults < file < flags, unknown keys rejected, the hash covers every key, shipped YAMLs load,
configs/default.yaml is the generated one."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest
import yaml

from projscore.config import (
    Config,
    ScoreConfig,
    config_hash,
    dump_config,
    load_config,
    provenance_hash,
    to_dict,
)
from projscore.config_file import defaults_yaml, field_docs
from projscore.errors import ConfigError
from projscore.pipeline.run_config import write_run_config
from projscore.pipeline.stage import STAGES, get_stage, stage_config_hash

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


def _leaves(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Dotted key -> value of every key of a config tree (a section's mapping-valued keys are leaves)."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict) and dataclasses.is_dataclass(getattr(Config(), key, None)) and not prefix:
            out.update(_leaves(value, f"{key}."))
        else:
            out[prefix + key] = value
    return out


def _key_differences(file_tree: dict[str, Any], code_tree: dict[str, Any]) -> list[str]:
    got, want = _leaves(file_tree), _leaves(code_tree)
    return (
        [f"{k}: missing from the file" for k in sorted(want.keys() - got.keys())]
        + [f"{k}: not a key of Config()" for k in sorted(got.keys() - want.keys())]
        + [
            f"{k}: {got[k]!r} in the file, {want[k]!r} in Config()"
            for k in sorted(got.keys() & want.keys())
            if got[k] != want[k]
        ]
    )


def test_default_yaml_has_every_key_of_the_code_and_no_other() -> None:
    path = REPO / "configs" / "default.yaml"
    assert _key_differences(yaml.safe_load(path.read_text()), to_dict(Config())) == []
    assert load_config(path) == Config()
    assert path.read_text() == defaults_yaml(), "configs/default.yaml is stale: run make configs"


def test_key_differences_see_a_missing_an_unknown_and_a_changed_key() -> None:
    tree = to_dict(Config())
    del tree["score"]["appearance"]
    tree["map2d"]["bogus"] = 1
    tree["seed"] = 5
    assert _key_differences(tree, to_dict(Config())) == [
        "score.appearance: missing from the file", "map2d.bogus: not a key of Config()", "seed: 5 in the file, 0 in Config()",
    ]  # fmt: skip


def test_every_key_has_a_doc_read_from_the_source() -> None:
    assert field_docs(ScoreConfig)["step_m"] == "Grid step between positions, metres."
    assert field_docs(ScoreConfig)["eye_height_m"].startswith("Viewing height above the floor, metres")
    cfg = Config()
    for f in dataclasses.fields(Config):
        section = getattr(cfg, f.name)
        if dataclasses.is_dataclass(section):
            docs = field_docs(type(section))
            assert set(docs) == {g.name for g in dataclasses.fields(section)}
            assert all(docs.values()), (
                f"{f.name}: keys without a doc: {[k for k, v in docs.items() if not v]}"
            )
        else:
            assert field_docs(Config)[f.name], f.name
    text = defaults_yaml()
    assert "  # Grid step between positions, metres.\n  step_m: 0.2\n" in text
    assert "# Building the NDT voxel map from labelled points.\nndt:\n" in text


def test_the_run_config_yaml_holds_every_key(tmp_path: Path) -> None:
    cfg = load_config(None, {"seed": 4, "score.eye_height_m": 1.2, "batch.workers": 3})
    digest = write_run_config(tmp_path, cfg)
    text = (tmp_path / "config.yaml").read_text()
    assert text.startswith(f"# config hash: {digest} (hash version 2)\n")
    tree = yaml.safe_load(text)
    assert _key_differences(tree, to_dict(cfg)) == [
        "batch.workers: 1 in the file, 3 in Config()"
    ]  # the batch section is written as its defaults
    assert load_config(tmp_path / "config.yaml") == dataclasses.replace(cfg, batch=Config().batch)


def _changed(value: Any) -> Any:
    """Another valid value of a config key of ``value``'s type."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, (int, float)):
        return value * 0.5 + 0.01 if isinstance(value, float) else value + 1
    if isinstance(value, str):
        return {"grid": "pso"}.get(value, value + "x")
    if isinstance(value, tuple):
        return (*value, value[0]) if value else ("paper",)
    if isinstance(value, dict):
        return {**value, "extra": 1.0}
    raise TypeError(value)


def test_the_hash_covers_every_key_and_each_stage_its_sections() -> None:
    base = Config()
    stages = [get_stage(name) for name in STAGES]
    seen = 0
    for f in dataclasses.fields(Config):
        section = getattr(base, f.name)
        keys = [g.name for g in dataclasses.fields(section)] if dataclasses.is_dataclass(section) else [None]
        for key in keys:
            if key is None:
                cfg = dataclasses.replace(base, **{f.name: _changed(section)})
            else:
                new = dataclasses.replace(section, **{key: _changed(getattr(section, key))})
                cfg = dataclasses.replace(base, **{f.name: new})
            label = f.name if key is None else f"{f.name}.{key}"
            assert config_hash(cfg) != config_hash(base), label
            for stage in stages:
                same = stage_config_hash(stage, cfg) == stage_config_hash(stage, base)
                assert same == (f.name not in stage.config_sections), (stage.name, label)
            seen += 1
    assert seen == len(_leaves(to_dict(base))) >= 87


def test_config_at_its_defaults_keeps_its_hash_and_the_provenance_tag_its_first_form() -> None:
    explicit = load_config(None, {"walls.semantics": True, "score.appearance": False, "method": "paper"})
    assert config_hash(explicit) == config_hash(Config())
    # The tag inside the artifacts (version 1) leaves the switches at their default out; the hash does not.
    assert provenance_hash(Config().score) == provenance_hash(
        {k: v for k, v in to_dict(Config().score).items() if k in ("step_m", "angles", "d_opt_m", "d_tol_m",
         "aspect_w", "aspect_h", "autofocus", "raycast_threads")}
    )  # fmt: skip
    assert config_hash(Config().score) != provenance_hash(Config().score)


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
