"""The cause of each judged surface: hand-built synthetic and real-scan ground truth with known obstructions."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from rooms import Box, box_room

from projscore.config import StudyConfig
from projscore.errors import InputError
from projscore.io.ground_truth import BlockedRect, load_ground_truth
from projscore.studies.loader import SURFACE_CORNER_COLUMNS, GroundTruth, GroundTruthWall
from projscore.studies.surface_causes import FP_CAUSES, REASON_CAUSES
from projscore.studies.surfaces_pr import evaluate_surfaces, fp_causes, ground_truth_from_points
from projscore.types import Wall

RES = 0.01
# Wall 0 along y = 0, x 0-6 m, z 0-2.5 m: what stands before it (reason, u0, u1, z0, z1).
BLOCKED = [
    ("picture", 0.5, 1.5, 1.2, 1.8),
    ("door", 2.0, 2.9, 0.0, 2.1),
    ("door frame", 1.93, 2.97, 0.0, 2.17),
    ("sofa", 3.5, 5.0, 0.0, 0.9),
]


def synthetic_gt(blocked=BLOCKED) -> GroundTruth:
    mask = np.ones((250, 600), bool)
    for _, u0, u1, z0, z1 in blocked:  # cells whose centres lie in the rectangle, as the generator's masks
        iu0, iu1 = (int(math.ceil(v / RES - 0.5 - 1e-9)) for v in (u0, u1))
        iv0, iv1 = (int(math.ceil(v / RES - 0.5 - 1e-9)) for v in (z0, z1))
        mask[iv0:iv1, iu0:iu1] = False
    rects = tuple(BlockedRect(*b) for b in blocked)
    wall = GroundTruthWall(
        0, np.array([0.0, 0.0]), np.array([6.0, 0.0]), np.array([0.0, 1.0]), 0.0, 2.5, RES, mask, rects
    )
    return GroundTruth("scene", (wall,))


def rect_row(u0: float, u1: float, z0: float, z1: float, score: float, y: float = 0.0) -> dict:
    """A surfaces.parquet row for a rectangle on the plane y = const."""
    row = dict(zip(SURFACE_CORNER_COLUMNS, np.ravel([(u1, y, z0), (u0, y, z0), (u0, y, z1), (u1, y, z1)])))
    w, h = u1 - u0, z1 - z0
    row.update(ix=0, iy=0, k=0, wall_id=0, score=score, area_m2=w * h, diagonal_m=math.hypot(w, h))
    return row


def judged(rows: list[dict], gt: GroundTruth) -> pd.DataFrame:
    """The merged surfaces of ``rows`` (each given a distinct score above the median) with their causes."""
    scored = [dict(r, score=10.0 + i) for i, r in enumerate(rows[::-1])][::-1]
    filler = [rect_row(0.0, 0.1, 0.0, 0.1, 1.0)] * (len(rows) + 1)
    return evaluate_surfaces(pd.DataFrame(scored + filler), gt, StudyConfig()).surfaces


def test_each_false_positive_gets_what_covers_it():
    rows = [
        rect_row(0.6, 1.4, 1.25, 1.7, 0),  # on the picture
        rect_row(2.1, 2.8, 0.5, 0.9, 0),  # on the door (and its frame)
        rect_row(3.6, 4.4, 0.3, 0.75, 0),  # behind the sofa
        rect_row(3.6, 4.4, 1.2, 1.65, 0),  # above the sofa: free
        rect_row(0.5, 1.3, 1.0, 1.45, 0, y=1.0),  # 1 m in front of the wall
        rect_row(5.6, 6.4, 1.0, 1.45, 0),  # half beyond the wall's end
        rect_row(2.7, 3.9, 0.2, 0.6, 0),  # 0.27 m on the door and frame, 0.4 m on the sofa
        rect_row(2.87, 3.7, 1.0, 1.4, 0),  # 0.1 of its 0.83 m on the door frame (12 % <= 15 %): a TP
    ]
    s = judged(rows, synthetic_gt())
    assert list(s.label) == ["FP", "FP", "FP", "TP", "FP", "FP", "FP", "TP"]
    assert list(s.cause) == [
        "picture",
        "door",
        "furniture",
        "free wall",
        "no wall",
        "no wall",
        "furniture",
        "free wall",
    ]


def test_ties_go_to_the_first_cause():
    # 0.2 m of door (u 2.7-2.9) and 0.2 m of sofa (u 3.5-3.7) at z 0.2-0.6: equal shares -> door.
    gt = synthetic_gt([b for b in BLOCKED if b[0] != "door frame"])
    s = judged([rect_row(2.7, 3.7, 0.2, 0.6, 0)], gt)
    assert list(s.cause) == ["door"] and FP_CAUSES.index("door") < FP_CAUSES.index("furniture")


def test_unknown_reason_is_an_error():
    gt = synthetic_gt([*BLOCKED, ("hammock", 5.2, 5.9, 0.5, 1.5)])
    with pytest.raises(InputError, match="hammock"):
        judged([rect_row(3.6, 4.4, 1.2, 1.65, 0)], gt)


@pytest.mark.slow
def test_every_generator_reason_has_a_cause(tmp_path):
    """The catalogue's object names, opening and defect kinds; and every reason of a home of each profile."""
    from projscore.synth import generator
    from projscore.synth.ground_truth import scene_truth, write_ground_truth
    from projscore.synth.scene import DEFECT_KINDS

    names = {
        i.name
        for d in (
            generator._WALL_ITEMS,
            generator._MOUNTED_ITEMS,
            generator._FREE_ITEMS,
            generator._FREE_TALL_ITEMS,
        )
        for i in d.values()
    }
    kinds = {"door", "doorway", "window", *(k for k in DEFECT_KINDS if k != "floor_hole")}
    assert names | kinds <= set(REASON_CAUSES)
    for profile in generator.PROFILES:
        scene = generator.generate_scene(profile, f"{profile}_0", 3)
        truths = scene_truth(scene)
        reasons = {b[0] for t in truths for b in t.blocked}
        assert reasons and reasons <= set(REASON_CAUSES), reasons - set(REASON_CAUSES)
        # The reader carries the rectangles as written.
        write_ground_truth(scene, tmp_path / profile)
        gt = load_ground_truth(tmp_path / profile)
        i = int(np.argmax([len(t.blocked) for t in truths]))
        assert [tuple(vars(b).values()) for b in gt.walls[i].blocked] == [tuple(b) for b in truths[i].blocked]


