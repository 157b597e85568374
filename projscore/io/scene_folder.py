"""One scene's folder in a run, ``RUN/<dataset>/<scene_id>/``: every artifact path by name.

:class:`SceneFolder` turns an artifact name into its path; code outside
``io/`` asks it for a path (``folder.path("reach")``) or, better, for the
artifact itself (``folder.load_reach()``, ``folder.save_reach(reach, hash)``).
The file names themselves are spelled once, in :mod:`projscore.io.artifact_names`
(:data:`ARTIFACTS`, :data:`RUN_FILES`, re-exported here).
The formats are documented in ``docs/artifacts.md``; every ``load_*`` method
validates the artifact's schema and shapes and raises a one-line
:class:`~projscore.errors.InputError` naming the file.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..types import ReachMap, ScoreGrid, VoxelMap, WallSet
from . import ground_truth, maps, reach, read_json_object, scores, walls, write_json_atomic
from .artifact_names import ARTIFACTS, DEFAULT_METHOD, METHOD_ARTIFACTS, RUN_FILES, method_file
from .ground_truth import GroundTruth
from .read_once import kept

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "ARTIFACTS", "DEFAULT_METHOD", "METHOD_ARTIFACTS", "RUN_FILES", "SceneFolder", "folder_name", "method_dir",
    "method_file", "run_file", "scene_folders", "scene_id_of",
]  # fmt: skip


def method_dir(scene_dir: str | Path, method: str = DEFAULT_METHOD) -> Path:
    """The folder of ``method``'s own artifacts (:data:`METHOD_ARTIFACTS`) in the scene folder ``scene_dir``."""
    return Path(scene_dir) if method == DEFAULT_METHOD else Path(scene_dir) / method


def folder_name(scene_id: str) -> str:
    """The folder name of a scene id: ``/`` (as in Hypersim's per-trajectory ``ai_001_001/cam_00``) and
    ``%`` are percent-encoded, so every scene id is one folder and the name maps back exactly."""
    return scene_id.replace("%", "%25").replace("/", "%2F")


def scene_id_of(name: str) -> str:
    """The scene id of a scene folder name (the inverse of :func:`folder_name`)."""
    return name.replace("%2F", "/").replace("%25", "%")


