"""Synthetic wall finishes: own random stream, colours in the scans, suitability in the ground truth."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from projscore.appearance import luminance
from projscore.config import Config, SynthConfig
from projscore.io.ply import read_ply
from projscore.pipeline.stages.synth import run_synth
from projscore.synth.generator import generate_scene
from projscore.synth.ground_truth import read_ground_truth
from projscore.synth.paint import (
    LUMINANCE_FLOOR,
    STRIPE_M,
    TEXTURE_CEILING,
    WHITE,
    Finish,
    scene_finishes,
    suitable_mask,
)
from projscore.synth.scene import WallFace
from projscore.synth.suite import plan

SMALL = SynthConfig(morphia_points_per_m2=150.0, paint_walls=False)
PAINTED = dataclasses.replace(SMALL, paint_walls=True)


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name not in ("manifest.json", ".lock")
    }


@pytest.fixture(scope="module")
def scannet_pair(tmp_path_factory) -> tuple[Path, Path]:
    off, on = tmp_path_factory.mktemp("off"), tmp_path_factory.mktemp("on")
    jobs = plan("scannet", 2, 0)
    run_synth(jobs, off, Config(synth=SMALL), progress=False)
    run_synth(jobs, on, Config(synth=PAINTED), progress=False)
    return off, on


def test_paint_changes_only_colours_and_ground_truth(scannet_pair):
    off, on = scannet_pair
    a, b = _files(off), _files(on)
    assert a.keys() == b.keys()
    differ = {k for k in a if a[k] != b[k]}
    assert differ and all(
        k.endswith(("labels.ply", "ground_truth.json", "ground_truth_masks.npz")) for k in differ
    )
    for key in (k for k in differ if k.endswith(".ply")):
        pa, pb = read_ply(off / key)["vertex"], read_ply(on / key)["vertex"]
        for name in ("x", "y", "z", "label"):
            assert np.array_equal(pa[name], pb[name])
        assert not np.array_equal(pa["red"], pb["red"])
    # The free-wall truth is unchanged; the painted one adds an appearance mask per wall.
    for scene_dir in sorted((off / "scannet").iterdir()):
        doc_off, masks_off = read_ground_truth(scene_dir)
        doc_on, masks_on = read_ground_truth(on / "scannet" / scene_dir.name)
        for w_off, w_on in zip(doc_off["walls"], doc_on["walls"]):
            assert np.array_equal(masks_off[w_off["mask_key"]], masks_on[w_on["mask_key"]])
            app = w_on["appearance"]
            assert masks_on[app["mask_key"]].shape == masks_on[w_on["mask_key"]].shape
        assert not any("appearance" in w for w in doc_off["walls"])


def test_scan_colours_follow_each_face_finish(scannet_pair):
    from projscore.datasets.scannet import read_axis_alignment

    _, on = scannet_pair
    scene = generate_scene("scannet", "scene0000_00", plan("scannet", 1, 0)[0].seed)
    finishes = scene_finishes(scene)
    folder = on / "scannet" / "scene0000_00"
    vert = read_ply(folder / "scene0000_00_vh_clean_2.labels.ply")["vertex"]
    m = read_axis_alignment(folder / "scene0000_00.txt")
    xyz = np.stack([vert[k] for k in "xyz"], 1).astype(np.float64) @ m[:3, :3].T + m[:3, 3]
    rgb = np.stack([vert["red"], vert["green"], vert["blue"]], 1)
    wall = vert["label"] == 1
    checked = 0
    for face in scene.faces:
        finish = finishes[face.id]
        u = (xyz[:, :2] - np.asarray(face.p0)) @ face.direction
        near = wall & (np.abs((xyz[:, :2] - np.asarray(face.p0)) @ face.normal) < 0.03)
        near &= (u > 0.2) & (u < face.length_m - 0.2) & (xyz[:, 2] > 0.1) & (xyz[:, 2] < face.z_max_m - 0.1)
        if near.sum() < 20:
            continue
        want = finish.colours(u[near], xyz[near, 2] - face.z_min_m)
        # Scan noise moves a point across a stripe or tile edge now and then; nearly all match.
        share = float(np.mean(np.all(rgb[near] == want, axis=1)))
        assert share > 0.9, (face.id, finish.kind, share)
        checked += 1
    assert checked >= 4


def test_suitable_mask_by_hand():
    face = WallFace(0, 0, (0.0, 0.0), (2.0, 0.0), 0.1, 0.0, 2.5, 7)
    shape = (25, 20)  # 0.1 m cells
    plain = Finish("plain", WHITE, WHITE)
    dark = Finish("dark", (60, 55, 50), (60, 55, 50))
    tiles = Finish("tiles", WHITE, (110, 120, 125), 1.4)
    assert suitable_mask(face, plain, shape, 0.1).all()
    assert not suitable_mask(face, dark, shape, 0.1).any()
    t = suitable_mask(face, tiles, shape, 0.1)
    assert not t[:14].any() and t[14:].all()  # rows below 1.4 m are tiled
    a, b = tiles.relative_luminance()
    assert a == pytest.approx(1.0) and b == pytest.approx(
        luminance(np.array((110, 120, 125))) / luminance(np.array(WHITE))
    )
    assert tiles.texture() == pytest.approx((a - b) / 2) and tiles.texture() > TEXTURE_CEILING
    assert dark.relative_luminance()[0] < LUMINANCE_FLOOR
    # The tile pattern in colours: a 0.2 m checker below 1.4 m, WHITE above.
    u = np.array([0.05, 0.05 + STRIPE_M, 0.05, 0.05])
    z = np.array([0.05, 0.05, 0.05 + STRIPE_M, 1.5])
    c = tiles.colours(u, z)
    assert tuple(c[0]) == WHITE and tuple(c[1]) == (110, 120, 125) and tuple(c[2]) == (110, 120, 125)
    assert tuple(c[3]) == WHITE


def test_finishes_come_from_their_own_stream():
    scene = generate_scene("scannet", "scene0000_00", 123)
    assert scene_finishes(scene) == scene_finishes(scene)
    kinds = {f.kind for s in range(6) for f in scene_finishes(dataclasses.replace(scene, seed=s)).values()}
    assert kinds == {"plain", "dark", "colour", "wallpaper", "tiles"}


def test_object_fronts_in_the_ground_truth_by_hand(tmp_path):
    import math

    from projscore.synth.ground_truth import object_truth, write_ground_truth
    from projscore.synth.scene import Room, SceneDescription, SceneObject

    h = 2.5
    corners = [(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)]
    faces = tuple(
        WallFace(i, 0, corners[i], corners[(i + 1) % 4], 0.2, 0.0, h, i + 1, True) for i in range(4)
    )
    room = Room(0, "bedroom", tuple(corners), 5, 6)
    # A wardrobe 1.2 m wide, 0.6 m deep, 2 m tall against the north wall (face 2, normal -y), turned to face
    # the room; a chair 0.3 m in front of its left part; a bookshelf (open shelves: no flat front).
    wardrobe = SceneObject(7, 3, "wardrobe", "box", (2.0, 2.7, 1.0), (1.2, 0.6, 2.0), math.pi, 0, 2)
    chair = SceneObject(8, 5, "chair", "chair", (1.65, 2.05, 0.45), (0.5, 0.5, 0.9), 0.0, 0, -1)
    shelf = SceneObject(9, 10, "bookshelf", "shelves", (3.6, 1.5, 0.9), (0.8, 0.35, 1.8), math.pi / 2, 0, 1)
    scene = SceneDescription("hand", "scannet", 0, h, (room,), faces, (), (wardrobe, chair, shelf))
    ((obj, kind, truth),) = object_truth(scene)
    assert obj.instance == 7 and kind == "cabinet"
    f = truth.face
    assert (
        np.allclose(f.normal, [0.0, -1.0])
        and f.p0[1] == pytest.approx(2.4)
        and f.length_m == pytest.approx(1.2)
    )
    assert truth.mask.shape == (200, 120)
    # The front's u runs from x = 2.6 down to x = 1.4; the chair (x 1.4-1.9, up to 0.9 m, 0.1-0.6 m in
    # front) blocks x in [1.4, 1.9], that is u in [0.7, 1.2].
    assert truth.free_area_m2 == pytest.approx(1.2 * 2.0 - 0.5 * 0.9, abs=1e-3)
    assert not truth.mask[10, 100] and truth.mask[10, 50] and truth.mask[150, 100]
    write_ground_truth(scene, tmp_path, object_surfaces=True)
    doc, masks = read_ground_truth(tmp_path)
    (entry,) = doc["surfaces"]
    assert entry["kind"] == "cabinet" and np.array_equal(masks[entry["mask_key"]], truth.mask)
    write_ground_truth(scene, tmp_path / "plain")
    assert "surfaces" not in read_ground_truth(tmp_path / "plain")[0]
