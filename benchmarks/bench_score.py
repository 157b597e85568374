"""Pose-scoring speed: fast scorer vs reference, and per-pose time as the map grows.

Synthetic floors are built procedurally from square rooms on a grid, joined by
full-height doors in every shared wall, with a cabinet and a picture per room:
about 50, 200 and 800 m^2 (2 x 2, 4 x 4 and 8 x 8 rooms of 3.5 m).  Each goes
through the real pipeline: LabelledPoints -> build_voxel_map -> extract_walls
-> build_reach -> PoseScorer.  Open3D ray casting runs on one thread
(``score.raycast_threads = 1``) so the figures are per core.

Run: ``python benchmarks/bench_score.py [--out DIR]`` or ``projscore bench``.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from rooms import plane_lattice  # noqa: E402

from projscore.config import Config, ReachConfig, ScoreConfig, WallsConfig
from projscore.ndt import build_voxel_map
from projscore.reach import build_reach
from projscore.score import PoseScorer, score_grid
from projscore.score.reference import ReferenceScorer
from projscore.types import NYU40_CEILING, NYU40_FLOOR, NYU40_WALL, LabelledPoints
from projscore.walls import extract_walls

ROOM_M = 3.5
HEIGHT_M = 2.6
DOOR_M = 0.9
SPACING_M = 0.04


def _box(bounds, spacing):
    x0, y0, z0, x1, y1, z1 = bounds
    out = []
    for x in (x0, x1):
        u, v = plane_lattice(y0, y1, z0, z1, spacing)
        out.append(np.stack([np.full_like(u, x), u, v], 1))
    for y in (y0, y1):
        u, v = plane_lattice(x0, x1, z0, z1, spacing)
        out.append(np.stack([u, np.full_like(u, y), v], 1))
    u, v = plane_lattice(x0, x1, y0, y1, spacing)
    out.append(np.stack([u, v, np.full_like(u, z1)], 1))
    return np.concatenate(out)


def synthetic_floor(n: int, seed: int = 0) -> LabelledPoints:
    """An n x n grid of rooms (ROOM_M square) with doors between neighbours, a cabinet and a picture each."""
    rng = np.random.default_rng(seed)
    size = n * ROOM_M
    parts: list[tuple[np.ndarray, int, int]] = []
    inst = 1
    for axis in (0, 1):
        for i in range(n + 1):
            line = i * ROOM_M
            for j in range(n):
                lo, hi = j * ROOM_M, (j + 1) * ROOM_M
                spans = [(lo, hi)]
                if 0 < i < n:  # interior wall: a full-height door in the middle
                    mid = (lo + hi) / 2 + rng.uniform(-0.8, 0.8)
                    spans = [(lo, mid - DOOR_M / 2), (mid + DOOR_M / 2, hi)]
                for a, b in spans:
                    u, v = plane_lattice(a, b, 0.0, HEIGHT_M, SPACING_M)
                    w = np.full_like(u, line)
                    xyz = np.stack([w, u, v], 1) if axis == 0 else np.stack([u, w, v], 1)
                    parts.append((xyz, NYU40_WALL, inst))
                    inst += 1
    u, v = plane_lattice(0, size, 0, size, SPACING_M)
    parts.append((np.stack([u, v, np.zeros_like(u)], 1), NYU40_FLOOR, inst))
    parts.append((np.stack([u, v, np.full_like(u, HEIGHT_M)], 1), NYU40_CEILING, inst + 1))
    inst += 2
    for rx in range(n):
        for ry in range(n):
            x0, y0 = rx * ROOM_M, ry * ROOM_M
            cx = x0 + rng.uniform(0.9, ROOM_M - 1.9)
            parts.append((_box((cx, y0 + 0.05, 0.0, cx + 1.0, y0 + 0.55, 0.9), SPACING_M), 3, inst))
            px = x0 + rng.uniform(0.6, ROOM_M - 1.6)
            pic = _box((px, y0 + ROOM_M - 0.03, 1.0, px + 0.9, y0 + ROOM_M - 0.005, 1.6), SPACING_M)
            parts.append((pic, 11, inst + 1))
            inst += 2
    xyz = np.concatenate([p for p, _, _ in parts])
    sem = np.concatenate([np.full(len(p), s) for p, s, _ in parts])
    ins = np.concatenate([np.full(len(p), i) for p, _, i in parts])
    return LabelledPoints(xyz.astype(np.float32), sem, ins, scene_id=f"floor{n}x{n}", source="bench")


def _morphia_full_grid(cfg: Config) -> dict:
    """Full grid (0.2 m, 36 yaws) of a seeded synthetic MORPHIA-profile home, amortised ms per pose."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from check_reference import prepare, synthetic_points

    walls, reach = prepare(synthetic_points("morphia", 0, cfg.seed), cfg, "morphia")
    t0 = time.perf_counter()
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    setup_s = time.perf_counter() - t0
    scorer.best_per_yaw(*reach.start_xy, np.zeros(1))  # compile / warm up
    t0 = time.perf_counter()
    grid, _table = score_grid(scorer, cfg.score)
    full_s = time.perf_counter() - t0
    return {
        "walls": len(walls.walls),
        "reachable_m2": round(float(reach.reachable().sum()) * reach.grid.resolution**2, 1),
        "scorer_setup_s": round(setup_s, 3),
        "full_grid_poses": int(grid.score.size),
        "full_grid_s": round(full_s, 3),
        "ms_per_pose_full_grid": 1000 * full_s / grid.score.size,
    }


def _peak_rss_mb() -> float:
    kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb / 1024.0 if sys.platform != "darwin" else kb / 2**20


