"""``projscore report``: the paper's studies as figures, CSV tables and report.md, from a run's artifacts."""

from __future__ import annotations

import time
from pathlib import Path

import click

from ..report.render import build_report


def _roots(values: tuple[str, ...]) -> dict[str, Path]:
    out = {}
    for v in values:
        name, sep, root = v.partition("=")
        if not sep or not name or not root:
            raise click.BadParameter(f"expected DATASET=ROOT, got {v!r}", param_hint="--points")
        out[name] = Path(root)
    return out


@click.command("report")
@click.option(
    "--run", "run_dir", required=True, type=click.Path(file_okay=False, path_type=Path), help="Run folder."
)
@click.option(
    "--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path), help="Output folder."
)
@click.option(
    "--points",
    multiple=True,
    metavar="DATASET=ROOT",
    help="Dataset root of a run dataset without synthetic ground truth: precision/recall from its labelled points.",
)
def command(run_dir: Path, out_dir: Path, points: tuple[str, ...]) -> None:
    """Write Figure 3a/3b, precision/recall, a score gallery, tables and report.md (never recomputes scores)."""
    t0 = time.perf_counter()
    path = build_report(run_dir, out_dir, points_roots=_roots(points) or None)
    click.echo(f"report: {path} ({time.perf_counter() - t0:.1f} s)")
