"""Beyond the paper: surface appearance, doors and furniture faces, the viewing height (hand-built rooms)."""

from __future__ import annotations

import dataclasses
import math
from functools import cache

import numpy as np
import pytest
from rooms import Box, box_room

from projscore.appearance import local_texture, luminance, saturation, scene_appearance
from projscore.config import Config, WallsConfig, config_hash, load_config
from projscore.errors import ConfigError
from projscore.io.walls import load_walls, save_walls
from projscore.methods import get_method
from projscore.ndt import build_voxel_map
from projscore.reach import build_reach
from projscore.score import PoseScorer, score_grid
from projscore.types import LabelledPoints
from projscore.walls import extract_walls

YAWS = 2.0 * np.pi * np.arange(36) / 36
LIGHT, DARK = (235, 235, 230), (40, 40, 40)


def _fast(cfg: Config) -> Config:
    return dataclasses.replace(cfg, score=dataclasses.replace(cfg.score, step_m=0.4, angles=12))


def _scene(points: LabelledPoints, method: str, fast: bool = False):
    """(walls, scorer, config) of ``points`` under ``method``."""
    vmap = build_voxel_map(points)
    reach = build_reach(vmap, Config().reach)
    cfg = get_method(method).configure(Config())
    cfg = _fast(cfg) if fast else cfg
    walls = extract_walls(vmap, cfg.walls, 0.3, cfg.seed)
    return walls, PoseScorer(walls, reach, cfg.score, cfg.projector), cfg


def _best(scorer: PoseScorer, x: float, y: float):
    poses = scorer.score_position(x, y, YAWS)
    k = max(range(len(poses)), key=lambda j: (poses[j].score, -j))
    return k, poses[k], poses


# ------------------------------------------------------------------ the appearance model


def test_luminance_saturation_and_texture_by_hand():
    assert luminance(np.array([255, 255, 255])) == pytest.approx(1.0)
    assert luminance(np.array([0, 0, 0])) == 0.0
    # sRGB 128 grey: ((128/255 + 0.055) / 1.055) ** 2.4 = 0.2158605
    assert luminance(np.array([128, 128, 128])) == pytest.approx(0.2158605, abs=1e-6)
    assert saturation(np.array([200, 200, 200])) == 0.0
    assert saturation(np.array([255, 0, 0])) == pytest.approx(1.0)
    # Stripes of 1 and 0.5 one cell wide: every 3x3 window with 3 columns holds 2:1 or 1:2 of them.
    stripes = np.tile(np.array([1.0, 0.5]), (4, 3))
    tex = local_texture(stripes)
    inner = tex[1:-1, 1:-1]
    assert np.allclose(inner, np.sqrt(2.0 / 9.0) * 0.5)  # std of {1, 1, .5} or {.5, .5, 1}: 0.5 * sqrt(2)/3
    flat = local_texture(np.full((3, 4), 0.7))
    assert np.allclose(flat, 0.0)


def test_suitability_mask_follows_floor_and_ceiling():
    grid = np.full((4, 6, 3), np.nan)
    grid[:, :3] = LIGHT
    grid[:, 3:] = DARK
    (app,) = scene_appearance([grid], luminance_floor=0.35, texture_ceiling=0.12, colour_weight=0.5)
    assert app.luminance[0, 0] == pytest.approx(1.0)  # the brightest wall colour is the reference
    y_ratio = luminance(np.array(DARK)) / luminance(np.array(LIGHT))
    assert app.luminance[0, 5] == pytest.approx(y_ratio)
    assert app.usable[:, 0].all() and not app.usable[:, 4:].any()
    assert not app.usable[:, 2].any() and not app.usable[:, 3].any()  # the edge between them is texture


# ------------------------------------------------------------------ light wall vs dark wall


def _light_dark_room(
    light: tuple[int, int, int] = LIGHT, dark: tuple[int, int, int] = DARK
) -> LabelledPoints:
    # Wall x=0 (instance 1) is light, x=5 (2) and the side walls dark; the centre (2.5, 2) is 2.5 m from both.
    return box_room(colours={1: light, 2: dark, 3: dark, 4: dark})


@cache
def _light_dark(method: str):
    return _scene(_light_dark_room(), method)


