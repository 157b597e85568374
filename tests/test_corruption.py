"""Every run artifact, damaged every way, fed to every command that reads it: a one-line error or a repair.

One small scored run is built per module; each case copies it, damages one artifact and runs one
command in-process.  The command must either exit non-zero with one ``projscore: error:`` line and
no traceback, or exit 0 having rebuilt the artifact byte for byte (the pipeline is deterministic)
with a one-line ``redone`` notice.
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from click.testing import CliRunner
from helpers.morphia_scene import write_morphia_scene

from projscore.cli import cli

SCENE = "morphia/room"
SCENE_DIR = Path("morphia") / "room"

ARTIFACTS = (
    "map.npz",
    "walls.json",
    "walls.npz",
    "reach.npz",
    "scores.npz",
    "surfaces.parquet",
    "config.yaml",
    "manifest.json",
)
RUN_LEVEL = ("config.yaml", "manifest.json")


def _commands(run: Path, out: Path) -> dict[str, list[str]]:
    r, near = str(run), ["--near", "1.5,1.2", "--radius", "2"]
    return {
        "walls": ["walls", "--run", r],
        "reach": ["reach", "--run", r],
        "score": ["score", "--run", r],
        "query-grid": ["query", "--run", r, "--scene", SCENE, *near],
        "query-pso": ["query", "--run", r, "--scene", SCENE, *near, "--method", "pso", "--max-evals", "40"],
        "warp": ["warp", "--run", r, "--scene", SCENE, "--pose", "1.5,1.2,0", "--out", str(out / "warp")],
        "export-scene": ["export-scene", "--run", r, "--scene", SCENE, "--out", str(out / "scene.glb")],
        "realism": ["realism", "--run", r],
        "status": ["status", "--run", r],
    }


COMMANDS = tuple(_commands(Path("R"), Path("O")))

READS: dict[str, set[str]] = {
    "walls": {"map.npz", "config.yaml", "manifest.json", "walls.json", "walls.npz"},
    "reach": {"map.npz", "walls.json", "walls.npz", "reach.npz", "config.yaml", "manifest.json"},
    "score": set(ARTIFACTS),
    "query-grid": set(ARTIFACTS) - {"map.npz"},
    "query-pso": set(ARTIFACTS) - {"map.npz", "scores.npz", "surfaces.parquet"},
    "warp": {"walls.json", "walls.npz", "reach.npz", "config.yaml", "manifest.json"},  # with --pose
    "export-scene": set(ARTIFACTS),
    "realism": set(ARTIFACTS),
    "status": {"manifest.json"},
}
"""Artifacts each command reads (directly or through the stages it runs first)."""


# ------------------------------------------------------------------ damages


def _map_leaves(value, leaf: Callable):
    if isinstance(value, dict):
        return {k: _map_leaves(v, leaf) for k, v in value.items()}
    if isinstance(value, list):
        return [_map_leaves(v, leaf) for v in value]
    return leaf(value)


def _number_leaf(replace) -> Callable:
    def leaf(v):
        return replace(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v

    return leaf


def _rewrite_npz(path: Path, change: Callable[[np.ndarray], np.ndarray]) -> None:
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: change(data[k]) for k in data.files}
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def _rewrite_text(path: Path, replace) -> None:
    if path.suffix == ".json":
        data = json.loads(path.read_text())
        path.write_text(json.dumps(_map_leaves(data, _number_leaf(replace))))
    else:
        data = yaml.safe_load(path.read_text())
        path.write_text(yaml.safe_dump(_map_leaves(data, _number_leaf(replace))))


def truncated(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def bit_flipped(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x10
    path.write_bytes(bytes(data))


def wrong_types(path: Path) -> None:
    if path.suffix == ".npz":
        _rewrite_npz(path, lambda a: np.full(a.shape, "x") if a.size else np.array(["x"]))
    elif path.suffix == ".parquet":
        table = pd.read_parquet(path)
        table.astype(str).to_parquet(path)
    else:
        _rewrite_text(path, lambda v: "x")


def nan_values(path: Path) -> None:
    if path.suffix == ".npz":
        _rewrite_npz(path, lambda a: np.full(a.shape, np.nan) if a.dtype.kind in "fc" else a)
    elif path.suffix == ".parquet":
        table = pd.read_parquet(path)
        for name in table.columns:
            if table[name].dtype.kind == "f":
                table[name] = np.nan
        table.to_parquet(path)
    else:
        _rewrite_text(path, lambda v: math.nan if isinstance(v, float) else v)


def empty(path: Path) -> None:
    path.write_bytes(b"")


DAMAGES: dict[str, Callable[[Path], None]] = {
    "truncated": truncated,
    "bit-flipped": bit_flipped,
    "wrong types": wrong_types,
    "NaN values": nan_values,
    "empty": empty,
}


# ------------------------------------------------------------------ the run


def _invoke(args: list[str]):
    return CliRunner().invoke(cli, args, catch_exceptions=True)


@pytest.fixture(scope="module")
def scored_run(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("corruption")
    write_morphia_scene(base / "homes", "room")
    run = base / "run"
    for args in (
        ["build-maps", "--dataset", "morphia", "--root", str(base / "homes"), "--out", str(run)],
        ["score", "--run", str(run), "--step", "0.5", "--angles", "4"],
    ):
        res = _invoke(args)
        assert res.exit_code == 0, res.output
    return run


def _artifact_path(run: Path, artifact: str) -> Path:
    return run / artifact if artifact in RUN_LEVEL else run / SCENE_DIR / artifact


def check_outcome(res, clean: Path, run: Path, artifact: str, command: str) -> None:
    """Non-zero with one error line and no traceback, or exit 0 with the artifact rebuilt (or not read)."""
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise AssertionError(f"{command} raised {type(res.exception).__name__}: {res.exception}") from (
            res.exception
        )
    assert "Traceback" not in res.output
    errors = [line for line in res.stderr.splitlines() if line.startswith("projscore: error:")]
    if res.exit_code != 0:
        failed = [line for line in res.stderr.splitlines() if line.startswith("  ")]
        assert len(errors) == 1 or (not errors and failed), res.stderr
        return
    assert not errors, res.stderr
    if artifact in READS[command] and artifact not in RUN_LEVEL:
        path = _artifact_path(run, artifact)
        assert path.read_bytes() == _artifact_path(clean, artifact).read_bytes(), (
            f"{command} exited 0 over a damaged {artifact} without rebuilding it:\n{res.output}"
        )
        assert "redone" in res.output, res.output


CASES = [(a, d, c) for a in ARTIFACTS for d in DAMAGES for c in COMMANDS if a in READS[c]]
FAST = {"truncated", "NaN values"}


@pytest.mark.parametrize(
    ("artifact", "damage", "command"),
    [
        pytest.param(a, d, c, id=f"{a}-{d}-{c}", marks=() if d in FAST else pytest.mark.slow)
        for a, d, c in CASES
    ],
)
def test_damaged_artifact(scored_run: Path, tmp_path: Path, artifact: str, damage: str, command: str) -> None:
    run = tmp_path / "run"
    shutil.copytree(scored_run, run)
    DAMAGES[damage](_artifact_path(run, artifact))
    out = tmp_path / "out"
    out.mkdir()
    res = _invoke(_commands(run, out)[command])
    check_outcome(res, scored_run, run, artifact, command)


def test_matrix_size() -> None:
    """The matrix covers every artifact kind, damage and reading command it names."""
    assert len(ARTIFACTS) == 8 and len(DAMAGES) == 5 and len(COMMANDS) == 9
    assert len(CASES) == sum(len(READS[c]) for c in COMMANDS) * len(DAMAGES)


# ------------------------------------------------------------------ the rows, one by one


def _copy(scored_run: Path, tmp_path: Path) -> Path:
    run = tmp_path / "run"
    shutil.copytree(scored_run, run)
    return run


def test_truncated_scores_are_redone_not_skipped(scored_run: Path, tmp_path: Path) -> None:
    run = _copy(scored_run, tmp_path)
    scores = run / SCENE_DIR / "scores.npz"
    size = scores.stat().st_size
    truncate = size // 3
    with open(scores, "r+b") as fh:
        fh.truncate(truncate)
    res = _invoke(["score", "--run", str(run)])
    assert res.exit_code == 0, res.output
    assert "score: 1 done, 0 failed, 0 skipped" in res.output
    # The run's stored settings are reused, and said so in one line.
    assert f"using the settings stored in {run / 'config.yaml'}: score.step_m=0.5 (default 0.2)" in res.stderr
    assert f"scores.npz changed since it was written ({truncate} bytes, {size} recorded)" in res.output
    assert scores.read_bytes() == (scored_run / SCENE_DIR / "scores.npz").read_bytes()


def test_a_replaced_artifact_of_the_same_size_is_redone(scored_run: Path, tmp_path: Path) -> None:
    run = _copy(scored_run, tmp_path)
    walls = run / SCENE_DIR / "walls.json"
    text = walls.read_text()
    walls.write_text(text.replace('"alpha_m": 0.3', '"alpha_m": 0.4'))  # same size, other bytes
    assert walls.stat().st_size == len(text)
    res = _invoke(["walls", "--run", str(run)])
    assert res.exit_code == 0, res.output
    assert (
        "walls: 1 done" in res.output
        and "walls.json changed since it was written (its sha256 differs)" in res.output
    )
    assert walls.read_text() == text


@pytest.mark.parametrize(("artifact", "stage"), [("reach.npz", "reach"), ("walls.json", "walls")])
def test_query_names_the_repair_and_score_repairs(
    scored_run: Path, tmp_path: Path, artifact: str, stage: str
) -> None:
    run = _copy(scored_run, tmp_path)
    truncated(run / SCENE_DIR / artifact)
    query = ["query", "--run", str(run), "--scene", SCENE, "--near", "1.5,1.2", "--radius", "2"]
    res = _invoke(query)
    assert res.exit_code == 1
    (line,) = [x for x in res.stderr.splitlines() if x.startswith("projscore: error:")]
    assert line.startswith(
        f"projscore: error: {run / SCENE_DIR / artifact}: changed since it was written ("
    ), line
    assert line.endswith(f"; projscore score --run {run} rebuilds it"), line
    res = _invoke(["score", "--run", str(run)])
    assert res.exit_code == 0, res.output
    assert f"{stage}: 1 done" in res.output and f"{artifact} changed since it was written" in res.output
    for name in ARTIFACTS[:6]:
        assert (run / SCENE_DIR / name).read_bytes() == (scored_run / SCENE_DIR / name).read_bytes(), name
    assert _invoke(query).exit_code == 0


def test_a_reader_refusal_names_the_command_that_rebuilds_it(scored_run: Path, tmp_path: Path) -> None:
    run = _copy(scored_run, tmp_path)
    truncated(run / SCENE_DIR / "walls.json")
    res = _invoke(
        ["warp", "--run", str(run), "--scene", SCENE, "--pose", "1.5,1.2,0", "--out", str(tmp_path / "w")]
    )
    assert res.exit_code == 1
    (line,) = [x for x in res.stderr.splitlines() if x.startswith("projscore: error:")]
    assert line.startswith(f"projscore: error: {run / SCENE_DIR / 'walls.json'}: ")
    assert line.endswith(f"; projscore score --run {run} rebuilds it")


def test_an_entry_without_output_digests_is_stale(scored_run: Path, tmp_path: Path) -> None:
    run = _copy(scored_run, tmp_path)
    manifest = json.loads((run / "manifest.json").read_text())
    del manifest["scenes"][SCENE]["reach"]["output_digests"]
    (run / "manifest.json").write_text(json.dumps(manifest))
    res = _invoke(["reach", "--run", str(run)])
    assert res.exit_code == 0, res.output
    assert "reach: 1 done" in res.output and "no output digests recorded" in res.output
