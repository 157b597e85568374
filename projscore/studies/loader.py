"""Read a run folder's artifacts into the in-memory inputs of the studies.

The studies and the report never recompute scores: everything they need is in
the run folder (see ``docs/artifacts.md``).  :func:`load_run` finds every
scene that has a ``scores.npz`` under ``RUN/<dataset>/<scene_id>/`` and reads
its scores, surfaces, reachability, summary, timing and (synthetic scenes)
ground truth.  ``load_run(run, method=M)`` reads scoring method ``M``'s own
artifacts (walls, scores, surfaces, timing: in the scene's method sub-folder)
with the reach map, summary and ground truth every method shares;
:func:`run_methods` lists the methods a run has scores of.  A scene whose artifacts are missing or broken is recorded in
``RunData.skipped`` with a one-line reason and the others are still loaded.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..config import Config, load_config
from ..errors import InputError, ProjscoreError
from ..io.ground_truth import GroundTruth, GroundTruthWall
from ..io.scene_folder import ARTIFACTS, DEFAULT_METHOD, SceneFolder, run_file, scene_folders
from ..io.scores import SURFACE_COLUMNS, SURFACE_CORNER_COLUMNS, SURFACE_INTEGER_COLUMNS
from ..types import ReachMap, ScoreGrid

__all__ = [
    "SURFACE_COLUMNS",
    "SURFACE_CORNER_COLUMNS",
    "GroundTruth",
    "GroundTruthWall",
    "RunData",
    "SceneData",
    "find_scene_dirs",
    "load_run",
    "load_scene",
    "run_methods",
]


@dataclass(frozen=True)
class SceneData:
    """Everything the studies read about one scene."""

    dataset: str
    """Dataset folder name in the run (``RUN/<dataset>/...``)."""
    scene_id: str
    profile: str
    """Dataset profile (hypersim / scannet / morphia / s3dis), from summary.json."""
    scores: ScoreGrid
    reach: ReachMap
    surfaces: pd.DataFrame
    """Rows of surfaces.parquet (columns :data:`SURFACE_COLUMNS`; ix, iy, k, wall_id int64), sorted by (iy, ix, k)."""
    summary: dict[str, Any] = field(default_factory=dict)
    timing: dict[str, Any] = field(default_factory=dict)
    ground_truth: GroundTruth | None = None
    wall_lines: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 2)))
    """(n, 2, 2) extracted walls' (p0, p1) on the floor plane from walls.json, metres (for drawing)."""

    @property
    def key(self) -> str:
        return f"{self.dataset}/{self.scene_id}"


@dataclass(frozen=True)
class RunData:
    """A loaded run: its config and its scenes (sorted by dataset, then scene id)."""

    run_dir: Path
    config: Config
    scenes: tuple[SceneData, ...]
    skipped: dict[str, str] = field(default_factory=dict)
    """``dataset/scene`` -> one-line reason for scenes that could not be loaded."""
    method: str = DEFAULT_METHOD
    """The scoring method whose artifacts were loaded."""

    @property
    def datasets(self) -> list[str]:
        return sorted({s.dataset for s in self.scenes})

    def scenes_of(self, dataset: str) -> list[SceneData]:
        return [s for s in self.scenes if s.dataset == dataset]


def in_grid_order(surfaces: pd.DataFrame) -> pd.DataFrame:
    """``surfaces`` sorted by (iy, ix, k), ties in table order, with a fresh index; a table already in that
    order (as the score stage writes it) is only re-indexed, which is what the stable sort would give."""
    keys = [surfaces[c].to_numpy() for c in ("iy", "ix", "k")]
    later = np.ones(max(len(surfaces) - 1, 0), dtype=bool)  # row i + 1 sorts after row i or ties with it
    for key in reversed(keys):  # the last key decides ties of the ones before it
        step = np.diff(key)
        later = (step > 0) | ((step == 0) & later)
    if later.all():
        return surfaces.reset_index(drop=True)
    return surfaces.sort_values(["iy", "ix", "k"], kind="stable").reset_index(drop=True)


def load_scene(
    scene_dir: Path, dataset: str, method: str = DEFAULT_METHOD, shared: SceneData | None = None
) -> SceneData:
    """Read one scene folder ``RUN/<dataset>/<scene_id>`` as ``method`` sees it (through :class:`SceneFolder`).

    ``shared`` (the same scene loaded for another method) lends its summary, reach map and ground
    truth, which every method shares, instead of reading them again.
    """
    folder = SceneFolder.at(scene_dir, method)
    if shared is not None:
        summary, reach, truth = shared.summary, shared.reach, shared.ground_truth
    else:
        summary = folder.load_summary() if folder.has("summary") else {}
        reach = folder.load_reach()
        truth = folder.load_ground_truth() if folder.has_ground_truth() else None
    timing = folder.load_timing() if folder.has("timing") else {}
    scores = folder.load_scores()
    surfaces = folder.load_surfaces()
    for c in SURFACE_INTEGER_COLUMNS:
        if surfaces[c].dtype != np.int64:
            surfaces[c] = surfaces[c].astype(np.int64)
    return SceneData(
        dataset=dataset,
        scene_id=folder.scene_id,
        profile=str(summary.get("profile", dataset)),
        scores=scores,
        reach=reach,
        surfaces=in_grid_order(surfaces),
        summary=summary,
        timing=timing,
        ground_truth=truth,
        wall_lines=folder.load_wall_lines() if folder.has("walls") else np.zeros((0, 2, 2)),
    )


def find_scene_dirs(run_dir: Path, method: str = DEFAULT_METHOD) -> list[tuple[str, Path]]:
    """``(dataset, scene_dir)`` of every folder ``RUN/<dataset>/<scene>/`` with ``method``'s scores.npz, sorted."""
    return [(f.dataset, f.dir) for f in scene_folders(run_dir, having="scores", method=method)]


def run_methods(run_dir: str | Path, known: Sequence[str]) -> list[str]:
    """The methods of ``known`` (in that order) that have scores of at least one scene of the run."""
    return [m for m in known if scene_folders(run_dir, having="scores", method=m)]


def load_run(
    run_dir: str | Path,
    datasets: Sequence[str] | None = None,
    method: str = DEFAULT_METHOD,
    shared_with: RunData | None = None,
) -> RunData:
    """Load every scene of a run scored by ``method`` (optionally only ``datasets``); the scenes of
    ``shared_with`` (the same run loaded for another method) lend what every method shares."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: run folder not found")
    cfg_path = run_file(run_dir, "config")
    config = load_config(cfg_path) if cfg_path.exists() else Config()
    scenes: list[SceneData] = []
    skipped: dict[str, str] = {}
    lend = {} if shared_with is None else {s.key: s for s in shared_with.scenes}
    for dataset, scene_dir in find_scene_dirs(run_dir, method):
        if datasets is not None and dataset not in datasets:
            continue
        try:
            scenes.append(load_scene(scene_dir, dataset, method, lend.get(f"{dataset}/{scene_dir.name}")))
        except ProjscoreError as err:
            skipped[f"{dataset}/{scene_dir.name}"] = str(err)
    if not scenes:
        where = "<dataset>/<scene>/" + ("" if method == DEFAULT_METHOD else f"{method}/")
        raise InputError(f"{run_dir}: no scene with {ARTIFACTS['scores']} under {where} could be loaded")
    return RunData(run_dir=run_dir, config=config, scenes=tuple(scenes), skipped=skipped, method=method)
