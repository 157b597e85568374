"""``projscore query``: the best projection pose within a radius, from the grid or by PSO."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import click
import numpy as np

from ..config import Config
from ..errors import InputError, SceneError
from ..io import dumps_json
from ..query import QueryResult, best_pose_grid, best_pose_pso
from ._common import config_option, parse_xy, run_config, seed_option


def scene_folder(run_dir: Path, scene: str) -> Path:
    folder = Path(run_dir) / scene
    if "/" not in scene.strip("/"):
        raise click.BadParameter(f"expected DATASET/SCENE, got {scene!r}", param_hint="--scene")
    if not folder.is_dir():
        raise InputError(f"{folder}: scene folder not found in the run")
    return folder


def load_scores(folder: Path):
    """ScoreGrid and surfaces table of a scene (scores.npz, surfaces.parquet if present)."""
    from ..io.scores import load_score_grid, load_surfaces

    path = folder / "scores.npz"
    if not path.is_file():
        raise InputError(f"{path}: not found (run `projscore score` first, or use --method pso)")
    surf_path = folder / "surfaces.parquet"
    surfaces = load_surfaces(surf_path) if surf_path.is_file() else None
    return load_score_grid(path), surfaces


def load_walls_reach(folder: Path):
    from ..io.reach import load_reach
    from ..io.walls import load_walls

    return load_walls(folder), load_reach(folder / "reach.npz")


def run_query(
    folder: Path,
    cfg: Config,
    near: tuple[float, float],
    radius: float,
    method: str,
    user: tuple[float, float] | None,
    max_evals: int,
    scorer=None,
) -> QueryResult:
    """Load what the method needs from the scene folder and answer the query."""
    if method == "grid":
        grid, surfaces = load_scores(folder)
        from ..io.reach import load_reach

        reach_path = folder / "reach.npz"
        reach = load_reach(reach_path) if reach_path.is_file() else None
        return best_pose_grid(grid, surfaces, near, radius, reach, user, cfg.query, cfg.projector)
    if scorer is None:
        from ..score import PoseScorer

        walls, reach = load_walls_reach(folder)
        scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
    return best_pose_pso(scorer, near, radius, cfg.query, cfg.projector, cfg.seed, user, max_evals)


def describe(res: QueryResult, scene: str) -> str:
    """Human-readable lines for one result."""
    lines = [
        f"{scene}: best pose ({res.method}) x {res.x:.2f} m, y {res.y:.2f} m, "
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
@click.option("--run", "run_dir", required=True, type=click.Path(path_type=Path), help="Run folder.")
@click.option("--scene", required=True, help="DATASET/SCENE inside the run, e.g. scannet/scene0000_00.")
@click.option("--near", required=True, help="Query point X,Y in metres (map frame).")
@click.option("--radius", type=float, default=None, help="Search radius, metres [config: query.radius_m].")
@click.option(
    "--method",
    type=click.Choice(["grid", "pso"]),
    default=None,
    help="grid = precomputed scores.npz; pso = live scoring [config: query.method].",
)
@click.option(
    "--user", default=None, help="User position X,Y in metres: keep the user in the robot camera's view."
)
@click.option("--max-evals", type=click.IntRange(min=1), default=1000, show_default=True, help="PSO budget.")
@click.option("--json", "as_json", is_flag=True, default=False, help="Print the result as JSON.")
@config_option
@seed_option
def command(run_dir, scene, near, radius, method, user, max_evals, as_json, config_path, seed) -> None:
    """Print the best pose near a point: pose, score, surface corners, size and distance."""
    near_xy = parse_xy(near, "--near")
    user_xy = parse_xy(user, "--user") if user else None
    cfg = run_config(run_dir, config_path, {"seed": seed, "query.radius_m": radius, "query.method": method})
    folder = scene_folder(run_dir, scene)
    res = run_query(folder, cfg, near_xy, cfg.query.radius_m, cfg.query.method, user_xy, max_evals)
    if as_json:
        click.echo(dumps_json({"scene": scene, **res.to_dict()}).rstrip("\n"))
        if not res.found:
            sys.exit(1)
        return
    if not res.found:
        raise SceneError(f"{scene}: {res.message}")
    click.echo(describe(res, scene))
