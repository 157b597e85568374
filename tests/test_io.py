"""Artifact I/O: atomic writes leave no temporaries, npz bytes are deterministic, bad files are named."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from projscore.errors import InputError
from projscore.io import TMP_MARK, atomic_path, clean_stale_temporaries, read_json, read_npz, write_npz_atomic


def test_npz_is_deterministic_and_round_trips(tmp_path: Path) -> None:
    arrays = {"b": np.arange(5, dtype=np.int16), "a": np.eye(3, dtype=np.float32), "s": np.array("x/1")}
    write_npz_atomic(tmp_path / "one.npz", arrays)
    time.sleep(1.1)  # a zip timestamp would change now
    write_npz_atomic(tmp_path / "two.npz", dict(reversed(list(arrays.items()))))
    assert (tmp_path / "one.npz").read_bytes() == (tmp_path / "two.npz").read_bytes()
    back = read_npz(tmp_path / "one.npz", required=("a", "b", "s"))
    np.testing.assert_array_equal(back["a"], arrays["a"])
    assert back["s"].shape == () and str(back["s"]) == "x/1"
    with pytest.raises(TypeError):
        write_npz_atomic(tmp_path / "obj.npz", {"o": np.array([{}], dtype=object)})


def test_atomic_path_failure_leaves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "out.json"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed")
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


def test_stale_temporaries_are_cleaned(tmp_path: Path) -> None:
    (tmp_path / f".scores{TMP_MARK}abcd.npz").write_bytes(b"partial")
    (tmp_path / "scores.npz").write_bytes(b"real")
    assert clean_stale_temporaries(tmp_path) == 1
    assert [p.name for p in tmp_path.iterdir()] == ["scores.npz"]


def test_bad_files_name_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "broken.npz"
    bad.write_bytes(b"PK\x03\x04 not really")
    with pytest.raises(InputError, match="broken.npz"):
        read_npz(bad)
    with pytest.raises(InputError, match="missing.npz: file not found"):
        read_npz(tmp_path / "missing.npz")
    write_npz_atomic(tmp_path / "few.npz", {"a": np.zeros(2)})
    with pytest.raises(InputError, match="missing array"):
        read_npz(tmp_path / "few.npz", required=("a", "b"))
    (tmp_path / "x.json").write_text("{nope")
    with pytest.raises(InputError, match="x.json: not valid JSON"):
        read_json(tmp_path / "x.json")
