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

RUN_FILES: dict[str, str] = {"manifest": "manifest.json", "config": "config.yaml", "lock": ".lock"}
"""Run-level file name by name (in ``RUN/``)."""
