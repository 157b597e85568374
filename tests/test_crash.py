"""SIGKILL a stage command at several moments, rerun it: the artifacts equal an uninterrupted run.

The command is a real click stage command built from ``projscore.cli._batch``
(``--workers``, ``--scheduler``, ``--force`` and ``run_and_report``) that runs
the build-map stage of ``test_batch`` over box-room scans.  The whole process
group is killed (the parent and, in Dask mode, its worker processes), as a
job scheduler or the OOM killer of a container would.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import click
import pytest
from helpers.batch_stage import BUILD_MAP, OUTPUTS, artifacts, build_map_stage, make_suite, temporaries

from projscore.cli._batch import batch_options, batch_overrides, run_and_report
from projscore.config import Config, load_config
from projscore.io import read_json
from projscore.pipeline.stage import SceneTask, Stage

TESTS = Path(__file__).resolve().parent
N_SCENES = 7


def slow_build_map_stage(task: SceneTask, config: Config) -> dict:
    """The build-map stage after a long wait: in one call that holds the GIL (as numba code does),
    or asleep."""
    if task.param("hold") == "gil":
        # A regular expression that backtracks for a long time: one C call that never releases the GIL.
        re.match(r"(a|aa)+$", "a" * 40 + "b")
    elif task.param("hold") == "sleep":
        time.sleep(30)
    return build_map_stage(task, config)


SLOW_BUILD_MAP = Stage("build-maps", slow_build_map_stage, outputs=OUTPUTS, config_sections=("ndt",))


@click.command()
@click.option("--scans", type=click.Path(path_type=Path), required=True)
@click.option("--run", "run_dir", type=click.Path(path_type=Path), required=True)
@click.option("--hold", type=click.Choice(["gil", "sleep"]), default=None, help="make every scene slow")
@batch_options
def crash_cli(
    scans: Path, run_dir: Path, hold: str | None, workers: int | None, scheduler: str | None, force: bool
) -> None:
    cfg = load_config(overrides=batch_overrides(workers, scheduler))
    params = (("hold", hold),) if hold else ()
    tasks = [
        SceneTask("test", p.stem, run_dir / "test" / p.stem, params=params, inputs=(p,))
        for p in sorted(scans.glob("*.npz"))
    ]
    stage = SLOW_BUILD_MAP if hold else BUILD_MAP
    sys.exit(run_and_report([stage], tasks, cfg, run_dir, force=force, progress=False))


def _command(scans: Path, run_dir: Path, *extra: str) -> list[str]:
    code = f"import sys; sys.path.insert(0, {str(TESTS)!r}); from test_crash import crash_cli; crash_cli()"
    return [sys.executable, "-c", code, "--scans", str(scans), "--run", str(run_dir), *extra]


def _run(scans: Path, run_dir: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(_command(scans, run_dir, *extra), capture_output=True, text=True, timeout=120)


def _run_and_kill(scans: Path, run_dir: Path, after_done: int, delay_s: float, *extra: str) -> int:
    """Start the command; SIGKILL it ``delay_s`` after the manifest first shows ``after_done`` scenes done."""
    proc = subprocess.Popen(
        _command(scans, run_dir, *extra),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    while _done_count(run_dir) < after_done and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(delay_s)
    os.killpg(proc.pid, signal.SIGKILL)  # the group: the parent and any Dask worker processes
    rc = proc.wait(timeout=30)
    # Wait until every process of the group is gone, so nothing writes behind the rerun's back.
    for _ in range(100):
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    return rc


def _done_count(run_dir: Path) -> int:
    path = run_dir / "manifest.json"
    if not path.exists():
        return 0
    scenes = read_json(path)["scenes"]  # safe while the run writes it: it is replaced atomically
    # "skipped" = done by an earlier run and still up to date (a resumed run marks them so).
    return sum(1 for st in scenes.values() if st.get("build-maps", {}).get("status") in ("done", "skipped"))


@pytest.fixture(scope="module")
def suite(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, bytes]]:
    root = tmp_path_factory.mktemp("crash")
    make_suite(root, n=N_SCENES, spacing=0.02)
    done = _run(root / "scans", root / "reference")
    assert done.returncode == 0, done.stderr
    assert f"{N_SCENES} done, 0 failed" in done.stdout
    reference = artifacts(root / "reference")
    assert len(reference) == 2 * N_SCENES
    return root, reference


@pytest.mark.parametrize(
    ("kills", "workers"),
    [
        (((0, 0.3), (3, 0.1)), "1"),  # during start-up, then in the middle of a scene while resuming
        (((2, 0.0),), "1"),  # right after a manifest update
        (((2, 0.05),), "2"),  # a local Dask cluster: parent and workers die together
    ],
    ids=["start-then-mid-scene", "after-scene", "dask-2-workers"],
)
def test_killed_run_resumes_to_identical_artifacts(suite, tmp_path: Path, kills, workers) -> None:
    root, reference = suite
    run_dir = tmp_path / "run"
    progress = []
    for after_done, delay_s in kills:
        rc = _run_and_kill(root / "scans", run_dir, after_done, delay_s, "--workers", workers)
        assert rc == -signal.SIGKILL, "the run ended before it could be killed"
        progress.append(_done_count(run_dir))
    assert progress[-1] < N_SCENES
    finished = _run(root / "scans", run_dir)
    assert finished.returncode == 0, finished.stderr
    # What was done before the kill is skipped, the rest is redone.
    assert f"{N_SCENES - progress[-1]} done, 0 failed, {progress[-1]} skipped" in finished.stdout
    assert artifacts(run_dir) == reference
    assert temporaries(run_dir) == []
    manifest = read_json(run_dir / "manifest.json")["scenes"]
    assert sorted(manifest) == [f"test/room{i}" for i in range(N_SCENES)]
    assert {s["build-maps"]["status"] for s in manifest.values()} <= {"done", "skipped"}


@pytest.mark.parametrize(
    ("workers", "hold"), [("2", "gil"), ("1", "sleep")], ids=["2-workers-holding-the-gil", "serial"]
)
def test_ctrl_c_stops_the_run_at_once(suite, tmp_path: Path, workers: str, hold: str) -> None:
    """SIGINT to the group (Ctrl-C) while the scenes are in long calls; then the run resumes."""
    root, reference = suite
    run_dir = tmp_path / "run"
    proc = subprocess.Popen(
        _command(root / "scans", run_dir, "--workers", workers, "--hold", hold),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        manifest = run_dir / "manifest.json"
        if manifest.exists() and read_json(manifest)["scenes"]:  # the first scenes have started
            break
        time.sleep(0.05)
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.monotonic()
    try:
        _, stderr = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    stopped_s = time.monotonic() - t0
    assert proc.returncode == 130, stderr
    # Typically 0.1-0.3 s; the bound leaves room for a loaded machine (a close may take 2 x 2 s).
    assert stopped_s < 10.0, f"the run took {stopped_s:.1f} s to stop after Ctrl-C"
    assert "Traceback" not in stderr, stderr
    assert "build-maps: interrupted; the scenes finished so far are kept" in stderr
    for _ in range(100):  # every worker process is gone too
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError("worker processes outlived the interrupted run")
    finished = _run(root / "scans", run_dir)
    assert finished.returncode == 0, finished.stderr
    assert artifacts(run_dir) == reference
    assert temporaries(run_dir) == []