def _prepare(n: int, cfg: Config):
    t0 = time.perf_counter()
    vmap = build_voxel_map(synthetic_floor(n, cfg.seed))
    walls = extract_walls(vmap, cfg.walls, cfg.walls.alpha_for("scannet"), cfg.seed)
    reach = build_reach(vmap, cfg.reach)
    prep_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    return vmap, walls, reach, scorer, prep_s, time.perf_counter() - t0


def _sample_positions(reach, k: int, rng) -> np.ndarray:
    cells = np.argwhere(reach.reachable())
    pick = cells[rng.choice(len(cells), size=min(k, len(cells)), replace=False)]
    g = reach.grid
    return g.origin_xy + (pick[:, ::-1] + rng.uniform(0.1, 0.9, (len(pick), 2))) * g.resolution


def run(
    out_dir: Path | None = None, sizes=(2, 4, 8), sample_positions: int = 200, ref_positions: int = 4
) -> dict:
    cfg = Config(
        walls=WallsConfig(max_walls=400),
        reach=ReachConfig(),
        score=ScoreConfig(raycast_threads=1),
    )
    rng = np.random.default_rng(cfg.seed)
    yaws = 2 * np.pi * np.arange(cfg.score.angles) / cfg.score.angles
    result: dict = {"angles": cfg.score.angles, "step_m": cfg.score.step_m, "floors": []}
    for n in sizes:
        vmap, walls, reach, scorer, prep_s, setup_s = _prepare(n, cfg)
        pos = _sample_positions(reach, sample_positions, rng)
        for x, y in pos[:10]:  # compile / warm up every code path
            scorer.best_per_yaw(x, y, yaws)
        t0 = time.perf_counter()
        for x, y in pos:
            scorer.best_per_yaw(x, y, yaws)
        dt = time.perf_counter() - t0
        floor = {
            "rooms": n * n,
            "area_m2": round((n * ROOM_M) ** 2, 1),
            "cells": len(vmap),
            "walls": len(walls.walls),
            "obstacle_boxes": scorer.scene.n_boxes,
            "prepare_s": round(prep_s, 2),
            "scorer_setup_s": round(setup_s, 3),
            "sampled_positions": len(pos),
            "ms_per_pose_sampled": 1000 * dt / (len(pos) * len(yaws)),
        }
        if n == sizes[0]:
            # The full grid of the smallest floor (home-sized), and the reference on a few positions.
            t0 = time.perf_counter()
            grid, table = score_grid(scorer, cfg.score)
            full_s = time.perf_counter() - t0
            floor["full_grid_positions"] = int(np.prod(grid.score.shape[:2]))
            floor["full_grid_poses"] = int(grid.score.size)
            floor["full_grid_s"] = round(full_s, 3)
            floor["ms_per_pose_full_grid"] = 1000 * full_s / grid.score.size
            ref = ReferenceScorer(walls, reach, cfg.score, cfg.projector)
            rp = pos[:ref_positions]
            t0 = time.perf_counter()
            ref_out = [ref.score_position(x, y, yaws) for x, y in rp]
            ref_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            fast_out = [scorer.score_position(x, y, yaws) for x, y in rp]
            fast_s = time.perf_counter() - t0
            agree = sum(
                a.wall_id == b.wall_id and math.isclose(a.score, b.score, rel_tol=1e-5, abs_tol=1e-12)
                for fa, fb in zip(fast_out, ref_out)
                for a, b in zip(fa, fb)
            )
            floor["reference_ms_per_pose"] = 1000 * ref_s / (len(rp) * len(yaws))
            floor["fast_ms_per_pose_same_poses"] = 1000 * fast_s / (len(rp) * len(yaws))
            floor["reference_over_fast"] = ref_s / max(fast_s, 1e-12)
            floor["reference_agreement"] = f"{agree}/{len(rp) * len(yaws)}"
        result["floors"].append(floor)
        del vmap, walls, reach, scorer
    result["morphia_home"] = _morphia_full_grid(cfg)
    base = result["floors"][0]["ms_per_pose_sampled"]
    for f in result["floors"]:
        f["ratio_to_smallest"] = f["ms_per_pose_sampled"] / base
    result["peak_rss_mb"] = round(_peak_rss_mb(), 1)
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "bench_score.json").write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    return result


def format_result(result: dict) -> str:
    lines = []
    for f in result["floors"]:
        line = (
            f"{f['area_m2']:7.1f} m^2 {f['walls']:4d} walls {f['obstacle_boxes']:7d} boxes: "
            f"{f['ms_per_pose_sampled']:.4f} ms/pose ({f['sampled_positions']} positions x {result['angles']} yaws)"
            f", x{f['ratio_to_smallest']:.2f} of smallest"
        )
        lines.append(line)
        if "ms_per_pose_full_grid" in f:
            lines.append(
                f"    full grid {f['full_grid_poses']} poses in {f['full_grid_s']:.2f} s: "
                f"{f['ms_per_pose_full_grid']:.4f} ms/pose amortised"
            )
            lines.append(
                f"    reference {f['reference_ms_per_pose']:.2f} ms/pose vs fast {f['fast_ms_per_pose_same_poses']:.4f}"
                f" ms/pose: x{f['reference_over_fast']:.0f}; agreement {f['reference_agreement']}"
            )
    if "morphia_home" in result:
        m = result["morphia_home"]
        lines.append(
            f"synthetic MORPHIA home ({m['walls']} walls, {m['reachable_m2']} m^2 reachable): full grid "
            f"{m['full_grid_poses']} poses in {m['full_grid_s']:.2f} s: {m['ms_per_pose_full_grid']:.4f} ms/pose"
        )
    lines.append(f"peak memory {result['peak_rss_mb']} MB")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="Folder for bench_score.json.")
    args = ap.parse_args(argv)
    print(format_result(run(args.out)))


if __name__ == "__main__":
    main()
