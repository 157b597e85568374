"""A scene scored in chunks of grid rows (serially or on two Dask workers) gives the same bytes as
one whole-scene run."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner
from helpers.morphia_scene import write_morphia_scene

from projscore.cli import cli
from projscore.config import load_config
from projscore.pipeline.stages import find_scene_tasks
from projscore.pipeline.stages import score as score_stage


def _artifacts(run: Path) -> dict[str, bytes]:
    names = ("scores.npz", "surfaces.parquet", "heatmap.png", "walls.json", "reach.npz")
    return {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*")) if p.name in names}


@pytest.fixture(scope="module")
def mapped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("chunks")
    write_morphia_scene(base / "homes", "room")
    run = base / "run"
    res = CliRunner().invoke(
        cli, ["build-maps", "--dataset", "morphia", "--root", str(base / "homes"), "--out", str(run)]
    )
    assert res.exit_code == 0, res.output
    return run


@pytest.mark.parametrize("workers", ["1", pytest.param("2", marks=pytest.mark.slow)])
def test_chunked_scoring_equals_whole(mapped: Path, tmp_path: Path, workers: str) -> None:
    whole, chunked = tmp_path / "whole", tmp_path / "chunked"
    shutil.copytree(mapped, whole)
    shutil.copytree(mapped, chunked)
    cfg = tmp_path / "chunks.yaml"
    cfg.write_text("score:\n  step_m: 0.25\n  angles: 12\nbatch:\n  chunk_rows: 3\n")
    plain = tmp_path / "plain.yaml"
    plain.write_text("score:\n  step_m: 0.25\n  angles: 12\n")
    runner = CliRunner()
    res = runner.invoke(cli, ["score", "--run", str(whole), "--config", str(plain)])
    assert res.exit_code == 0, res.output
    res = runner.invoke(cli, ["score", "--run", str(chunked), "--config", str(cfg), "--workers", workers])
    assert res.exit_code == 0, res.output
    a, b = _artifacts(whole), _artifacts(chunked)
    assert len(a) == 5 and a == b
    task = find_scene_tasks(chunked)[0]
    config = load_config(cfg)
    # The chunked path really ran in pieces.
    assert len(score_stage.chunks(task, config, score_stage.prepare(task, config))) >= 3
