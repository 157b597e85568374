"""The machine and software a result was made with, and how two of them differ.

Same inputs, config and seed give the same bytes only with the same versions
of the numerical packages on the same kind of CPU (``requirements.lock`` pins
the versions); :func:`collect_environment` records what decides the numbers,
so that results can say what made them and a new run can say when it differs.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import platform
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import InputError

SCHEMA = "environment/1"

KEY_PACKAGES = (
    "numpy", "scipy", "numba", "llvmlite", "open3d", "pandas", "pyarrow", "opencv-python-headless",
    "matplotlib", "dask",
)  # fmt: skip
"""The locked packages whose versions decide the numbers of the study (distribution names)."""

LOCK_FILE = Path(__file__).resolve().parents[1] / "requirements.lock"
"""The lock file beside the package (an editable install from the repository)."""

CPUINFO = Path("/proc/cpuinfo")

SIMD_FLAGS = (
    "sse4_1", "sse4_2", "avx", "avx2", "fma", "f16c", "avx512f", "avx512cd", "avx512bw", "avx512dq", "avx512vl",
    "avx512_vnni", "avx512_bf16", "avx512_fp16", "amx_tile", "asimd", "sve", "sve2",
)  # fmt: skip
"""CPU features that select the vector code of numpy, numba and Open3D (and so the last digits of a sum)."""

_TEXTS = ("python", "platform", "cpu_model", "cpu_simd", "lock_sha256")


@dataclass(frozen=True)
class Environment:
    """What made a result: interpreter, platform, CPU and the versions of :data:`KEY_PACKAGES`."""

    python: str
    """CPython version, e.g. ``3.11.7``."""
    platform: str
    """System, architecture and C library, e.g. ``Linux-x86_64-glibc2.36`` (not the kernel, which
    computes nothing of ours)."""
    cpu_model: str
    """The CPU's model name from ``/proc/cpuinfo`` (or ``platform.processor()``, "" if neither says)."""
    cpu_simd: str = ""
    """Those of :data:`SIMD_FLAGS` the CPU has, space-separated (a model name may hide them)."""
    packages: dict[str, str] = field(default_factory=dict)
    """Distribution name -> installed version ("" when not installed), in :data:`KEY_PACKAGES` order."""
    lock_sha256: str = ""
    """sha256 (hex) of ``requirements.lock`` ("" without one)."""

    def to_dict(self) -> dict[str, Any]:
        return {"schema": SCHEMA, **{k: getattr(self, k) for k in _TEXTS}, "packages": dict(self.packages)}

    @classmethod
    def from_dict(cls, doc: Any, source: str | Path) -> Environment:
        """Rebuild a record of :meth:`to_dict`; anything else raises a one-line :class:`InputError`."""
        if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
            raise InputError(f"{source}: not an environment record (expected schema {SCHEMA!r})")
        packages = doc.get("packages")
        if not all(isinstance(doc.get(k), str) for k in _TEXTS) or not (
            isinstance(packages, dict) and all(isinstance(v, str) for v in packages.values())
        ):
            raise InputError(f"{source}: {', '.join(_TEXTS)} must be strings, packages a name -> version map")
        return cls(**{k: doc[k] for k in _TEXTS}, packages={str(k): v for k, v in packages.items()})


def _cpuinfo_value(cpuinfo: str, keys: tuple[str, ...]) -> str:
    """The value of the first line of ``/proc/cpuinfo`` text whose key is one of ``keys`` ("" if none)."""
    for line in cpuinfo.splitlines():
        key, sep, value = line.partition(":")
        if sep and key.strip().lower() in keys and value.strip():
            return " ".join(value.split())
    return ""


def cpu_model(cpuinfo: str) -> str:
    """The CPU's model name in the text of ``/proc/cpuinfo`` ("" if it names none)."""
    return _cpuinfo_value(cpuinfo, ("model name", "hardware", "cpu model"))


def cpu_simd(cpuinfo: str) -> str:
    """The :data:`SIMD_FLAGS` of the first CPU in the text of ``/proc/cpuinfo``, in that order."""
    have = set(_cpuinfo_value(cpuinfo, ("flags", "features")).split())
    return " ".join(f for f in SIMD_FLAGS if f in have)


def _platform() -> str:
    libc, version = platform.libc_ver()
    return "-".join(part for part in (platform.system(), platform.machine(), f"{libc}{version}") if part)


def _installed(name: str) -> str:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return ""


def collect_environment(lock_file: Path | None = LOCK_FILE, cpuinfo: Path = CPUINFO) -> Environment:
    """The environment of this process: Python, platform, CPU model and vector features, the versions of
    :data:`KEY_PACKAGES`, the lock's hash."""
    try:
        text = cpuinfo.read_text(errors="replace")
    except OSError:
        text = ""
    lock = lock_file.read_bytes() if lock_file is not None and lock_file.is_file() else None
    return Environment(
        python=platform.python_version(),
        platform=_platform(),
        cpu_model=cpu_model(text) or platform.processor(),
        cpu_simd=cpu_simd(text),
        packages={name: _installed(name) for name in KEY_PACKAGES},
        lock_sha256=hashlib.sha256(lock).hexdigest() if lock is not None else "",
    )


def environment_differences(current: Environment, recorded: Environment) -> list[str]:
    """What differs, most telling first: packages (in :data:`KEY_PACKAGES` order), CPU, its vector
    features, Python, platform, the lock file; each as ``what now (recorded: then)``."""

    def shown(value: str) -> str:
        return value or "none"

    out = [
        f"{name} {shown(current.packages.get(name, ''))} (recorded: {shown(recorded.packages.get(name, ''))})"
        for name in dict.fromkeys([*current.packages, *recorded.packages])
        if current.packages.get(name, "") != recorded.packages.get(name, "")
    ]
    for label, now, then in (
        ("CPU", current.cpu_model, recorded.cpu_model),
        ("CPU vector features", current.cpu_simd, recorded.cpu_simd),
        ("Python", current.python, recorded.python),
        ("platform", current.platform, recorded.platform),
        ("requirements.lock sha256", current.lock_sha256[:12], recorded.lock_sha256[:12]),
    ):
        if now != then:
            out.append(f"{label} {shown(now)} (recorded: {shown(then)})")
    return out


def environment_note(current: Environment, recorded: Environment | None, where: str | Path) -> str | None:
    """One line on how ``current`` differs from the environment that made the results in ``where``
    (naming the first differences), or None when it is the same."""
    if recorded is None:
        return f"{where} records no environment (environment.json) to compare this one with"
    diffs = environment_differences(current, recorded)
    if not diffs:
        return None
    more = f", and {len(diffs) - 2} more" if len(diffs) > 2 else ""
    return (
        f"this environment differs from the one that made {where}: {'; '.join(diffs[:2])}{more} "
        "(numbers may differ in their last digits)"
    )