def test_appearance_chooses_the_light_wall():
    walls_off, off, _ = _light_dark("paper")
    walls_on, on, _ = _light_dark("appearance")
    k_off, best_off, poses_off = _best(off, 2.5, 2.0)
    k_on, best_on, poses_on = _best(on, 2.5, 2.0)
    # Off: today's choice is the dark wall x=5 (the first of two equal yaws).
    assert np.allclose(best_off.corners[:, 0], 5.0, atol=0.06)
    # On: the light wall x=0; the dark walls hold no image from any yaw.
    assert best_on.score > 0
    assert np.allclose(best_on.corners[:, 0], 0.0, atol=0.06)
    for pose in poses_on:
        if pose.score > 0:
            assert np.allclose(pose.corners[:, 0], 0.0, atol=0.06)
    # The light wall's image is the paper's, scaled by its cells' mean suitability (<= 1).
    assert best_on.score == pytest.approx(poses_off[k_on].score * _mean_suitability(on, best_on), rel=1e-9)
    assert best_on.score <= poses_off[k_on].score


def _mean_suitability(scorer: PoseScorer, pose) -> float:
    """Mean suitability of the wall cells whose centres lie inside the pose's image (independent lookup)."""
    grid = scorer.grids[pose.wall_id]
    app = scorer.appearance[pose.wall_id]
    u = (pose.corners[:, :2] - grid.p0) @ grid.tangent
    z = pose.corners[:, 2]
    cols = (grid.col_u > u.min()) & (grid.col_u < u.max())
    rows = (grid.row_z > z.min()) & (grid.row_z < z.max())
    return float(np.mean(app.suitability[np.ix_(rows, cols)]))


def test_appearance_off_is_unchanged_by_colours():
    plain = _scene(box_room(), "paper")[1]
    coloured = _light_dark("paper")[1]
    for a, b in zip(plain.score_position(2.5, 2.0, YAWS), coloured.score_position(2.5, 2.0, YAWS)):
        assert a.score == b.score and a.wall_id == b.wall_id
        assert np.array_equal(a.corners, b.corners, equal_nan=True)


def test_white_room_scores_as_the_paper():
    white = {i: (255, 255, 255) for i in range(1, 7)}
    points = box_room(colours=white)
    _, paper, _ = _scene(points, "paper")
    _, on, _ = _scene(points, "appearance")
    for a, b in zip(paper.score_position(2.0, 1.6, YAWS), on.score_position(2.0, 1.6, YAWS)):
        assert a.score == b.score and np.array_equal(a.corners, b.corners, equal_nan=True)


def test_patterned_wall_loses_to_a_plain_one():
    # Wall x=5 is as light as x=0 but papered with vertical stripes 0.2 m wide of two shades.
    points = _light_dark_room(dark=LIGHT)
    rgb = points.rgb.copy()
    on_x5 = (points.instance == 2) & (np.floor(points.xyz[:, 1] / 0.2).astype(int) % 2 == 1)
    rgb[on_x5] = (120, 120, 115)
    points = dataclasses.replace(points, rgb=rgb)
    _, off, _ = _scene(points, "paper")
    _, on, _ = _scene(points, "appearance")
    assert np.allclose(_best(off, 2.5, 2.0)[1].corners[:, 0], 5.0, atol=0.06)
    best_on = _best(on, 2.5, 2.0)[1]
    assert best_on.score > 0 and np.allclose(best_on.corners[:, 0], 0.0, atol=0.06)


def test_wall_colours_round_trip_and_stay_out_of_the_paper_artifacts(tmp_path):
    walls_on, _, _ = _light_dark("appearance")
    walls_off, _, _ = _light_dark("paper")
    assert all(w.thin_rgb is not None for w in walls_on.walls)
    assert all(w.thin_rgb is None for w in walls_off.walls)
    save_walls(tmp_path / "on", walls_on, "h")
    save_walls(tmp_path / "off", walls_off, "h")
    back = load_walls(tmp_path / "on")
    for a, b in zip(walls_on.walls, back.walls):
        assert np.array_equal(a.thin_rgb, b.thin_rgb)
    with np.load(tmp_path / "off" / "walls.npz") as data:
        assert not any(k.startswith("thin_rgb") for k in data.files)
    assert "surface_class" not in (tmp_path / "off" / "walls.json").read_text()


