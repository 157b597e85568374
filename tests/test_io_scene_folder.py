"""SceneFolder: every artifact saved and loaded back through one object, and every reader refuses bad files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from projscore import score
from projscore.errors import InputError
from projscore.io import read_npz, write_json_atomic, write_npz_atomic
from projscore.io.artifact_names import ARTIFACTS
from projscore.io.ground_truth import GroundTruth
from projscore.io.scene_folder import SceneFolder, scene_folders
from projscore.io.scores import SURFACE_COLUMNS, SURFACE_CORNER_COLUMNS
from projscore.studies import loader
from projscore.types import FREE, OCCUPIED, UNKNOWN, Grid2D, ReachMap, ScoreGrid, VoxelMap, Wall, WallSet


def _voxel_map() -> VoxelMap:
    m = 5
    rng = np.random.default_rng(1)
    return VoxelMap(
        voxel_size=0.1,
        origin=np.array([-1.0, -2.0, 0.0]),
        ijk=rng.integers(0, 20, (m, 3)).astype(np.int32),
        mean=rng.normal(size=(m, 3)).astype(np.float32),
        cov=np.tile(np.array([1e-3, 0, 0, 1e-3, 0, 1e-3], np.float32), (m, 1)),
        count=np.arange(1, m + 1, dtype=np.uint32),
        semantic=np.array([1, 1, 2, 2, 5], np.uint16),
        instance=np.array([3, 3, 0, 0, 9], np.uint32),
        floor_z=0.05,
        scene_id="s1",
        source="morphia",
    )


def _walls() -> WallSet:
    wall = Wall(
        p0=np.array([0.0, 0.0]),
        p1=np.array([3.0, 0.0]),
        normal=np.array([0.0, 1.0]),
        z_min=0.0,
        z_max=2.5,
        thin_ijk=np.array([[1, 0, 2], [2, 0, 2]], np.int32),
        thick_ijk=np.array([[1, 0, 2], [2, 0, 2], [2, 1, 2]], np.int32),
        rms_m=0.01,
        inliers=2,
    )
    return WallSet(
        walls=(wall,),
        other_ijk=np.array([[5, 5, 5]], np.int32),
        voxel_size=0.1,
        origin=np.zeros(3),
        floor_z=0.0,
    )


def _reach() -> ReachMap:
    occ = np.array([[FREE, FREE, OCCUPIED], [UNKNOWN, FREE, FREE]], np.int8)
    return ReachMap(
        grid=Grid2D(origin_xy=np.array([0.5, -0.5]), resolution=0.1, shape=(2, 3)),
        occupancy=occ,
        traversable=occ == FREE,
        cost_m=np.array([[0, 0.1, np.inf], [np.inf, 0.14, 0.24]], np.float32),
        start_xy=np.array([0.55, -0.45]),
        floor_z=0.0,
        robot_radius_m=0.25,
    )


def _scores() -> ScoreGrid:
    s = np.zeros((2, 3, 4), np.float32)
    s[1, 2, 3] = 1.5
    return ScoreGrid(
        origin_xy=np.array([0.4, -0.4]),
        step_m=0.2,
        yaw_rad=np.linspace(0, 2 * np.pi, 4, endpoint=False),
        score=s,
        wall_id=np.where(s > 0, 0, -1).astype(np.int16),
    )


def _surfaces() -> pd.DataFrame:
    row = {c: 0.5 for c in SURFACE_COLUMNS}
    row.update(ix=2, iy=1, k=3, wall_id=0, score=1.5)
    table = pd.DataFrame([row], columns=list(SURFACE_COLUMNS))
    return table.astype({"ix": np.int32, "iy": np.int32, "k": np.int32, "wall_id": np.int16})


def _ground_truth() -> tuple[dict, dict[str, np.ndarray]]:
    mask = np.ones((250, 300), bool)
    mask[:, 100:150] = False
    doc = {
        "schema": "ground_truth/1",
        "scene_id": "s1",
        "floor_z_m": 0.0,
        "resolution_m": 0.01,
        "walls": [
            {
                "id": 4,
                "p0": [0, 0],
                "p1": [3, 0],
                "normal": [0, 1],
                "z_min_m": 0.0,
                "z_max_m": 2.5,
                "mask_key": "w",
            }
        ],
    }
    return doc, {"w": mask}


def test_every_artifact_round_trips_under_its_documented_name(tmp_path: Path) -> None:
    folder = SceneFolder(tmp_path, "synthetic", "s1")
    vmap, walls, reach, grid, table = _voxel_map(), _walls(), _reach(), _scores(), _surfaces()
    doc, masks = _ground_truth()
    folder.save_map(vmap)
    folder.save_summary({"profile": "morphia", "points": 10})
    folder.save_walls(walls, config_hash="abc")
    merges = [{"id": 0, "pieces": [[0.0, 0.0, 1.0, 0.0]], "gaps": []}]
    folder.save_wall_merges(merges)
    folder.save_reach(reach, config_hash="def")
    folder.save_occupancy(reach)
    folder.save_scores(grid, config_hash="ghi")
    folder.save_surfaces(table)
    folder.save_timing({"score": {"seconds": 1.0}})
    folder.save_ground_truth(doc, masks)
    written = sorted(p.name for p in folder.dir.iterdir())
    expected = {k for k in ARTIFACTS if k not in ("walls_figure", "heatmap")}
    assert written == sorted(ARTIFACTS[k] for k in expected)
    assert folder.has(*expected) and not folder.has("heatmap")
    assert folder.load_wall_merges() == merges

    back = folder.load_map()
    for name in ("ijk", "mean", "cov", "count", "semantic", "instance", "origin"):
        np.testing.assert_array_equal(getattr(back, name), getattr(vmap, name))
    assert back.floor_z == vmap.floor_z and back.scene_id == "s1"
    assert folder.load_summary() == {"profile": "morphia", "points": 10}
    assert folder.load_timing() == {"score": {"seconds": 1.0}}

    w = folder.load_walls()
    np.testing.assert_array_equal(w.walls[0].thick_ijk, walls.walls[0].thick_ijk)
    np.testing.assert_array_equal(w.other_ijk, walls.other_ijk)
    np.testing.assert_array_equal(folder.load_wall_lines(), [[[0, 0], [3, 0]]])
    assert folder.walls_config_hash() == "abc"

    r = folder.load_reach()
    np.testing.assert_array_equal(r.occupancy, reach.occupancy)
    np.testing.assert_array_equal(r.cost_m, reach.cost_m)
    assert r.grid.shape == (2, 3) and folder.reach_config_hash() == "def"
    # map_server: top row = largest y; 0 occupied, 254 free, 205 unknown.
    np.testing.assert_array_equal(folder.load_occupancy_image(), [[205, 254, 254], [254, 254, 0]])

    g = folder.load_scores()
    np.testing.assert_array_equal(g.score, grid.score)
    np.testing.assert_array_equal(g.wall_id, grid.wall_id)
    assert folder.scores_config_hash() == "ghi"
    pd.testing.assert_frame_equal(folder.load_surfaces(), table)

    gt = folder.load_ground_truth()
    assert isinstance(gt, GroundTruth) and gt.scene_id == "s1" and gt.walls[0].wall_id == 4
    assert gt.walls[0].mask.sum() == 250 * 250 and gt.walls[0].length_m == 3.0
    assert [f.key for f in scene_folders(tmp_path)] == ["synthetic/s1"]


def test_one_definition_of_the_surfaces_columns() -> None:
    assert loader.SURFACE_COLUMNS == SURFACE_COLUMNS
    assert tuple(score.surfaces_frame([]).columns) == SURFACE_COLUMNS
    assert SURFACE_CORNER_COLUMNS == tuple(f"c{i}{a}" for i in range(4) for a in "xyz")
    assert loader.SURFACE_CORNER_COLUMNS == SURFACE_CORNER_COLUMNS


def _expect(match: str, load) -> None:
    with pytest.raises(InputError, match=match) as err:
        load()
    assert "\n" not in str(err.value)


def test_scores_and_reach_without_schema_are_refused(tmp_path: Path) -> None:
    folder = SceneFolder(tmp_path, "d", "s")
    folder.save_scores(_scores())
    arrays = read_npz(folder.path("scores"))
    del arrays["schema"]
    write_npz_atomic(folder.path("scores"), arrays)
    _expect(r"scores\.npz: missing array\(s\) schema", folder.load_scores)
    arrays["schema"] = np.array("scores/2")
    write_npz_atomic(folder.path("scores"), arrays)
    _expect(r"scores\.npz: schema is 'scores/2', expected 'scores/1'", folder.load_scores)
    arrays.update(schema=np.array("scores/1"), wall_id=np.zeros((2, 3), np.int16))
    write_npz_atomic(folder.path("scores"), arrays)
    _expect("inconsistent shapes", folder.load_scores)

    folder.save_reach(_reach())
    arrays = read_npz(folder.path("reach"))
    del arrays["occupancy"]
    write_npz_atomic(folder.path("reach"), arrays)
    _expect(r"reach\.npz: missing array\(s\) occupancy", folder.load_reach)


def test_bad_surfaces_tables_are_refused(tmp_path: Path) -> None:
    folder = SceneFolder(tmp_path, "d", "s")
    folder.save_surfaces(_surfaces().drop(columns=["incidence_rad"]))
    _expect(r"surfaces\.parquet: missing column\(s\) incidence_rad", folder.load_surfaces)
    folder.save_surfaces(_surfaces().astype({"ix": np.float64}))
    _expect(r"column\(s\) ix must hold integers", folder.load_surfaces)
    folder.path("surfaces").write_bytes(b"PAR1 not really")
    _expect("not a readable Parquet file", folder.load_surfaces)


def test_bad_ground_truth_is_refused(tmp_path: Path) -> None:
    folder = SceneFolder(tmp_path, "d", "s")
    doc, masks = _ground_truth()

    def case(change, match: str, new_masks=None) -> None:
        d = {**doc, "walls": [dict(doc["walls"][0])]}
        change(d)
        folder.save_ground_truth(d, new_masks if new_masks is not None else masks)
        _expect(match, folder.load_ground_truth)

    case(lambda d: d.pop("schema"), r"ground_truth\.json: schema is None, expected 'ground_truth/1'")
    case(lambda d: d.pop("walls"), "expected an object with a 'walls' list")
    case(lambda d: d.pop("resolution_m"), "'resolution_m' must be a number")
    case(lambda d: d["walls"][0].pop("normal"), "wall 0 lacks 'normal'")
    case(lambda d: d["walls"][0].update(p1=[1, 2, 3]), "wall 0 'p1' must be 2 finite numbers")
    case(lambda d: d["walls"][0].update(z_min_m=3.0), "z_min_m 3.0 above z_max_m 2.5")
    case(lambda d: None, r"ground_truth_masks\.npz: no mask 'w'", new_masks={"other": masks["w"]})
    case(lambda d: None, "mask w must be 2-D", new_masks={"w": np.ones(5, bool)})


def test_other_json_artifacts_are_checked(tmp_path: Path) -> None:
    folder = SceneFolder(tmp_path, "d", "s")
    write_json_atomic(folder.path("summary"), [1, 2])
    _expect(r"summary\.json: expected a JSON object, got list", folder.load_summary)
    write_json_atomic(
        folder.path("walls"), {"schema": "walls/1", "walls": [{"p0": [0, 0, 0], "p1": [1, 0, 0]}]}
    )
    _expect("walls need p0 and p1", folder.load_wall_lines)
    write_json_atomic(folder.path("walls"), {"walls": []})
    _expect(r"walls\.json: schema is None", folder.load_wall_lines)


def test_load_run_skips_a_scene_whose_scores_have_no_schema(tmp_path: Path) -> None:
    for name in ("good", "old"):
        folder = SceneFolder(tmp_path, "d", name)
        folder.save_scores(_scores())
        folder.save_reach(_reach())
        folder.save_surfaces(_surfaces())
    old = SceneFolder(tmp_path, "d", "old")
    arrays = read_npz(old.path("scores"))
    del arrays["schema"]
    write_npz_atomic(old.path("scores"), arrays)
    run = loader.load_run(tmp_path)
    assert [s.key for s in run.scenes] == ["d/good"]
    assert "scores.npz: missing array(s) schema" in run.skipped["d/old"]
    surf = run.scenes[0].surfaces
    assert list(surf.columns) == list(SURFACE_COLUMNS) and surf["ix"].dtype == np.int64


def test_png_round_trip_and_unreadable_images(tmp_path: Path) -> None:
    from projscore.io.images import read_image, write_png

    rng = np.random.default_rng(4)
    img = rng.integers(0, 256, (9, 16, 3)).astype(np.uint8)
    write_png(tmp_path / "a.png", img)
    np.testing.assert_array_equal(read_image(tmp_path / "a.png"), img)  # PNG is lossless
    write_png(tmp_path / "b.png", img)
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    (tmp_path / "bad.png").write_bytes(b"\x89PNG not really")
    _expect(r"bad\.png: not a readable image", lambda: read_image(tmp_path / "bad.png"))
    _expect(r"absent\.png: file not found", lambda: read_image(tmp_path / "absent.png"))


def test_reading_score_artifacts_loads_neither_the_kernels_nor_open3d() -> None:
    code = (
        "import sys, projscore.io.scores, projscore.io.scene_folder; "
        "print(sorted(m for m in ('numba', 'open3d', 'projscore.score') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
