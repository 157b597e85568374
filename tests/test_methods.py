"""Scoring methods: the ablation switches, the 2D laser-map baseline, each on a hand-built room."""

from __future__ import annotations

import dataclasses
from functools import cache, lru_cache

import numpy as np
import pytest
from rooms import Box, box_room

from projscore.config import Config, config_hash, to_dict
from projscore.errors import ConfigError
from projscore.methods import METHODS, get_method
from projscore.methods.map2d_walls import laser_slice, map2d_walls
from projscore.ndt import build_voxel_map
from projscore.reach import build_reach
from projscore.score import PoseScorer, score_grid

# A 5 x 4 x 2.6 m room: a picture on wall x=0 and a shelf on wall x=5, both above the laser plane (0.3 m);
# a tall wardrobe 0.2 m in front of wall y=4.
PICTURE = Box((0.0, 1.0, 1.2, 0.04, 2.0, 1.8), 11, 10)
SHELF = Box((4.7, 1.0, 1.0, 5.0, 3.0, 1.4), 15, 11)
WARDROBE = Box((1.5, 3.2, 0.0, 3.5, 3.8, 2.2), 39, 12)
FAST = {"score": {"step_m": 0.4, "angles": 12}}


@lru_cache(maxsize=1)
def _room():
    vmap = build_voxel_map(box_room(objects=(PICTURE, SHELF, WARDROBE)))
    return vmap, build_reach(vmap, Config().reach)


def _config(**sections) -> Config:
    cfg = Config()
    merged = {name: dict(values) for name, values in FAST.items()}
    for name, values in sections.items():
        merged.setdefault(name, {}).update(values)
    for name, values in merged.items():
        cfg = dataclasses.replace(cfg, **{name: dataclasses.replace(getattr(cfg, name), **values)})
    return cfg


@cache
def _run(method: str):
    """(walls, surfaces table) of the room under ``method``."""
    vmap, reach = _room()
    m = get_method(method)
    cfg = m.configure(_config())
    walls = m.extract(vmap, cfg, 0.3)
    _, table = score_grid(PoseScorer(walls, reach, cfg.score, cfg.projector), cfg.score)
    return walls, table


def _overlapping(table, axis: str, value: float, box: Box) -> int:
    """Rectangles on the wall plane ``axis = value`` that overlap ``box``'s face on it (area > 1 cm^2)."""
    other = "y" if axis == "x" else "x"
    x0, y0, z0, x1, y1, z1 = box.bounds
    lo, hi = (y0, y1) if axis == "x" else (x0, x1)
    cols = [f"c{i}" for i in range(4)]
    on = np.all([np.abs(table[f"{c}{axis}"] - value) < 0.1 for c in cols], axis=0)
    a = np.min([table[f"{c}{other}"] for c in cols], axis=0)
    b = np.max([table[f"{c}{other}"] for c in cols], axis=0)
    za = np.min([table[f"{c}z"] for c in cols], axis=0)
    zb = np.max([table[f"{c}z"] for c in cols], axis=0)
    overlap = np.clip(np.minimum(b, hi) - np.maximum(a, lo), 0, None) * np.clip(
        np.minimum(zb, z1) - np.maximum(za, z0), 0, None
    )
    return int(np.count_nonzero(on & (overlap > 1e-4)))


# ------------------------------------------------------------------ registry and switches


def test_registry_names_and_unknown_method():
    assert list(METHODS) == [
        "paper", "2d-map", "no-semantics", "no-occlusion", "no-thin-set", "no-angle", "no-distance",
        "appearance", "surface-classes", "eye-height", "whole-walls",
    ]  # fmt: skip
    with pytest.raises(ConfigError, match="unknown scoring method 'nope'"):
        get_method("nope")


def test_switches_at_default_keep_the_config_hash():
    base = Config()
    explicit = _config(
        walls={"semantics": True, "thin_refit": True}, score={"occlusion": True, "angle_term": True}
    )
    assert config_hash(explicit) == config_hash(_config())
    assert config_hash(get_method("paper").configure(base)) == config_hash(base)
    assert config_hash(dataclasses.replace(base, method="paper")) == config_hash(base)
    hashes = {config_hash(m.configure(base)) for m in METHODS.values()}
    assert len(hashes) == len(METHODS)  # every method is its own config