# ------------------------------------------------------------------ a wardrobe front


def _wardrobe_room() -> LabelledPoints:
    """Every wall hidden behind floor-to-ceiling curtains 0.15 m in front of it; a wardrobe (NYU40 cabinet)
    1.5 m wide and 2 m tall stands in the room, its front the plane y = 1.6 facing +y."""
    length, width, height = 5.0, 4.0, 2.6
    curtains = [
        Box((0.15, 0.0, 0.0, 0.2, width, height), 16, 20),
        Box((length - 0.2, 0.0, 0.0, length - 0.15, width, height), 16, 21),
        Box((0.0, 0.15, 0.0, length, 0.2, height), 16, 22),
        Box((0.0, width - 0.2, 0.0, length, width - 0.15, height), 16, 23),
    ]
    wardrobe = Box((1.5, 1.0, 0.0, 3.0, 1.6, 2.0), 3, 30)
    return box_room((length, width, height), objects=(*curtains, wardrobe))


@cache
def _wardrobe(method: str):
    walls, scorer, cfg = _scene(_wardrobe_room(), method, fast=True)
    grid, table = score_grid(scorer, cfg.score)
    return walls, grid, table


def test_wardrobe_front_is_a_surface_with_furniture_classes():
    walls, grid, table = _wardrobe("surface-classes")
    assert {w.surface_class for w in walls.walls} >= {"wall", "cabinet"}
    assert grid.score.max() > 0
    best = table.loc[table["score"].idxmax()]
    corners = best[[f"c{i}{a}" for i in range(4) for a in "xyz"]].to_numpy(float).reshape(4, 3)
    assert walls.walls[int(best["wall_id"])].surface_class == "cabinet"
    assert np.all(np.abs(corners[:, 1] - 1.6) <= 0.02)  # on the front plane within 2 cm
    assert np.all((corners[:, 0] >= 1.5 - 0.02) & (corners[:, 0] <= 3.0 + 0.02))
    assert np.all((corners[:, 2] >= -0.02) & (corners[:, 2] <= 2.0 + 0.02))
    # Every scoring rectangle is on a wardrobe face (the walls are all behind curtains).
    assert set(walls.walls[int(i)].surface_class for i in table["wall_id"].unique()) == {"cabinet"}


def test_wardrobe_room_scores_zero_with_walls_only():
    walls, grid, table = _wardrobe("paper")
    assert walls.walls and all(w.surface_class == "wall" for w in walls.walls)
    assert grid.score.max() == 0 and len(table) == 0


def test_excluded_and_unknown_surface_classes_are_config_errors():
    with pytest.raises(ConfigError, match="'television' is not a projection surface"):
        WallsConfig(surface_classes=("wall", "television"))
    with pytest.raises(ConfigError, match="walls.surface_classes"):
        load_config(overrides={"walls.surface_classes": ["wall", "sofa"]})
    with pytest.raises(ConfigError, match="holds 'wall'"):
        WallsConfig(surface_classes=("door",))
    assert WallsConfig().min_cells_for("door", 0.1) == 100  # 1.0 m^2 of 0.1 m cells
    assert WallsConfig().min_cells_for("wall", 0.1) == 20


# ------------------------------------------------------------------ the viewing height


def _bookcase_room() -> LabelledPoints:
    """6 x 4 x 3.2 m: bookcases 1.8 m tall along both long walls (free wall above them, 1.4 m); the short
    walls carry a low cabinet (0-0.6 m) and wall cabinets (1.8-3.2 m): a free band 0.6-1.8 m."""
    length, width, height = 6.0, 4.0, 3.2
    objects = [
        Box((0.0, 0.0, 0.0, length, 0.35, 1.8), 10, 20),
        Box((0.0, width - 0.35, 0.0, length, width, 1.8), 10, 21),
        Box((0.0, 0.35, 0.0, 0.4, width - 0.35, 0.6), 15, 22),
        Box((0.0, 0.35, 1.8, 0.35, width - 0.35, height), 15, 23),
        Box((length - 0.4, 0.35, 0.0, length, width - 0.35, 0.6), 15, 24),
        Box((length - 0.35, 0.35, 1.8, length, width - 0.35, height), 15, 25),
    ]
    return box_room((length, width, height), objects=objects)


