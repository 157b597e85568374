"""Scoring throughput of the default synthetic suite: ``projscore score --workers 2`` vs serial.

What a user runs, through the command line: the suite (8 Hypersim, 12 ScanNet
and 7 MORPHIA synthetic homes) is generated and its maps, walls and reach are
built once (not timed); then ``projscore score --run RUN --force --workers W``
runs for W = 1 and W = 2 in alternating order (1, 2, then 2, 1, ...), so that
drift in the load of a shared machine hits both alike.  Each time is the whole
command, with the local cluster's start and stop and the interpreter start.
The speed-up of each pair and their median are printed; the artifacts of
every run (scores.npz, surfaces.parquet, heatmap.png) must be byte-identical.
The commands run with the thread settings a user has: OMP_NUM_THREADS and
NUMBA_NUM_THREADS are removed from their environment (``projscore bench`` sets
them to 1 for the per-core benchmarks), so the serial run may use both cores
for large ray batches, as it does for a user.

    .venv/bin/python benchmarks/bench_suite_throughput.py [--pairs 3] [--synth datasets/synthetic] [--out DIR]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PROFILES = ("hypersim", "scannet", "morphia")
COMPARED = ("scores.npz", "surfaces.parquet", "heatmap.png")
PROJSCORE = [sys.executable, "-m", "projscore"]


USER_ENV = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS")}


def _run(args: list[str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run(
        [*PROJSCORE, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=USER_ENV
    )
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        sys.exit(f"projscore {' '.join(args)} failed:\n{done.stderr.strip()}")
    return seconds


def _artifact_digest(run_dir: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(p for name in COMPARED for p in run_dir.glob(f"*/*/{name}")):
        digest.update(str(path.relative_to(run_dir)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _prepare(synth: Path, run_dir: Path) -> None:
    if not all((synth / p).is_dir() for p in PROFILES):
        print(f"generating the default synthetic suite into {synth} ...", flush=True)
        _run(["synth", "--suite", "default", "--out", str(synth), "--workers", "2"])
    print("building maps, walls and reach (not timed) ...", flush=True)
    for profile in PROFILES:
        _run(["build-maps", "--dataset", profile, "--root", str(synth / profile), "--out", str(run_dir),
              "--workers", "2"])  # fmt: skip
    _run(["walls", "--run", str(run_dir), "--workers", "2"])
    _run(["reach", "--run", str(run_dir), "--workers", "2"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=3, help="serial / 2-worker pairs to time")
    parser.add_argument("--synth", type=Path, default=Path("datasets/synthetic"),
                        help="the default synthetic suite (generated here if missing)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=None, help="folder for bench_suite_throughput.json")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        _prepare(args.synth.resolve(), run_dir)
        scenes = len(list(run_dir.glob("*/*/map.npz")))
        times: dict[int, list[float]] = {1: [], 2: []}
        digests = set()
        for pair in range(args.pairs):
            for workers in (1, 2) if pair % 2 == 0 else (2, 1):
                seconds = _run(["score", "--run", str(run_dir), "--force", "--workers", str(workers)])
                times[workers].append(seconds)
                digests.add(_artifact_digest(run_dir))
                print(f"pair {pair + 1}: {workers} worker(s) {seconds:6.2f} s", flush=True)
    ratios = [s / p for s, p in zip(times[1], times[2])]
    result = {
        "scenes": scenes,
        "cores": os.cpu_count(),
        "serial_s": [round(t, 2) for t in times[1]],
        "workers2_s": [round(t, 2) for t in times[2]],
        "speedup_per_pair": [round(r, 3) for r in ratios],
        "speedup_median": round(statistics.median(ratios), 3),
        "identical_artifacts": len(digests) == 1,
    }
    print(f"{scenes} scenes on {os.cpu_count()} cores")
    print("speed-up per pair: " + ", ".join(f"{r:.2f}x" for r in ratios))
    print(f"median speed-up  : {result['speedup_median']:.2f}x (target >= 1.7x)")
    print(f"identical artifacts in all {2 * args.pairs} runs: {result['identical_artifacts']}")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench_suite_throughput.json").write_text(json.dumps(result, indent=2) + "\n")
    if not result["identical_artifacts"]:
        sys.exit("artifacts differ between runs")


if __name__ == "__main__":
    main()
