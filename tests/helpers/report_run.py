"""A tiny run folder of hand-made scene artifacts for the report."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from projscore.io import write_json_atomic, write_npz_atomic
from projscore.studies.loader import SURFACE_CORNER_COLUMNS

ROOM_X, ROOM_Y = 3.0, 2.0


def write_scene(
    folder: Path, profile: str, diagonal_m: float, gt: bool, walls_ms: float = 4.0, u0_m: float = 0.5
) -> None:
    """A 3 x 2 m room: every grid point 0.4 m or more from the walls scores 1 + ix on yaw 0.

    Each scoring pose's rectangle sits on the wall y = 0 at u in [u0_m, u0_m + w], z in [1.0, 1.0 + h]
    with the given diagonal.
    """
    folder.mkdir(parents=True)
    res = 0.1
    h, w = int(ROOM_Y / res), int(ROOM_X / res)
    trav = np.zeros((h, w), bool)
    trav[3:-3, 3:-3] = True  # cells whose centres are >= 0.35 m from the walls
    cost = np.where(trav, 1.0, np.inf).astype(np.float32)
    write_npz_atomic(
        folder / "reach.npz",
        {
            "schema": np.array("reach/1"),
            "origin_xy": np.zeros(2),
            "resolution_m": np.array(res),
            "occupancy": np.where(trav, 0, 100).astype(np.int8),
            "traversable": trav,
            "cost_m": cost,
            "start_xy": np.array([1.55, 1.05]),
            "floor_z_m": np.array(0.0),
            "robot_radius_m": np.array(0.25),
        },
    )
    step, k = 0.2, 4
    gh, gw = int(ROOM_Y / step) + 1, int(ROOM_X / step) + 1
    score = np.zeros((gh, gw, k), np.float32)
    xs, ys = np.meshgrid(np.arange(gw) * step, np.arange(gh) * step)
    inside = (
        (xs >= 0.4 - 1e-9) & (xs <= ROOM_X - 0.4 + 1e-9) & (ys >= 0.4 - 1e-9) & (ys <= ROOM_Y - 0.4 + 1e-9)
    )
    score[..., 0] = np.where(inside, 1.0 + np.arange(gw)[None, :], 0.0)
    wall_id = np.where(score > 0, 0, -1).astype(np.int16)
    write_npz_atomic(
        folder / "scores.npz",
        {
            "schema": np.array("scores/1"),
            "origin_xy": np.zeros(2),
            "step_m": np.array(step),
            "yaw_rad": np.linspace(0, 2 * np.pi, k, endpoint=False),
            "score": score,
            "wall_id": wall_id,
        },
    )
    wd = diagonal_m * 16 / math.hypot(16, 9)
    hd = diagonal_m * 9 / math.hypot(16, 9)
    rows = []
    for iy, ix, kk in np.argwhere(score > 0):
        u0, u1, z0, z1 = u0_m, u0_m + wd, 1.0, 1.0 + hd
        corners = [(u1, 0, z0), (u0, 0, z0), (u0, 0, z1), (u1, 0, z1)]
        row = dict(zip(SURFACE_CORNER_COLUMNS, np.ravel(corners).astype(float)))
        row.update(
            ix=np.int32(ix),
            iy=np.int32(iy),
            k=np.int32(kk),
            x=ix * step,
            y=iy * step,
            yaw_rad=0.0,
            wall_id=np.int16(0),
            area_m2=wd * hd,
            diagonal_m=diagonal_m,
            distance_m=iy * step,
            incidence_rad=0.0,
            score=float(score[iy, ix, kk]),
        )
        rows.append(row)
    pd.DataFrame(rows).to_parquet(folder / "surfaces.parquet")
    write_json_atomic(
        folder / "summary.json",
        {
            "scene_id": folder.name,
            "dataset": "synthetic",
            "profile": profile,
            "extent_min_m": [0, 0, 0],
            "extent_max_m": [ROOM_X, ROOM_Y, 2.5],
        },
    )
    write_json_atomic(
        folder / "walls.json", {"schema": "walls/1", "walls": [{"id": 0, "p0": [0, 0], "p1": [3, 0]}]}
    )
    write_json_atomic(
        folder / "timing.json", {"score": {"seconds": 1.0, "poses": gh * gw * k, "ms_per_pose": walls_ms}}
    )
    if gt:
        mask = np.ones((250, 300), bool)
        mask[:, 150:200] = False  # a door at u 1.5-2.0 m splits the wall into two free regions
        write_npz_atomic(folder / "ground_truth_masks.npz", {"wall_0": mask})
        write_json_atomic(
            folder / "ground_truth.json",
            {
                "schema": "ground_truth/1",
                "scene_id": folder.name,
                "floor_z_m": 0.0,
                "resolution_m": 0.01,
                "walls": [
                    {
                        "id": 0,
                        "p0": [0, 0],
                        "p1": [3, 0],
                        "normal": [0, 1],
                        "z_min_m": 0.0,
                        "z_max_m": 2.5,
                        "length_m": 3.0,
                        "mask_key": "wall_0",
                        "blocked": [{"reason": "door", "u0_m": 1.5, "u1_m": 2.0, "z0_m": 0.0, "z1_m": 2.5}],
                    }
                ],
            },
        )


def make_tiny_run(tmp_path: Path) -> Path:
    """Two MORPHIA-like homes whose images (1 m) succeed and one ScanNet-like scene whose (0.5 m) do not."""
    run = tmp_path / "run"
    write_scene(run / "synth-morphia" / "home_a", "morphia", 1.0, gt=True)
    write_scene(run / "synth-morphia" / "home_b", "morphia", 1.0, gt=True)
    write_scene(run / "synth-scannet" / "scene_a", "scannet", 0.5, gt=True, walls_ms=10.0)
    cfg = "# config hash: 0123456789abcdef\nseed: 3\nstudy: {samples_per_radius: 20, radius_max_m: 2.0}\n"
    (run / "config.yaml").write_text(cfg)
    return run
