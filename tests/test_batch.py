"""The batch engine: identical artifacts in every mode, fault isolation, resume, chunking.

The mode comparison runs the real build-maps stage (``projscore.pipeline.stages.build_maps``)
on box rooms (``tests/rooms.py``) written in the ScanNet export layout.  The
other tests use ``BUILD_MAP`` below, a compact stage of the same kind: it
reads a labelled scan file, builds the NDT map with ``projscore.ndt`` and writes
``map.npz`` and ``summary.json`` through ``projscore.io``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers.batch_stage import BUILD_MAP, OUTPUTS, artifacts, build_map_stage, make_suite
from rooms import Box, box_room

from projscore.config import Config, load_config
from projscore.errors import SceneError
from projscore.io import TMP_MARK, read_json, read_npz, write_npz_atomic
from projscore.io.maps import load_voxel_map
from projscore.pipeline.engine import WORKER_DIED, run_stage
from projscore.pipeline.manifest import RunManifest, fingerprint_inputs
from projscore.pipeline.stage import SceneTask, Stage

# ------------------------------------------------------------------ stages (module level: picklable)


def faulty_stage(task: SceneTask, config: Config) -> dict:
    """``build_map_stage``, except for scenes told to fail in one of three ways."""
    mode = task.param("mode")
    if mode == "user":
        raise SceneError(f"scene {task.key}: no walls found")
    if mode == "bug":
        return {"cells": {}["missing"]}
    if mode == "die":
        os._exit(1)  # the worker process dies without a word, like the OOM killer's victim
    return build_map_stage(task, config)


def _part_sum(task: SceneTask, config: Config, rows: tuple[int, int], scan: dict) -> np.ndarray:
    xyz = scan["xyz"].astype(np.float64)
    lo, hi = rows
    # A per-row reduction over the points (order-fixed), standing in for a row-chunked score grid.
    y_cell = np.floor(xyz[:, 1] / 0.5).astype(int)
    return np.array([np.sort(xyz[y_cell == r, 0] * xyz[y_cell == r, 2]).sum() for r in range(lo, hi)])


PREPARE_CALLS: list[str] = []
"""Scenes whose inputs this process prepared (one entry per prepare call)."""


def _read_scan(task: SceneTask, config: Config) -> dict:
    PREPARE_CALLS.append(task.key)
    return read_npz(task.inputs[0])


def rows_stage(task: SceneTask, config: Config, scan: dict) -> dict:
    return _merge(task, config, [_part_sum(task, config, (0, 8), scan)], scan)


def _chunks(task: SceneTask, config: Config, scan: dict) -> list[tuple[int, int]]:
    rows = config.batch.chunk_rows
    return [(lo, min(lo + rows, 8)) for lo in range(0, 8, rows)] if rows > 0 else []


def _merge(task: SceneTask, config: Config, parts: list[np.ndarray], scan: dict) -> dict:
    rows = np.concatenate(parts)
    write_npz_atomic(Path(task.scene_dir) / "rows.npz", {"row_sum": rows, "n_parts": np.array(len(parts))})
    return {"rows": int(rows.size), "prepared": PREPARE_CALLS.count(task.key)}


FAULTY = Stage("build-maps", faulty_stage, outputs=OUTPUTS, config_sections=("ndt",))
ROWS = Stage(
    "rows",
    rows_stage,
    outputs=("rows.npz",),
    prepare=_read_scan,
    chunks=_chunks,
    run_chunk=_part_sum,
    merge=_merge,
)


# ------------------------------------------------------------------ suite


# ------------------------------------------------------------------ tests


def write_scannet_export(root: Path, n: int = 4, spacing: float = 0.04) -> list[str]:
    """``n`` box rooms in the votenet ScanNet layout (``<scene>_vert_all.npy`` + labels)."""
    root.mkdir(parents=True, exist_ok=True)
    names = []
    for i in range(n):
        objects = [Box((0.5 + 0.3 * i, 0.5, 0.0, 1.2 + 0.3 * i, 1.0, 0.8), label=3, instance=7)]
        pts = box_room(
            (3.0 + 0.5 * i, 3.0 + 0.25 * i, 2.5), spacing=spacing, objects=objects, noise_m=0.005, seed=i
        )
        name = f"scene{i:04d}_00"
        rgb = np.full((len(pts), 3), 128.0, dtype=np.float32)
        np.save(root / f"{name}_vert_all.npy", np.concatenate([pts.xyz, rgb], axis=1))
        np.save(root / f"{name}_sem_label_all.npy", pts.semantic.astype(np.int64))
        np.save(root / f"{name}_ins_label_all.npy", pts.instance.astype(np.int64))
        names.append(name)
    return names


def test_serial_local_and_address_give_identical_artifacts(tmp_path: Path) -> None:
    """The build-maps stage (projscore.pipeline.stages.build_maps.run) in the three modes, byte for byte."""
    from dask.distributed import LocalCluster

    from projscore.pipeline.stages import build_maps

    cfg = load_config()
    data = tmp_path / "data"
    names = write_scannet_export(data)
    results = {}
    with LocalCluster(
        n_workers=2, processes=True, dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"}
    ) as cluster:
        for mode, kwargs in {
            "serial": {"workers": 1},
            "local2": {"workers": 2},
            "address": {"scheduler": cluster.scheduler_address},
        }.items():
            run_dir = tmp_path / mode
            tasks = build_maps.scene_tasks("scannet-export", data, run_dir)
            report = run_stage(build_maps.STAGE, tasks, cfg, run_dir=run_dir, progress=False, **kwargs)
            assert report.ok and sorted(report.done) == [f"scannet-export/{n}" for n in names], (
                report.summary()
            )
            results[mode] = artifacts(run_dir)
    assert len(results["serial"]) == 2 * len(names)
    assert results["local2"] == results["serial"]
    assert results["address"] == results["serial"]
    # The maps are the real thing: every box room has its floor at z = 0 and its walls.
    for name in names:
        vmap = load_voxel_map(tmp_path / "serial" / "scannet-export" / name / "map.npz")
        assert abs(vmap.floor_z) < 0.05
        assert (vmap.semantic == 1).sum() > 100


def test_manifest_records_every_scene(tmp_path: Path) -> None:
    cfg = load_config()
    tasks = make_suite(tmp_path, n=2)
    run_stage(BUILD_MAP, tasks, cfg, run_dir=tmp_path / "run", progress=False)
    data = read_json(tmp_path / "run" / "manifest.json")
    assert data["schema"] == "manifest/1"
    for task in tasks:
        entry = data["scenes"][task.key]["build-maps"]
        assert entry["status"] == "done"
        assert entry["outputs"] == list(OUTPUTS)
        assert entry["input_fingerprint"] == fingerprint_inputs(task.inputs)
        assert entry["info"]["cells"] == len(load_voxel_map(task.scene_dir / "map.npz").ijk)
        assert entry["seconds"] > 0 and entry["peak_rss_mb"] > 10
        assert entry["error"] is None


def test_fault_isolation_under_two_workers(tmp_path: Path) -> None:
    cfg = load_config()
    modes = {1: {"mode": "user"}, 2: {"mode": "bug"}, 3: {"mode": "die"}}
    tasks = make_suite(tmp_path, n=6, params=modes)
    report = run_stage(FAULTY, tasks, cfg, run_dir=tmp_path / "run", workers=2, progress=False)
    assert sorted(report.done) == ["test/room0", "test/room4", "test/room5"]
    assert report.failed["test/room1"] == "scene test/room1: no walls found"
    assert report.failed["test/room2"] == "internal error: KeyError: 'missing'"
    assert report.failed["test/room3"] == WORKER_DIED
    assert "failed: test/room1, test/room2, test/room3" in report.summary()
    manifest = RunManifest.load(tmp_path / "run")
    for key, reason in report.failed.items():
        entry = manifest.get(key, "build-maps")
        assert entry["status"] == "failed" and entry["error"] == reason and "\n" not in reason
    assert "KeyError" in manifest.get("test/room2", "build-maps")["traceback"].splitlines()[-1]
    # The good scenes are exactly what a serial run of the good scenes writes.
    good = [t for t in make_suite(tmp_path / "ref", n=6) if t.scene_id in ("room0", "room4", "room5")]
    run_stage(BUILD_MAP, good, cfg, run_dir=tmp_path / "ref" / "run", progress=False)
    assert artifacts(tmp_path / "run") == artifacts(tmp_path / "ref" / "run")


def worker_facts_stage(task: SceneTask, config: Config) -> dict:
    """Writes nothing; reports how the worker process running it was started and configured."""
    import dask

    return {
        "pid": os.getpid(),
        "ppid": os.getppid(),
        "profiler": dask.config.get("distributed.worker.profile.enabled"),
        "tick": dask.config.get("distributed.admin.tick.interval"),
        "omp_threads": os.environ.get("OMP_NUM_THREADS"),
        # The fork server's own environment: libraries it imported read their thread counts there.
        "server_env": Path(f"/proc/{os.getppid()}/environ").read_bytes().split(b"\0"),
    }


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the fork server is used on Linux only")
def test_local_workers_are_forked_from_a_server_with_profiler_off(tmp_path: Path) -> None:
    tasks = [SceneTask("test", f"s{i}", tmp_path / "run" / "test" / f"s{i}") for i in range(4)]
    report = run_stage(
        Stage("facts", worker_facts_stage, outputs=()), tasks, load_config(), workers=2, progress=False
    )
    facts = list(report.done.values())
    assert len(facts) == 4 and len({f["pid"] for f in facts}) == 2
    assert all(f["ppid"] != os.getpid() for f in facts)  # children of the fork server, not of this process
    assert all(f["profiler"] is False and f["tick"] == "1s" and f["omp_threads"] == "1" for f in facts)
    assert all(b"OMP_NUM_THREADS=1" in f["server_env"] for f in facts)


def test_serial_fault_isolation(tmp_path: Path) -> None:
    cfg = load_config()
    tasks = make_suite(tmp_path, n=3, params={0: {"mode": "bug"}, 1: {"mode": "user"}})
    report = run_stage(FAULTY, tasks, cfg, run_dir=tmp_path / "run", progress=False)
    assert sorted(report.done) == ["test/room2"] and sorted(report.failed) == ["test/room0", "test/room1"]


def test_resume_skips_up_to_date_and_redoes_changed(tmp_path: Path) -> None:
    cfg = load_config()
    run_dir = tmp_path / "run"
    tasks = make_suite(tmp_path, n=4)
    first = run_stage(BUILD_MAP, tasks, cfg, run_dir=run_dir, progress=False)
    assert len(first.done) == 4
    reference = artifacts(run_dir)

    again = run_stage(BUILD_MAP, tasks, cfg, run_dir=run_dir, progress=False)
    assert len(again.skipped) == 4 and not again.done
    assert RunManifest.load(run_dir).get("test/room0", "build-maps")["status"] == "skipped"

    # Changed input bytes, a deleted output, a stale temporary, a failed scene: only those are redone.
    scan1 = tasks[1].inputs[0]
    data = read_npz(scan1)
    data["xyz"] = data["xyz"] + np.float32(0.01)
    write_npz_atomic(scan1, data)
    (tasks[2].scene_dir / "summary.json").unlink()
    stale = tasks[3].scene_dir / f".map{TMP_MARK}deadbeef.npz"
    stale.write_bytes(b"half a file")
    third = run_stage(BUILD_MAP, tasks, cfg, run_dir=run_dir, progress=False)
    assert sorted(third.done) == ["test/room1", "test/room2"]
    assert sorted(third.skipped) == ["test/room0", "test/room3"]
    assert not stale.exists()
    after = artifacts(run_dir)
    assert after["test/room2/summary.json"] == reference["test/room2/summary.json"]
    assert after["test/room1/map.npz"] != reference["test/room1/map.npz"]

    # Another config hash redoes everything; so does force.
    other = load_config(overrides={"ndt.voxel_size_m": 0.2})
    assert len(run_stage(BUILD_MAP, tasks, other, run_dir=run_dir, progress=False).done) == 4
    assert len(run_stage(BUILD_MAP, tasks, other, run_dir=run_dir, progress=False).skipped) == 4
    forced = run_stage(BUILD_MAP, tasks, other, run_dir=run_dir, force=True, progress=False)
    assert len(forced.done) == 4


def test_failed_and_pending_scenes_are_redone(tmp_path: Path) -> None:
    cfg = load_config()
    run_dir = tmp_path / "run"
    tasks = make_suite(tmp_path, n=2)
    run_stage(BUILD_MAP, tasks, cfg, run_dir=run_dir, progress=False)
    manifest = RunManifest.load(run_dir)
    entry = dict(manifest.get("test/room0", "build-maps"))
    manifest.set("test/room0", "build-maps", {**entry, "status": "pending"})
    manifest.set("test/room1", "build-maps", {**entry, "status": "failed", "error": "x"})
    manifest.save()
    report = run_stage(BUILD_MAP, tasks, cfg, run_dir=run_dir, progress=False)
    assert sorted(report.done) == ["test/room0", "test/room1"]


def test_missing_input_fails_the_scene_and_is_never_skipped(tmp_path: Path) -> None:
    cfg = load_config()
    tasks = make_suite(tmp_path, n=2)
    tasks[0].inputs[0].unlink()
    run_dir = tmp_path / "run"
    report = run_stage(BUILD_MAP, tasks, cfg, run_dir=run_dir, progress=False)
    assert report.failed["test/room0"].endswith("room0.npz: file not found")
    assert RunManifest.load(run_dir).get("test/room0", "build-maps")["input_fingerprint"] is None


def test_stage_that_forgets_an_output_fails(tmp_path: Path) -> None:
    cfg = load_config()
    task = make_suite(tmp_path, n=1)[0]
    stage = Stage("build-maps", build_map_stage, outputs=(*OUTPUTS, "x.npz"))
    report = run_stage(stage, [task], cfg, run_dir=tmp_path / "run", progress=False)
    assert report.failed[task.key] == "internal error: RuntimeError: stage finished without writing x.npz"


@pytest.mark.parametrize("workers", [1, 2])
def test_chunked_stage_matches_unchunked(tmp_path: Path, workers: int) -> None:
    whole_cfg = load_config()
    chunk_cfg = load_config(overrides={"batch.chunk_rows": 3})
    out = {}
    for name, cfg in {"whole": whole_cfg, "chunked": chunk_cfg}.items():
        tasks = make_suite(tmp_path / name, n=3, spacing=0.08)
        PREPARE_CALLS.clear()
        report = run_stage(ROWS, tasks, cfg, workers=workers, progress=False)
        assert report.ok, report.summary()
        if workers == 1:  # one prepare per scene, not one per chunk (on Dask: at most one per worker)
            assert all(info["prepared"] == 1 for info in report.done.values()), report.done
        else:  # without it each of a scene's five jobs (plan, three chunks, merge) would prepare
            assert all(1 <= info["prepared"] <= 3 for info in report.done.values()), report.done
        out[name] = {t.key: read_npz(t.scene_dir / "rows.npz") for t in tasks}
    for key, whole in out["whole"].items():
        chunked = out["chunked"][key]
        assert int(chunked["n_parts"]) == 3 and int(whole["n_parts"]) == 1
        assert chunked["row_sum"].tobytes() == whole["row_sum"].tobytes()
        # Against a direct computation of the same row sums.
        xyz = read_npz(tmp_path / "whole" / "scans" / f"{key.split('/')[1]}.npz")["xyz"].astype(np.float64)
        rows = np.floor(xyz[:, 1] / 0.5).astype(int)
        ref = [np.sort(xyz[rows == r, 0] * xyz[rows == r, 2]).sum() for r in range(8)]
        np.testing.assert_array_equal(whole["row_sum"], ref)


def test_duplicate_keys_and_bad_worker_count_are_rejected(tmp_path: Path) -> None:
    cfg = load_config()
    task = make_suite(tmp_path, n=1)[0]
    with pytest.raises(ValueError, match="duplicate"):
        run_stage(BUILD_MAP, [task, task], cfg, progress=False)
    from projscore.errors import ConfigError

    with pytest.raises(ConfigError, match="at least 1"):
        run_stage(BUILD_MAP, [task], cfg, workers=0, progress=False)