@pytest.mark.parametrize(
    ("name", "changed"),
    [
        ("no-semantics", {("walls", "semantics"): False}),
        ("no-occlusion", {("score", "occlusion"): False}),
        ("no-thin-set", {("walls", "thin_refit"): False}),
        ("no-angle", {("score", "angle_term"): False}),
        ("no-distance", {("score", "autofocus"): True}),
        ("2d-map", {}),
    ],
)
def test_each_method_sets_only_its_switch(name, changed):
    base = to_dict(Config())
    got = to_dict(get_method(name).configure(Config()))
    diffs = {
        (section, key): got[section][key]
        for section in base
        if isinstance(base[section], dict)
        for key in base[section]
        if got[section][key] != base[section][key]
    }
    assert diffs == changed
    assert got["method"] == name


# ------------------------------------------------------------------ walls


def test_score_only_ablations_keep_the_paper_walls():
    paper = _run("paper")[0]
    for name in ("no-occlusion", "no-angle", "no-distance"):
        walls = _run(name)[0]
        assert len(walls.walls) == len(paper.walls)
        for a, b in zip(walls.walls, paper.walls):
            assert np.array_equal(a.thin_ijk, b.thin_ijk) and np.array_equal(a.thick_ijk, b.thick_ijk)
            assert np.array_equal(a.p0, b.p0) and np.array_equal(a.p1, b.p1)
        assert np.array_equal(walls.other_ijk, paper.other_ijk)


def test_no_thin_set_takes_the_thick_set_as_surface():
    vmap = build_voxel_map(box_room(noise_m=0.03, seed=1))  # noisy walls: thicker than one voxel
    cfg = Config()
    paper = get_method("paper").extract(vmap, cfg, 0.3)
    walls = get_method("no-thin-set").extract(vmap, get_method("no-thin-set").configure(cfg), 0.3)
    assert len(walls.walls) == len(paper.walls) == 4
    assert all(np.array_equal(w.thin_ijk, w.thick_ijk) for w in walls.walls)
    assert sum(len(w.thick_ijk) - len(w.thin_ijk) for w in paper.walls) > 100  # alpha 0.3 > half a voxel


def test_no_semantics_makes_the_wardrobe_front_a_wall():
    def on_front(ws):
        return [w for w in ws.walls if abs(w.p0[1] - 3.2) < 0.1 and abs(w.p1[1] - 3.2) < 0.1]

    assert not on_front(_run("paper")[0])
    front = on_front(_run("no-semantics")[0])
    assert len(front) == 1
    assert front[0].normal[1] < -0.99  # faces the room (-y)
    assert abs(front[0].length_m - 2.0) < 0.25


def test_laser_slice_is_the_layer_at_laser_height():
    vmap = _room()[0]
    ij, xy = laser_slice(vmap, Config().map2d)
    k = int(np.floor((vmap.floor_z + 0.3 - vmap.origin[2]) / vmap.voxel_size))
    expect = np.unique(vmap.ijk[vmap.ijk[:, 2] == k, :2], axis=0)
    assert np.array_equal(ij, expect)
    # The picture (z >= 1.2) and the shelf (z >= 1.0) are not in the slice, the wardrobe (z >= 0) is.
    assert not np.any((xy[:, 0] > 4.6) & (xy[:, 1] > 1.05) & (xy[:, 1] < 2.95) & (xy[:, 0] < 4.95))
    assert np.any((xy[:, 0] > 1.5) & (xy[:, 0] < 3.5) & (np.abs(xy[:, 1] - 3.2) < 0.06))


