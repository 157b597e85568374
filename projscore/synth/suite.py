"""Generating many synthetic scenes: scene names and seeds, the default suite, resumable parallel runs.

Each scene's seed comes from (config seed, profile, index) only, so a scene is
the same whether it is made alone, in a suite, serially or in a worker
process.  A scene folder is complete when its marker ``.synth_complete.json``
(written last, atomically) matches the scene's seed, the generator version and the generator config;
complete scenes are skipped on a rerun.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import SynthConfig, config_hash
from ..errors import ConfigError, ProjscoreError
from ..io import read_json, write_json_atomic
from .generator import GENERATOR_VERSION, PROFILES, generate_scene, scene_seed

MARKER = ".synth_complete.json"
DEFAULT_SUITE: dict[str, int] = {"hypersim": 8, "scannet": 12, "morphia": 7}
"""Scenes per profile of ``projscore synth --suite default``."""


@dataclass(frozen=True)
class SceneJob:
    """One scene to generate."""

    profile: str
    index: int
    scene_id: str
    seed: int
    """The scene's own seed (from :func:`~.generator.scene_seed`)."""


def scene_name(profile: str, index: int) -> str:
    """The native-looking folder name of scene ``index`` of a profile."""
    if profile == "scannet":
        return f"scene{index:04d}_00"
    if profile == "morphia":
        return f"apartment_{index + 1:02d}"
    if profile == "hypersim":
        return f"ai_001_{index + 1:03d}"
    raise ConfigError(f"unknown synthetic profile '{profile}'; known: {', '.join(PROFILES)}")


def plan(profile: str, scenes: int, seed: int) -> list[SceneJob]:
    """Jobs for ``scenes`` scenes of one profile."""
    if scenes < 1:
        raise ConfigError(f"--scenes must be at least 1, got {scenes}")
    return [SceneJob(profile, i, scene_name(profile, i), scene_seed(seed, profile, i)) for i in range(scenes)]


def plan_suite(name: str, seed: int) -> list[SceneJob]:
    """Jobs of a named suite (only ``default``)."""
    if name != "default":
        raise ConfigError(f"unknown suite '{name}'; known: default")
    return [job for profile, n in DEFAULT_SUITE.items() for job in plan(profile, n, seed)]


def _marker(job: SceneJob, cfg: SynthConfig) -> dict[str, Any]:
    return {
        "profile": job.profile,
        "scene_id": job.scene_id,
        "seed": job.seed,
        "generator": GENERATOR_VERSION,
        "synth_config_hash": config_hash(cfg),
    }


def is_complete(job: SceneJob, out: Path, cfg: SynthConfig) -> bool:
    path = Path(out) / job.profile / job.scene_id / MARKER
    if not path.is_file():
        return False
    try:
        return read_json(path) == _marker(job, cfg)
    except ProjscoreError:
        return False


def make_scene(job: SceneJob, out: Path, cfg: SynthConfig) -> dict[str, Any]:
    """Generate and write one scene under ``out/<profile>/<scene_id>``; return facts."""
    from .writers import WRITERS

    t0 = time.perf_counter()
    scene = generate_scene(job.profile, job.scene_id, job.seed)
    facts = WRITERS[job.profile](scene, Path(out) / job.profile, cfg)
    write_json_atomic(Path(out) / job.profile / job.scene_id / MARKER, _marker(job, cfg))
    facts.update(
        {
            "rooms": len(scene.rooms),
            "floor_area_m2": round(sum(r.area_m2() for r in scene.rooms), 2),
            "walls": len(scene.faces),
            "objects": len(scene.objects),
            "seconds": round(time.perf_counter() - t0, 3),
        }
    )
    return facts


def _safe(job: SceneJob, out: Path, cfg: SynthConfig) -> tuple[str, dict[str, Any] | str]:
    try:
        return "done", make_scene(job, out, cfg)
    except ProjscoreError as err:
        return "failed", str(err)
    except Exception as err:  # a bug: keep its last line, go on with the other scenes
        return "failed", "internal error: " + traceback.format_exception_only(type(err), err)[-1].strip()


@dataclass
class SynthReport:
    done: dict[str, dict[str, Any]]
    skipped: list[str]
    failed: dict[str, str]


def run(
    jobs: list[SceneJob],
    out: Path,
    cfg: SynthConfig,
    workers: int = 1,
    force: bool = False,
    on_done: Callable[[str], None] | None = None,
) -> SynthReport:
    """Make every job not already complete; ``workers`` > 1 runs scenes in separate processes."""
    report = SynthReport({}, [], {})
    todo = []
    for job in jobs:
        key = f"{job.profile}/{job.scene_id}"
        if not force and is_complete(job, out, cfg):
            report.skipped.append(key)
            if on_done:
                on_done(key)
        else:
            todo.append(job)
    results: dict[str, tuple[str, Any]] = {}
    if workers <= 1 or len(todo) <= 1:
        for job in todo:
            key = f"{job.profile}/{job.scene_id}"
            results[key] = _safe(job, out, cfg)
            if on_done:
                on_done(key)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(_safe, job, out, cfg): f"{job.profile}/{job.scene_id}" for job in todo}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                if on_done:
                    on_done(futures[fut])
    for job in todo:
        key = f"{job.profile}/{job.scene_id}"
        status, value = results[key]
        if status == "done":
            report.done[key] = value
        else:
            report.failed[key] = value
    return report
