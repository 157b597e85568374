"""Fuzzing the adapters: any bytes or arrays as input files give a ProjscoreError or a result.

Nothing else may escape (no IndexError, ValueError, MemoryError ...): a user's
bad file must end in a one-line message, never a traceback.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from projscore.config import Config
from projscore.datasets import get_adapter
from projscore.errors import ProjscoreError
from projscore.io.ply import read_ply
from projscore.ndt import build_voxel_map

# More examples for a deeper local run: PROJSCORE_FUZZ_EXAMPLES=1000 pytest tests/test_adapter_properties.py
SETTINGS = settings(
    max_examples=int(os.environ.get("PROJSCORE_FUZZ_EXAMPLES", "30")),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
CFG = Config()

_PLY_TYPES = ["char", "uchar", "short", "ushort", "int", "uint", "float", "double"]


def _load_and_map(adapter: str, root: Path, scene: str) -> None:
    """Load a scene and build its map; only ProjscoreError may escape."""
    try:
        points = get_adapter(adapter).load(root, scene, CFG)
    except ProjscoreError as err:
        assert "\n" not in str(err)
        return
    assert len(points) > 0
    assert np.isfinite(points.xyz).all()
    try:
        build_voxel_map(points, CFG.ndt)
    except ProjscoreError:
        pass


class _Root:
    """A fresh temporary folder per example (tmp_path is shared across hypothesis examples)."""

    def __enter__(self) -> Path:
        self.path = Path(tempfile.mkdtemp(prefix="projscore-fuzz-"))
        return self.path

    def __exit__(self, *exc: object) -> None:
        shutil.rmtree(self.path, ignore_errors=True)


@st.composite
def ply_headers(draw: st.DrawFn) -> bytes:
    """A plausible PLY header: random format, elements, typed and list properties, counts."""
    fmt = draw(st.sampled_from(["ascii", "binary_little_endian", "binary_big_endian"]))
    lines = ["ply", f"format {fmt} 1.0"]
    n_vert = draw(st.integers(0, 12))
    lines.append(f"element vertex {n_vert}")
    props = draw(
        st.lists(st.sampled_from(["x", "y", "z", "red", "green", "blue", "label", "instance"]), unique=True)
    )
    for name in props:
        lines.append(f"property {draw(st.sampled_from(_PLY_TYPES))} {name}")
    if draw(st.booleans()):
        lines.append(f"element face {draw(st.integers(0, 6))}")
        count_t = draw(st.sampled_from(["uchar", "int", "float"]))
        lines.append(f"property list {count_t} {draw(st.sampled_from(_PLY_TYPES))} vertex_indices")
    lines.append("end_header")
    return ("\n".join(lines) + "\n").encode()


@SETTINGS
@given(header=ply_headers(), body=st.binary(max_size=400), text_body=st.booleans())
def test_random_ply_files_for_scannet_and_morphia(header: bytes, body: bytes, text_body: bool) -> None:
    if text_body:  # ASCII bodies of numbers (and the odd word) reach the ASCII parser's checks
        body = " ".join(str(x) for x in np.frombuffer(body[: len(body) // 2 * 2], np.int16)).encode()
    with _Root() as root:
        for adapter, path in (
            ("scannet", root / "scene0001_00" / "scene0001_00_vh_clean_2.labels.ply"),
            ("morphia", root / "scene0001_00" / "scene0001_00.ply"),
        ):
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(header + body)
            (path.parent / "label_map.tsv").write_text("id\tname\tnyu40\n0\twall\t\n1\tfloor\t\n")
            try:
                read_ply(path)
            except ProjscoreError:
                pass
            _load_and_map(adapter, root, "scene0001_00")


@SETTINGS
@given(data=st.binary(max_size=600))
def test_random_bytes_everywhere(data: bytes) -> None:
    with _Root() as root:
        d = root / "scene0002_00"
        d.mkdir()
        for name in (
            "scene0002_00_vh_clean_2.labels.ply",
            "scene0002_00_vh_clean_2.0.010000.segs.json",
            "scene0002_00.aggregation.json",
            "scene0002_00.txt",
        ):
            (d / name).write_bytes(data)
        _load_and_map("scannet", root, "scene0002_00")
        for suffix in ("_vert.npy", "_sem_label.npy", "_ins_label.npy"):
            (root / f"scene0002_00{suffix}").write_bytes(data)
        _load_and_map("scannet-export", root, "scene0002_00")
        for sub in ("points", "semantic_mask", "instance_mask"):
            (root / sub).mkdir()
            (root / sub / "scene0003_00.bin").write_bytes(data)
        _load_and_map("scannet-export", root, "scene0003_00")
        ann = root / "Area_1" / "room_1" / "Annotations"
        ann.mkdir(parents=True)
        (ann / "wall_1.txt").write_bytes(data)
        _load_and_map("s3dis", root, "Area_1_room_1")
        (d / "scene0002_00.ply").write_bytes(data)
        (d / "label_map.tsv").write_bytes(data)
        _load_and_map("morphia", root, "scene0002_00")


_dtypes = st.sampled_from(
    [np.float32, np.float64, np.int32, np.int64, np.uint8, np.uint16, np.uint32, np.bool_]
)


@SETTINGS
@given(
    vert=hnp.arrays(
        np.float64,
        st.sampled_from([(12, 6), (12, 3), (12,), (0, 6), (12, 6, 1)]),
        elements=st.floats(-1e30, 1e30) | st.just(float("nan")) | st.integers(-300, 300),
    ),
    sem=hnp.arrays(np.int64, st.sampled_from([(12,), (11,), (12, 1)]), elements=st.integers(-3, 60)),
    ins=hnp.arrays(np.int64, st.sampled_from([(12,), (13,)]), elements=st.integers(-2, 2**31)),
    dtypes=st.tuples(_dtypes, _dtypes, _dtypes),
)
def test_random_arrays_as_votenet_and_mmdet3d_files(
    vert: np.ndarray, sem: np.ndarray, ins: np.ndarray, dtypes: tuple
) -> None:
    with np.errstate(invalid="ignore", over="ignore"):
        vert, sem, ins = vert.astype(dtypes[0]), sem.astype(dtypes[1]), ins.astype(dtypes[2])
    with _Root() as root:
        np.save(root / "s_vert.npy", vert)
        np.save(root / "s_sem_label.npy", sem)
        np.save(root / "s_ins_label.npy", ins)
        _load_and_map("scannet-export", root, "s")
        for sub, arr in (("points", vert), ("semantic_mask", sem), ("instance_mask", ins)):
            (root / sub).mkdir()
            arr.tofile(root / sub / "m.bin")
        _load_and_map("scannet-export", root, "m")


@SETTINGS
@given(
    rows=st.lists(
        st.lists(st.floats(allow_nan=True, allow_infinity=True) | st.integers(-(10**20), 10**20), max_size=8),
        max_size=6,
    ),
    name=st.sampled_from(["wall_1.txt", "floor_2.txt", "lamp_1.txt", "wall.txt", "chair_x.txt"]),
)
def test_random_s3dis_annotations(rows: list[list[float]], name: str) -> None:
    with _Root() as root:
        ann = root / "Area_2" / "hall_1" / "Annotations"
        ann.mkdir(parents=True)
        (ann / name).write_text("\n".join(" ".join(str(v) for v in row) for row in rows) + "\n")
        _load_and_map("s3dis", root, "Area_2_hall_1")


@SETTINGS
@given(
    xyz=hnp.arrays(
        np.float32, st.tuples(st.integers(0, 20), st.just(3)), elements=st.floats(-1e6, 1e6, width=32)
    ),
    big=st.booleans(),
)
def test_random_points_build_maps_or_fail_cleanly(xyz: np.ndarray, big: bool) -> None:
    """Coordinates up to 10^6 m (far beyond the map's cell range when ``big``) never crash the map build."""
    with _Root() as root:
        from projscore.io.ply import write_ply

        n = xyz.shape[0]
        scale = np.float32(1.0 if big else 1e-4)
        d = root / "s"
        d.mkdir()
        vertex = {"x": xyz[:, 0] * scale, "y": xyz[:, 1] * scale, "z": xyz[:, 2] * scale}
        vertex["label"] = (np.arange(n) % 3).astype(np.int32)
        write_ply(d / "s.ply", {"vertex": vertex})
        (d / "label_map.tsv").write_text("id\tname\tnyu40\n1\tfloor\t\n2\twall\t\n")
        _load_and_map("morphia", root, "s")
