"""Speed of the NDT map build: a 1-million-point labelled scan at 0.1 m (target: under 2 s on one core).

The scan is a furnished 12 x 7.5 x 2.6 m home (tests/rooms.py box_room with
furniture) sampled so that it holds one million points, with 5 mm noise.
Run::

    OMP_NUM_THREADS=1 taskset -c 0 .venv/bin/python benchmarks/bench_ndt.py [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import numpy as np  # noqa: E402
from rooms import Box, box_room  # noqa: E402

from projscore.config import NdtConfig  # noqa: E402
from projscore.ndt import build_voxel_map  # noqa: E402
from projscore.types import LabelledPoints  # noqa: E402


def million_point_scan(n: int = 1_000_000) -> LabelledPoints:
    furniture = [
        Box((0.5, 0.1, 0.0, 2.5, 1.0, 0.8), 6, 10),
        Box((4.0, 6.8, 0.0, 6.0, 7.4, 2.0), 39, 11),
        Box((8.0, 3.0, 0.0, 9.2, 4.0, 0.75), 7, 12),
        Box((10.0, 0.1, 0.0, 11.8, 0.6, 0.9), 3, 13),
    ]
    pts = box_room(size=(12.0, 7.5, 2.6), spacing=0.0172, objects=furniture, noise_m=0.005, seed=1)
    idx = np.random.default_rng(0).choice(len(pts), size=min(n, len(pts)), replace=False)
    rgb = np.random.default_rng(1).integers(0, 255, (idx.size, 3))
    return LabelledPoints(pts.xyz[idx], pts.semantic[idx], pts.instance[idx], "home", "bench", rgb=rgb)


def run(repeats: int = 3) -> dict:
    scan = million_point_scan()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        vmap = build_voxel_map(scan, NdtConfig(voxel_size_m=0.1))
        times.append(time.perf_counter() - t0)
    return {
        "points": len(scan),
        "cells": len(vmap),
        "voxel_size_m": 0.1,
        "seconds_best": round(min(times), 3),
        "seconds_all": [round(t, 3) for t in times],
        "target_s": 2.0,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="Folder for bench_ndt.json.")
    args = ap.parse_args(argv)
    result = run()
    print(
        f"ndt: {result['points']} points -> {result['cells']} cells at 0.1 m in {result['seconds_best']:.2f} s "
        f"(best of {len(result['seconds_all'])}; target < {result['target_s']} s)"
    )
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench_ndt.json").write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
