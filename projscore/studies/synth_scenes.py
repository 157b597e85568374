"""The synthetic scenes that ``projscore synth --pictures`` draws: one per profile.

:class:`ProfileScene` is what :func:`projscore.report.synth_plots.write_profile_pictures`
draws; :func:`projscore.studies.dataset_points.profile_scenes` makes them
(with the written scan read back through the real adapter, so that the
picture shows what the pipeline really gets).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..synth.scene import SceneDescription
from ..synth.suite import SceneJob
from ..types import LabelledPoints

SCAN_PROFILES = ("scannet", "morphia")
"""Profiles whose written scan is shown beside the scene (their adapters read a point scan)."""


@dataclass(frozen=True)
class ProfileScene:
    """One profile's pictured scene."""

    profile: str
    scene_id: str
    scene: SceneDescription
    """The scene regenerated from its job's seed."""
    points: LabelledPoints | None
    """The written scan as the profile's adapter reads it (None: not read, or not a scan profile)."""


def first_of_each_profile(jobs: Sequence[SceneJob]) -> list[SceneJob]:
    """The first job of every profile, in job order."""
    out, seen = [], set()
    for job in jobs:
        if job.profile not in seen:
            seen.add(job.profile)
            out.append(job)
    return out
