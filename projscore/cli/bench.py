"""``projscore bench``: run the speed benchmarks in ``benchmarks/`` (one process each, one core each).

Speed is measured here, not in timed tests.  Each benchmark is a script of the
source tree; ``--only`` picks some, ``--out`` collects their JSON figures.
Figures are single runs on a shared machine: compare ratios measured in one run.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import click

from ..errors import InputError

BENCH_DIR = Path(__file__).resolve().parents[2] / "benchmarks"
BENCHMARKS: dict[str, tuple[str, bool]] = {
    "ndt": ("bench_ndt.py", True),
    "walls-reach": ("bench_walls_reach.py", False),
    "score": ("bench_score.py", True),
    "reference": ("check_reference.py", True),
    "query": ("bench_query.py", False),
    "batch": ("bench_batch.py", False),
    "throughput": ("bench_suite_throughput.py", True),
    "methods": ("bench_methods.py", True),
    "live": ("bench_live.py", True),
}
"""name -> (script, whether it takes ``--out DIR``)."""


@click.command("bench")
@click.option(
    "--only",
    "names",
    multiple=True,
    type=click.Choice(sorted(BENCHMARKS)),
    help="Run only these benchmarks (repeatable; default: ndt, walls-reach, score).",
)
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder for the benchmarks' JSON figures (default: print only).")  # fmt: skip
def command(names, out_dir) -> None:
    """Time the NDT build, wall extraction + reachability, and the pose scorer (fast vs reference, map growth)."""
    names = names or ("ndt", "walls-reach", "score")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
    failed = []
    for name in names:
        script, takes_out = BENCHMARKS[name]
        path = BENCH_DIR / script
        if not path.is_file():
            raise InputError(f"{path}: benchmark script not found (benchmarks ship with the source tree)")
        args = [sys.executable, str(path)]
        if takes_out and out_dir is not None:
            args += ["--out", str(out_dir)]
        click.echo(f"== {name}: {script}")
        if subprocess.run(args, env=env).returncode != 0:
            failed.append(name)
    if failed:
        raise InputError(f"benchmark(s) failed: {', '.join(failed)}")
