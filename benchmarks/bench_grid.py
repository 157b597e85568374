"""Grid scoring speed on one scored scene of a run: ms per reachable pose, this checkout against another.

Loads the scene's ``walls.npz``/``walls.json`` and ``reach.npz`` (the ``paper`` method's), builds the
scorer with Open3D on one thread (``score.raycast_threads = 1``; that build, the obstacle scenes, is the
score stage's set-up, timed too) and times :func:`score_grid` over the whole grid (0.2 m, 36 yaws).  With ``--other DIR`` (another checkout of projscore, e.g. today's main)
the two codes are timed alternately, each in its own process pinned to the same core (``taskset``), for
``--rounds`` rounds; the ratio per round is reported (of wall-clock seconds, and of the process's CPU
seconds, which other load on the machine disturbs less), with both grids checked equal.  Each code
compiles into its own fresh numba cache in an untimed first run (a cache left by older sources of an
imported module would otherwise be used: numba checks only the file that defines a function).

Run: ``python benchmarks/bench_grid.py --scene runs/synthetic/morphia/apartment_03 --other ../main``
(``--scene`` takes several scenes: each is timed in its own rounds).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def time_grid(scene: Path) -> dict:
    """Score the scene's whole grid once (after a warm-up position); seconds, poses and a digest."""
    import numpy as np

    from projscore.config import Config
    from projscore.io.reach import load_reach
    from projscore.io.walls import load_walls
    from projscore.score import PoseScorer, reachable_positions, score_grid

    cfg = Config()
    score_cfg = dataclasses.replace(cfg.score, raycast_threads=1)
    walls, reach = load_walls(scene), load_reach(scene / "reach.npz")
    PoseScorer(walls, reach, score_cfg, cfg.projector)  # the set-up's compiled kernels, warm
    s0, sc0 = time.perf_counter(), time.process_time()
    scorer = PoseScorer(walls, reach, score_cfg, cfg.projector)
    setup, setup_cpu = time.perf_counter() - s0, time.process_time() - sc0
    scorer.best_per_yaw(*reach.start_xy, np.zeros(1))  # compile / warm up
    t0, c0 = time.perf_counter(), time.process_time()
    grid, table = score_grid(scorer, score_cfg)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    poses = int(reachable_positions(grid, reach).sum()) * grid.yaw_rad.size
    digest = hashlib.sha256(grid.score.tobytes() + grid.wall_id.tobytes()).hexdigest()[:16]
    return {"seconds": seconds, "cpu_seconds": cpu, "reachable_poses": poses,
            "ms_per_reachable_pose": 1000 * seconds / poses, "cpu_ms_per_reachable_pose": 1000 * cpu / poses,
            "surfaces": len(table), "digest": digest, "setup_seconds": setup,
            "setup_cpu_seconds": setup_cpu}  # fmt: skip


def _child(code_dir: Path, scene: Path, core: int, cache: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(code_dir), NUMBA_CACHE_DIR=str(cache))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--scene", str(scene), "--child"]
    if shutil.which("taskset"):
        cmd = ["taskset", "-c", str(core), *cmd]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True, cwd=code_dir)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--scene", type=Path, nargs="+", required=True, help="scored scene folders (walls, reach)"
    )
    ap.add_argument("--other", type=Path, default=None, help="another projscore checkout to compare with")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--core", type=int, default=0, help="the CPU core both codes are pinned to")
    ap.add_argument("--out", type=Path, default=None, help="write bench_grid.json here")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(time_grid(args.scene[0].resolve())))
        return
    codes = {"this": REPO} | ({"other": args.other.resolve()} if args.other else {})
    results = []
    with tempfile.TemporaryDirectory(prefix="bench-grid-") as tmp:
        caches = {name: Path(tmp) / name for name in codes}
        for name in codes:  # compile into the fresh caches, untimed
            _child(codes[name], args.scene[0].resolve(), args.core, caches[name])
        for scene in (s.resolve() for s in args.scene):
            print(scene, flush=True)
            results.append(_rounds(scene, codes, caches, args))
    result = results[0] if len(results) == 1 else {"scenes": results}
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench_grid.json").write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")


def _rounds(scene: Path, codes: dict[str, Path], caches: dict[str, Path], args) -> dict:
    """Alternating rounds of the codes on one scene; the result with the median ratios."""
    rounds = []
    for r in range(args.rounds):
        order = list(codes) if r % 2 == 0 else list(codes)[::-1]
        res = {name: _child(codes[name], scene, args.core, caches[name]) for name in order}
        rounds.append(res)
        line = "  ".join(
            f"{n} {res[n]['ms_per_reachable_pose']:.4f} ms ({res[n]['cpu_ms_per_reachable_pose']:.4f} cpu)"
            f" set-up {res[n]['setup_cpu_seconds']:.2f} s cpu"
            for n in codes
        )
        if "other" in res:
            if res["this"]["digest"] != res["other"]["digest"]:
                raise SystemExit(f"{scene} round {r}: the two codes give different grids")
            line += f"  ratio other/this {res['other']['seconds'] / res['this']['seconds']:.2f}"
            line += f" ({res['other']['cpu_seconds'] / res['this']['cpu_seconds']:.2f} cpu"
            line += (
                f", set-up {res['other']['setup_cpu_seconds'] / res['this']['setup_cpu_seconds']:.2f} cpu)"
            )
        print(f"round {r}: {line}", flush=True)
    result = {"scene": str(scene), "rounds": rounds}
    if "other" in codes:
        for key, name in (
            ("seconds", "median_ratio_other_over_this"),
            ("cpu_seconds", "median_cpu_ratio_other_over_this"),
            ("setup_cpu_seconds", "median_setup_cpu_ratio_other_over_this"),
        ):
            result[name] = statistics.median(x["other"][key] / x["this"][key] for x in rounds)
        print(
            f"median ratio other/this: {result['median_ratio_other_over_this']:.2f} "
            f"({result['median_cpu_ratio_other_over_this']:.2f} cpu; set-up "
            f"{result['median_setup_cpu_ratio_other_over_this']:.2f} cpu)"
        )
    return result


if __name__ == "__main__":
    main()
