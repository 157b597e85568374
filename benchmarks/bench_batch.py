"""Throughput of the batch engine: 2 local Dask workers vs serial on a CPU-bound suite.

Each scene builds NDT maps of a dense box room at several voxel sizes (pure
numpy, single-threaded), so the stage is CPU-bound and the speed-up measures the
engine.  The 2-worker time includes starting the local cluster.  The artifacts
of both runs are compared byte for byte.

    .venv/bin/python benchmarks/bench_batch.py [--scenes 12] [--spacing 0.01]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from rooms import box_room  # noqa: E402

from projscore.config import Config, load_config  # noqa: E402
from projscore.io import read_npz, write_npz_atomic  # noqa: E402
from projscore.io.maps import voxel_map_arrays  # noqa: E402
from projscore.ndt import build_voxel_map  # noqa: E402
from projscore.pipeline.engine import SceneTask, run_stage  # noqa: E402
from projscore.pipeline.manifest import RunManifest  # noqa: E402
from projscore.pipeline.stage import Stage  # noqa: E402
from projscore.types import LabelledPoints  # noqa: E402

VOXEL_SIZES_M = (0.05, 0.07, 0.1, 0.14, 0.2)


def multi_resolution_stage(task: SceneTask, config: Config) -> dict:
    """scan.npz -> maps.npz holding the cell counts of NDT maps at several voxel sizes."""
    scan = read_npz(task.inputs[0])
    points = LabelledPoints(
        scan["xyz"], scan["semantic"], scan["instance"], scene_id=task.scene_id, source="bench"
    )
    out = {}
    for vs in VOXEL_SIZES_M:
        ndt = load_config(overrides={"ndt.voxel_size_m": vs}).ndt
        arrays = voxel_map_arrays(build_voxel_map(points, ndt))
        out[f"count_{int(vs * 100):03d}"] = arrays["count"]
        out[f"mean_{int(vs * 100):03d}"] = arrays["mean"]
    write_npz_atomic(Path(task.scene_dir) / "maps.npz", out)
    return {"points": len(points)}


def make_tasks(root: Path, n: int, spacing: float) -> list[SceneTask]:
    tasks = []
    for i in range(n):
        pts = box_room((4.0 + 0.1 * i, 3.5, 2.6), spacing=spacing, noise_m=0.003, seed=i)
        scan = root / "scans" / f"room{i:02d}.npz"
        write_npz_atomic(scan, {"xyz": pts.xyz, "semantic": pts.semantic, "instance": pts.instance})
        tasks.append(
            SceneTask("bench", f"room{i:02d}", root / "run" / "bench" / f"room{i:02d}", inputs=(scan,))
        )
    return tasks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=12)
    parser.add_argument("--spacing", type=float, default=0.01, help="scan point spacing, metres")
    args = parser.parse_args()
    cfg = load_config()
    with tempfile.TemporaryDirectory() as tmp:
        times, outputs, scene_s, scene_cpu = {}, {}, {}, {}
        for workers in (1, 2):
            root = Path(tmp) / f"w{workers}"
            tasks = make_tasks(root, args.scenes, args.spacing)
            t0 = time.perf_counter()
            report = run_stage(
                Stage("bench", multi_resolution_stage, outputs=("maps.npz",)),
                tasks,
                cfg,
                run_dir=root / "run",
                workers=workers,
                progress=False,
            )
            times[workers] = time.perf_counter() - t0
            assert report.ok, report.summary()
            outputs[workers] = [(t.scene_dir / "maps.npz").read_bytes() for t in tasks]
            scene_s[workers] = float(np.mean([info["seconds"] for info in report.done.values()]))
            manifest = RunManifest.load(root / "run")
            scene_cpu[workers] = float(np.mean([manifest.get(t.key, "bench")["cpu_seconds"] for t in tasks]))
        points = np.mean([len(read_npz(t.inputs[0])["xyz"]) for t in tasks])
    same = outputs[1] == outputs[2]
    print(f"{args.scenes} scenes, {points:,.0f} points each, {len(VOXEL_SIZES_M)} maps per scene")
    print(f"serial    : {times[1]:6.2f} s   per scene {scene_s[1]:.2f} s wall, {scene_cpu[1]:.2f} s CPU")
    print(
        f"2 workers : {times[2]:6.2f} s   per scene {scene_s[2]:.2f} s wall, {scene_cpu[2]:.2f} s CPU"
        " (total includes cluster start-up)"
    )
    print(f"load avg  : {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (other processes share them)")
    print(f"speed-up  : {times[1] / times[2]:.2f}x   identical artifacts: {same}")


if __name__ == "__main__":
    main()
