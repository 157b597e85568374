"""Every command's numeric options fed NaN, negative, huge and empty values: a one-line refusal.

The options are found by walking the click commands (every option whose type is a number, and the
X,Y / X,Y,YAW text options), so a new numeric option joins the fuzz without editing this file.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import click
import pytest
from click.testing import CliRunner
from helpers.viewer_scene import SCENE, write_scored_room
from hypothesis import given
from hypothesis import strategies as st

from projscore.cli import cli
from projscore.cli._common import MAX_COORDINATE, FiniteFloat, parse_numbers

NUMBER_TYPES = (click.types.IntParamType, click.types.FloatParamType, FiniteFloat)
COORDINATES = {"--near": 2, "--user": 2, "--pose": 3}
"""Text options holding comma-separated numbers, and how many."""
SIGNED = {"--near", "--user", "--pose", "--robot-heading"}
"""Options for which a negative value is meaningful (a coordinate, a heading): it may run."""
HUGE_OK = {"--seed"}
"""Options for which a huge value is meaningful (any non-negative integer is a seed)."""
SERVERS = {"serve", "view"}
SKIPPED = {"report"}
"""Commands left out: the report has no numeric option."""


def _values(option: click.Option) -> dict[str, str]:
    n = COORDINATES.get(option.opts[0])
    if n is not None:
        return {
            "NaN": ",".join(["nan"] * n),
            "negative": ",".join(["-1"] * n),
            "huge": ",".join(["1e308"] * n),
            "empty": "",
        }
    integer = isinstance(option.type, click.types.IntParamType)
    return {
        "NaN": "nan",
        "negative": "-1",
        "huge": str(10**12) if integer else "1e308",
        "empty": "",
    }


def _required(run: Path, out: Path, homes: Path) -> dict[str, list[str]]:
    r, scene = str(run), ["--scene", SCENE]
    return {
        "build-maps": ["--dataset", "morphia", "--root", str(homes), "--out", str(out / "maps")],
        "export-scene": ["--run", r, *scene, "--out", str(out / "scene.glb")],
        "live": [
            "--synthetic",
            "scannet",
            "--near",
            "1,1",
            "--stages",
            "2",
        ],  # an accepted value replays 2 steps
        "query": ["--run", r, *scene, "--near", "2,2"],
        "reach": ["--run", r],
        "realism": ["--run", r],
        # Every fuzzed value of reproduce's options is refused before the study starts.
        "reproduce": [
            "--synth",
            str(out / "synth"),
            "--run",
            str(out / "study"),
            "--out",
            str(out / "results"),
        ],
        "score": ["--run", r],
        "serve": ["--run", r],
        "status": ["--run", r],
        "synth": ["--out", str(out / "synth")],
        "view": ["--run", r, *scene],
        "walls": ["--run", r],
        "warp": ["--run", r, *scene, "--pose", "2,2,0", "--out", str(out / "warp")],
    }


def _numeric_options() -> list[tuple[str, str, str, str]]:
    ctx = click.Context(cli)
    cases = []
    for name in cli.list_commands(ctx):
        if name in SKIPPED:
            continue
        command = cli.get_command(ctx, name)
        for option in command.params:
            if not isinstance(option, click.Option) or option.is_flag:
                continue
            if isinstance(option.type, NUMBER_TYPES) or option.opts[0] in COORDINATES:
                for kind, value in _values(option).items():
                    cases.append((name, option.opts[0], kind, value))
    return cases


CASES = _numeric_options()


@pytest.fixture(scope="module")
def fuzz_run(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("fuzz") / "run"
    write_scored_room(run)
    return run


def test_the_fuzz_covers_every_numeric_option() -> None:
    options = {(c, o) for c, o, _, _ in CASES}
    for want in [
        ("score", "--step"),
        ("score", "--angles"),
        ("query", "--radius"),
        ("query", "--max-evals"),
        ("query", "--user"),
        ("warp", "--pose"),
        ("warp", "--min-scale"),
        ("reach", "--robot-radius"),
        ("walls", "--alpha"),
        ("build-maps", "--voxel-size"),
        ("serve", "--pso-time-limit"),
        ("view", "--port"),
        ("synth", "--scenes"),
        ("live", "--seed"),
    ]:
        assert want in options, want
    assert len(CASES) == 4 * len(options)


def _meaningful(option: str, kind: str) -> bool:
    """A value the option accepts (a negative coordinate, a huge seed): the command may run with it."""
    return (kind == "negative" and option in SIGNED) or (kind == "huge" and option in HUGE_OK)


@pytest.mark.parametrize(
    ("command", "option", "kind", "value"),
    [pytest.param(*case, marks=pytest.mark.slow if _meaningful(case[1], case[2]) else ()) for case in CASES],
    ids=[f"{c}{o}={k}" for c, o, k, _ in CASES],
)
def test_bad_number_is_refused_in_one_line(
    fuzz_run: Path, tmp_path: Path, command, option, kind, value
) -> None:
    meaningful = _meaningful(option, kind)
    if meaningful and command in SERVERS:
        pytest.skip("an accepted value would start a server that runs until stopped")
    homes = tmp_path / "homes"
    homes.mkdir()
    run = tmp_path / "run"
    shutil.copytree(fuzz_run, run)  # commands write into the run (its config.yaml)
    args = _required(run, tmp_path, homes)[command]
    if option in args:  # the value under test replaces the one given
        i = args.index(option)
        args = args[:i] + args[i + 2 :]
    res = CliRunner().invoke(cli, [command, *args, option, value])
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise AssertionError(f"{command} {option} {value!r} raised {res.exception!r}") from res.exception
    assert "Traceback" not in res.output
    if meaningful:
        return  # a meaningful value: the command may run (and may find nothing there)
    assert res.exit_code != 0, f"{command} {option} {value!r} was accepted:\n{res.output}"
    errors = [line for line in res.stderr.splitlines() if line.startswith(("Error:", "projscore: error:"))]
    assert len(errors) == 1, res.stderr


# ------------------------------------------------------------------ properties of the parsers


@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=12)))
def test_finite_float_returns_a_bounded_finite_number_or_refuses(text: str) -> None:
    kind = FiniteFloat(above=0.0, at_most=1000.0)
    try:
        number = kind.convert(text, None, None)
    except click.BadParameter:
        return
    assert math.isfinite(number) and 0.0 < number <= 1000.0


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4))
def test_parse_numbers_keeps_exactly_the_bounded_finite_pairs(values: list[float]) -> None:
    text = ",".join(repr(v) for v in values)
    ok = len(values) == 2 and all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in values)
    try:
        got = parse_numbers(text, "--near", 2, "X,Y")
    except click.BadParameter:
        assert not ok
        return
    assert ok and got == tuple(values)
