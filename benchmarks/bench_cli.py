"""Command-line latency: the whole ``projscore query`` process on the 90 m^2 benchmark home.

The home of ``bench_serve.py`` (the generator's hypersim home 7) is written as a one-scene run folder and
scored (``projscore score``).  Then, each a fresh process, timed from start to exit:

- ``projscore query --search grid`` (``--rounds`` times; median and min), beside ``python -c pass`` and
  ``python -c "import numpy"`` in the same rounds, so the import floor of this machine is visible;
- ``projscore query --search pso`` after a fresh set-up: ``projscore warmup`` (which ``make setup`` runs) into an
  empty numba cache folder (``NUMBA_CACHE_DIR``), then the first and the second PSO query; and, in another
  empty cache, the first PSO query without the warmup (every kernel compiled inside it).

Targets: grid whole process <= 0.7 s; first PSO after a fresh set-up <= 5 s.  The slowest imports of one
grid query (``python -X importtime``) are listed, to show where the rest goes.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_cli.py [--work DIR] [--rounds 10] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_serve import SCENE, build_run  # noqa: E402

from projscore.config import Config  # noqa: E402
from projscore.io.scene_folder import SceneFolder  # noqa: E402


def run_process(args: list[str], env: dict[str, str]) -> float:
    """Seconds from start to exit of one process (which must succeed)."""
    t0 = time.perf_counter()
    subprocess.run(args, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def slowest_imports(args: list[str], env: dict[str, str], top: int = 8) -> list[tuple[str, float]]:
    """Top-level packages of one process by cumulative import time (seconds), from ``-X importtime``."""
    err = subprocess.run([args[0], "-X", "importtime", *args[1:]], env=env, check=True,
                         capture_output=True, text=True).stderr  # fmt: skip
    totals: dict[str, float] = {}
    for line in err.splitlines():
        if not line.startswith("import time:") or "|" not in line:
            continue
        _, cumulative, name = (part.strip() for part in line.split("|"))
        if not name.startswith(" ") and cumulative.isdigit():  # a top-level import (no indentation)
            root = name.split(".")[0]
            totals[root] = totals.get(root, 0.0) + int(cumulative) / 1e6
    return sorted(totals.items(), key=lambda kv: -kv[1])[:top]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, default=None, help="folder for the run (default: a temporary one)")
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="bench_cli_"))
    run = work / "run"
    env = dict(os.environ, PYTHONPATH=str(REPO))
    py = sys.executable
    cfg = Config()
    if not (run / SCENE / "map.npz").is_file():
        points, _, _ = build_run(run, cfg)
        # The profile, as build-maps records it (the walls stage reads it, and fingerprints the file).
        SceneFolder.at(run / SCENE).save_summary(
            {"dataset": SCENE.split("/")[0], "profile": SCENE.split("/")[0]}
        )
        (work / "near.json").write_text(json.dumps(list(points[0])))
    near = json.loads((work / "near.json").read_text())
    if not (run / SCENE / "scores.npz").is_file():
        print("scoring the benchmark home (once) ...", flush=True)
        subprocess.run([py, "-m", "projscore", "score", "--run", str(run)], env=env, check=True)
    query = [py, "-m", "projscore", "query", "--run", str(run), "--scene", SCENE,
             "--near", f"{near[0]:.3f},{near[1]:.3f}", "--radius", "3"]  # fmt: skip
    grid, bare, numpy_only = [], [], []
    for _ in range(args.rounds):
        bare.append(run_process([py, "-c", "pass"], env))
        numpy_only.append(run_process([py, "-c", "import numpy"], env))
        grid.append(run_process([*query, "--search", "grid"], env))
    with tempfile.TemporaryDirectory(prefix="numba_cache_") as cache:
        cold_env = dict(env, NUMBA_CACHE_DIR=cache)
        warmup = run_process([py, "-m", "projscore", "warmup"], cold_env)
        pso_first = run_process([*query, "--search", "pso"], cold_env)
        pso_second = run_process([*query, "--search", "pso"], cold_env)
    with tempfile.TemporaryDirectory(prefix="numba_cache_") as cache:
        pso_no_warmup = run_process([*query, "--search", "pso"], dict(env, NUMBA_CACHE_DIR=cache))
    result = {
        "scene": SCENE,
        "rounds": args.rounds,
        "grid_s": {"median": statistics.median(grid), "min": min(grid)},
        "python_pass_s": {"median": statistics.median(bare), "min": min(bare)},
        "import_numpy_s": {"median": statistics.median(numpy_only), "min": min(numpy_only)},
        "warmup_s": warmup,
        "pso_first_after_setup_s": pso_first,
        "pso_second_s": pso_second,
        "pso_first_without_warmup_s": pso_no_warmup,
        "grid_slowest_imports_s": slowest_imports([*query, "--search", "grid"], env),
    }
    print(f"grid query, whole process: median {result['grid_s']['median']:.2f} s, "
          f"min {result['grid_s']['min']:.2f} s (target <= 0.7 s)")  # fmt: skip
    print(f"  floor: python -c pass {result['python_pass_s']['median']:.2f} s, "
          f"import numpy {result['import_numpy_s']['median']:.2f} s")  # fmt: skip
    print("  slowest imports: " + ", ".join(f"{n} {s:.2f} s" for n, s in result["grid_slowest_imports_s"]))
    print(f"PSO query, first after a fresh set-up (projscore warmup {warmup:.1f} s into an empty numba cache): "
          f"{pso_first:.1f} s (target <= 5 s); second: {pso_second:.1f} s; "
          f"first without the warmup: {pso_no_warmup:.1f} s")  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
