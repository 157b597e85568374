"""One scene of a run, ``RUN/<dataset>/<scene_id>``, and the artifacts a query or a warp reads."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..io.reach import load_reach
from ..io.scene_folder import DEFAULT_METHOD, SceneFolder
from ..io.scores import load_score_grid, load_surface_row
from ..io.walls import load_walls
from ..types import ReachMap, ScoreGrid, WallSet


def split_scene_key(key: str) -> tuple[str, str]:
    """``"DATASET/SCENE"`` -> ``("DATASET", "SCENE")``; ValueError when there is no ``/`` inside.

    The scene id may itself hold a ``/`` (``hypersim/ai_001_001/cam_00``): only
    the first one separates the dataset.
    """
    dataset, sep, scene_id = key.strip("/").partition("/")
    if not sep or not dataset or not scene_id:
        raise ValueError(f"expected DATASET/SCENE, got {key!r}")
    return dataset, scene_id


def scene_folder(run_dir: str | Path, key: str, method: str = DEFAULT_METHOD) -> SceneFolder:
    """The folder of scene ``key`` (``DATASET/SCENE``) in a run, as scoring ``method`` sees it; InputError if
    it is not there."""
    try:
        dataset, scene_id = split_scene_key(key)
    except ValueError as err:
        raise InputError(f"{run_dir}: {err}") from None
    folder = SceneFolder(Path(run_dir), dataset, scene_id, method)
    if not folder.dir.is_dir():
        raise InputError(f"{folder.dir}: scene folder not found in the run")
    return folder


def load_walls_reach(folder: SceneFolder) -> tuple[WallSet, ReachMap]:
    """The scene's walls (the method's walls.json + walls.npz) and reachability (reach.npz)."""
    return load_walls(folder.method_dir), load_reach(folder.path("reach"))


def load_scores(
    folder: SceneFolder,
) -> tuple[ScoreGrid, Callable[[int, int, int], dict[str, Any] | None] | None]:
    """The scene's score grid and a reader of its surfaces rows by (ix, iy, k) (None without surfaces.parquet).

    The reader opens surfaces.parquet only when the lookup asks for the row of the pose it picked.
    """
    path = folder.path("scores")
    if not path.is_file():
        scoring = "" if folder.method == DEFAULT_METHOD else f" --scoring {folder.method}"
        raise InputError(f"{path}: not found (run `projscore score{scoring}` first, or use --search pso)")
    if not folder.has("surfaces"):
        return load_score_grid(path), None
    surfaces = folder.path("surfaces")
    return load_score_grid(path), lambda ix, iy, k: load_surface_row(surfaces, ix, iy, k)


def load_reach_if_present(folder: SceneFolder) -> ReachMap | None:
    """reach.npz of the scene, or None when the scene has none."""
    return load_reach(folder.path("reach")) if folder.has("reach") else None
