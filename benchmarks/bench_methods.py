"""Time per pose of every scoring method, side by side on the same homes.

For seeded synthetic homes of the generator's profiles (mesh sampled into
labelled points, as ``check_reference.py`` does) the voxel map and the
reachability map are built once; then, per method of
:data:`projscore.methods.METHODS`: its walls (``Method.extract``), its scorer
(``PoseScorer`` under ``Method.configure``) and the full grid (0.2 m,
36 yaws); then ``paper`` and the methods on its walls scored in one pass against each alone (walls
extracted once, scorers set up and grids scored both ways; ``alone_over_shared``).  The methods run in alternating order over ``--rounds`` rounds, so
each ratio to ``paper`` is taken within one round on the same machine load;
the median over rounds is reported.  Open3D ray casting runs on one thread.

Run: ``python benchmarks/bench_methods.py [--out DIR] [--methods paper,2d-map]`` or
``projscore bench --only methods``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from check_reference import synthetic_points  # noqa: E402

from projscore.config import Config, ScoreConfig
from projscore.methods import DEFAULT_METHOD, METHODS, get_method
from projscore.ndt import build_voxel_map
from projscore.reach import build_reach
from projscore.score import PoseScorer, SharedWalls, grid_spec, reachable_positions, score_grid, score_grids

PROFILES = ("scannet", "hypersim", "morphia")


def time_method(method: str, vmap, reach, cfg: Config, profile: str) -> dict:
    """Walls, scorer set-up and the full grid of one method on one home, seconds and ms per pose."""
    m = get_method(method)
    mcfg = m.configure(cfg)
    t0 = time.perf_counter()
    walls = m.extract(vmap, mcfg, mcfg.walls.alpha_for(profile))
    walls_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    scorer = PoseScorer(walls, reach, mcfg.score, mcfg.projector)
    setup_s = time.perf_counter() - t0
    scorer.best_per_yaw(*reach.start_xy, np.zeros(1))  # compile / warm up
    t0 = time.perf_counter()
    grid, _ = score_grid(scorer, mcfg.score)
    grid_s = time.perf_counter() - t0
    reachable = int(reachable_positions(grid, reach).sum()) * grid.score.shape[2]
    return {
        "walls": len(walls.walls),
        "walls_s": walls_s,
        "setup_s": setup_s,
        "grid_s": grid_s,
        "poses": int(grid.score.size),
        "reachable_poses": reachable,
        "ms_per_pose": 1000 * grid_s / grid.score.size,
        "ms_per_reachable_pose": 1000 * grid_s / max(reachable, 1),
    }


def time_shared(group: list[str], vmap, reach, cfg: Config, profile: str) -> dict:
    """The methods of ``group`` (paper and the methods on its walls) scored in one pass
    (:func:`score_grids` over scorers on one :class:`SharedWalls`) and each alone, from the walls on;
    seconds of each way and whether every grid is the same."""
    configs = [get_method(m).configure(cfg) for m in group]
    walls = get_method(DEFAULT_METHOD).extract(vmap, configs[0], configs[0].walls.alpha_for(profile))
    t0 = time.perf_counter()
    alone = []
    for c in configs:
        alone.append(score_grid(PoseScorer(walls, reach, c.score, c.projector), c.score)[0])
    alone_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    shared = SharedWalls(walls)
    scorers = [PoseScorer(walls, reach, c.score, c.projector, shared=shared) for c in configs]
    together = score_grids(scorers, cfg.score)
    shared_s = time.perf_counter() - t0
    same = all(
        a.score.tobytes() == b.score.tobytes() and a.wall_id.tobytes() == b.wall_id.tobytes()
        for a, (b, _, _) in zip(alone, together)
    )
    return {"alone_s": alone_s, "shared_s": shared_s, "same_grids": same}


def run(out_dir: Path | None = None, methods=tuple(METHODS), rounds: int = 3) -> dict:
    cfg = dataclasses.replace(Config(), score=ScoreConfig(raycast_threads=1))
    methods = [DEFAULT_METHOD, *[m for m in methods if m != DEFAULT_METHOD]]
    result: dict = {"rounds": rounds, "angles": cfg.score.angles, "step_m": cfg.score.step_m, "homes": []}
    for profile in PROFILES:
        vmap = build_voxel_map(synthetic_points(profile, 0, cfg.seed))
        reach = build_reach(vmap, cfg.reach)
        _, (h, w) = grid_spec(reach, cfg.score.step_m)
        runs: dict[str, list[dict]] = {m: [] for m in methods}
        for r in range(rounds):
            order = methods if r % 2 == 0 else methods[::-1]
            for m in order:
                runs[m].append(time_method(m, vmap, reach, cfg, profile))
        home = {"profile": profile, "grid_positions": h * w, "methods": {}}
        group = [m for m in methods if m == DEFAULT_METHOD or get_method(m).scores_paper_walls]
        if len(group) > 1:
            shared = [time_shared(group, vmap, reach, cfg, profile) for _ in range(rounds)]
            home["shared_pass"] = {
                "methods": group,
                "alone_s": statistics.median(x["alone_s"] for x in shared),
                "shared_s": statistics.median(x["shared_s"] for x in shared),
                "alone_over_shared": statistics.median(x["alone_s"] / x["shared_s"] for x in shared),
                "same_grids": all(x["same_grids"] for x in shared),
            }
        for m in methods:
            per_round = [x["ms_per_reachable_pose"] for x in runs[m]]
            ratios = [a["grid_s"] / max(b["grid_s"], 1e-12) for a, b in zip(runs[m], runs[DEFAULT_METHOD])]
            home["methods"][m] = {
                **{k: runs[m][-1][k] for k in ("walls", "poses", "reachable_poses")},
                "walls_s": statistics.median(x["walls_s"] for x in runs[m]),
                "setup_s": statistics.median(x["setup_s"] for x in runs[m]),
                "ms_per_pose": statistics.median(x["ms_per_pose"] for x in runs[m]),
                "ms_per_reachable_pose": statistics.median(per_round),
                "grid_time_over_paper": statistics.median(ratios),
            }
        result["homes"].append(home)
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "bench_methods.json").write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    return result


def format_result(result: dict) -> str:
    lines = [f"full grid {result['step_m']} m x {result['angles']} yaws, median of {result['rounds']} rounds"]
    for home in result["homes"]:
        lines.append(f"{home['profile']} home ({home['grid_positions']} grid positions):")
        for m, f in home["methods"].items():
            lines.append(
                f"  {m:13s} {f['walls']:3d} walls  walls {f['walls_s']:.3f} s  setup {f['setup_s']:.3f} s  "
                f"{f['ms_per_reachable_pose']:.4f} ms/reachable pose  x{f['grid_time_over_paper']:.2f} of paper"
            )
        if "shared_pass" in home:
            sp = home["shared_pass"]
            lines.append(
                f"  one pass of {', '.join(sp['methods'])}: {sp['shared_s']:.2f} s against {sp['alone_s']:.2f} s "
                f"alone (x{sp['alone_over_shared']:.2f}), grids {'identical' if sp['same_grids'] else 'DIFFER'}"
            )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="write bench_methods.json here")
    ap.add_argument("--methods", default=",".join(METHODS), help="comma-separated methods (paper always)")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    print(format_result(run(args.out, tuple(args.methods.split(",")), args.rounds)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
