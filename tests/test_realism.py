"""The realism table: statistics against maps and runs the tests build, and against the search-radius study."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from projscore.cli import cli
from projscore.studies.loader import load_run
from projscore.studies.realism import (
    CROSSING_COLUMN,
    DISTANCE_COLUMN,
    GAIN_COLUMN,
    TABLE_RADII_M,
    driven_distance,
    free_wall_share,
    realism_tables,
    success_gain,
    wall_detection,
)
from projscore.studies.search_radius import dataset_selections, radius_scene, success_table
from projscore.synth.profiles import SCANNET_FIT_SCANS, SCANNET_HELD_OUT_SCANS
from projscore.types import VoxelMap, Wall, WallSet

VS = 0.1


def _room_map(obstacle: bool) -> VoxelMap:
    """A wall plane x = -0.05 (cells i = -1, y 0..4, z 0..2.5), floor x 0..3, and a box 0.3 m in front.

    The box's cells have centres x = 0.35, y 1.05..1.95, z 0.55..1.45 (label 5, chair).
    """
    ijk, mean, sem, inst = [], [], [], []
    for j in range(40):
        for k in range(25):
            ijk.append((-1, j, k))
            mean.append((-0.05, (j + 0.5) * VS, (k + 0.5) * VS))
            sem.append(1)
            inst.append(7)
    for i in range(30):
        for j in range(40):
            ijk.append((i, j, -1))
            mean.append(((i + 0.5) * VS, (j + 0.5) * VS, -0.05))
            sem.append(2)
            inst.append(8)
    if obstacle:
        for j in range(10, 20):
            for k in range(5, 15):
                ijk.append((3, j, k))
                mean.append((0.35, (j + 0.5) * VS, (k + 0.5) * VS))
                sem.append(5)
                inst.append(9)
    n = len(ijk)
    cov = np.zeros((n, 6), np.float32)
    cov[:, 0] = 1e-5  # xx: thin along x (the wall's normal)
    cov[:, 3] = 1e-3  # yy
    cov[:, 5] = 1e-3  # zz
    return VoxelMap(
        voxel_size=VS,
        origin=np.zeros(3),
        ijk=np.asarray(ijk, np.int32),
        mean=np.asarray(mean, np.float32),
        cov=cov,
        count=np.ones(n, np.uint32),
        semantic=np.asarray(sem, np.uint16),
        instance=np.asarray(inst, np.uint32),
        floor_z=0.0,
    )


def _wall(y0: float, y1: float) -> Wall:
    return Wall(
        p0=np.array([-0.05, y0]),
        p1=np.array([-0.05, y1]),
        normal=np.array([1.0, 0.0]),
        z_min=0.0,
        z_max=2.5,
        thin_ijk=np.zeros((0, 3), np.int32),
        thick_ijk=np.zeros((0, 3), np.int32),
        rms_m=0.0,
        inliers=0,
    )


def test_free_wall_share_counts_the_cells_the_box_blocks() -> None:
    assert free_wall_share(_room_map(False)) == 1.0
    # Band 0.5-2.0 m: wall rows z = 0.55..1.95 (15 rows) x 40 columns.  The box blocks the cells within
    # one voxel of its cells along the wall and in height: columns y = 0.95..2.05 (12), rows 0.55..1.55 (11).
    assert free_wall_share(_room_map(True)) == pytest.approx(1 - 12 * 11 / (40 * 15))
    # With a clearance of 0.25 m the box, 0.35-0.45 m in front of the wall, obstructs nothing.
    assert free_wall_share(_room_map(True), clearance_m=0.25) == 1.0


def _walls(*walls: Wall) -> WallSet:
    return WallSet(
        walls=walls, other_ijk=np.zeros((0, 3), np.int32), voxel_size=VS, origin=np.zeros(3), floor_z=0.0
    )


def test_wall_detection_share_and_segments_per_instance() -> None:
    vmap = _room_map(False)
    walls = _walls(_wall(0.0, 2.0))
    found, per_wall = wall_detection(vmap, walls)
    # Found: columns y <= 2.0 + 0.1 (centres 0.05..2.05: 21 of 40).
    assert found == pytest.approx(21 / 40) and per_wall == 1.0
    two = _walls(_wall(0.0, 2.0), _wall(2.1, 4.0))
    found, per_wall = wall_detection(vmap, two)
    assert found == 1.0 and per_wall == 2.0
    assert wall_detection(vmap, _walls()) == (0.0, 0.0)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("realism")
    runner = CliRunner()
    for args in (
        ["synth", "--profile", "scannet", "--scenes", "2", "--seed", "3", "--out", str(root / "synth")],
        [
            "build-maps",
            "--dataset",
            "scannet",
            "--root",
            str(root / "synth" / "scannet"),
            "--out",
            str(root / "run"),
        ],
        ["score", "--run", str(root / "run"), "--step", "0.4", "--angles", "12"],
    ):
        res = runner.invoke(cli, args)
        assert res.exit_code == 0, res.output
    return root / "run"


def test_table_agrees_with_the_search_radius_study_and_the_maps(small_run: Path) -> None:
    table, scenes = realism_tables(small_run)
    assert list(table["dataset"]) == ["scannet"] and len(scenes) == 2
    run = load_run(small_run)
    rs = [radius_scene(s.scene_id, s.scores, s.surfaces, s.reach) for s in run.scenes]
    curve = success_table(dataset_selections("scannet", rs, run.config.study, run.config.seed))
    curve = curve[curve["metric"] == "euclidean"]
    pct = {}
    for r in TABLE_RADII_M:
        pct[r] = float(curve[np.isclose(curve["radius_m"], r)]["success_pct"].iloc[0])
        assert table[f"success_pct_{r:g}m"].iloc[0] == pytest.approx(pct[r])
    assert table[GAIN_COLUMN].iloc[0] == pytest.approx(pct[1.2] - pct[0.2])
    # The driven distance: Figure 3b's table of the same selections, its last point and its 2.5 m crossing.
    from projscore.studies.distance import distance_table

    d = distance_table(dataset_selections("scannet", rs, run.config.study, run.config.seed))
    d = d[d["metric"] == "euclidean"].sort_values("radius_m")
    assert table[DISTANCE_COLUMN].iloc[0] == pytest.approx(float(d["mean_distance_m"].iloc[-1]))
    reach = d[d["mean_distance_m"] >= 2.5]
    want = float(reach["radius_m"].iloc[0]) if len(reach) else float("nan")
    assert table[CROSSING_COLUMN].iloc[0] == pytest.approx(want, nan_ok=True)
    # Within rooms that have a success: the share of scenes with one, NaN in the others.
    has = scenes["no_success"] == 0.0
    assert (
        scenes.loc[has, "success_cell_share_where_any"].tolist()
        == scenes.loc[has, "success_cell_share"].tolist()
    )
    assert scenes.loc[~has, "success_cell_share_where_any"].isna().all()
    if has.any():
        want_where = scenes.loc[has, "success_cell_share"].mean()
        assert table["success_cell_share_where_any"].iloc[0] == pytest.approx(want_where)
    # Floor area: the floor-labelled columns of map.npz, counted here independently.
    from projscore.io.maps import load_voxel_map

    for row in scenes.itertuples():
        vmap = load_voxel_map(small_run / "scannet" / row.scene_id / "map.npz")
        cols = {tuple(c) for c in vmap.ijk[vmap.semantic == 2][:, :2].tolist()}
        assert row.floor_area_m2 == pytest.approx(len(cols) * 0.01)
        assert 0.0 <= row.success_cell_share <= 1.0 and 0.0 <= row.gt_free_wall_share <= 1.0
    assert table["no_success_share"].iloc[0] == pytest.approx(scenes["no_success"].mean())


def test_cli_prints_the_table_and_writes_csvs(small_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "realism.csv"
    res = CliRunner().invoke(cli, ["realism", "--run", str(small_run), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "| search-radius success at 0.2 m (%) |" in res.output
    assert "| same, within scenes that have one |" in res.output
    assert "| success gained from 0.2 to 1.2 m (points) |" in res.output
    assert "| driven distance at the largest radius (m) |" in res.output
    assert "| radius where the driven distance reaches 2.5 m (m) |" in res.output
    assert out.is_file() and (tmp_path / "realism_scenes.csv").is_file()
    bad = CliRunner().invoke(cli, ["realism", "--run", str(tmp_path / "missing")])
    assert bad.exit_code == 1 and "run folder not found" in bad.output


def test_cli_keeps_only_the_scenes_asked_for(small_run: Path) -> None:
    _, scenes = realism_tables(small_run)
    one = str(scenes["scene_id"].iloc[0])
    res = CliRunner().invoke(cli, ["realism", "--run", str(small_run), "--scenes", one])
    assert res.exit_code == 0, res.output
    assert "| scenes | 1 |" in res.output
    bad = CliRunner().invoke(cli, ["realism", "--run", str(small_run), "--scenes", " , "])
    assert bad.exit_code != 0 and "--scenes" in bad.output


def test_driven_distance_last_point_and_first_crossing() -> None:
    import pandas as pd

    # Two starts per radius; a start without a pose (found False, distance NaN) is left out of the mean.
    radii = [0.2, 0.4, 0.6, 0.8]
    dist = [[0.1, 0.3], [1.0, 2.0], [2.4, 2.8], [3.0, float("nan")]]
    rows = [
        {"dataset": "d", "metric": "euclidean", "radius_m": r, "distance_m": x, "found": bool(np.isfinite(x))}
        for r, xs in zip(radii, dist)
        for x in xs
    ]
    last, crossing = driven_distance(pd.DataFrame(rows))
    assert last == pytest.approx(3.0) and crossing == pytest.approx(0.6)  # means 0.2, 1.5, 2.6, 3.0
    last, crossing = driven_distance(pd.DataFrame(rows), limit_m=5.0)
    assert last == pytest.approx(3.0) and np.isnan(crossing)
    empty = pd.DataFrame(columns=["dataset", "metric", "radius_m", "distance_m", "found"])
    assert all(np.isnan(v) for v in driven_distance(empty))


def test_success_gain_is_the_difference_of_the_two_radii() -> None:
    import pandas as pd

    sel = pd.DataFrame(
        {"radius_m": [0.2] * 4 + [1.2] * 4 + [5.0] * 4, "success": [1, 0, 0, 0, 1, 1, 1, 0, 1, 1, 1, 1]}
    )
    assert success_gain(sel) == pytest.approx(50.0)
    assert success_gain(sel, (1.2, 5.0)) == pytest.approx(25.0)
    assert np.isnan(success_gain(sel, (0.2, 2.0)))


@pytest.mark.realdata
@pytest.mark.slow
def test_real_scans_give_the_measured_curve(realdata_scannet: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    for args in (
        [
            "build-maps",
            "--dataset",
            "scannet-export",
            "--root",
            str(realdata_scannet),
            "--out",
            str(tmp_path),
        ],
        ["score", "--run", str(tmp_path)],
    ):
        res = runner.invoke(cli, args)
        assert res.exit_code == 0, res.output
    table, scenes = realism_tables(tmp_path)
    row = table.iloc[0]
    # The curve the report of the same run shows (issue 13): 82 / 90 / 92 / 92 %.
    assert [round(row[f"success_pct_{r:g}m"]) for r in (0.2, 1.2, 5.0, 10.0)] == [82, 90, 92, 92]
    assert row["success_cell_share_where_any"] == pytest.approx(0.916, abs=0.001)
    assert row[GAIN_COLUMN] == pytest.approx(8.0, abs=0.5)
    # The rooms split for the calibration's held-out check: the hard starts are all in held-out rooms
    # (the kitchen scene0003_00 and the office scene0005_00, narrow aisles between furniture).
    fit, _ = realism_tables(tmp_path, scene_ids=SCANNET_FIT_SCANS)
    held, _ = realism_tables(tmp_path, scene_ids=SCANNET_HELD_OUT_SCANS)
    assert int(fit["scenes"].iloc[0]) == 6 and int(held["scenes"].iloc[0]) == 5
    assert fit["success_cell_share_where_any"].iloc[0] == pytest.approx(0.999, abs=0.001)
    assert held["success_cell_share_where_any"].iloc[0] == pytest.approx(0.834, abs=0.001)
    assert [round(held[f"success_pct_{r:g}m"].iloc[0]) for r in (0.2, 1.2, 5.0)] == [87, 96, 100]
    # scene0004_00 (a glass-walled room) has no wall segment and no successful pose.
    s4 = scenes[scenes["scene_id"] == "scene0004_00"].iloc[0]
    assert s4["walls"] == 0 and s4["no_success"] == 1.0 and row["no_success_share"] == pytest.approx(1 / 11)
