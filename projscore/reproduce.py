"""``make reproduce``: the paper's whole study, end to end.

By default on the bundled synthetic suite (generated on first use into
``datasets/synthetic``): synth -> build-maps (hypersim, scannet and morphia
profiles, read by the real adapters) -> score -> report.  With
``--datasets "scannet=/data/scannet hypersim=/data/hypersim"`` it runs the same
stages on real dataset roots instead.  Each step is the public command, so the
run is exactly what a user would get by typing them.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

SYNTH_PROFILES = ("hypersim", "scannet", "morphia")


def _call(args: list[str], workers: int) -> int:
    from .cli import cli
    from .cli._batch import INTERRUPTED

    name = args[0]
    command = cli.get_command(None, name)
    if workers and any(p.name == "workers" for p in command.params):
        args = [*args, "--workers", str(workers)]
    click.echo(f"\n$ projscore {' '.join(args)}")
    try:
        cli.main(args, prog_name="projscore", standalone_mode=False)
    except SystemExit as stop:
        if stop.code == INTERRUPTED:  # Ctrl-C stops the whole study, not only this stage
            raise
        return int(stop.code or 0)
    except click.ClickException as err:
        err.show()
        return 1
    return 0


def _warp_example_scene(run_dir: Path) -> tuple[str, tuple[float, float]] | None:
    """The first scored scene (MORPHIA-like first) and its start position, for the warp example."""
    from .errors import ProjscoreError
    from .io.reach import load_reach
    from .io.scores import load_score_grid

    scored = sorted(run_dir.glob("*/*/scores.npz"), key=lambda p: (p.parent.parent.name != "morphia", str(p)))
    for path in scored:
        try:
            if not load_score_grid(path).score.any():
                continue  # nothing to project on in this scene
            reach = load_reach(path.parent / "reach.npz")
        except ProjscoreError:
            continue
        return f"{path.parent.parent.name}/{path.parent.name}", (
            float(reach.start_xy[0]),
            float(reach.start_xy[1]),
        )
    return None


def _parse_datasets(text: str) -> list[tuple[str, Path]]:
    pairs = []
    for item in text.split():
        if "=" not in item:
            raise click.BadParameter(f"expected NAME=ROOT, got {item!r}", param_hint="--datasets")
        name, root = item.split("=", 1)
        pairs.append((name, Path(root)))
    return pairs


@click.command()
@click.option("--run", "run_dir", type=click.Path(path_type=Path), default=Path("runs/synthetic"))
@click.option("--out", "out_dir", type=click.Path(path_type=Path), default=Path("results/synthetic"))
@click.option("--synth", "synth_dir", type=click.Path(path_type=Path), default=Path("datasets/synthetic"))
@click.option("--datasets", default="", help='Real dataset roots: "scannet=/data/scannet hypersim=/data/h".')
@click.option("--workers", type=int, default=2, help="Parallel worker processes.")
@click.option("--config", "config_path", default=None, help="Config YAML for every stage.")
def main(
    run_dir: Path, out_dir: Path, synth_dir: Path, datasets: str, workers: int, config_path: str | None
) -> None:
    """Run the whole study and write the report."""
    t0 = time.perf_counter()
    extra = ["--config", config_path] if config_path else []
    if datasets:
        roots = _parse_datasets(datasets)
    else:
        if _call(["synth", "--suite", "default", "--out", str(synth_dir), *extra], workers) != 0:
            sys.exit("reproduce: generating the synthetic suite failed")
        roots = [(p, synth_dir / p) for p in SYNTH_PROFILES]
    failures = 0
    for name, root in roots:
        failures += (
            _call(
                ["build-maps", "--dataset", name, "--root", str(root), "--out", str(run_dir), *extra], workers
            )
            != 0
        )
    failures += _call(["score", "--run", str(run_dir), *extra], workers) != 0
    if _call(["report", "--run", str(run_dir), "--out", str(out_dir)], 0) != 0:
        sys.exit("reproduce: the report failed")
    example = _warp_example_scene(run_dir)
    if example is not None:
        scene, (x, y) = example
        args = [
            "warp",
            "--run",
            str(run_dir),
            "--scene",
            scene,
            "--near",
            f"{x:.2f},{y:.2f}",
            "--radius",
            "3",
        ]
        failures += _call([*args, "--out", str(out_dir / "warp_example"), *extra], 0) != 0
    minutes = (time.perf_counter() - t0) / 60
    note = (
        f" ({failures} stage(s) reported failed scenes; see projscore status --run {run_dir})"
        if failures
        else ""
    )
    click.echo(f"\nreproduce: done in {minutes:.1f} min{note}. Report: {out_dir / 'report.md'}")


if __name__ == "__main__":
    main()
