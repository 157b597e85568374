"""Generating many synthetic scenes: scene names and seeds, the default suite, one scene's files.

Each scene's seed comes from (config seed, profile, index) only, so a scene is
the same whether it is made alone, in a suite, serially or in a worker
process.  Many scenes run as the ``synth`` stage of the batch engine
(:mod:`projscore.pipeline.stages.synth`), which also resumes: a scene whose
files exist and were made with the same seed and generator config is skipped.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import SynthConfig
from ..errors import ConfigError
from .generator import PROFILES, generate_scene, scene_seed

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


def make_scene(job: SceneJob, out: Path, cfg: SynthConfig) -> dict[str, Any]:
    """Generate and write one scene under ``out/<profile>/<scene_id>``; return facts."""
    from .writers import WRITERS

    t0 = time.perf_counter()
    scene = generate_scene(job.profile, job.scene_id, job.seed)
    facts = WRITERS[job.profile](scene, Path(out) / job.profile, cfg)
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
