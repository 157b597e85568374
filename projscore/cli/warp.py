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

The plan is made by :mod:`projscore.plan.warp` and written by
:func:`projscore.plan.outputs.write_warp_outputs`.
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from ..io.images import read_image
from ..io.scene_folder import DEFAULT_METHOD
from ..plan.outputs import WARP_FILES, write_warp_outputs
from ..plan.warp import WarpResult, warp_for_pose, warp_near
from ._common import (
    MAX_COORDINATE,
    RADIUS_M,
    FiniteFloat,
    answer_scoring_option,
    check_writable,
    config_option,
    parse_numbers,
    parse_xy,
    renamed,
    run_config,
    search_options,
    seed_option,
)
from ._scene import answering_method, intact_scene_folder, method_config, scene_option

NEAR_ONLY = ("radius", "search", "user")
"""Options that choose the pose near ``--near``; with ``--pose`` they would be ignored."""


def parse_pose(text: str) -> tuple[float, float, float]:
    x, y, yaw_deg = parse_numbers(text, "--pose", 3, "X,Y,YAW (m, m, deg)")
    return x, y, math.radians(yaw_deg)


def check_pose_or_near(pose: str | None, near: str | None, given: dict[str, object]) -> None:
    """Exactly one of --pose and --near; --radius, --search and --user only with --near."""
    if (pose is None) == (near is None):
        raise click.UsageError("give exactly one of --pose X,Y,YAW or --near X,Y")
    stray = [f"--{name}" for name in NEAR_ONLY if given.get(name) is not None]
    if pose is not None and stray:
        raise click.UsageError(f"{' and '.join(stray)} only apply with --near (--pose gives the pose itself)")


def summary(result: WarpResult, out_dir: Path) -> str:
    """What the command prints: the goal, the PTU angles, the scale, and where the files went."""
    plan = result.plan
    x, y, _ = result.base_pose
    lines = [
        f"{result.scene}: goal ({x:.2f}, {y:.2f}) m, robot heading {math.degrees(plan.robot_pose[2]):.1f} deg; "
        f"pan {math.degrees(plan.pan_rad):.1f} deg, tilt {math.degrees(plan.tilt_rad):.1f} deg; "
        f"{plan.mm_per_px:.2f} mm/px on the wall"
    ]
    if plan.rect_scale < 1.0:
        lines.append(
            f"  the surface overhangs the projector image: using it at {plan.rect_scale * 100:.1f} % size"
        )
    lines.append(f"  wrote {', '.join(WARP_FILES)} to {out_dir}")
    return "\n".join(lines)


@click.command("warp")
@click.option("--run", "run_dir", required=True, type=click.Path(path_type=Path), help="Run folder.")
@scene_option("DATASET/SCENE inside the run.")
@click.option("--pose", default=None, help="Base pose X,Y,YAW: metres, metres, projector heading in degrees.")
@click.option("--near", default=None, help="Instead of --pose: take the best pose near X,Y (metres).")
@click.option(
    "--radius", type=RADIUS_M, default=None, help="With --near: search radius, m [config: query.radius_m]."
)
@search_options
@answer_scoring_option
@click.option("--user", default=None, help="With --near: keep the user at X,Y in the robot camera's view.")
@click.option(
    "--robot-heading",
    type=FiniteFloat(at_least=-MAX_COORDINATE, at_most=MAX_COORDINATE),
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
    type=FiniteFloat(at_least=0.1, at_most=1.0),
    default=1.0,
    show_default=True,
    help="A rectangle that overhangs the projector image may shrink about its centre down to this scale.",
)
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False, path_type=Path))
@config_option
@seed_option
def command(
    run_dir, scene, pose, near, radius, search, old_search, scoring, user, robot_heading, image_path, min_scale,
    out_dir, config_path, seed,
) -> None:  # fmt: skip
    """Plan pan/tilt and warp content onto the wall rectangle of a pose."""
    method = renamed(search, old_search, "--method", "--search")
    check_pose_or_near(pose, near, {"radius": radius, "search": method, "user": user})
    check_writable(out_dir, "--out", is_dir=True)
    base_pose = parse_pose(pose) if pose is not None else None
    near_xy = parse_xy(near, "--near") if near is not None else None
    user_xy = parse_xy(user, "--user") if user is not None else None
    cfg = run_config(run_dir, config_path, {"seed": seed, "query.radius_m": radius, "query.method": method})
    scoring, notice = answering_method(run_dir, scene, cfg, scoring, "warp")
    folder = intact_scene_folder(run_dir, scene, scoring)
    shown = {
        "robot_heading_rad": None if robot_heading is None else math.radians(robot_heading),
        "content": read_image(image_path) if image_path else None,
        "content_name": str(image_path) if image_path else None,
        "min_scale": min_scale,
    }
    if base_pose is not None:
        if folder.method != DEFAULT_METHOD:  # scored on the method's walls: they must be the current config's
            cfg = method_config(run_dir, folder, cfg, "walls")
        result = warp_for_pose(folder, cfg, base_pose, **shown)
    else:
        # The grid answers from scores.npz, PSO from the walls: they must be the current config's.
        cfg = method_config(run_dir, folder, cfg, "score" if cfg.query.method == "grid" else "walls")
        result = warp_near(folder, cfg, near_xy, user_xy=user_xy, **shown)
    write_warp_outputs(result, out_dir)
    click.echo(summary(result, out_dir))
    if notice:
        click.echo(notice, err=True)
