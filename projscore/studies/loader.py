"""Read a run folder's artifacts into the in-memory inputs of the studies.

The studies and the report never recompute scores: everything they need is in
the run folder (see ``docs/artifacts.md``).  :func:`load_run` finds every
scene that has a ``scores.npz`` under ``RUN/<dataset>/<scene_id>/`` and reads
its scores, surfaces, reachability, summary, timing and (synthetic scenes)
ground truth.  A scene whose artifacts are missing or broken is recorded in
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
from ..io import check_schema, read_json, read_npz
from ..types import Grid2D, ReachMap, ScoreGrid

SURFACE_CORNER_COLUMNS: tuple[str, ...] = tuple(f"c{i}{a}" for i in range(4) for a in "xyz")
"""Rectangle corner columns of ``surfaces.parquet``: bottom-left, bottom-right, top-right, top-left."""
SURFACE_COLUMNS: tuple[str, ...] = (
    "ix",
    "iy",
    "k",
    "wall_id",
    *SURFACE_CORNER_COLUMNS,
    "area_m2",
    "diagonal_m",
    "distance_m",
    "score",
)
"""The ``surfaces.parquet`` columns the studies read."""


@dataclass(frozen=True)
class GroundTruthWall:
    """One ground-truth wall and its free-projection mask (the ``ground_truth/1`` structure)."""

    wall_id: int
    p0: np.ndarray
    """(2,) float64 wall start on the floor plane, metres; u runs p0 -> p1."""
    p1: np.ndarray
    """(2,) float64 wall end, metres."""
    normal: np.ndarray
    """(2,) float64 unit normal pointing into the room."""
    z_min_m: float
    z_max_m: float
    resolution_m: float
    """Mask cell edge, metres."""
    mask: np.ndarray
    """(n_v, n_u) bool: cell [iv, iu] covers u in [iu, iu+1)*res, z in z_min + [iv, iv+1)*res; True = free."""

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))

    @property
    def direction(self) -> np.ndarray:
        """(2,) unit vector p0 -> p1."""
        d = self.p1 - self.p0
        return d / max(float(np.linalg.norm(d)), 1e-12)


@dataclass(frozen=True)
class GroundTruth:
    """Ground truth of one scene: the free projection regions of every real wall."""

    scene_id: str
    walls: tuple[GroundTruthWall, ...]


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
    """Rows of surfaces.parquet (columns :data:`SURFACE_COLUMNS`), sorted by (iy, ix, k)."""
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

    @property
    def datasets(self) -> list[str]:
        return sorted({s.dataset for s in self.scenes})

    def scenes_of(self, dataset: str) -> list[SceneData]:
        return [s for s in self.scenes if s.dataset == dataset]


# ------------------------------------------------------------------ readers


def read_scores(path: Path) -> ScoreGrid:
    """``scores.npz`` (schema scores/1) -> :class:`ScoreGrid`."""
    data = read_npz(path, required=("origin_xy", "step_m", "yaw_rad", "score"))
    if "schema" in data:
        check_schema(path, data["schema"], "scores", 1)
    score = data["score"].astype(np.float32)
    if score.ndim != 3:
        raise InputError(f"{path}: score must be (H, W, K), got shape {score.shape}")
    yaw = data["yaw_rad"].astype(np.float64).reshape(-1)
    if yaw.shape[0] != score.shape[2]:
        raise InputError(f"{path}: yaw_rad has {yaw.shape[0]} angles but score has {score.shape[2]}")
    wall_id = data.get("wall_id")
    if wall_id is None:
        wall_id = np.where(score > 0, 0, -1).astype(np.int16)
    if wall_id.shape != score.shape:
        raise InputError(f"{path}: wall_id shape {wall_id.shape} differs from score shape {score.shape}")
    return ScoreGrid(
        origin_xy=data["origin_xy"].astype(np.float64).reshape(2),
        step_m=float(data["step_m"]),
        yaw_rad=yaw,
        score=score,
        wall_id=wall_id.astype(np.int16),
    )


def read_reach(path: Path) -> ReachMap:
    """``reach.npz`` (schema reach/1) -> :class:`ReachMap`."""
    data = read_npz(path, required=("origin_xy", "resolution_m", "traversable", "cost_m"))
    if "schema" in data:
        check_schema(path, data["schema"], "reach", 1)
    trav = data["traversable"].astype(bool)
    cost = data["cost_m"].astype(np.float32)
    if trav.ndim != 2 or cost.shape != trav.shape:
        raise InputError(f"{path}: traversable {trav.shape} and cost_m {cost.shape} must be equal (H, W)")
    occ = data.get("occupancy")
    if occ is None or occ.shape != trav.shape:
        occ = np.where(trav, 0, 100).astype(np.int8)
    grid = Grid2D(
        origin_xy=data["origin_xy"].astype(np.float64).reshape(2),
        resolution=float(data["resolution_m"]),
        shape=(int(trav.shape[0]), int(trav.shape[1])),
    )
    start = data.get("start_xy", np.full(2, np.nan))
    return ReachMap(
        grid=grid,
        occupancy=occ.astype(np.int8),
        traversable=trav,
        cost_m=cost,
        start_xy=np.asarray(start, dtype=np.float64).reshape(2),
        floor_z=float(data.get("floor_z_m", np.nan)),
        robot_radius_m=float(data.get("robot_radius_m", np.nan)),
    )


def read_surfaces(path: Path) -> pd.DataFrame:
    """``surfaces.parquet`` -> DataFrame with :data:`SURFACE_COLUMNS`, sorted by (iy, ix, k)."""
    try:
        df = pd.read_parquet(path)
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except Exception as err:  # pyarrow raises several types for a corrupt file
        raise InputError(f"{path}: not a readable parquet file ({type(err).__name__})") from None
    missing = [c for c in SURFACE_COLUMNS if c not in df.columns]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    df = df[list(SURFACE_COLUMNS)].copy()
    for c in ("ix", "iy", "k"):
        df[c] = df[c].astype(np.int64)
    df["wall_id"] = df["wall_id"].astype(np.int64)
    return df.sort_values(["iy", "ix", "k"], kind="stable").reset_index(drop=True)


def read_ground_truth(json_path: Path, masks_path: Path) -> GroundTruth:
    """``ground_truth.json`` + ``ground_truth_masks.npz`` -> :class:`GroundTruth`."""
    meta = read_json(json_path)
    if not isinstance(meta, dict) or "walls" not in meta:
        raise InputError(f"{json_path}: expected an object with a 'walls' list")
    if "schema" in meta:
        check_schema(json_path, meta["schema"], "ground_truth", 1)
    masks = read_npz(masks_path)
    res = float(meta.get("resolution_m", 0.01))
    walls = []
    for i, w in enumerate(meta["walls"]):
        try:
            key = str(w["mask_key"])
            wall = GroundTruthWall(
                wall_id=int(w.get("id", i)),
                p0=np.asarray(w["p0"], dtype=np.float64).reshape(2),
                p1=np.asarray(w["p1"], dtype=np.float64).reshape(2),
                normal=np.asarray(w["normal"], dtype=np.float64).reshape(2),
                z_min_m=float(w["z_min_m"]),
                z_max_m=float(w["z_max_m"]),
                resolution_m=res,
                mask=masks[key].astype(bool),
            )
        except KeyError as err:
            raise InputError(
                f"{json_path}: wall {i} lacks {err} (or its mask in {masks_path.name})"
            ) from None
        if wall.mask.ndim != 2:
            raise InputError(f"{masks_path}: mask {key} must be 2-D (n_v, n_u)")
        walls.append(wall)
    return GroundTruth(scene_id=str(meta.get("scene_id", "")), walls=tuple(walls))


def load_scene(scene_dir: Path, dataset: str) -> SceneData:
    """Read one scene folder ``RUN/<dataset>/<scene_id>``."""
    scene_dir = Path(scene_dir)
    summary = read_json(scene_dir / "summary.json") if (scene_dir / "summary.json").exists() else {}
    timing = read_json(scene_dir / "timing.json") if (scene_dir / "timing.json").exists() else {}
    scores = read_scores(scene_dir / "scores.npz")
    reach = read_reach(scene_dir / "reach.npz")
    surfaces = read_surfaces(scene_dir / "surfaces.parquet")
    gt = None
    gt_json, gt_masks = scene_dir / "ground_truth.json", scene_dir / "ground_truth_masks.npz"
    if gt_json.exists() and gt_masks.exists():
        gt = read_ground_truth(gt_json, gt_masks)
    lines = np.zeros((0, 2, 2))
    if (scene_dir / "walls.json").exists():
        doc = read_json(scene_dir / "walls.json")
        try:
            lines = np.array([[w["p0"], w["p1"]] for w in doc.get("walls", [])], dtype=np.float64).reshape(
                -1, 2, 2
            )
        except (KeyError, TypeError, ValueError, AttributeError):
            raise InputError(f"{scene_dir / 'walls.json'}: walls need p0 and p1 (2 floats each)") from None
    return SceneData(
        dataset=dataset,
        scene_id=scene_dir.name,
        profile=str(summary.get("profile", dataset)),
        scores=scores,
        reach=reach,
        surfaces=surfaces,
        summary=summary if isinstance(summary, dict) else {},
        timing=timing if isinstance(timing, dict) else {},
        ground_truth=gt,
        wall_lines=lines,
    )


def find_scene_dirs(run_dir: Path) -> list[tuple[str, Path]]:
    """``(dataset, scene_dir)`` of every folder ``RUN/<dataset>/<scene>/`` holding scores.npz, sorted."""
    out = []
    for scores in sorted(Path(run_dir).glob("*/*/scores.npz")):
        scene_dir = scores.parent
        out.append((scene_dir.parent.name, scene_dir))
    return out


def load_run(run_dir: str | Path, datasets: Sequence[str] | None = None) -> RunData:
    """Load every scored scene of a run (optionally only ``datasets``)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise InputError(f"{run_dir}: run folder not found")
    cfg_path = run_dir / "config.yaml"
    config = load_config(cfg_path) if cfg_path.exists() else Config()
    scenes: list[SceneData] = []
    skipped: dict[str, str] = {}
    for dataset, scene_dir in find_scene_dirs(run_dir):
        if datasets is not None and dataset not in datasets:
            continue
        try:
            scenes.append(load_scene(scene_dir, dataset))
        except ProjscoreError as err:
            skipped[f"{dataset}/{scene_dir.name}"] = str(err)
    if not scenes:
        raise InputError(f"{run_dir}: no scene with scores.npz under <dataset>/<scene>/ could be loaded")
    return RunData(run_dir=run_dir, config=config, scenes=tuple(scenes), skipped=skipped)
