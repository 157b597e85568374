"""``projscore warp``: pan, tilt and the warped projector frame for a pose (or the best pose near a point).

Writes into ``--out``:

* ``warp.json``: the plan (pan/tilt in radians and degrees, the 3x3 homography
  content px -> projector px, rectangle and content corners in the map and in
  projector pixels, the projector pose in the map, mm per projector pixel on
  the wall) plus the scene, pose and score it was made for;
* ``warped.png``: the projector-sized frame to show (``cv2.warpPerspective``);
* ``preview.png``: the wall as seen from the projector with the content on it;
* ``robot.json`` and ``robot.yaml``: the robot-facing goal message
  (:func:`projscore.projector.robot_message`).
"""

from __future__ import annotations

import math
from pathlib import Path

import click
import cv2
import numpy as np
import yaml

from ..errors import InputError, SceneError
from ..io import atomic_path, write_json_atomic, write_text_atomic
from ..projector import plan_projection, robot_message, test_pattern, warp_content
from ._common import config_option, parse_xy, run_config, seed_option
from .query import load_walls_reach, run_query, scene_folder


def parse_pose(text: str) -> tuple[float, float, float]:
    try:
        x, y, yaw_deg = (float(v) for v in text.split(","))
    except ValueError:
        raise click.BadParameter(f"expected X,Y,YAW (m, m, deg), got {text!r}", param_hint="--pose") from None
    return x, y, math.radians(yaw_deg)


def read_image(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{path}: not a readable image")
    return img


def write_png(path: Path, image: np.ndarray) -> None:
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise InputError(f"{path}: could not encode the PNG")
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.tobytes())


@click.command("warp")
@click.option("--run", "run_dir", required=True, type=click.Path(path_type=Path), help="Run folder.")
@click.option("--scene", required=True, help="DATASET/SCENE inside the run.")
@click.option("--pose", default=None, help="Base pose X,Y,YAW: metres, metres, projector heading in degrees.")
@click.option("--near", default=None, help="Instead of --pose: take the best pose near X,Y (metres).")
@click.option(
    "--radius", type=float, default=None, help="With --near: search radius, m [config: query.radius_m]."
)
@click.option(
    "--method", type=click.Choice(["grid", "pso"]), default=None, help="With --near [config: query.method]."
)
@click.option("--user", default=None, help="With --near: keep the user at X,Y in the robot camera's view.")
@click.option(
    "--robot-heading",
    type=float,
    default=None,
    help="Robot body heading in degrees (default: the pose's yaw, or the user rule's heading).",
)
@click.option(
    "--image",
    "image_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Content image (default: a checkerboard test pattern with a border).",
)
@click.option(
    "--min-scale",
    type=click.FloatRange(0.1, 1.0),
    default=1.0,
    show_default=True,
    help="A rectangle that overhangs the projector image may shrink about its centre down to this scale.",
)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path))
@config_option
@seed_option
def command(
    run_dir,
    scene,
    pose,
    near,
    radius,
    method,
    user,
    robot_heading,
    image_path,
    min_scale,
    out_dir,
    config_path,
    seed,
) -> None:
    """Plan pan/tilt and warp content onto the wall rectangle of a pose."""
    if (pose is None) == (near is None):
        raise click.UsageError("give exactly one of --pose X,Y,YAW or --near X,Y")
    cfg = run_config(run_dir, config_path, {"seed": seed, "query.radius_m": radius, "query.method": method})
    folder = scene_folder(run_dir, scene)
    walls, reach = load_walls_reach(folder)
    floor_z = float(walls.floor_z) if math.isfinite(float(walls.floor_z)) else float(reach.floor_z)
    heading = None if robot_heading is None else math.radians(robot_heading)
    from ..score import PoseScorer

    scorer = None
    if pose is not None:
        x, y, yaw = parse_pose(pose)
        scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
        ps = scorer.score_pose(x, y, yaw)
        if ps.score <= 0 or ps.wall_id < 0:
            raise SceneError(
                f"{scene}: pose ({x:.2f}, {y:.2f}, {math.degrees(yaw):.1f} deg) lights no surface (score 0)"
            )
        corners, score, wall_id = np.asarray(ps.corners, dtype=np.float64), float(ps.score), int(ps.wall_id)
    else:
        user_xy = parse_xy(user, "--user") if user else None
        if cfg.query.method == "pso":
            scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
        res = run_query(
            folder, cfg, parse_xy(near, "--near"), cfg.query.radius_m, cfg.query.method, user_xy, 1000, scorer
        )
        if not res.found:
            raise SceneError(f"{scene}: {res.message}")
        x, y, yaw = res.x, res.y, res.yaw_rad
        corners, score, wall_id = res.corners, res.score, res.wall_id
        if corners is None:
            ps = PoseScorer(walls, reach, cfg.score, cfg.projector).score_pose(x, y, yaw)
            corners = np.asarray(ps.corners, dtype=np.float64)
        if heading is None and user_xy is not None:
            heading = res.robot_heading_rad

    content = (
        read_image(image_path)
        if image_path
        else test_pattern(cfg.projector.width_px, cfg.projector.height_px)
    )
    size = (int(content.shape[1]), int(content.shape[0]))
    plan = plan_projection(
        (x, y, yaw), corners, cfg.projector, floor_z, size, robot_heading_rad=heading, min_scale=min_scale
    )
    warped = warp_content(content, plan)

    out_dir.mkdir(parents=True, exist_ok=True)
    context = {
        "scene": scene,
        "base_pose": {"x_m": x, "y_m": y, "yaw_rad": yaw, "yaw_deg": math.degrees(yaw)},
        "score": score,
        "wall_id": wall_id,
        "floor_z_m": floor_z,
        "content": str(image_path) if image_path else "test pattern",
    }
    write_json_atomic(out_dir / "warp.json", {"schema": "warp/1", **context, **plan.to_dict()})
    write_png(out_dir / "warped.png", warped)
    from ..report.warp_preview import render_warp_preview

    render_warp_preview(
        out_dir / "preview.png", plan, warped, walls, wall_id, title=f"{scene}: wall {wall_id}"
    )
    msg = robot_message(plan, extra={"scene": scene, "score": score, "wall_id": wall_id})
    write_json_atomic(out_dir / "robot.json", msg)
    write_text_atomic(out_dir / "robot.yaml", yaml.safe_dump(msg, sort_keys=False, default_flow_style=None))
    click.echo(
        f"{scene}: goal ({x:.2f}, {y:.2f}) m, robot heading {math.degrees(plan.robot_pose[2]):.1f} deg; "
        f"pan {math.degrees(plan.pan_rad):.1f} deg, tilt {math.degrees(plan.tilt_rad):.1f} deg; "
        f"{plan.mm_per_px:.2f} mm/px on the wall"
    )
    if plan.rect_scale < 1.0:
        click.echo(
            f"  the surface overhangs the projector image: using it at {plan.rect_scale * 100:.1f} % size"
        )
    click.echo(f"  wrote warp.json, warped.png, preview.png, robot.json, robot.yaml to {out_dir}")
