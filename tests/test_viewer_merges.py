"""The viewer's drawing of how ``whole-walls`` put its walls together: pieces, bridged and kept gaps, why."""

from __future__ import annotations

import numpy as np
import pytest
from rooms import box_room

from projscore.config import Config
from projscore.ndt import build_voxel_map
from projscore.viewer.content import merge_drawing
from projscore.wall_model import merge_record, whole_walls

MERGES = [
    {
        "id": 0,
        "pieces": [[0.0, 0.0, 2.0, 0.0], [2.8, 0.0, 5.0, 0.0]],
        "gaps": [{"a": [2.0, 0.0], "b": [2.8, 0.0], "bridged": True, "reason": "unscanned"}],
    },
    {
        "id": 1,
        "pieces": [[5.0, 0.0, 5.0, 1.5]],
        "gaps": [{"a": [5.0, 1.5], "b": [5.0, 2.5], "bridged": False, "reason": "passage"}],
    },
    {"id": 2, "pieces": [[5.0, 2.5, 5.0, 4.0]], "gaps": []},
]


def test_merge_drawing_by_hand():
    d = merge_drawing(MERGES, 0.25)
    assert d.pieces.shape == (4, 2, 3) and np.all(d.pieces[:, :, 2] == 0.25)
    assert d.pieces[1].tolist() == [[2.8, 0.0, 0.25], [5.0, 0.0, 0.25]]
    assert d.bridged.tolist() == [[[2.0, 0.0, 0.25], [2.8, 0.0, 0.25]]]
    assert d.kept.tolist() == [[[5.0, 1.5, 0.25], [5.0, 2.5, 0.25]]]
    assert [t for t, _ in d.gap_labels] == ["wall 0: 0.80 m, unscanned", "wall 1: 1.00 m, passage"]
    assert d.gap_labels[0][1] == pytest.approx((2.4, 0.0, 0.25))
    assert d.summary.splitlines() == [
        "- wall 0: 2 pieces; gaps 0.80 m bridged (unscanned)",
        "- wall 1: 1 pieces; gaps 1.00 m kept (passage)",
    ]
    empty = merge_drawing([{"id": 0, "pieces": [[0.0, 0.0, 1.0, 0.0]], "gaps": []}], 0.0)
    assert empty.bridged.shape == (0, 2, 3) and empty.summary == "no gaps: every wall is one piece"


def test_merge_drawing_of_a_wall_bridged_over_an_unscanned_stretch():
    # The south wall of a box room has no points from x = 2.0 to 2.8 m: one wall, its gap drawn bridged.
    room = box_room(size=(5.0, 4.0, 2.6))
    keep = ~((room.instance == 3) & (room.xyz[:, 0] > 2.0) & (room.xyz[:, 0] < 2.8))
    points = type(room)(room.xyz[keep], room.semantic[keep], room.instance[keep], "room", "test")
    d = merge_drawing(merge_record(whole_walls(build_voxel_map(points, Config().ndt), 0.3)), 0.1)
    assert len(d.bridged) == 1 and len(d.kept) == 0
    a, b = d.bridged[0]
    assert abs(a[1]) < 0.1 and abs(b[1]) < 0.1  # on the south wall
    assert abs(b[0] - a[0]) == pytest.approx(0.8, abs=0.15)
    assert d.gap_labels[0][0].endswith("unscanned")
    assert len(d.pieces) == 5  # the south wall's two pieces and the three other walls
