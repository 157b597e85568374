"""The files of ``projscore warp``: the content image it reads and the five files it writes.

``warp.json`` (the plan, :meth:`WarpResult.warp_document`), ``warped.png``
(the projector frame), ``preview.png`` (the wall as the projector sees it,
:mod:`projscore.report.warp_preview`), ``robot.json`` and ``robot.yaml`` (the
robot-facing goal, :meth:`WarpResult.robot_document`).  Every file is written
atomically through :mod:`projscore.io`.  The PNG and image codecs here belong
in ``io/`` beside the other formats.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import yaml

from ..errors import InputError
from ..io import write_bytes_atomic, write_json_atomic, write_text_atomic
from .warp import WarpResult

WARP_FILES: tuple[str, ...] = ("warp.json", "warped.png", "preview.png", "robot.json", "robot.yaml")
"""The files :func:`write_warp_outputs` writes, in order."""


def read_content_image(path: str | Path) -> np.ndarray:
    """(H, W, 3) uint8 BGR image of a PNG/JPEG/... file; InputError naming the file if unreadable."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{path}: not a readable image")
    return img


def png_bytes(image: np.ndarray, path: str | Path) -> bytes:
    """The PNG encoding of ``image`` (OpenCV channel order); ``path`` names it in the error."""
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise InputError(f"{path}: could not encode the PNG")
    return buf.tobytes()


def write_warp_outputs(result: WarpResult, out_dir: str | Path) -> list[Path]:
    """Write the five files of :data:`WARP_FILES` into ``out_dir``; return their paths."""
    from ..report.warp_preview import render_warp_preview  # matplotlib only when files are written

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / name for name in WARP_FILES]
    warp_json, warped_png, preview_png, robot_json, robot_yaml = paths
    write_json_atomic(warp_json, result.warp_document())
    write_bytes_atomic(warped_png, png_bytes(result.warped, warped_png))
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
