"""The environment record: CPU and package versions read right, written and read back, differences named."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import platform
from pathlib import Path

import numpy as np
import pytest

from projscore.environment import (
    KEY_PACKAGES,
    Environment,
    collect_environment,
    cpu_model,
    cpu_simd,
    environment_differences,
    environment_note,
)
from projscore.errors import InputError
from projscore.io.environment import read_environment, write_environment
from projscore.report.environment import environment_markdown

X86 = """processor\t: 0
vendor_id\t: AuthenticAMD
model name\t: AMD EPYC 7B13 64-Core Processor
flags\t\t: fpu sse sse2 ssse3 fma sse4_1 sse4_2 avx f16c avx2 avx512f avx512bw

processor\t: 1
model name\t: Something Else
flags\t\t: fpu sse
"""
ARM = """processor\t: 0
BogoMIPS\t: 50.00
Features\t: fp asimd evtstrm aes pmull sha1 sha2 crc32 sve
CPU implementer\t: 0x41
"""


def test_cpu_model_and_vector_features_come_from_the_first_cpu() -> None:
    assert cpu_model(X86) == "AMD EPYC 7B13 64-Core Processor"
    assert cpu_simd(X86) == "sse4_1 sse4_2 avx avx2 fma f16c avx512f avx512bw"
    assert cpu_model(ARM) == "" and cpu_simd(ARM) == "asimd sve"
    assert cpu_model("") == "" and cpu_simd("") == ""


def test_collect_reads_this_process_and_hashes_the_lock(tmp_path: Path) -> None:
    lock, info = tmp_path / "requirements.lock", tmp_path / "cpuinfo"
    lock.write_bytes(b"numpy==2.0.0 \\\n    --hash=sha256:00\n")
    info.write_text(X86)
    env = collect_environment(lock, info)
    assert env.python == platform.python_version()
    assert env.cpu_model == "AMD EPYC 7B13 64-Core Processor" and "avx2" in env.cpu_simd.split()
    assert list(env.packages) == list(KEY_PACKAGES) and env.packages["numpy"] == np.__version__
    assert env.lock_sha256 == hashlib.sha256(lock.read_bytes()).hexdigest()
    assert env.platform.startswith(platform.system()) and platform.machine() in env.platform
    assert collect_environment(tmp_path / "none.lock", tmp_path / "no-cpuinfo").lock_sha256 == ""


def _env(**changes) -> Environment:
    base = Environment(
        python="3.11.7",
        platform="Linux-x86_64-glibc2.36",
        cpu_model="AMD EPYC",
        cpu_simd="avx avx2",
        packages={"numpy": "2.4.6", "scipy": "1.17.1", "numba": "0.68.1"},
        lock_sha256="ab" * 32,
    )
    return dataclasses.replace(base, **changes)


def test_differences_name_packages_first_then_the_cpu() -> None:
    now = _env(cpu_model="Intel Xeon", packages={"numpy": "2.2.0", "scipy": "1.17.1", "numba": ""})
    assert environment_differences(now, _env()) == [
        "numpy 2.2.0 (recorded: 2.4.6)",
        "numba none (recorded: 0.68.1)",
        "CPU Intel Xeon (recorded: AMD EPYC)",
    ]
    assert environment_differences(_env(), _env()) == []
    assert environment_note(_env(), _env(), "results/synthetic") is None
    note = environment_note(now, _env(), "results/synthetic")
    assert note == (
        "this environment differs from the one that made results/synthetic: numpy 2.2.0 (recorded: 2.4.6); "
        "numba none (recorded: 0.68.1), and 1 more (numbers may differ in their last digits)"
    )
    assert "\n" not in note
    assert environment_note(_env(cpu_simd="avx avx2 avx512f"), _env(), "r") == (
        "this environment differs from the one that made r: CPU vector features avx avx2 avx512f "
        "(recorded: avx avx2) (numbers may differ in their last digits)"
    )
    assert (
        environment_note(_env(), None, "r")
        == "r records no environment (environment.json) to compare this one with"
    )


def test_written_and_read_back_and_bad_files_named(tmp_path: Path) -> None:
    assert read_environment(tmp_path) is None
    path = write_environment(tmp_path, _env())
    assert path == tmp_path / "environment.json"
    assert read_environment(tmp_path) == _env()
    assert json.loads(path.read_text())["schema"] == "environment/1"
    path.write_text(json.dumps({"schema": "environment/1", "python": 3}))
    with pytest.raises(InputError, match=r"environment\.json: python, platform"):
        read_environment(tmp_path)
    path.write_text("[]")
    with pytest.raises(InputError, match=r"environment\.json: not an environment record"):
        read_environment(tmp_path)


def test_the_report_section_names_the_versions_and_the_cpu() -> None:
    lines = environment_markdown(_env())
    assert lines[0] == "## Environment" and lines[-1] == ""
    text = "\n".join(lines)
    for needle in (
        "Python 3.11.7",
        "Linux-x86_64-glibc2.36",
        "AMD EPYC (avx avx2)",
        "numpy 2.4.6",
        "abababab",
    ):
        assert needle in text
