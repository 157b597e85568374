"""Query benchmark: PSO with live scoring against the brute-force grid optimum.

For random queries (a reachable query point, radius uniform in [1, 5] m) it
compares the best score PSO finds with at most ``--max-evals`` score
evaluations to the best precomputed grid score in the same disc, and reports
the latency of both methods.  Must show (issue): PSO reaches >= 95 % of the
grid optimum in >= 95 % of the queries with <= 1000 evaluations.

Scene: ``--run RUN --scene DATASET/SCENE`` uses a scored run folder
(walls, reach.npz, scores.npz, surfaces.parquet; the run's scores must come
from the default config, which the live scorer uses too); without it a furnished box room (the test
fixture ``tests/rooms.py``) is built and scored in memory.

    .venv/bin/python benchmarks/bench_query.py --queries 200 [--run RUN --scene DATASET/SCENE] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from projscore.config import Config  # noqa: E402
from projscore.query import best_pose_grid, best_pose_pso  # noqa: E402
from projscore.score import PoseScorer, score_grid  # noqa: E402


def furnished_room(cfg: Config):
    """A 6 x 4.5 m room with a cabinet, a picture, a table and a shelf; walls, reach, scores."""
    from rooms import Box, box_room

    from projscore.ndt import build_voxel_map
    from projscore.reach import build_reach
    from projscore.walls import extract_walls

    objects = [
        Box((2.0, 4.0, 0.0, 3.5, 4.5, 0.9), 3, 10),
        Box((5.97, 1.5, 1.0, 6.0, 2.5, 1.8), 11, 11),
        Box((2.5, 1.8, 0.0, 3.2, 2.5, 0.75), 7, 12),
        Box((0.0, 0.5, 0.0, 0.4, 1.7, 2.0), 10, 13),
    ]
    pts = box_room(size=(6.0, 4.5, 2.6), spacing=0.03, objects=objects)
    vmap = build_voxel_map(pts, cfg.ndt)
    walls = extract_walls(vmap, cfg.walls, cfg.walls.alpha_for("scannet"), cfg.seed)
    reach = build_reach(vmap, cfg.reach)
    return walls, reach


def load_scene(run: Path, scene: str, cfg: Config):
    from projscore.io.reach import load_reach
    from projscore.io.walls import load_walls

    folder = run / scene
    return load_walls(folder), load_reach(folder / "reach.npz")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--max-evals", type=int, default=1000)
    ap.add_argument("--run", type=Path, default=None)
    ap.add_argument("--scene", default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    cfg = Config(seed=args.seed)
    if args.run is not None:
        walls, reach = load_scene(args.run, args.scene, cfg)
    else:
        walls, reach = furnished_room(cfg)
    scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    t0 = time.perf_counter()
    if args.run is not None and (args.run / args.scene / "scores.npz").is_file():
        from projscore.io.scores import load_score_grid, load_surfaces

        grid = load_score_grid(args.run / args.scene / "scores.npz")
        surfaces = load_surfaces(args.run / args.scene / "surfaces.parquet")
        print(f"grid: {grid.score.shape} poses loaded from the run; best {grid.score.max():.3f} m^2")
    else:
        grid, surfaces = score_grid(scorer, cfg.score)
        print(f"grid: {grid.score.shape} poses scored in {time.perf_counter() - t0:.1f} s")
    grid_s = time.perf_counter() - t0

    rng = np.random.default_rng(args.seed)
    xs, ys = reach.grid.cell_centers()
    ok = reach.reachable()
    cand = np.stack([xs[ok], ys[ok]], 1)
    rows = []
    for q in range(args.queries):
        near = cand[rng.integers(len(cand))]
        radius = float(rng.uniform(1.0, 5.0))
        g = best_pose_grid(grid, surfaces, (near[0], near[1]), radius, reach, None, cfg.query, cfg.projector)
        p = best_pose_pso(
            scorer,
            (near[0], near[1]),
            radius,
            cfg.query,
            cfg.projector,
            seed=args.seed + q,
            max_evaluations=args.max_evals,
        )
        ratio = (p.score / g.score) if g.score > 0 else float("nan")
        rows.append(
            {
                "near": near.tolist(),
                "radius_m": radius,
                "grid_score": g.score,
                "pso_score": p.score,
                "ratio": ratio,
                "pso_evaluations": p.evaluations,
                "grid_s": g.seconds,
                "pso_s": p.seconds,
            }
        )
        if (q + 1) % 20 == 0:
            done = [r["ratio"] for r in rows if np.isfinite(r["ratio"])]
            print(
                f"{q + 1} queries: {np.mean(np.array(done) >= 0.95) * 100:.1f} % at >= 95 % of grid optimum"
            )
    ratios = np.array([r["ratio"] for r in rows])
    valid = np.isfinite(ratios)
    hit = float(np.mean(ratios[valid] >= 0.95)) if valid.any() else float("nan")
    summary = {
        "queries": len(rows),
        "queries_with_grid_score": int(valid.sum()),
        "fraction_pso_ge_95pct": hit,
        "median_ratio": float(np.median(ratios[valid])) if valid.any() else float("nan"),
        "min_ratio": float(np.min(ratios[valid])) if valid.any() else float("nan"),
        "max_pso_evaluations": int(max(r["pso_evaluations"] for r in rows)),
        "grid_latency_ms_median": 1000 * float(np.median([r["grid_s"] for r in rows])),
        "pso_latency_s_median": float(np.median([r["pso_s"] for r in rows])),
        "pso_latency_s_p95": float(np.percentile([r["pso_s"] for r in rows], 95)),
        "grid_precompute_s": grid_s,
    }
    print(json.dumps(summary, indent=2))
    if args.json:
        args.json.write_text(json.dumps({"summary": summary, "queries": rows}, indent=2) + "\n")
    verdict = "PASS" if hit >= 0.95 and summary["max_pso_evaluations"] <= args.max_evals else "FAIL"
    print(f"{verdict}: PSO >= 95 % of the grid optimum in {hit * 100:.1f} % of queries (need >= 95 %)")


if __name__ == "__main__":
    main()
