"""``projscore live``: replay a changing map through a live scene, step by step."""

from __future__ import annotations

import time
from pathlib import Path

import click
import numpy as np

from ..errors import ConfigError, InputError
from ..io.maps import load_voxel_map
from ..live.changes import diff_maps
from ..live.scene import LiveScene, recompute
from ..methods import get_method
from ..synth.generator import PROFILES
from ..types import VoxelMap
from ._common import (
    RADIUS_M,
    check_writable,
    config_option,
    parse_xy,
    resolve_config,
    scoring_option,
    seed_option,
)


def _snapshots(folder: Path) -> list[Path]:
    """The maps of a snapshot folder in time order: ``*.npz`` files, or sub-folders holding a ``map.npz``."""
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder of map snapshots")
    files = sorted(p for p in folder.glob("*.npz") if p.is_file())
    if not files:
        files = sorted(p / "map.npz" for p in folder.iterdir() if (p / "map.npz").is_file())
    if not files:
        raise InputError(f"{folder}: no map snapshots (*.npz files or */map.npz)")
    return files


def check_same_scene(before: VoxelMap, after: VoxelMap, name: object) -> None:
    """Refuse a snapshot of another scene or grid: a replay follows one map as it changes."""
    if after.scene_id != before.scene_id:
        raise InputError(f"{name}: scene {after.scene_id!r}, but the replay is of {before.scene_id!r}")
    if after.voxel_size != before.voxel_size or not np.array_equal(after.origin, before.origin):
        raise InputError(f"{name}: voxel size or origin differs from the first snapshot's")


@click.command("live")
@click.option(
    "--snapshots",
    type=click.Path(path_type=Path),
    default=None,
    help="Folder of map snapshots in time order (*.npz sorted by name, or */map.npz).",
)
@click.option(
    "--synthetic",
    type=click.Choice(PROFILES),
    default=None,
    help="Instead: a synthetic home of this profile, furnished one object per step.",
)
@click.option(
    "--index", type=click.IntRange(0, 10**6), default=0, show_default=True, help="Synthetic scene index."
)
@click.option(
    "--stages", type=click.IntRange(1, 10000), default=None, help="Synthetic steps (default: one per object)."
)
@click.option(
    "--write",
    type=click.Path(file_okay=False, path_type=Path),
    default=None,
    help="Also write the synthetic steps as WRITE/stage_NNN.npz.",
)
@click.option(
    "--profile",
    type=click.Choice(PROFILES),
    default=None,
    help="Profile that selects alpha [default: --synthetic or scannet].",
)
@click.option("--near", required=True, help="Query point X,Y in metres.")
@click.option("--radius", type=RADIUS_M, default=None, help="Query radius, metres [config: query.radius_m].")
@click.option(
    "--check/--no-check", default=True, show_default=True, help="Compare every step with a full recompute."
)
@scoring_option
@seed_option
@config_option
def command(
    snapshots, synthetic, index, stages, write, profile, near, radius, check, scoring, seed, config_path
) -> None:
    """Per step: update time, the best pose near a point, and whether the scores equal a full recompute."""
    cfg = resolve_config(config_path, {"seed": seed, "query.radius_m": radius})
    method = get_method(cfg.method if scoring is None else scoring)
    near_xy = parse_xy(near, "--near")
    if (snapshots is None) == (synthetic is None):
        raise ConfigError("give either --snapshots FOLDER or --synthetic PROFILE")
    if write is not None:
        check_writable(write, "--write", is_dir=True)
    alpha = cfg.walls.alpha_for(profile or synthetic or "scannet")
    if snapshots is not None:
        maps = ((p, load_voxel_map(p)) for p in _snapshots(snapshots))
    else:
        from ..synth.snapshots import furnishing_stages, write_furnishing_stages

        if write is not None:
            paths = write_furnishing_stages(write, synthetic, index, cfg.seed, stages)
            click.echo(f"live: wrote {len(paths)} steps -> {write}")
            maps = ((p, load_voxel_map(p)) for p in paths)
        else:
            stages_of = furnishing_stages(synthetic, index, cfg.seed, stages, ndt_cfg=cfg.ndt)
            maps = ((f"{synthetic} step {i}", vmap) for i, vmap in enumerate(stages_of))
    live = None
    mismatches = incremental = steps = 0
    for step, (name, vmap) in enumerate(maps):
        t0 = time.perf_counter()
        if live is not None and snapshots is not None:  # the synthetic steps are one home by construction
            check_same_scene(live.vmap, vmap, name)
        if live is None:
            live = LiveScene(vmap, cfg, alpha, method=method)
            what = f"built ({len(live.walls.walls)} walls, {live.shape[0] * live.shape[1]} positions)"
        else:
            rep = live.update(diff_maps(live.vmap, vmap))
            incremental += not rep.full_rescore
            what = (
                f"{rep.cells} cells, {len(rep.walls_changed)} walls changed, {rep.positions_changed} positions "
                f"changed, {rep.poses_rescored} poses "
                f"rescored in full" + (f" (full rescore: {rep.reason})" if rep.full_rescore else "")
            )
        seconds = time.perf_counter() - t0
        res = live.query(near_xy, cfg.query.radius_m)
        pose = (
            f"best ({res.x:.2f}, {res.y:.2f}) yaw {res.yaw_rad * 57.29577951308232:.0f} deg score {res.score:.3f} "
            f"wall {res.wall_id}"
            if res.found
            else "no pose"
        )
        line = f"step {step:3d}: {seconds * 1000:8.1f} ms  {what}; {pose}"
        if check:
            grid, table = recompute(live.vmap, cfg, alpha, method)
            got = live.score_grid()
            same = (
                got.score.shape == grid.score.shape
                and bool((got.score == grid.score).all() and (got.wall_id == grid.wall_id).all())
                and live.surfaces().equals(table)
            )
            mismatches += not same
            line += f"; equals full recompute: {'yes' if same else 'NO'}"
        click.echo(line)
        steps += 1
    if live is None:
        raise InputError("live: no map to replay")
    if steps > 1:
        click.echo(f"live: {incremental} of {steps - 1} updates incremental ({method.name})")
    if mismatches:
        raise SystemExit(1)