@cache
def _bookcases(method: str):
    walls, scorer, cfg = _scene(_bookcase_room(), method, fast=True)
    grid, table = score_grid(scorer, cfg.score)
    return scorer, cfg, table


def _centre_z(row) -> float:
    return 0.5 * (float(row["c0z"]) + float(row["c2z"]))


def test_eye_height_moves_the_best_surface_down_to_the_viewer():
    _, _, paper = _bookcases("paper")
    scorer, cfg, eye = _bookcases("eye-height")
    best_paper = paper.loc[paper["score"].idxmax()]
    best_eye = eye.loc[eye["score"].idxmax()]
    assert _centre_z(best_paper) >= 2.1  # over the bookcases
    assert abs(_centre_z(best_eye) - 1.2) <= cfg.score.eye_tolerance_m + 0.05  # where a seated viewer looks
    assert best_eye["score"] < best_paper["score"]


def test_eye_height_factor_scales_the_paper_score():
    _, _, paper = _bookcases("paper")
    scorer, cfg, eye = _bookcases("eye-height")
    sc = cfg.score
    keys = ["ix", "iy", "k"]
    both = paper.merge(eye, on=keys, suffixes=("_p", "_e"))
    same = both[np.isclose(both["c0z_p"], both["c0z_e"]) & np.isclose(both["c2z_p"], both["c2z_e"])
                & np.isclose(both["c0x_p"], both["c0x_e"]) & np.isclose(both["c0y_p"], both["c0y_e"])]  # fmt: skip
    assert len(same) > 20
    # Where the image is the paper's, the score is the paper's times the factor of its centre height.
    zc = 0.5 * (same["c0z_p"] + same["c2z_p"])
    off = np.abs(zc - (scorer.walls.floor_z + sc.eye_height_m)) - sc.eye_tolerance_m
    factor = 1.0 - np.minimum(1.0, np.maximum(0.0, off) / sc.eye_falloff_m)
    assert np.allclose(same["score_e"], same["score_p"] * factor, rtol=1e-9)
    assert (factor < 1).any() and (factor == 1).any()


def test_settings_at_default_keep_the_config_hash():
    base = Config()
    explicit = load_config(
        overrides={
            "walls.surface_classes": ["wall"], "walls.store_colours": False, "score.appearance": False,
            "score.eye_height_m": 0.0, "score.luminance_floor": 0.35, "score.texture_ceiling": 0.12,
        }
    )  # fmt: skip
    assert config_hash(explicit) == config_hash(base)
    _, scorer, _ = _light_dark("paper")
    assert math.isnan(scorer.rule.focus.eye_z_m) and scorer.rule.suitability.size == 0


# ------------------------------------------------------------------ the study, the report section, the figures


def _reach_of_light_dark():
    return build_reach(build_voxel_map(_light_dark_room()), Config().reach)


