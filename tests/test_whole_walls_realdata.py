"""whole-walls on the 11 real ScanNet scans of ../shared/realdata (skipped where absent): the walls found
against the scans' own wall instance labels, beside paper's Algorithm 1."""

from __future__ import annotations

import pytest
from conftest import realdata_root

from projscore.config import Config
from projscore.datasets import get_adapter
from projscore.methods import get_method
from projscore.ndt import build_voxel_map
from projscore.studies.wall_finding import dataset_table, labelled_wall_points, wall_finding

pytestmark = pytest.mark.realdata

SCENES = (
    "scene0000_00 scene0001_00 scene0002_00 scene0003_00 scene0004_00 scene0005_00 scene0005_01"
    " scene0006_00 scene0006_01 scene0006_02 scene0007_00"
).split()


@pytest.fixture(scope="module")
def measured():
    import pandas as pd

    root = realdata_root() / "scannet"
    if not all(
        (root / f"{s}_ins_label.npy").exists() or (root / f"{s}_ins_label_all.npy").exists() for s in SCENES
    ):
        pytest.skip(f"real ScanNet scans not present at {root}")

    cfg = Config()
    adapter = get_adapter("scannet-export")
    alpha = cfg.walls.alpha_for("scannet")
    rows = []
    for scene in SCENES:
        points = adapter.load(root, scene, cfg)
        vmap = build_voxel_map(points, cfg.ndt)
        truth = labelled_wall_points(points)
        for name in ("paper", "whole-walls"):
            method = get_method(name)
            walls = method.extract(vmap, method.configure(cfg), alpha)
            rows.append(
                {"dataset": "scannet", "scene_id": scene, "method": name}
                | wall_finding(truth, walls, vmap.floor_z)
            )
    return dataset_table(pd.DataFrame(rows)).set_index("method")


def test_whole_walls_find_the_real_walls(measured) -> None:
    row = measured.loc["whole-walls"]
    assert row["instances"] == 42
    # Measured 0.984, 0.976 (41 of 42), 0.905 (38 of 42), 1.19 on these scans; the targets are
    # 0.97, 0.92, 0.85 and 1.3.
    assert row["union_coverage"] >= 0.97
    assert row["instances_covered_share"] >= 0.95
    assert row["one_segment_recall"] >= 0.88
    assert row["segments_per_instance"] <= 1.3


def test_paper_finds_them_in_pieces(measured) -> None:
    # Algorithm 1 on the same scans: 0.854, 0.69 (29 of 42), 0.50 (21 of 42), 1.30.
    paper, whole = measured.loc["paper"], measured.loc["whole-walls"]
    assert paper["union_coverage"] == pytest.approx(0.854, abs=0.01)
    assert paper["instances_one_segment"] == 21
    assert whole["instances_one_segment"] >= paper["instances_one_segment"] + 15