def test_map2d_walls_are_the_room_outline_flat_to_the_nominal_height():
    vmap = _room()[0]
    cfg = Config()
    ws = map2d_walls(vmap, cfg.map2d, cfg.walls, 0)
    # One line per room wall, its normal into the room; the wardrobe's 2 m faces are lines of the map too.
    for normal, axis, value in (((1, 0), 0, 0.0), ((-1, 0), 0, 5.0), ((0, 1), 1, 0.0), ((0, -1), 1, 4.0)):
        on = [w for w in ws.walls if abs(w.p0[axis] - value) < 0.03 and abs(w.p1[axis] - value) < 0.03]
        assert len(on) == 1
        assert on[0].normal @ np.array(normal, float) > 0.999
        assert on[0].length_m > (4.0 if axis == 1 else 3.0) * 0.9
    assert len(ws.walls) == 6
    for w in ws.walls:
        assert w.z_min == pytest.approx(vmap.floor_z, abs=0.1)
        assert w.z_max - w.z_min == pytest.approx(2.5, abs=0.1)
        assert np.array_equal(w.thin_ijk, w.thick_ijk)
        rows = np.unique(w.thin_ijk[:, 2]).size
        assert rows == round((w.z_max - w.z_min) / vmap.voxel_size)


def test_map2d_drops_the_wall_behind_an_obstacle_in_the_slice():
    vmap = _room()[0]
    cfg = Config()
    ws = map2d_walls(vmap, cfg.map2d, cfg.walls, 0)
    back = [w for w in ws.walls if w.normal[1] < -0.99 and abs(w.p0[1] - 4.0) < 0.05]
    assert len(back) == 1
    xs = (back[0].thin_ijk[:, 0] + 0.5) * vmap.voxel_size + vmap.origin[0]
    assert not np.any((xs > 1.55) & (xs < 3.45))  # behind the wardrobe (0.2 m in front of the wall)
    assert np.any(xs < 1.4) and np.any(xs > 3.6)
    prisms = ws.other_ijk
    assert np.unique(prisms[:, 2]).size == round(2.5 / vmap.voxel_size)


# ------------------------------------------------------------------ surfaces


def test_2d_map_proposes_a_surface_over_the_picture_and_the_shelf_and_paper_does_not():
    paper = _run("paper")[1]
    map2d = _run("2d-map")[1]
    assert len(paper) and len(map2d)
    assert _overlapping(paper, "x", 0.0, PICTURE) == 0
    assert _overlapping(paper, "x", 5.0, SHELF) == 0
    assert _overlapping(map2d, "x", 0.0, PICTURE) > 0
    assert _overlapping(map2d, "x", 5.0, SHELF) > 0


def test_without_occlusion_a_surface_behind_the_wardrobe_is_proposed():
    vmap, reach = _room()
    out = {}
    for name in ("paper", "no-occlusion"):
        m = get_method(name)
        cfg = m.configure(_config())
        walls = m.extract(vmap, cfg, 0.3)
        # In front of the wardrobe, facing it and the wall behind it (y = 4); no other wall is in view.
        out[name] = PoseScorer(walls, reach, cfg.score, cfg.projector).score_pose(2.5, 2.0, np.pi / 2)
    hidden = out["no-occlusion"]
    assert hidden.score > 0 and np.allclose(hidden.corners[:, 1], 4.0, atol=0.06)
    x0, _, z0, x1, _, z1 = WARDROBE.bounds
    assert hidden.corners[:, 2].min() < z1 - 0.3 and x0 < hidden.corners[:, 0].mean() < x1
    seen = out["paper"]
    assert seen.score < hidden.score
    if seen.score > 0:  # only the strip of wall above the wardrobe
        assert seen.corners[:, 2].min() >= z1 - 0.1


def _dist_f(d):
    return 1.0 - np.minimum(1.0, np.abs(d - 3.0) / 5.0)


def test_score_terms_follow_the_switches():
    """Score = area x |cos incidence| x distance factor, with a switched-off term equal to 1."""
    paper, no_angle, no_dist = _run("paper")[1], _run("no-angle")[1], _run("no-distance")[1]
    np.testing.assert_allclose(
        paper.score, paper.area_m2 * np.cos(paper.incidence_rad) * _dist_f(paper.distance_m), rtol=1e-6
    )
    np.testing.assert_allclose(no_angle.score, no_angle.area_m2 * _dist_f(no_angle.distance_m), rtol=1e-6)
    np.testing.assert_allclose(no_dist.score, no_dist.area_m2 * np.cos(no_dist.incidence_rad), rtol=1e-6)
    assert no_angle.score.max() > paper.score.max()
    assert (no_angle.score > no_angle.area_m2 * np.cos(no_angle.incidence_rad) * _dist_f(no_angle.distance_m)
            * (1 + 1e-3)).any()  # fmt: skip