def test_study_counts_changed_choices_and_renders(tmp_path):
    from projscore.io.scene_folder import SceneFolder
    from projscore.report.surface_settings import (
        plot_appearance_maps,
        plot_best_surfaces,
        surface_settings_section,
    )
    from projscore.studies.surface_settings import (
        best_surfaces,
        choice_changes,
        scene_appearance_maps,
        scene_settings,
    )

    reach = _reach_of_light_dark()
    for method in ("paper", "appearance"):
        walls, scorer, cfg = _light_dark(method)
        cfg = _fast(cfg)
        _, table = score_grid(PoseScorer(walls, reach, cfg.score, cfg.projector), cfg.score)
        folder = SceneFolder(tmp_path, "hand", "room", method)
        folder.method_dir.mkdir(parents=True, exist_ok=True)
        folder.save_walls(walls, "h")
        folder.save_surfaces(table)
        if method == "paper":
            folder.save_reach(reach, "h")
            (folder.dir / "scores.npz").write_bytes(b"")  # scene_folders() finds scenes by their scores
    best = best_surfaces(tmp_path, ("paper", "appearance"))
    assert list(best["method"]) == ["paper", "appearance"]
    on = best.iloc[1]
    assert abs(on["centre_x"]) < 0.06 and abs(best.iloc[0]["centre_x"] - 5.0) < 0.06
    changes = choice_changes(best)
    assert changes.set_index("method").loc["appearance", "changed"] == 1
    assert changes.set_index("method").loc["paper", "changed"] == 0
    text = surface_settings_section(changes, figure="fig.png")
    assert text.startswith("## ") and "| hand | appearance | 1 | 1 | 1 | 0 |" in text and "fig.png" in text
    import pandas as pd

    truth = pd.DataFrame({"method": ["paper", "appearance"], "dataset": ["hand", "hand"],
                          "unsuitable_pct": [40.0, 0.0], "best_on_unsuitable": [1, 0]})  # fmt: skip
    text = surface_settings_section(changes, truth=truth)
    assert "unsuitable_pct" in text and "| 40.0 | 1 |" in text and "| 0.0 | 0 |" in text
    paths = plot_best_surfaces(
        scene_settings(tmp_path, "hand", "room", ("paper", "appearance")), tmp_path / "f"
    )
    assert all(p.stat().st_size > 1000 for p in paths)
    maps = scene_appearance_maps(SceneFolder(tmp_path, "hand", "room", "appearance"), Config())
    assert len(maps) == 4 and maps[3].usable.any() and not maps[1].usable.any()
    assert plot_appearance_maps(maps, tmp_path / "a")[0].stat().st_size > 1000


def test_unsuitable_fraction_by_hand():
    from projscore.studies.surface_settings import unsuitable_fraction

    mask = np.ones((250, 400), bool)  # 1 cm cells: 4 m x 2.5 m face along +x from the origin
    mask[:, 200:] = False  # right half unsuitable (e.g. dark paint)
    faces = [(np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0]), 0.0, mask)]
    rect = np.array([[1.0, 0.02, 1.0], [3.0, 0.02, 1.0], [3.0, 0.02, 2.0], [1.0, 0.02, 2.0]])
    assert unsuitable_fraction(rect, faces, 0.01) == pytest.approx(0.5)
    assert math.isnan(unsuitable_fraction(rect + [0, 1.0, 0], faces, 0.01))  # 1 m off the face plane


@pytest.mark.parametrize("blocked", [False, True])
def test_wardrobe_front_against_object_truth(tmp_path, blocked):
    from projscore.io.scene_folder import SceneFolder
    from projscore.studies.surface_settings import object_surface_truth

    walls, _, table = _wardrobe("surface-classes")
    folder = SceneFolder(tmp_path, "hand", "room", "surface-classes")
    folder.method_dir.mkdir(parents=True)
    folder.save_walls(walls, "h")
    folder.save_surfaces(table)
    (folder.dir / "scores.npz").write_bytes(b"")  # scene_folders() finds scenes by their scores
    mask = np.full((200, 150), not blocked)  # 1 cm cells of the 1.5 m x 2 m front
    front = {"id": 0, "kind": "cabinet", "p0": [3.0, 1.6], "p1": [1.5, 1.6], "normal": [0.0, 1.0],
             "z_min_m": 0.0, "z_max_m": 2.0, "mask_key": "surface_000"}  # fmt: skip
    doc = {"schema": "ground_truth/1", "scene_id": "room", "floor_z_m": 0.0, "resolution_m": 0.01,
           "walls": [], "surfaces": [front]}  # fmt: skip
    SceneFolder(tmp_path, "hand", "room").save_ground_truth(doc, {"surface_000": mask})
    (row,) = object_surface_truth(tmp_path, Config()).to_dict("records")
    assert row["fronts"] == 1 and row["candidates_off_walls"] > 0
    if blocked:
        assert row["on_free_front"] == 0 and row["fronts_big_enough"] == 0 and row["precision_pct"] == 0
    else:
        # Candidates on the back face (y = 1.0) lie on no front: the share on the free front is below 100 %.
        assert 0 < row["on_free_front"] <= row["candidates_off_walls"]
        assert row["fronts_big_enough"] == 1 and row["fronts_found"] == 1 and row["recall_pct"] == 100
