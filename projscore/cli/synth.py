"""``projscore synth``: generate synthetic homes with ground truth in the native dataset layouts."""

from __future__ import annotations

from pathlib import Path

import click

from ..errors import ConfigError
from ..pipeline.stages.synth import run_synth
from ..synth.generator import PROFILES
from ..synth.suite import plan, plan_suite
from ._batch import INTERRUPTED
from ._common import config_option, resolve_config, seed_option


@click.command("synth")
@click.option("--profile", type=click.Choice(PROFILES), default=None, help="Dataset profile to imitate.")
@click.option(
    "--scenes",
    type=click.IntRange(min=1, max=10000),
    default=3,
    show_default=True,
    help="Number of scenes of --profile.",
)
@click.option("--suite", type=click.Choice(["default"]), default=None, help="A named suite (all profiles).")
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("datasets/synthetic"),
    show_default=True,
    help="Output root; scenes go to OUT/<profile>/<scene> (build-maps --root OUT/<profile>).",
)
@click.option(
    "--workers",
    type=click.IntRange(min=1, max=256),
    default=1,
    show_default=True,
    help="1 = serial; N > 1 = a local Dask cluster of N worker processes.",
)
@click.option("--force", is_flag=True, help="Regenerate scenes that are already complete.")
@click.option(
    "--pictures",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Also write a PNG (top view + rendered view) of the first scene of each profile into this folder.",
)
@seed_option
@config_option
def command(profile, scenes, suite, out, workers, force, pictures, seed, config_path) -> None:
    """Write synthetic scenes (mesh/scan/renders + ground_truth.json) as OUT/<profile>/<scene>."""
    cfg = resolve_config(config_path, {"seed": seed})
    if suite is None and profile is None:
        raise ConfigError("give --profile hypersim|scannet|morphia or --suite default")
    jobs = plan_suite(suite, cfg.seed) if suite else plan(profile, scenes, cfg.seed)
    try:
        report = run_synth(jobs, out, cfg, workers=workers, force=force)
    except KeyboardInterrupt:
        click.echo("\nsynth: interrupted; the scenes finished so far are kept", err=True)
        raise SystemExit(INTERRUPTED) from None
    click.echo(
        f"synth: {len(report.done)} written, {len(report.skipped)} already complete, "
        f"{len(report.failed)} failed -> {out}"
    )
    if pictures is not None:
        from ..report.synth_plots import write_profile_pictures
        from ..studies.dataset_points import profile_scenes

        for path in write_profile_pictures(profile_scenes(jobs, data_root=out), pictures):
            click.echo(f"picture: {path}")
    for key, msg in sorted(report.failed.items()):
        click.echo(f"  {key}: {msg}", err=True)
    if report.failed:
        raise SystemExit(1)
