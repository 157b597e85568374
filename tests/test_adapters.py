"""Dataset adapters and the PLY reader on hand-built files with known answers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from rooms import box_room

from projscore.config import Config
from projscore.datasets import get_adapter
from projscore.datasets.labels import S3DIS_TO_NYU40, nyu40_id, read_scannet_label_map
from projscore.datasets.morphia import MorphiaAdapter
from projscore.datasets.scannet import (
    ScannetAdapter,
    read_axis_alignment,
    sample_mesh_surface,
)
from projscore.errors import InputError, ProjscoreError
from projscore.io.maps import save_voxel_map
from projscore.io.ply import read_ply, write_ply
from projscore.ndt import build_voxel_map

CFG = Config()

# ------------------------------------------------------------------------- PLY


def _vertex_table(n: int = 7) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    return {
        "x": rng.normal(size=n).astype(np.float32),
        "y": rng.normal(size=n).astype(np.float32),
        "z": rng.normal(size=n).astype(np.float32),
        "red": rng.integers(0, 256, n).astype(np.uint8),
        "label": rng.integers(0, 41, n).astype(np.uint16),
        "instance": rng.integers(-5, 1000, n).astype(np.int32),
        "weight": rng.normal(size=n).astype(np.float64),
    }


@pytest.mark.parametrize("binary", [True, False])
def test_ply_round_trip_keeps_types_values_and_faces(tmp_path: Path, binary: bool) -> None:
    vertex = _vertex_table()
    faces = np.array([[0, 1, 2], [2, 3, 4], [4, 5, 6]], np.int32)
    path = tmp_path / "m.ply"
    write_ply(path, {"vertex": vertex}, faces=faces, binary=binary)
    back = read_ply(path)
    assert list(back) == ["vertex", "face"]
    for name, arr in vertex.items():
        assert back["vertex"][name].dtype == arr.dtype, name
        np.testing.assert_array_equal(back["vertex"][name], arr)
    np.testing.assert_array_equal(back["face"]["vertex_indices"], faces)
    # An independent reader sees the same mesh.
    mesh = trimesh.load(path, process=False)
    np.testing.assert_allclose(mesh.vertices, np.stack([vertex["x"], vertex["y"], vertex["z"]], 1), atol=1e-6)
    np.testing.assert_array_equal(mesh.faces, faces)


def test_ply_reads_big_endian_and_quads(tmp_path: Path) -> None:
    header = (
        "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
        "property double z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n"
    )
    xyz = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], ">f8")
    face = np.array([4], ">u1").tobytes() + np.array([0, 1, 2, 3], ">u4").tobytes()
    path = tmp_path / "q.ply"
    path.write_bytes(header.encode() + xyz.tobytes() + face)
    back = read_ply(path)
    np.testing.assert_array_equal(back["vertex"]["y"], [0, 0, 1, 1])
    np.testing.assert_array_equal(back["face"]["vertex_indices"], [[0, 1, 2, 3]])


def test_ply_bad_files_raise_one_line_input_errors(tmp_path: Path) -> None:
    path = tmp_path / "m.ply"
    write_ply(path, {"vertex": _vertex_table(50)}, faces=np.array([[0, 1, 2]]))
    data = path.read_bytes()
    cases = {
        "trunc.ply": data[:-20],
        "noheader.ply": b"ply\nformat ascii 1.0\nelement vertex 3\n",
        "magic.ply": b"PK\x03\x04garbage",
        "type.ply": b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n1\n",
        "ascii_nan_word.ply": b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\nabc\n",
        "ascii_short.ply": b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n2\n",
        "mixed.ply": (
            b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nelement face 2\n"
            b"property list uchar int vertex_indices\nend_header\n0\n1\n2\n3\n3 0 1 2\n4 0 1 2 3\n"
        ),
        "range.ply": b"ply\nformat ascii 1.0\nelement vertex 1\nproperty uchar x\nend_header\n300\n",
    }
    for name, payload in cases.items():
        (tmp_path / name).write_bytes(payload)
        with pytest.raises(InputError) as err:
            read_ply(tmp_path / name)
        assert name in str(err.value) and "\n" not in str(err.value), name
    with pytest.raises(InputError, match="file not found"):
        read_ply(tmp_path / "absent.ply")


def test_ply_reads_a_million_vertices_quickly(tmp_path: Path) -> None:
    import time

    n = 1_000_000
    rng = np.random.default_rng(0)
    vertex = {k: rng.random(n, dtype=np.float32) for k in ("x", "y", "z")}
    vertex["label"] = rng.integers(0, 40, n).astype(np.uint16)
    faces = rng.integers(0, n, (n, 3)).astype(np.int32)
    write_ply(tmp_path / "big.ply", {"vertex": vertex}, faces=faces)
    t0 = time.perf_counter()
    back = read_ply(tmp_path / "big.ply")
    seconds = time.perf_counter() - t0
    np.testing.assert_array_equal(back["face"]["vertex_indices"], faces)
    assert seconds < 3.0, seconds  # one frombuffer per element; generous for a busy machine


def test_ply_header_claiming_2e9_vertices_is_refused_before_allocating(tmp_path: Path) -> None:
    import time
    import tracemalloc

    path = tmp_path / "huge.ply"
    header = b"ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\n"
    header += b"property float x\nproperty float y\nproperty float z\nend_header\n"
    path.write_bytes(header + bytes(1024))
    ascii_path = tmp_path / "huge_ascii.ply"
    ascii_path.write_bytes(header.replace(b"binary_little_endian", b"ascii") + b"0 0 0\n" * 170)
    for p in (path, ascii_path):
        tracemalloc.start()
        t0 = time.perf_counter()
        with pytest.raises(InputError) as err:
            read_ply(p)
        seconds = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        msg = str(err.value)
        assert msg.startswith(str(p)) and "2000000000" in msg and "\n" not in msg, msg
        assert seconds < 0.5 and peak < 8 * 2**20, (seconds, peak)  # 2e9 vertices would be 24 GB


def test_ply_mixed_list_lengths_in_binary_are_refused(tmp_path: Path) -> None:
    header = (
        "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
        "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
    )
    body = np.zeros(4, "<f4").tobytes()
    body += (
        bytes([3])
        + np.array([0, 1, 2], "<i4").tobytes()
        + bytes([4])
        + np.array([0, 1, 2, 3], "<i4").tobytes()
    )
    (tmp_path / "m.ply").write_bytes(header.encode() + body)
    with pytest.raises(InputError, match="mixed lengths in 'vertex_indices'"):
        read_ply(tmp_path / "m.ply")


@pytest.mark.parametrize("adapter", ["scannet", "morphia"])
def test_a_coordinate_of_1e38_m_is_refused_as_wrong_units(tmp_path: Path, adapter: str) -> None:
    vertex = {k: np.zeros(4, np.float32) for k in "xyz"}
    vertex["x"][2] = np.float32(1e38)
    vertex["label"] = np.array([1, 1, 2, 2], np.uint16)
    scene = tmp_path / "scene0000_00"
    scene.mkdir()
    name = "scene0000_00_vh_clean_2.labels.ply" if adapter == "scannet" else "scene0000_00.ply"
    write_ply(scene / name, {"vertex": vertex})
    (scene / "label_map.tsv").write_text("id\tname\tnyu40\n1\twall\t\n2\tfloor\t\n")
    with pytest.raises(InputError) as err:
        get_adapter(adapter).load(tmp_path, "scene0000_00", CFG)
    msg = str(err.value)
    assert name in msg and "1e+38 m" in msg and "wrong units" in msg and "\n" not in msg, msg


# ---------------------------------------------------------------------- labels


def test_label_lookups(tmp_path: Path) -> None:
    assert nyu40_id("Wall") == 1 and nyu40_id("night_stand") == 32 and nyu40_id("bookcase") == 10
    assert nyu40_id("other-furniture") == 39 and nyu40_id("no such thing") is None
    assert S3DIS_TO_NYU40["beam"] == 38 and S3DIS_TO_NYU40["board"] == 30 and S3DIS_TO_NYU40["clutter"] == 40
    tsv = tmp_path / "t.tsv"
    tsv.write_text(
        "id\traw_category\tcategory\tcount\tnyu40id\n1\twall\twall\t9\t1\n57\tarmchair\tchair\t3\t5\n"
    )
    table = read_scannet_label_map(tsv)
    assert table.raw_to_nyu40 == {"wall": 1, "armchair": 5} and table.id_to_nyu40 == {1: 1, 57: 5}
    tsv.write_text("id\traw_category\tnyu40id\n1\twall\tone\n")
    with pytest.raises(InputError, match="not an integer"):
        read_scannet_label_map(tsv)


# --------------------------------------------------------------------- scannet

# A wall 4 m x 2.5 m in the plane y = 0 (two triangles, 4 vertices) and a floor
# 4 m x 3 m in z = 0 (two triangles sharing the wall's bottom edge).
WALL_FLOOR_XYZ = np.array(
    [[0, 0, 0], [4, 0, 0], [4, 0, 2.5], [0, 0, 2.5], [0, 3, 0], [4, 3, 0]],
    dtype=np.float32,
)
WALL_FLOOR_FACES = np.array([[0, 1, 2], [0, 2, 3], [0, 1, 5], [0, 5, 4]], np.int32)
WALL_FLOOR_LABEL = np.array([1, 1, 1, 1, 2, 2], np.uint16)  # the wall's bottom vertices are "wall"


def _scannet_scene(
    root: Path,
    scene: str = "scene0007_00",
    xyz: np.ndarray = WALL_FLOOR_XYZ,
    faces: np.ndarray | None = WALL_FLOOR_FACES,
    label: np.ndarray | None = WALL_FLOOR_LABEL,
    colour: bool = True,
) -> Path:
    d = root / scene
    d.mkdir(parents=True, exist_ok=True)
    n = xyz.shape[0]
    vertex = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}
    if colour:
        vertex |= {
            "red": (np.arange(n) * 40).astype(np.uint8),
            "green": np.full(n, 7, np.uint8),
            "blue": np.full(n, 9, np.uint8),
            "alpha": np.full(n, 255, np.uint8),
        }
    if label is not None:
        vertex["label"] = label
    name = f"{scene}_vh_clean_2.labels.ply" if label is not None else f"{scene}_vh_clean_2.ply"
    write_ply(d / name, {"vertex": vertex}, faces=faces)
    return d


def test_scannet_samples_triangles_at_the_configured_density(tmp_path: Path) -> None:
    _scannet_scene(tmp_path)
    density = 400.0
    pts = ScannetAdapter(surface_density_per_m2=density).load(tmp_path, "scene0007_00", CFG)
    assert ScannetAdapter().list_scenes(tmp_path) == ["scene0007_00"]
    n_vert = WALL_FLOOR_XYZ.shape[0]
    np.testing.assert_array_equal(pts.xyz[:n_vert], WALL_FLOOR_XYZ)  # every vertex kept
    np.testing.assert_array_equal(pts.semantic[:n_vert], WALL_FLOOR_LABEL)
    samples, sem = pts.xyz[n_vert:].astype(np.float64), pts.semantic[n_vert:]
    wall = np.abs(samples[:, 1]) < 1e-6
    floor = np.abs(samples[:, 2]) < 1e-6
    assert np.all(wall | floor)  # every sample on one of the two planes
    # Each triangle gets floor(d * A) or one more point: 10 m^2 wall, 12 m^2 floor.
    assert 4000 <= wall.sum() - (wall & floor).sum() <= 4002
    assert 4800 <= floor.sum() - (wall & floor).sum() <= 4802
    w = samples[wall & ~floor]
    assert w[:, 0].min() >= 0 and w[:, 0].max() <= 4 and w[:, 2].min() >= 0 and w[:, 2].max() <= 2.5
    # Uniform over the surface: 1 m strips of the wall hold a quarter each.
    strips = np.histogram(w[:, 0], bins=[0, 1, 2, 3, 4])[0]
    assert np.all(np.abs(strips - 1000) < 120), strips
    # Wall samples are wall; floor samples take the nearest vertex's label.
    assert np.all(sem[wall & ~floor] == 1)
    f = samples[floor & ~wall]
    near_far_edge = f[:, 1] > 1.5 + 1e-6  # closer to the y=3 vertices (label 2) than the y=0 ones (label 1)
    assert np.all(sem[floor & ~wall][near_far_edge] == 2) and np.all(sem[floor & ~wall][f[:, 1] < 1.5] == 1)
    assert pts.rgb is not None and pts.rgb.shape == (len(pts), 3)
    # At 400 points/m^2 a 0.1 m cell expects 4 points: about e^-4 = 1.8 % of the
    # 1000 wall cells stay empty (Poisson); at the default density none does.
    for adapter, lo, hi in (
        (ScannetAdapter(surface_density_per_m2=density), 5, 40),
        (ScannetAdapter(), 0, 0),
    ):
        vm = build_voxel_map(adapter.load(tmp_path, "scene0007_00", CFG))
        wall_cells = {(i, k) for i, j, k in vm.ijk.tolist() if j == 0 and 0 <= k < 25 and 0 <= i < 40}
        assert lo <= 40 * 25 - len(wall_cells) <= hi


def test_scannet_sample_labels_follow_the_nearest_vertex() -> None:
    v = np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0]], float)
    labels = np.array([5, 6, 7])
    pts, nearest = sample_mesh_surface(v, np.array([[0, 1, 2]]), 500.0, np.random.default_rng(1))
    assert 1500 <= len(pts) <= 1501
    brute = np.argmin(((pts[:, None, :] - v[None]) ** 2).sum(-1), 1)
    np.testing.assert_array_equal(labels[nearest], labels[brute])
    # Inside the triangle: barycentric coordinates all >= 0.
    assert np.all(pts[:, 0] >= -1e-12) and np.all(pts[:, 1] >= -1e-12)
    assert np.all(pts[:, 0] / 2 + pts[:, 1] / 3 <= 1 + 1e-12)


def test_scannet_is_deterministic_and_seeded(tmp_path: Path) -> None:
    _scannet_scene(tmp_path)
    a = ADAPTERS_SCANNET.load(tmp_path, "scene0007_00", Config(seed=4))
    b = ADAPTERS_SCANNET.load(tmp_path, "scene0007_00", Config(seed=4))
    c = ADAPTERS_SCANNET.load(tmp_path, "scene0007_00", Config(seed=5))
    np.testing.assert_array_equal(a.xyz, b.xyz)
    assert a.xyz.shape != c.xyz.shape or not np.array_equal(a.xyz, c.xyz)


ADAPTERS_SCANNET = ScannetAdapter()


def test_scannet_applies_axis_alignment(tmp_path: Path) -> None:
    d = _scannet_scene(tmp_path)
    c, s = np.cos(0.3), np.sin(0.3)
    m = np.array([[c, -s, 0, 1.5], [s, c, 0, -2.0], [0, 0, 1, 0.25], [0, 0, 0, 1]])
    (d / "scene0007_00.txt").write_text(
        "colorHeight = 968\naxisAlignment = "
        + " ".join(f"{x:.9f}" for x in m.ravel())
        + "\nnumDepthFrames = 5\n"
    )
    np.testing.assert_allclose(read_axis_alignment(d / "scene0007_00.txt"), m, atol=1e-9)
    pts = ADAPTERS_SCANNET.load(tmp_path, "scene0007_00", CFG)
    want = WALL_FLOOR_XYZ.astype(np.float64) @ m[:3, :3].T + m[:3, 3]
    np.testing.assert_allclose(pts.xyz[:6], want, atol=1e-5)
    # Samples lie on the moved planes: back-transform and check y = 0 or z = 0.
    back = (pts.xyz[6:].astype(np.float64) - m[:3, 3]) @ m[:3, :3]
    assert np.all((np.abs(back[:, 1]) < 1e-4) | (np.abs(back[:, 2]) < 1e-4))
    (d / "scene0007_00.txt").write_text("axisAlignment = 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0\n")
    with pytest.raises(InputError, match="16 numbers"):
        ADAPTERS_SCANNET.load(tmp_path, "scene0007_00", CFG)
    (d / "scene0007_00.txt").write_text("sceneType = Bedroom\n")  # a test scan: no alignment
    assert read_axis_alignment(d / "scene0007_00.txt") is None


def _annotations(d: Path, scene: str, seg: list[int], groups: list[dict]) -> None:
    (d / f"{scene}_vh_clean_2.0.010000.segs.json").write_text(
        json.dumps({"sceneId": scene, "segIndices": seg})
    )
    (d / f"{scene}.aggregation.json").write_text(json.dumps({"sceneId": scene, "segGroups": groups}))


def test_scannet_instances_from_segments_and_aggregation(tmp_path: Path) -> None:
    d = _scannet_scene(tmp_path)
    # Vertices 0-3 (wall) are segments 10 and 11; 4-5 (floor) segment 12; 12 is in no group.
    _annotations(
        d,
        "scene0007_00",
        [10, 10, 11, 11, 12, 12],
        [
            {"id": 0, "objectId": 0, "segments": [10], "label": "wall"},
            {"id": 1, "objectId": 3, "segments": [11], "label": "wall"},
        ],
    )
    pts = ScannetAdapter(surface_density_per_m2=0).load(tmp_path, "scene0007_00", CFG)
    np.testing.assert_array_equal(pts.instance, [1, 1, 4, 4, 0, 0])
    # "id" is accepted when "objectId" is absent.
    _annotations(d, "scene0007_00", [10, 10, 11, 11, 12, 12], [{"id": 6, "segments": [12], "label": "floor"}])
    pts = ScannetAdapter(surface_density_per_m2=0).load(tmp_path, "scene0007_00", CFG)
    np.testing.assert_array_equal(pts.instance, [0, 0, 0, 0, 7, 7])
    _annotations(d, "scene0007_00", [10, 10, 11], [])
    with pytest.raises(InputError, match="3 entries for 6 mesh vertices"):
        ADAPTERS_SCANNET.load(tmp_path, "scene0007_00", CFG)


def test_scannet_labels_from_aggregation_and_label_table(tmp_path: Path) -> None:
    d = _scannet_scene(tmp_path, label=None)
    (tmp_path / "scannetv2-labels.combined.tsv").write_text(
        "id\traw_category\tcategory\tcount\tnyu40id\n1\twall\twall\t1\t1\n2\tfloor\tfloor\t1\t2\n"
    )
    groups = [
        {"objectId": 0, "segments": [1], "label": "wall"},
        {"objectId": 1, "segments": [2], "label": "floor"},
    ]
    _annotations(d, "scene0007_00", [1, 1, 1, 1, 2, 2], groups)
    pts = ScannetAdapter(surface_density_per_m2=0).load(tmp_path, "scene0007_00", CFG)
    np.testing.assert_array_equal(pts.semantic, [1, 1, 1, 1, 2, 2])
    np.testing.assert_array_equal(pts.instance, [1, 1, 1, 1, 2, 2])
    groups[1]["label"] = "flor"
    _annotations(d, "scene0007_00", [1, 1, 1, 1, 2, 2], groups)
    with pytest.raises(InputError, match="unknown label name 'flor'"):
        ADAPTERS_SCANNET.load(tmp_path, "scene0007_00", CFG)


def test_scannet_label_ids_above_40_go_through_the_table(tmp_path: Path) -> None:
    _scannet_scene(tmp_path, label=np.array([1, 1, 1, 1, 57, 57], np.uint16))
    with pytest.raises(InputError, match="not NYU40 ids"):
        ADAPTERS_SCANNET.load(tmp_path, "scene0007_00", CFG)
    (tmp_path / "scannetv2-labels.combined.tsv").write_text(
        "id\traw_category\tcategory\tcount\tnyu40id\n1\twall\twall\t1\t1\n57\tcarpet\tfloor\t1\t2\n"
    )
    pts = ScannetAdapter(surface_density_per_m2=0).load(tmp_path, "scene0007_00", CFG)
    np.testing.assert_array_equal(pts.semantic, [1, 1, 1, 1, 2, 2])


def test_scannet_bad_input(tmp_path: Path) -> None:
    (tmp_path / "scene0001_00").mkdir()
    with pytest.raises(InputError, match="missing labelled mesh"):
        ADAPTERS_SCANNET.load(tmp_path, "scene0001_00", CFG)
    nan = WALL_FLOOR_XYZ.copy()
    nan[2, 1] = np.nan
    _scannet_scene(tmp_path, "scene0002_00", xyz=nan)
    with pytest.raises(InputError, match="NaN"):
        ADAPTERS_SCANNET.load(tmp_path, "scene0002_00", CFG)
    _scannet_scene(
        tmp_path, "scene0003_00", xyz=np.zeros((0, 3), np.float32), faces=None, label=np.zeros(0, np.uint16)
    )
    with pytest.raises(InputError, match="empty scene"):
        ADAPTERS_SCANNET.load(tmp_path, "scene0003_00", CFG)
    d = _scannet_scene(tmp_path, "scene0004_00")
    ply = d / "scene0004_00_vh_clean_2.labels.ply"
    ply.write_bytes(ply.read_bytes()[:-7])
    with pytest.raises(InputError, match="truncated"):
        ADAPTERS_SCANNET.load(tmp_path, "scene0004_00", CFG)
    _scannet_scene(tmp_path, "scene0005_00", faces=np.array([[0, 1, 99]]))
    with pytest.raises(InputError, match="out of range"):
        ADAPTERS_SCANNET.load(tmp_path, "scene0005_00", CFG)


# -------------------------------------------------------------- scannet-export


def _votenet(root: Path, scene: str, n: int = 200, suffix: str = "", seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    vert = np.concatenate([rng.uniform(0, 4, (n, 3)), rng.integers(0, 256, (n, 3))], 1).astype(np.float32)
    sem = rng.integers(0, 41, n).astype(np.uint32)
    ins = rng.integers(0, 9, n).astype(np.uint32)
    np.save(root / f"{scene}_vert{suffix}.npy", vert)
    np.save(root / f"{scene}_sem_label{suffix}.npy", sem)
    np.save(root / f"{scene}_ins_label{suffix}.npy", ins)
    return {"vert": vert, "sem": sem, "ins": ins}


def test_scannet_export_votenet_layouts(tmp_path: Path) -> None:
    ad = get_adapter("scannet-export")
    a = _votenet(tmp_path, "scene0001_00")
    _votenet(tmp_path, "scene0002_00", n=10, seed=1)
    b = _votenet(tmp_path, "scene0002_00", n=30, suffix="_all", seed=2)  # preferred over _vert.npy
    np.save(tmp_path / "scene0002_00_bbox.npy", np.zeros((2, 7)))
    assert ad.list_scenes(tmp_path) == ["scene0001_00", "scene0002_00"]
    pts = ad.load(tmp_path, "scene0001_00", CFG)
    np.testing.assert_array_equal(pts.xyz, a["vert"][:, :3])
    np.testing.assert_array_equal(pts.rgb, a["vert"][:, 3:].astype(np.uint8))
    np.testing.assert_array_equal(pts.semantic, a["sem"])
    np.testing.assert_array_equal(pts.instance, a["ins"])
    assert pts.source == "scannet-export" and ad.profile == "scannet"
    pts = ad.load(tmp_path, "scene0002_00", CFG)
    np.testing.assert_array_equal(pts.xyz, b["vert"][:, :3])
    # mmdetection3d's own npy export: raw frame plus a matrix beside it.
    m = np.eye(4)
    m[:3, 3] = [1.0, -2.0, 0.5]
    np.save(tmp_path / "scene0001_00_axis_align_matrix.npy", m)
    pts = ad.load(tmp_path, "scene0001_00", CFG)
    np.testing.assert_allclose(pts.xyz, a["vert"][:, :3] + m[:3, 3], atol=1e-5)


def test_scannet_export_mmdet3d_layout_with_alignment(tmp_path: Path) -> None:
    ad = get_adapter("scannet-export")
    rng = np.random.default_rng(5)
    n = 300
    vert = np.concatenate([rng.uniform(-3, 3, (n, 3)), rng.integers(0, 256, (n, 3))], 1).astype(np.float32)
    sem = rng.integers(0, 41, n).astype(np.int64)
    for sub, arr in (("points", vert), ("semantic_mask", sem), ("instance_mask", sem * 3)):
        (tmp_path / sub).mkdir()
        arr.tofile(tmp_path / sub / "scene0009_00.bin")
    assert ad.list_scenes(tmp_path) == ["scene0009_00"]
    pts = ad.load(tmp_path, "scene0009_00", CFG)
    np.testing.assert_array_equal(pts.xyz, vert[:, :3])
    np.testing.assert_array_equal(pts.semantic, sem)
    np.testing.assert_array_equal(pts.instance, sem * 3)
    m = np.array([[0, -1, 0, 2], [1, 0, 0, 0], [0, 0, 1, -1], [0, 0, 0, 1]], float)
    (tmp_path / "scene0009_00.txt").write_text("axisAlignment = " + " ".join(map(str, m.ravel())) + "\n")
    pts = ad.load(tmp_path, "scene0009_00", CFG)
    want = np.stack([2 - vert[:, 1], vert[:, 0], vert[:, 2] - 1], 1)
    np.testing.assert_allclose(pts.xyz, want, atol=1e-5)
    assert tmp_path / "scene0009_00.txt" in ad.scene_files(tmp_path, "scene0009_00")


def test_scannet_export_bad_input(tmp_path: Path) -> None:
    ad = get_adapter("scannet-export")
    cases = {}
    good = _votenet(tmp_path, "scene0000_00")

    def case(name: str, pattern: str, breaker) -> None:  # the good arrays with one file broken
        for key, suffix in (("vert", "_vert"), ("sem", "_sem_label"), ("ins", "_ins_label")):
            np.save(tmp_path / f"{name}{suffix}.npy", good[key])
        breaker(name)
        cases[name] = pattern

    case("s_dtype", "float", lambda s: np.save(tmp_path / f"{s}_vert.npy", good["vert"].astype(np.int32)))
    case("s_shape", r"\(N, 6\)", lambda s: np.save(tmp_path / f"{s}_vert.npy", good["vert"][:, :5]))
    case("s_len", "199 values for 200", lambda s: np.save(tmp_path / f"{s}_sem_label.npy", good["sem"][:-1]))
    nan = good["vert"].copy()
    nan[7, 2] = np.nan
    case("s_nan", "NaN", lambda s: np.save(tmp_path / f"{s}_vert.npy", nan))
    case("s_ids", "not NYU40", lambda s: np.save(tmp_path / f"{s}_sem_label.npy", good["sem"] + 41))
    case(
        "s_neg",
        "negative",
        lambda s: np.save(tmp_path / f"{s}_ins_label.npy", good["ins"].astype(np.int64) - 9),
    )
    case(
        "s_empty", "empty scene", lambda s: np.save(tmp_path / f"{s}_vert.npy", np.zeros((0, 6), np.float32))
    )
    case("s_nosem", "missing semantic", lambda s: (tmp_path / f"{s}_sem_label.npy").unlink())
    raw = (tmp_path / "scene0000_00_vert.npy").read_bytes()
    case("s_trunc", "truncated .npy file", lambda s: (tmp_path / f"{s}_vert.npy").write_bytes(raw[:-100]))
    case("s_junk", "not a readable", lambda s: (tmp_path / f"{s}_vert.npy").write_bytes(b"\x93NUMPY garbage"))
    for scene, pattern in cases.items():
        with pytest.raises(InputError, match=pattern) as err:
            ad.load(tmp_path, scene, CFG)
        assert scene in str(err.value)
    (tmp_path / "points").mkdir()
    (tmp_path / "points" / "scene0003_00.bin").write_bytes(b"\0" * 25)
    with pytest.raises(InputError, match="not a multiple of 24"):
        ad.load(tmp_path, "scene0003_00", CFG)


# ------------------------------------------------------------------------ s3dis


def _s3dis_room(root: Path, files: dict[str, str]) -> Path:
    ann = root / "Area_3" / "office_2" / "Annotations"
    ann.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (ann / name).write_text(text)
    return ann


def test_s3dis_room(tmp_path: Path) -> None:
    _s3dis_room(
        tmp_path,
        {
            "wall_1.txt": "0.0 0.0 0.0 10 20 30\n0.0 1.0 2.5 11 21 31\n",
            "floor_1.txt": "1.5 1.5 0.0 1 2 3\n",
            "chair_2.txt": "1.0 2.0 0.45 200 100 50\n1.1 2.0 0.45 200 100 50\n1.2 2.0 0.9 255 0 0\n",
            "Board_1.txt": "3 0.0 1.5 250 250 250\n",
        },
    )
    (tmp_path / "Area_3" / "office_2" / "office_2.txt").write_text("not read\n")
    ad = get_adapter("s3dis")
    assert ad.list_scenes(tmp_path) == ["Area_3_office_2"]
    pts = ad.load(tmp_path, "Area_3_office_2", CFG)
    # Sorted file order: Board_1, chair_2, floor_1, wall_1 -> instances 1..4.
    np.testing.assert_array_equal(pts.semantic, [30, 5, 5, 5, 2, 1, 1])
    np.testing.assert_array_equal(pts.instance, [1, 2, 2, 2, 3, 4, 4])
    np.testing.assert_allclose(pts.xyz[-1], [0.0, 1.0, 2.5])
    np.testing.assert_array_equal(pts.rgb[1], [200, 100, 50])
    assert ad.profile == "s3dis" and pts.scene_id == "Area_3_office_2"


@pytest.mark.parametrize(
    ("files", "pattern"),
    [
        ({"sofa_1.txt": "1 2 3 4 5 6\n", "lamp_1.txt": "1 2 3 4 5 6\n"}, "unknown label name 'lamp'"),
        ({"wall_1.txt": "1 2 3 4 5 6\n1 2 x 4 5 6\n"}, "corrupt annotation"),
        ({"wall_1.txt": "1 2 3 4 5\n1 2 3 4 5\n"}, "6 columns"),
        ({"wall_1.txt": "1 2 3 4 5 6\n1 2 3 4 5\n"}, "NaN"),
        ({"wall_1.txt": "nan 2 3 4 5 6\n"}, "NaN"),
        ({"wall_1.txt": ""}, "empty annotation"),
        ({}, "empty scene"),
    ],
)
def test_s3dis_bad_input(tmp_path: Path, files: dict[str, str], pattern: str) -> None:
    _s3dis_room(tmp_path, files)
    with pytest.raises(InputError, match=pattern):
        get_adapter("s3dis").load(tmp_path, "Area_3_office_2", CFG)


# ---------------------------------------------------------------------- morphia


def _morphia(root: Path, scene: str, labels: np.ndarray, label_map: str, binary: bool = True) -> Path:
    d = root / scene
    d.mkdir(parents=True, exist_ok=True)
    n = labels.size
    xyz = np.stack([np.arange(n), np.arange(n) * 0.5, np.full(n, 0.25)], 1).astype(np.float32)
    vertex = {
        "x": xyz[:, 0],
        "y": xyz[:, 1],
        "z": xyz[:, 2],
        "red": np.full(n, 9, np.uint8),
        "green": np.full(n, 8, np.uint8),
        "blue": np.full(n, 7, np.uint8),
        "label": labels.astype(np.int32),
        "instance": np.arange(n, dtype=np.int32) // 2,
    }
    write_ply(d / f"{scene}.ply", {"vertex": vertex}, binary=binary)
    (d / "label_map.tsv").write_text(label_map)
    return d


@pytest.mark.parametrize("binary", [True, False])
def test_morphia_label_map_names_and_ids(tmp_path: Path, binary: bool) -> None:
    _morphia(
        tmp_path,
        "flat",
        np.array([10, 11, 12, 10, 0]),
        "id\tname\tnyu40\n10\tWall\t\n11\tmy sofa\t6\n12\tnight_stand\t\n",
        binary,
    )
    ad = get_adapter("morphia")
    pts = ad.load(tmp_path, "flat", CFG)
    np.testing.assert_array_equal(pts.semantic, [1, 6, 32, 1, 0])
    np.testing.assert_array_equal(pts.instance, [0, 0, 1, 1, 2])
    np.testing.assert_allclose(pts.xyz[:, 1], [0, 0.5, 1, 1.5, 2])
    np.testing.assert_array_equal(pts.rgb[0], [9, 8, 7])
    assert ad.profile == "morphia" and isinstance(ad, MorphiaAdapter)
    assert ad.load_map(tmp_path, "flat") is None


def test_morphia_bad_labels(tmp_path: Path) -> None:
    ad = get_adapter("morphia")
    _morphia(tmp_path, "a", np.array([1, 2]), "id\tname\tnyu40\n1\twall\t\n2\tsquiggle\t\n")
    with pytest.raises(InputError, match="unknown label name 'squiggle'") as err:
        ad.load(tmp_path, "a", CFG)
    assert "label_map.tsv" in str(err.value)
    _morphia(tmp_path, "b", np.array([1, 3]), "id\tname\tnyu40\n1\twall\t\n")
    with pytest.raises(InputError, match="label id 3"):
        ad.load(tmp_path, "b", CFG)
    d = _morphia(tmp_path, "c", np.array([1]), "id\tname\tnyu40\n1\twall\t\n")
    (d / "label_map.tsv").unlink()
    with pytest.raises(InputError, match="missing label map"):
        ad.load(tmp_path, "c", CFG)
    _morphia(tmp_path, "e", np.array([1]), "id\tname\tnyu40\n1\twall\t77\n")
    with pytest.raises(InputError, match="outside 0..40"):
        ad.load(tmp_path, "e", CFG)


def test_morphia_built_map(tmp_path: Path) -> None:
    vmap = build_voxel_map(box_room(size=(3.0, 2.0, 2.0), spacing=0.05, scene_id="den"))
    save_voxel_map(tmp_path / "den" / "map.npz", vmap)
    ad = get_adapter("morphia")
    assert ad.list_scenes(tmp_path) == ["den"]
    back = ad.load_map(tmp_path, "den")
    assert back is not None and back.floor_z == vmap.floor_z
    np.testing.assert_array_equal(back.ijk, vmap.ijk)
    np.testing.assert_array_equal(back.cov, vmap.cov)
    with pytest.raises(InputError, match="only a built map.npz"):
        ad.load(tmp_path, "den", CFG)
    (tmp_path / "den" / "map.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="map.npz"):
        ad.load_map(tmp_path, "den")


# -------------------------------------------------------------------- registry


def test_every_adapter_is_registered_and_documents_its_tree() -> None:
    import importlib

    for name, profile in (
        ("scannet", "scannet"),
        ("scannet-export", "scannet"),
        ("s3dis", "s3dis"),
        ("morphia", "morphia"),
    ):
        ad = get_adapter(name)
        assert ad.name == name and ad.profile == profile
        doc = importlib.import_module(type(ad).__module__).__doc__ or ""
        assert "root/" in doc and ("├──" in doc or "└──" in doc), name


def test_missing_root_is_an_input_error(tmp_path: Path) -> None:
    for name in ("scannet", "scannet-export", "s3dis", "morphia"):
        with pytest.raises(ProjscoreError, match="not a folder"):
            get_adapter(name).list_scenes(tmp_path / "nowhere")
