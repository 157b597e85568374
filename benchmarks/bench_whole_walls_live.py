"""Walls that stay put: a synthetic home being furnished (``projscore live --synthetic``), step by step.

Per step: the cells that changed, how far the changed cells lie in front of the nearest wall of the step
before, how many walls of each method changed (a wall is unchanged when its id holds the same end points
and cells), and whether the wall count changed.  The target for ``whole-walls``: no step whose changed
cells all lie more than ``whole_walls.hidden_depth_m`` (furniture that near hides the wall's surface) from
every wall changes a wall; the count over 0.3 m is printed beside it.  Run::

    .venv/bin/python benchmarks/bench_whole_walls_live.py --profile morphia [--stages 20]
"""

from __future__ import annotations

import argparse

import numpy as np

from projscore.config import Config
from projscore.live.changes import diff_maps
from projscore.methods import get_method
from projscore.synth.snapshots import furnishing_stages
from projscore.types import Wall, WallSet

AWAY_M = (0.3, Config().whole_walls.hidden_depth_m)


def same_wall(a: Wall, b: Wall) -> bool:
    return (
        np.array_equal(a.p0, b.p0)
        and np.array_equal(a.p1, b.p1)
        and np.array_equal(a.thin_ijk, b.thin_ijk)
        and np.array_equal(a.thick_ijk, b.thick_ijk)
    )


def changed_walls(old: WallSet, new: WallSet) -> int:
    """Walls whose id does not hold the same wall any more (ids past the shorter set count as changed)."""
    same = sum(same_wall(a, b) for a, b in zip(old.walls, new.walls, strict=False))
    return max(len(old.walls), len(new.walls)) - same


def distance_to_walls(xy: np.ndarray, walls: WallSet) -> float:
    """Smallest floor-plane distance of the points to any wall segment, metres (inf without walls)."""
    best = np.inf
    for w in walls.walls:
        d = np.asarray(w.p1) - np.asarray(w.p0)
        t = np.clip(((xy - w.p0) @ d) / max(float(d @ d), 1e-12), 0.0, 1.0)
        best = min(best, float(np.min(np.linalg.norm(xy - (w.p0 + t[:, None] * d), axis=1))))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="morphia")
    parser.add_argument("--index", type=int, default=0)
    parser.add_argument("--stages", type=int, default=None)
    args = parser.parse_args()
    cfg = Config()
    alpha = cfg.walls.alpha_for(args.profile)
    names = ("paper", "whole-walls")
    methods = {n: (get_method(n), get_method(n).configure(cfg)) for n in names}
    prev_map, prev = None, {}
    away_changed = {(n, d): 0 for n in names for d in AWAY_M}
    kept = {n: 0 for n in names}
    steps = 0
    print(
        f"{'step':>4s} {'cells':>6s} {'front m':>8s}  "
        + "  ".join(f"{n + ' walls (changed)':>24s}" for n in names)
    )
    for step, vmap in enumerate(
        furnishing_stages(args.profile, args.index, cfg.seed, args.stages, ndt_cfg=cfg.ndt)
    ):
        walls = {n: m.extract(vmap, c, alpha) for n, (m, c) in methods.items()}
        if prev_map is None:
            print(f"{step:4d} {'':6s} {'':8s}  " + "  ".join(f"{len(walls[n].walls):24d}" for n in names))
        else:
            ch = diff_maps(prev_map, vmap)
            ijk = ch.touched_ijk()
            xy = vmap.origin[:2] + (ijk[:, :2] + 0.5) * vmap.voxel_size
            front = distance_to_walls(xy, prev["whole-walls"]) if len(xy) else np.inf
            cols = []
            for n in names:
                k = changed_walls(prev[n], walls[n])
                kept[n] += k == 0 or len(prev[n].walls) == len(walls[n].walls)
                for d in AWAY_M:
                    away_changed[n, d] += front > d and k > 0
                cols.append(f"{len(walls[n].walls):17d} ({k:3d})")
            steps += 1
            print(f"{step:4d} {len(ijk):6d} {front:8.2f}  " + "  ".join(cols))
        prev_map, prev = vmap, walls
    for n in names:
        away = "; ".join(
            f"{away_changed[n, d]} of {steps} steps changed a wall with every changed cell over {d} m away"
            for d in AWAY_M
        )
        print(f"{n}: {away}; wall count kept in {kept[n]} of {steps}")


if __name__ == "__main__":
    main()