@dataclass(frozen=True)
class SceneFolder:
    """The folder ``RUN/<dataset>/<scene_id>`` and the artifacts in it, as one scoring method sees them.

    The artifacts of :data:`METHOD_ARTIFACTS` (walls, scores, surfaces, heatmap, timing) are ``method``'s:
    in the scene folder for ``paper``, in its sub-folder ``<method>/`` for any other.
    """

    run_dir: Path
    dataset: str
    scene_id: str
    method: str = DEFAULT_METHOD

    @classmethod
    def at(cls, scene_dir: str | Path, method: str = DEFAULT_METHOD) -> SceneFolder:
        """The scene folder at ``scene_dir`` (its parent's name is the dataset)."""
        scene_dir = Path(scene_dir)
        return cls(scene_dir.parent.parent, scene_dir.parent.name, scene_id_of(scene_dir.name), method)

    @property
    def dir(self) -> Path:
        return Path(self.run_dir) / self.dataset / folder_name(self.scene_id)

    @property
    def method_dir(self) -> Path:
        """Where this method's own artifacts are (the scene folder for ``paper``)."""
        return method_dir(self.dir, self.method)

    @property
    def key(self) -> str:
        return f"{self.dataset}/{self.scene_id}"

    def path(self, artifact: str) -> Path:
        """The file of ``artifact`` (a key of :data:`ARTIFACTS`)."""
        try:
            return self.dir / method_file(artifact, self.method)
        except KeyError:
            raise KeyError(f"unknown artifact {artifact!r}; known: {', '.join(ARTIFACTS)}") from None

    def has(self, *artifacts: str) -> bool:
        """True when every named artifact's file exists."""
        return all(self.path(a).is_file() for a in artifacts)

    # -- map.npz (voxelmap/1)
    def load_map(self) -> VoxelMap:
        return maps.load_voxel_map(self.path("map"))

    def save_map(self, vmap: VoxelMap) -> None:
        maps.save_voxel_map(self.path("map"), vmap)

    # -- summary.json, timing.json (JSON objects)
    def load_summary(self) -> dict[str, Any]:
        return read_json_object(self.path("summary"))

    def save_summary(self, summary: dict[str, Any]) -> None:
        write_json_atomic(self.path("summary"), summary)

    def load_timing(self) -> dict[str, Any]:
        return read_json_object(self.path("timing"))

    def save_timing(self, timing: dict[str, Any]) -> None:
        write_json_atomic(self.path("timing"), timing)

    # -- walls.json + walls.npz (walls/1)
    def load_walls(self) -> WallSet:
        paths = (self.path("walls"), self.path("walls_cells"))
        return kept("walls", paths, lambda: walls.load_walls(self.method_dir))

    def load_wall_lines(self) -> np.ndarray:
        """(n, 2, 2) wall end points from walls.json alone."""
        return walls.load_wall_lines(self.method_dir)

    def save_walls(self, wall_set: WallSet, config_hash: str = "", extra: dict | None = None) -> None:
        walls.save_walls(self.method_dir, wall_set, config_hash, extra)

    def walls_config_hash(self) -> str | None:
        return walls.walls_config_hash(self.method_dir)

    def load_wall_merges(self) -> list[dict] | None:
        """Each wall's pieces and gaps (``wall_merges.json``), or None for a method that writes none."""
        return walls.load_wall_merges(self.method_dir)

    def save_wall_merges(self, merges: list[dict]) -> None:
        walls.save_wall_merges(self.method_dir, merges)

    # -- reach.npz (reach/1) and the map_server pair
    def load_reach(self) -> ReachMap:
        return kept("reach", (self.path("reach"),), lambda: reach.load_reach(self.path("reach")))

    def save_reach(self, reach_map: ReachMap, config_hash: str = "") -> None:
        reach.save_reach(self.path("reach"), reach_map, config_hash)

    def reach_config_hash(self) -> str | None:
        return reach.reach_config_hash(self.path("reach"))

    def save_occupancy(self, reach_map: ReachMap) -> tuple[Path, Path]:
        """``occupancy.pgm`` + ``occupancy.yaml`` (ROS map_server)."""
        return reach.write_map_server(self.path("occupancy_image").with_suffix(""), reach_map)

    def load_occupancy_image(self) -> np.ndarray:
        """(H, W) uint8 pixels of ``occupancy.pgm`` (top row = largest y)."""
        return reach.read_pgm(self.path("occupancy_image"))

    # -- scores.npz (scores/1) and surfaces.parquet
    def load_scores(self) -> ScoreGrid:
        return kept("scores", (self.path("scores"),), lambda: scores.load_score_grid(self.path("scores")))

    def save_scores(self, grid: ScoreGrid, config_hash: str = "") -> None:
        scores.save_score_grid(self.path("scores"), grid, config_hash)

    def scores_config_hash(self) -> str | None:
        return scores.score_config_hash(self.path("scores"))

    def load_surfaces(self) -> pd.DataFrame:
        path = self.path("surfaces")
        return kept("surfaces", (path,), lambda: scores.load_surfaces(path), lambda t: t.copy())

    def save_surfaces(self, table: pd.DataFrame) -> None:
        scores.save_surfaces(self.path("surfaces"), table)

    # -- ground_truth.json + ground_truth_masks.npz (ground_truth/1)
    def has_ground_truth(self) -> bool:
        return self.has("ground_truth", "ground_truth_masks")

    def load_ground_truth(self) -> GroundTruth:
        paths = (self.path("ground_truth"), self.path("ground_truth_masks"))
        return kept("ground_truth", paths, lambda: ground_truth.load_ground_truth(self.dir))

    def load_ground_truth_document(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        paths = (self.path("ground_truth"), self.path("ground_truth_masks"))
        return kept(
            "ground_truth_document",
            paths,
            lambda: ground_truth.read_ground_truth_document(self.dir),
            lambda doc: (copy.deepcopy(doc[0]), dict(doc[1])),
        )

    def save_ground_truth(self, doc: dict[str, Any], masks: dict[str, np.ndarray]) -> None:
        ground_truth.save_ground_truth(self.dir, doc, masks)


def run_file(run_dir: str | Path, name: str) -> Path:
    """A run-level file (``manifest``, ``config``, ``lock``) of ``RUN/``."""
    return Path(run_dir) / RUN_FILES[name]


def scene_folders(
    run_dir: str | Path, having: str = "scores", method: str = DEFAULT_METHOD
) -> list[SceneFolder]:
    """Every ``RUN/<dataset>/<scene>/`` holding ``method``'s artifact ``having``, sorted by dataset and scene."""
    rel = Path(method_file(having, method))
    found = sorted(Path(run_dir).glob(f"*/*/{rel.as_posix()}"))
    return [SceneFolder.at(p.parents[len(rel.parts) - 1], method) for p in found]
