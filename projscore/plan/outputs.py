"""The files of ``projscore warp``: the content image it reads and the five files it writes.

``warp.json`` (the plan, :meth:`WarpResult.warp_document`), ``warped.png``
(the projector frame), ``preview.png`` (the wall as the projector sees it,
:mod:`projscore.report.warp_preview`), ``robot.json`` and ``robot.yaml`` (the
robot-facing goal, :meth:`WarpResult.robot_document`).  Every file is written
atomically through :mod:`projscore.io`; images are read and written by :mod:`projscore.io.images`.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from ..io import write_json_atomic, write_text_atomic
from ..io.images import write_png
from .warp import WarpResult

WARP_FILES: tuple[str, ...] = ("warp.json", "warped.png", "preview.png", "robot.json", "robot.yaml")
"""The files :func:`write_warp_outputs` writes, in order."""


def write_warp_outputs(result: WarpResult, out_dir: str | Path) -> list[Path]:
    """Write the five files of :data:`WARP_FILES` into ``out_dir``; return their paths."""
    from ..report.warp_preview import render_warp_preview  # matplotlib only when files are written

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / name for name in WARP_FILES]
    warp_json, warped_png, preview_png, robot_json, robot_yaml = paths
    write_json_atomic(warp_json, result.warp_document())
    write_png(warped_png, result.warped)
    render_warp_preview(
        preview_png,
        result.plan,
        result.warped,
        result.walls,
        result.wall_id,
        title=f"{result.scene}: wall {result.wall_id}",
    )
    msg = result.robot_document()
    write_json_atomic(robot_json, msg)
    write_text_atomic(robot_yaml, yaml.safe_dump(msg, sort_keys=False, default_flow_style=None))
    return paths
