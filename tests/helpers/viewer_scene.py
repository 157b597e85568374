"""A scored box room written as a run folder scene for the viewer and the glTF export."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

from helpers.scored_room import record_scored
from projscore.config import Config, dump_config
from projscore.io.scene_folder import SceneFolder

SCENE = "test/room"
ROOM = (5.0, 4.0, 2.6)


PICTURE = (4.97, 1.2, 1.0, 5.0, 2.0, 1.8)
"""Bounds of the picture on the x = 5 wall (x0, y0, z0, x1, y1, z1), metres."""


def room_config() -> Config:
    cfg = Config()
    return dataclasses.replace(cfg, score=dataclasses.replace(cfg.score, step_m=0.25, angles=12))


def room_ground_truth(folder: SceneFolder) -> None:
    """Free regions of the room's four walls (5 cm cells); the picture is blocked."""
    res, height = 0.05, ROOM[2]
    length, width = ROOM[0], ROOM[1]
    walls = [
        ((0.0, 0.0), (length, 0.0), (0.0, 1.0)),
        ((length, 0.0), (length, width), (-1.0, 0.0)),
        ((length, width), (0.0, width), (0.0, -1.0)),
        ((0.0, width), (0.0, 0.0), (1.0, 0.0)),
    ]
    doc = {"schema": "ground_truth/1", "scene_id": "room", "resolution_m": res, "walls": []}
    masks = {}
    for i, (p0, p1, normal) in enumerate(walls):
        n_u = int(round(math.dist(p0, p1) / res))
        mask = np.ones((int(round(height / res)), n_u), bool)
        blocked = []
        if i == 1:
            u0, u1, z0, z1 = PICTURE[1], PICTURE[4], PICTURE[2], PICTURE[5]
            mask[int(z0 / res) : int(z1 / res), int(u0 / res) : int(u1 / res)] = False
            blocked.append({"reason": "picture", "u0_m": u0, "u1_m": u1, "z0_m": z0, "z1_m": z1})
        key = f"wall_{i:03d}"
        masks[key] = mask
        doc["walls"].append(
            {
                "id": i,
                "p0": p0,
                "p1": p1,
                "normal": normal,
                "z_min_m": 0.0,
                "z_max_m": height,
                "mask_key": key,
                "blocked": blocked,
            }
        )
    folder.dir.mkdir(parents=True, exist_ok=True)
    folder.save_ground_truth(doc, masks)


def write_scored_room(run_dir: Path) -> SceneFolder:
    """A scored run of one box room (a cabinet and a picture in it) with its ground truth: ``test/room``."""
    sys.path.insert(0, str(Path(__file__).parent))
    from rooms import Box, box_room

    from projscore.ndt import build_voxel_map
    from projscore.reach import build_reach
    from projscore.score import PoseScorer, score_grid
    from projscore.walls import extract_walls

    cfg = room_config()
    objects = [Box((2.0, 3.5, 0.0, 3.0, 4.0, 0.9), 3, 10), Box(PICTURE, 11, 11)]
    vmap = build_voxel_map(box_room(size=ROOM, spacing=0.03, objects=objects), cfg.ndt)
    walls = extract_walls(vmap, cfg.walls, cfg.walls.alpha_for("scannet"), 0)
    reach = build_reach(vmap, cfg.reach)
    grid, surfaces = score_grid(PoseScorer(walls, reach, cfg.score, cfg.projector), cfg.score)
    folder = SceneFolder(run_dir, "test", "room")
    folder.dir.mkdir(parents=True)
    folder.save_map(vmap)
    folder.save_walls(walls)
    folder.save_reach(reach)
    folder.save_scores(grid)
    folder.save_surfaces(surfaces)
    room_ground_truth(folder)
    (run_dir / "config.yaml").write_text(dump_config(cfg))
    record_scored(run_dir, folder.dir, cfg, grid, walls, reach)
    return folder
