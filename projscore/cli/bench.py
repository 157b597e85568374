"""``projscore bench``: the pose-scoring speed benchmark (``benchmarks/bench_score.py``)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import click

from ..errors import InputError

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_score.py"


def _load_bench():
    if not BENCH.is_file():
        raise InputError(f"{BENCH}: benchmark script not found (it ships with the source tree)")
    spec = importlib.util.spec_from_file_location("bench_score", BENCH)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


@click.command("bench")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder for bench_score.json (default: print only).")  # fmt: skip
@click.option("--quick", is_flag=True, default=False, help="Only the two smaller floors, fewer positions.")
def command(out_dir, quick) -> None:
    """Time the fast scorer and the reference on the same poses, and per-pose time as maps grow."""
    bench = _load_bench()
    kwargs = {"sizes": (2, 4), "sample_positions": 50, "ref_positions": 2} if quick else {}
    click.echo(bench.format_result(bench.run(out_dir, **kwargs)))
