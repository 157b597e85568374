"""``make reproduce``: the paper's whole study, end to end.

By default on the bundled synthetic suite (generated on first use into
``datasets/synthetic``): synth -> build-maps (hypersim, scannet and morphia
profiles, read by the real adapters) -> score (after walls and reach) ->
report, then one warp example.  With
``--datasets "scannet=/data/scannet hypersim=/data/hypersim"`` it runs the same
stages on real dataset roots instead.  Each step calls the library function
the command of the same name calls, with one config and one Dask session for
the whole study; the warp example runs the ``projscore warp`` command.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import click

from .config import Config, load_config
from .errors import ProjscoreError
from .pipeline.engine import DaskSession, StageReport, run_stage
from .pipeline.graph import run_pipeline
from .pipeline.lock import run_lock
from .pipeline.run_config import write_run_config
from .pipeline.stages import build_maps, find_scene_tasks
from .pipeline.stages.synth import run_synth
from .synth.suite import plan_suite

SYNTH_PROFILES = ("hypersim", "scannet", "morphia")
INTERRUPTED = 130
"""Exit code after Ctrl-C (128 + SIGINT)."""


def _print(report: StageReport) -> None:
    click.echo(report.summary())
    for key in sorted(report.failed):
        click.echo(f"  {key}: {report.failed[key]}", err=True)


def _warp_example_scene(run_dir: Path) -> tuple[str, tuple[float, float]] | None:
    """The first scored scene (MORPHIA-like first) and its start position, for the warp example."""
    from .io.reach import load_reach
    from .io.scene_folder import SceneFolder
    from .io.scores import load_score_grid

    scored = sorted(run_dir.glob("*/*/scores.npz"), key=lambda p: (p.parent.parent.name != "morphia", str(p)))
    for path in scored:
        folder = SceneFolder.at(path.parent)
        try:
            if not load_score_grid(folder.path("scores")).score.any():
                continue  # nothing to project on in this scene
            reach = load_reach(folder.path("reach"))
        except ProjscoreError:
            continue
        return folder.key, (float(reach.start_xy[0]), float(reach.start_xy[1]))
    return None


def _parse_datasets(text: str) -> list[tuple[str, Path]]:
    pairs = []
    for item in text.split():
        if "=" not in item:
            raise click.BadParameter(f"expected NAME=ROOT, got {item!r}", param_hint="--datasets")
        name, root = item.split("=", 1)
        pairs.append((name, Path(root)))
    return pairs


def _warp_example(run_dir: Path, out_dir: Path, config_path: str | None) -> int:
    """``projscore warp`` for the best pose near the start of the first scored scene (0: nothing to do)."""
    example = _warp_example_scene(run_dir)
    if example is None:
        return 0
    scene, (x, y) = example
    args = ["warp", "--run", str(run_dir), "--scene", scene, "--near", f"{x:.2f},{y:.2f}", "--radius", "3"]
    args += ["--out", str(out_dir / "warp_example")] + (["--config", config_path] if config_path else [])
    click.echo(f"\n$ projscore {' '.join(args)}")
    return subprocess.run([sys.executable, "-m", "projscore", *args], check=False).returncode


def run_study(
    run_dir: Path, out_dir: Path, roots: list[tuple[str, Path]], config: Config, session: DaskSession
) -> int:
    """build-maps of every root, score (after the stages it needs), the report; returns the failed stage count."""
    from .report.render import build_report

    failures = 0
    with run_lock(run_dir):
        write_run_config(run_dir, config)
        for name, root in roots:
            click.echo(f"\nreproduce: build-maps --dataset {name} --root {root}")
            tasks = build_maps.scene_tasks(name, root, run_dir)
            report = run_stage(build_maps.STAGE, tasks, config, run_dir=run_dir, session=session)
            _print(report)
            failures += not report.ok
        click.echo("\nreproduce: score (walls and reach first)")
        reports = run_pipeline(
            ["score"], find_scene_tasks(run_dir), config, run_dir=run_dir, session=session, on_report=_print
        )
        failures += not reports[-1].ok
        click.echo("\nreproduce: report")
        click.echo(f"report: {build_report(run_dir, out_dir)}")
    return failures


@click.command()
@click.option("--run", "run_dir", type=click.Path(path_type=Path), default=Path("runs/synthetic"))
@click.option("--out", "out_dir", type=click.Path(path_type=Path), default=Path("results/synthetic"))
@click.option("--synth", "synth_dir", type=click.Path(path_type=Path), default=Path("datasets/synthetic"))
@click.option("--datasets", default="", help='Real dataset roots: "scannet=/data/scannet hypersim=/data/h".')
@click.option("--workers", type=click.IntRange(min=1), default=2, help="Parallel worker processes.")
@click.option("--config", "config_path", default=None, help="Config YAML for every stage.")
def main(
    run_dir: Path, out_dir: Path, synth_dir: Path, datasets: str, workers: int, config_path: str | None
) -> None:
    """Run the whole study and write the report."""
    t0 = time.perf_counter()
    try:
        config = load_config(config_path, {"batch.workers": workers})
        roots = _parse_datasets(datasets) if datasets else [(p, synth_dir / p) for p in SYNTH_PROFILES]
        with DaskSession(workers, config.batch.scheduler, "projscore.pipeline.stages.score") as session:
            if not datasets:
                click.echo(f"reproduce: synth --suite default --out {synth_dir}")
                report = run_synth(plan_suite("default", config.seed), synth_dir, config, session=session)
                click.echo(f"synth: {len(report.done)} written, {len(report.skipped)} already complete")
                if not report.ok:
                    _print(report)
                    sys.exit("reproduce: generating the synthetic suite failed")
            failures = run_study(run_dir, out_dir, roots, config, session)
        failures += _warp_example(run_dir, out_dir, config_path) != 0
    except KeyboardInterrupt:
        click.echo("\nreproduce: interrupted; the same command resumes the study", err=True)
        sys.exit(INTERRUPTED)
    except ProjscoreError as err:
        sys.exit(f"reproduce: error: {err}")
    minutes = (time.perf_counter() - t0) / 60
    note = (
        f" ({failures} step(s) reported failed scenes; see projscore status --run {run_dir})"
        if failures
        else ""
    )
    click.echo(f"\nreproduce: done in {minutes:.1f} min{note}. Report: {out_dir / 'report.md'}")


if __name__ == "__main__":
    main()
