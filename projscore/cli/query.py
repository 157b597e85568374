"""``projscore query``: the best projection pose within a radius, from the grid or by PSO."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import click
import numpy as np

from ..errors import SceneError
from ..io import dumps_json
from ..plan.best_pose import best_pose_near
from ..query import QueryResult
from ._common import (
    RADIUS_M,
    answer_scoring_option,
    config_option,
    parse_xy,
    renamed,
    run_config,
    search_options,
    seed_option,
)
from ._scene import answering_method, intact_scene_folder, method_config, scene_option

MAX_PSO_EVALUATIONS = 100_000
"""Largest PSO budget ``--max-evals`` takes (about 20 s of scoring on a 90 m^2 home)."""


def describe(res: QueryResult, scene: str, scoring: str) -> str:
    """Human-readable lines for one result (``scoring``: the scoring method that answered)."""
    lines = [
        f"{scene}: best pose ({res.method}, {scoring}) x {res.x:.2f} m, y {res.y:.2f} m, "
        f"yaw {math.degrees(res.yaw_rad):.1f} deg (robot heading {math.degrees(res.robot_heading_rad):.1f} deg)",
        f"  score {res.score:.3f} m^2 on wall {res.wall_id}",
    ]
    if res.corners is not None:
        width = float(np.linalg.norm(res.corners[1] - res.corners[0]))
        height = float(np.linalg.norm(res.corners[3] - res.corners[0]))
        lines.append(
            f"  surface {width:.2f} x {height:.2f} m ({res.area_m2:.2f} m^2), diagonal {res.diagonal_m:.2f} m "
            f'({res.diagonal_in:.1f}"), distance {res.distance_m:.2f} m'
        )
        names = ("bottom-left", "bottom-right", "top-right", "top-left")
        for name, c in zip(names, res.corners):
            lines.append(f"  {name:>12}: ({c[0]:.3f}, {c[1]:.3f}, {c[2]:.3f}) m")
    if res.user_xy is not None:
        lines.append(
            f"  user at ({res.user_xy[0]:.2f}, {res.user_xy[1]:.2f}) m, {res.user_distance_m:.2f} m away"
        )
    unit = "score evaluations" if res.method == "pso" else "grid poses"
    lines.append(f"  {res.evaluations} {unit} in {res.seconds * 1000:.1f} ms")
    return "\n".join(lines)


@click.command("query")
@click.option(
    "--run", "run_dir", default=None, type=click.Path(path_type=Path), help="Run folder (or --server)."
)
@scene_option("DATASET/SCENE inside the run, e.g. scannet/scene0000_00.")
@click.option("--near", required=True, help="Query point X,Y in metres (map frame).")
@click.option("--radius", type=RADIUS_M, default=None, help="Search radius, metres [config: query.radius_m].")
@search_options
@answer_scoring_option
@click.option(
    "--user", default=None, help="User position X,Y in metres: keep the user in the robot camera's view."
)
@click.option(
    "--max-evals",
    type=click.IntRange(min=1, max=MAX_PSO_EVALUATIONS),
    default=1000,
    show_default=True,
    help="PSO budget (score evaluations).",
)
@click.option("--json", "as_json", is_flag=True, default=False, help="Print the result as JSON.")
@click.option(
    "--server",
    default=None,
    metavar="URL",
    help="Ask a running `projscore serve` (its run, config and live map) instead of reading --run.",
)
@click.option(
    "--token-file",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Bearer token for --server.",
)
@config_option
@seed_option
def command(
    run_dir, scene, near, radius, search, old_search, scoring, user, max_evals, as_json, server, token_file,
    config_path, seed,
) -> None:  # fmt: skip
    """Print the best pose near a point: pose, score, surface corners, size and distance."""
    method = renamed(search, old_search, "--method", "--search")
    near_xy = parse_xy(near, "--near")
    user_xy = parse_xy(user, "--user") if user is not None else None
    if server is not None:
        ask_server(server, token_file, scene, near_xy, radius, method, scoring, user_xy, max_evals, as_json)
        return
    if run_dir is None:
        raise click.UsageError("give --run RUN (or --server URL)")
    cfg = run_config(run_dir, config_path, {"seed": seed, "query.radius_m": radius, "query.method": method})
    scoring, notice = answering_method(run_dir, scene, cfg, scoring, "query")
    folder = intact_scene_folder(run_dir, scene, scoring)
    # The grid answers from scores.npz, PSO from the walls: they must be the current config's.
    cfg = method_config(run_dir, folder, cfg, "score" if cfg.query.method == "grid" else "walls")
    res = best_pose_near(folder, cfg, near_xy, user_xy=user_xy, max_evaluations=max_evals)
    if as_json:
        click.echo(dumps_json({"scene": scene, "scoring": folder.method, **res.to_dict()}).rstrip("\n"))
        if not res.found:
            sys.exit(1)
    elif not res.found:
        raise SceneError(f"{scene}: {res.message}")
    else:
        click.echo(describe(res, scene, folder.method))
    if notice:
        click.echo(notice, err=True)


def ask_server(
    server, token_file, scene, near_xy, radius, method, scoring, user_xy, max_evals, as_json
) -> None:
    """``projscore query --server URL``: the query asked of a running service, printed as in process."""
    from ..client import ServeClient, query_result
    from .serve import read_token

    token = read_token(token_file) if token_file is not None else None
    with ServeClient(server, token) as client:
        answer = client.best_pose(
            scene, near_xy, radius, user_xy=user_xy, search=method, method=scoring,
            max_evaluations=max_evals,
        )  # fmt: skip
    res = query_result(answer)
    if as_json:
        click.echo(
            dumps_json(
                {
                    "scene": scene,
                    "scoring": answer.method,
                    "map_version": answer.map_version,
                    **res.to_dict(),
                }
            ).rstrip("\n")  # fmt: skip
        )
        if not res.found:
            sys.exit(1)
        return
    if not res.found:
        raise SceneError(f"{scene}: {res.message}")
    click.echo(describe(res, scene, answer.method) + f"\n  map version {answer.map_version} of {server}")
