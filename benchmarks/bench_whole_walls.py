"""Wall extraction time per scene: ``whole-walls`` against ``paper``'s Algorithm 1, as a ratio in one run.

Every scene map of the run (``RUN/<dataset>/<scene>/map.npz``) is extracted by both methods, the fastest
of at least five runs and 0.3 s each, one core; the target is a ratio of at most 2 per scene.  Run::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_whole_walls.py --run RUN
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

from projscore.config import Config  # noqa: E402
from projscore.io.scene_folder import scene_folders  # noqa: E402
from projscore.methods import get_method  # noqa: E402
from projscore.pipeline.stages.walls import scene_profile  # noqa: E402


def best_of(fn, repeats: int = 5, min_seconds: float = 0.3) -> float:
    """Fastest of at least ``repeats`` runs and of as many more as fit in ``min_seconds`` (a map of a few
    milliseconds gets tens of runs: one stall of a shared machine does not make its time)."""
    best, spent, runs = float("inf"), 0.0, 0
    while runs < repeats or spent < min_seconds:
        t0 = time.perf_counter()
        fn()
        took = time.perf_counter() - t0
        best, spent, runs = min(best, took), spent + took, runs + 1
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True)
    args = parser.parse_args()
    base = Config()
    print(f"{'scene':40s} {'cells':>7s} {'paper ms':>9s} {'whole ms':>9s} {'ratio':>6s}")
    ratios = []
    for folder in scene_folders(args.run, having="map"):
        vmap = folder.load_map()
        alpha = base.walls.alpha_for(scene_profile(folder.dir, folder.dataset))
        times = {}
        for name in ("paper", "whole-walls"):
            method = get_method(name)
            config = method.configure(base)
            times[name] = best_of(lambda m=method, c=config, v=vmap, a=alpha: m.extract(v, c, a))
        ratio = times["whole-walls"] / times["paper"]
        ratios.append(ratio)
        print(
            f"{folder.key:40s} {len(vmap):7d} {1e3 * times['paper']:9.1f} {1e3 * times['whole-walls']:9.1f}"
            f" {ratio:6.2f}"
        )
    print(f"ratio whole-walls / paper: max {max(ratios):.2f}, median {sorted(ratios)[len(ratios) // 2]:.2f}")


if __name__ == "__main__":
    main()
