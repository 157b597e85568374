"""One scene's folder in a run, ``RUN/<dataset>/<scene_id>/``: every artifact path by name.

:class:`SceneFolder` is the one place that spells artifact file names; code
outside ``io/`` asks it for a path (``folder.path("reach")``) or, better, for
the artifact itself (``folder.load_reach()``).  The formats are documented in
``docs/artifacts.md``; each reader validates its schema.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

ARTIFACTS: dict[str, str] = {
    "map": "map.npz",
    "summary": "summary.json",
    "walls": "walls.json",
    "walls_cells": "walls.npz",
    "walls_figure": "walls.png",
    "reach": "reach.npz",
    "occupancy_image": "occupancy.pgm",
    "occupancy_yaml": "occupancy.yaml",
    "scores": "scores.npz",
    "surfaces": "surfaces.parquet",
    "heatmap": "heatmap.png",
    "timing": "timing.json",
    "ground_truth": "ground_truth.json",
    "ground_truth_masks": "ground_truth_masks.npz",
}
"""Artifact name -> file name inside the scene folder."""


def folder_name(scene_id: str) -> str:
    """The folder name of a scene id: ``/`` (as in Hypersim's per-trajectory ``ai_001_001/cam_00``) and
    ``%`` are percent-encoded, so every scene id is one folder and the name maps back exactly."""
    return scene_id.replace("%", "%25").replace("/", "%2F")


def scene_id_of(name: str) -> str:
    """The scene id of a scene folder name (the inverse of :func:`folder_name`)."""
    return name.replace("%2F", "/").replace("%25", "%")


RUN_FILES: dict[str, str] = {"manifest": "manifest.json", "config": "config.yaml", "lock": ".lock"}
"""Run-level file name by name (in ``RUN/``)."""


@dataclass(frozen=True)
class SceneFolder:
    """The folder ``RUN/<dataset>/<scene_id>`` and the artifacts in it."""

    run_dir: Path
    dataset: str
    scene_id: str

    @classmethod
    def at(cls, scene_dir: str | Path) -> SceneFolder:
        """The scene folder at ``scene_dir`` (its parent's name is the dataset)."""
        scene_dir = Path(scene_dir)
        return cls(scene_dir.parent.parent, scene_dir.parent.name, scene_id_of(scene_dir.name))

    @property
    def dir(self) -> Path:
        return Path(self.run_dir) / self.dataset / folder_name(self.scene_id)

    @property
    def key(self) -> str:
        return f"{self.dataset}/{self.scene_id}"

    def path(self, artifact: str) -> Path:
        """The file of ``artifact`` (a key of :data:`ARTIFACTS`)."""
        try:
            return self.dir / ARTIFACTS[artifact]
        except KeyError:
            raise KeyError(f"unknown artifact {artifact!r}; known: {', '.join(ARTIFACTS)}") from None

    def has(self, *artifacts: str) -> bool:
        """True when every named artifact's file exists."""
        return all(self.path(a).is_file() for a in artifacts)


def run_file(run_dir: str | Path, name: str) -> Path:
    """A run-level file (``manifest``, ``config``, ``lock``) of ``RUN/``."""
    return Path(run_dir) / RUN_FILES[name]