def test_reader_rejects_a_bad_blocked_entry(tmp_path):
    from projscore.synth.generator import generate_scene
    from projscore.synth.ground_truth import read_ground_truth, save_ground_truth, write_ground_truth

    write_ground_truth(generate_scene("scannet", "s", 0), tmp_path)
    doc, masks = read_ground_truth(tmp_path)
    doc["walls"][0]["blocked"] = [{"reason": "picture", "u0_m": "left", "u1_m": 1, "z0_m": 0, "z1_m": 1}]
    save_ground_truth(tmp_path, doc, masks)
    with pytest.raises(InputError, match="wall 0 blocked entry 0"):
        load_ground_truth(tmp_path)


def test_real_scan_causes_from_the_obstructing_labels():
    """Wall y = 0 of a 6 x 4 m room: a picture patch, a door, a cabinet and a stretch the scan missed."""
    objects = [
        Box((0.5, 0.0, 1.2, 1.5, 0.03, 1.8), label=11, instance=10),  # picture on the wall
        Box((2.0, 0.0, 0.0, 2.9, 0.04, 2.1), label=8, instance=11),  # door
        Box((3.5, 0.0, 0.0, 5.0, 0.5, 0.9), label=3, instance=12),  # cabinet in front
    ]
    pts = box_room(size=(6.0, 4.0, 2.5), spacing=0.02, objects=objects)
    xyz = pts.xyz.astype(np.float64)
    hole = (xyz[:, 1] < 0.01) & (xyz[:, 0] > 5.1) & (xyz[:, 0] < 5.9) & (xyz[:, 2] > 1.0) & (xyz[:, 2] < 2.0)
    keep = ~hole
    wall = Wall(
        np.array([0.0, 0.0]), np.array([6.0, 0.0]), np.array([0.0, 1.0]), 0.0, 2.5,
        np.zeros((0, 3), np.int32), np.zeros((0, 3), np.int32), 0.0, 0,
    )  # fmt: skip
    gt = ground_truth_from_points(xyz[keep], pts.semantic[keep], [wall])
    obs = gt.walls[0].obstruction
    assert obs.shape == gt.walls[0].mask.shape and obs.dtype == np.uint16
    assert (obs[26:34, 12:28] == 11).all() and (obs[2:40, 42:56] == 8).all() and (obs[2:16, 72:98] == 3).all()
    assert (obs[gt.walls[0].mask] == 0).all()  # free cells have no obstruction
    rows = [
        rect_row(0.6, 1.4, 1.3, 1.7, 0),  # picture
        rect_row(2.1, 2.8, 0.5, 0.9, 0),  # door
        rect_row(3.6, 4.4, 0.2, 0.6, 0),  # cabinet
        rect_row(5.2, 5.8, 1.2, 1.6, 0),  # the hole in the scan
        rect_row(3.6, 4.4, 1.3, 1.75, 0),  # above the cabinet: free
    ]
    s = judged(rows, gt)
    assert list(s.cause) == ["picture", "door", "furniture", "unscanned", "free wall"]


def test_fp_causes_table():
    gt = synthetic_gt()
    one = evaluate_surfaces(
        pd.DataFrame(
            [rect_row(0.6, 1.4, 1.25, 1.7, 5), rect_row(2.1, 2.8, 0.5, 0.9, 4)]
            + [rect_row(0, 0.1, 0, 0.1, 1)] * 3
        ),
        gt,
        StudyConfig(),
    )
    two = evaluate_surfaces(
        pd.DataFrame(
            [rect_row(0.7, 1.3, 1.3, 1.7, 5), rect_row(3.6, 4.4, 1.2, 1.65, 4)]
            + [rect_row(0, 0.1, 0, 0.1, 1)] * 3
        ),
        gt,
        StudyConfig(),
    )
    table = fp_causes([("a", one), ("a", two), ("b", two)])
    assert list(table.columns) == ["dataset", "cause", "fp", "share_pct"]
    assert len(table) == 2 * len(FP_CAUSES)
    a = table[table.dataset == "a"].set_index("cause")
    assert a.fp.to_dict() == {
        "door": 1,
        "window": 0,
        "picture": 2,
        "furniture": 0,
        "unscanned": 0,
        "no wall": 0,
    }
    assert a.share_pct["picture"] == pytest.approx(200 / 3) and a.share_pct.sum() == pytest.approx(100)
    b = table[table.dataset == "b"].set_index("cause")
    assert b.fp["picture"] == 1 and b.share_pct["picture"] == 100.0
    empty = fp_causes(
        [("c", evaluate_surfaces(pd.DataFrame([rect_row(3.6, 4.4, 1.2, 1.65, 4)] * 2), gt, StudyConfig()))]
    )
    assert (empty.fp == 0).all() and empty.share_pct.isna().all()
