"""Speed of wall extraction + reachability on a 90 m^2 home at 0.1 m (target: under 3 s on one core).

The home is 12 m x 7.5 m: four outer walls, interior walls with doors making
five rooms, floor, ceiling and furniture boxes, sampled every 2 cm with
3 mm noise.  The NDT build is not timed.  Run::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_walls_reach.py
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from rooms import Box, box_room  # noqa: E402

from projscore.config import Config  # noqa: E402
from projscore.ndt import build_voxel_map  # noqa: E402
from projscore.reach import build_reach  # noqa: E402
from projscore.walls import extract_walls  # noqa: E402


def home_points():
    wall = 1
    objects = [
        # interior walls 0.1 m thick with 0.9 m doors (header above 2.1 m)
        Box((5.0, 0.0, 0.0, 5.1, 2.0, 2.6), wall, 20),
        Box((5.0, 2.9, 0.0, 5.1, 7.5, 2.6), wall, 21),
        Box((5.0, 2.0, 2.1, 5.1, 2.9, 2.6), wall, 22),
        Box((0.0, 4.0, 0.0, 3.0, 4.1, 2.6), wall, 23),
        Box((3.9, 4.0, 0.0, 5.0, 4.1, 2.6), wall, 24),
        Box((3.0, 4.0, 2.1, 3.9, 4.1, 2.6), wall, 25),
        Box((8.5, 0.0, 0.0, 8.6, 3.0, 2.6), wall, 26),
        Box((8.5, 3.9, 0.0, 8.6, 7.5, 2.6), wall, 27),
        Box((8.5, 3.0, 2.1, 8.6, 3.9, 2.6), wall, 28),
        Box((8.6, 4.5, 0.0, 12.0, 4.6, 2.6), wall, 29),
        # furniture
        Box((0.3, 0.3, 0.0, 2.3, 1.2, 0.8), 6, 40),
        Box((2.0, 2.0, 0.7, 3.2, 3.0, 0.75), 7, 41),
        Box((6.0, 6.5, 0.0, 8.0, 7.5, 2.0), 3, 42),
        Box((9.0, 0.2, 0.0, 11.0, 2.2, 0.5), 4, 43),
        Box((10.0, 5.0, 0.0, 11.8, 5.6, 0.9), 12, 44),
        Box((0.5, 5.0, 0.0, 1.5, 6.0, 0.45), 5, 45),
    ]
    return box_room(
        size=(12.0, 7.5, 2.6), spacing=0.02, objects=objects, noise_m=0.003, seed=1, scene_id="home"
    )


def main() -> None:
    cfg = Config()
    points = home_points()
    vmap = build_voxel_map(points, cfg.ndt)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        walls = extract_walls(vmap, cfg.walls, cfg.walls.alpha_for("hypersim"), cfg.seed)
        t1 = time.perf_counter()
        reach = build_reach(vmap, cfg.reach)
        t2 = time.perf_counter()
        best = min(best, t2 - t0)
        print(f"walls {t1 - t0:.3f} s  reach {t2 - t1:.3f} s  total {t2 - t0:.3f} s")
    print(
        f"home 90 m^2: {len(points)} points, {len(vmap)} cells, {len(walls.walls)} walls, "
        f"{reach.reachable().sum() * 0.01:.1f} m^2 reachable; best total {best:.3f} s (target < 3 s)"
    )


if __name__ == "__main__":
    main()
