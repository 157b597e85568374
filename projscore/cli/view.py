"""``projscore view``: the scene in 3D in the browser (viser), until Ctrl-C."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import click

from ..pipeline.freshness import check_intact
from ._common import answer_scoring_option, config_option, run_config
from ._scene import answering_method, method_config


@click.command("view")
@click.option("--run", "run_dir", required=True, type=click.Path(path_type=Path), help="Run folder.")
@click.option("--scene", required=True, help="DATASET/SCENE inside the run, e.g. scannet/scene0000_00.")
@click.option("--host", default="127.0.0.1", show_default=True, help="Address to serve on.")
@click.option(
    "--port", type=click.IntRange(0, 65535), default=8080, show_default=True, help="Port (0 = any free)."
)
@click.option(
    "--image",
    "image_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Content image shown on the wall (default: the test pattern).",
)
@answer_scoring_option
@config_option
def command(run_dir, scene, host, port, image_path, scoring, config_path) -> None:
    """Serve an interactive 3D view of a scored scene; click the floor for the best pose near it."""
    from ..io.images import read_rgb
    from ..viewer.app import SceneViewer, start_server
    from ..viewer.content import load_scene_content, scene_folder_of

    t0 = time.perf_counter()
    cfg = run_config(run_dir, config_path, {})
    scoring, notice = answering_method(run_dir, scene, cfg, scoring, "view")
    folder = scene_folder_of(run_dir, scene, scoring)
    check_intact(run_dir, folder.dir)
    cfg = method_config(run_dir, folder, cfg, "score")
    content = load_scene_content(folder, cfg)
    image = read_rgb(image_path) if image_path else None
    server = start_server(host, port)
    try:
        SceneViewer(server, content, image)
        url = f"http://{host}:{server.get_port()}"
        click.echo(
            f"{content.key}: viewer at {url} (loaded in {time.perf_counter() - t0:.2f} s; Ctrl-C stops)"
        )
        if notice:
            click.echo(notice, err=True)
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        click.echo("stopped", err=True)
        sys.exit(130)
    finally:
        server.stop()
