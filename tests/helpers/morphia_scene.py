"""A MORPHIA-style scan folder of a box room, written for the adapters and the batch."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rooms import box_room

from projscore.io.ply import write_ply


def write_morphia_scene(root: Path, name: str, floor: bool = True) -> None:
    pts = box_room(size=(3.0, 2.5, 2.4), spacing=0.05)
    keep = np.ones(len(pts), bool) if floor else pts.semantic != 2
    folder = root / name
    folder.mkdir(parents=True)
    vertex = {
        "x": pts.xyz[keep, 0],
        "y": pts.xyz[keep, 1],
        "z": pts.xyz[keep, 2],
        "label": pts.semantic[keep].astype(np.int32),
        "instance": pts.instance[keep].astype(np.int32),
    }
    write_ply(folder / f"{name}.ply", {"vertex": vertex})
    (folder / "label_map.tsv").write_text("id\tname\tnyu40\n1\twall\t\n2\tfloor\t\n22\tceiling\t\n")
