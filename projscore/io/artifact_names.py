"""The file name of every artifact of a run, by artifact name: the one place that spells them.

Use them through :class:`~projscore.io.scene_folder.SceneFolder` (which
re-exports both tables); they live in this leaf module so that the format
modules (``walls``, ``ground_truth``) and ``scene_folder`` can all use them
without importing each other in a circle.
"""

from __future__ import annotations

ARTIFACTS: dict[str, str] = {
    "map": "map.npz",
    "summary": "summary.json",
    "walls": "walls.json",
    "walls_cells": "walls.npz",
    "walls_figure": "walls.png",
    "wall_merges": "wall_merges.json",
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

METHOD_ARTIFACTS: tuple[str, ...] = (
    "walls",
    "walls_cells",
    "wall_merges",
    "scores",
    "surfaces",
    "heatmap",
    "timing",
)
"""Artifacts each scoring method writes for itself: those of a method other than ``paper`` live in the
scene's method sub-folder ``RUN/<dataset>/<scene>/<method>/``; ``paper``'s in the scene folder itself."""

DEFAULT_METHOD = "paper"
"""The method whose artifacts are the scene folder's own."""


def method_file(artifact: str, method: str = DEFAULT_METHOD) -> str:
    """The file of ``artifact`` relative to the scene folder for ``method`` (``2d-map/scores.npz``)."""
    name = ARTIFACTS[artifact]
    return name if method == DEFAULT_METHOD or artifact not in METHOD_ARTIFACTS else f"{method}/{name}"


RUN_FILES: dict[str, str] = {"manifest": "manifest.json", "config": "config.yaml", "lock": ".lock"}
"""Run-level file name by name (in ``RUN/``)."""
