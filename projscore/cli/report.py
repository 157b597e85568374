"""``projscore report``: the paper's studies as figures, CSV tables and report.md, from a run's artifacts.

Load the run (:func:`projscore.studies.loader.load_run`), compute the studies
(:func:`projscore.studies.run_studies.compute_studies`, with real scans'
precision/recall against the ground truth of their labelled points,
:func:`projscore.studies.dataset_points.real_scan_truths`),
render them (:func:`projscore.report.render.write_report`).
"""

from __future__ import annotations

import time
from pathlib import Path

import click

from ..environment import collect_environment
from ..errors import SceneError
from ..io.read_once import read_once
from ..report.render import write_report
from ..studies.dataset_points import real_scan_truths, scan_points_reader
from ..studies.loader import load_run
from ..studies.run_studies import compute_studies
from ._common import check_writable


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
@click.option(
    "--reference",
    "references",
    multiple=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="A scored run of real scans whose realism rows stand beside this run's (repeatable).",
)
@click.option(
    "--skip-broken",
    is_flag=True,
    default=False,
    help="Report the other scenes when some scene's artifacts cannot be read (each named on stderr).",
)
def command(
    run_dir: Path, out_dir: Path, points: tuple[str, ...], references: tuple[Path, ...], skip_broken: bool
) -> None:
    """Write Figure 3a/3b, precision/recall, the realism table, a score gallery, tables and report.md
    (never recomputes scores)."""
    t0 = time.perf_counter()
    check_writable(out_dir, "--out", is_dir=True)
    roots = _roots(points)
    with read_once():  # the studies share the artifacts they read
        run = load_run(run_dir)
        if run.skipped:
            if not skip_broken:
                key, reason = sorted(run.skipped.items())[0]
                raise SceneError(
                    f"{len(run.skipped)} scene(s) of {run_dir} cannot be read, first {key}: {reason} "
                    "(--skip-broken reports the others)"
                )
            for key, reason in sorted(run.skipped.items()):
                click.echo(f"report: skipping {key}: {reason}", err=True)
        truths = real_scan_truths(run, roots) if roots else None
        results = compute_studies(
            run,
            truths=truths,
            read_points=scan_points_reader(run.config, roots),
            reference_runs=list(references),
        )
        paths = write_report(results, out_dir, collect_environment())
    click.echo(f"report: {paths[-1]} ({time.perf_counter() - t0:.1f} s)")
