"""``projscore export-scene``: the scene in 3D as one glTF binary (``.glb``), for any glTF viewer."""

from __future__ import annotations

from pathlib import Path

import click

from ..pipeline.freshness import check_intact
from ._common import (
    RADIUS_M,
    check_writable,
    config_option,
    parse_xy,
    renamed,
    run_config,
    scoring_option,
    search_options,
    seed_option,
)
from ._scene import method_config, scoring_name


@click.command("export-scene")
@click.option("--run", "run_dir", required=True, type=click.Path(path_type=Path), help="Run folder.")
@click.option("--scene", required=True, help="DATASET/SCENE inside the run, e.g. scannet/scene0000_00.")
@click.option(
    "--near", default=None, help="Also draw the best pose near X,Y (metres): robot, frustum, rectangle."
)
@click.option(
    "--radius", type=RADIUS_M, default=None, help="With --near: search radius, m [config: query.radius_m]."
)
@search_options
@scoring_option
@click.option(
    "--image",
    "image_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Content image on the wall (default: the test pattern).",
)
@click.option("--ceiling/--no-ceiling", default=True, show_default=True, help="Include the ceiling cells.")
@click.option(
    "--out", "out_path", required=True, type=click.Path(dir_okay=False, path_type=Path), help="The .glb file."
)
@config_option
@seed_option
def command(
    run_dir,
    scene,
    near,
    radius,
    search,
    old_search,
    scoring,
    image_path,
    ceiling,
    out_path,
    config_path,
    seed,
) -> None:
    """Write map cells, walls, floor layers, heat map and (with --near) a pose to a .glb file."""
    from ..io.images import read_rgb
    from ..viewer.content import load_scene_content, scene_folder_of
    from ..viewer.export import export_glb
    from ..viewer.pose import find_pose, pose_view

    method = renamed(search, old_search, "--method", "--search")
    near_xy = parse_xy(near, "--near") if near is not None else None
    check_writable(out_path, "--out", is_dir=False)
    cfg = run_config(run_dir, config_path, {"seed": seed, "query.radius_m": radius, "query.method": method})
    folder = scene_folder_of(run_dir, scene, scoring_name(cfg, scoring))
    check_intact(run_dir, folder.dir)
    cfg = method_config(run_dir, folder, cfg, "score")
    content = load_scene_content(folder, cfg)
    pose = None
    if near_xy is not None:
        result = find_pose(content, near_xy, cfg.query.radius_m, cfg.query.method)
        pose = pose_view(content, result, read_rgb(image_path) if image_path else None)
    size = export_glb(out_path, content, pose, ceiling)
    click.echo(f"{content.key}: wrote {out_path} ({size / 1e6:.2f} MB)")
    if pose is not None:
        click.echo(f"  pose {pose.summary()}")
