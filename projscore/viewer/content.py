"""What the 3D views show of one scene, read from the run through :class:`SceneFolder`.

:func:`load_scene_content` reads the map, walls, reach map, scores and
surfaces (and the ground truth where the scene has it) and derives the
arrays every view draws: cell centres and colours, the floor layers as
images and the TP/FP judgement of the found surfaces.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..config import Config
from ..errors import InputError
from ..io.ground_truth import GroundTruth
from ..io.scene_folder import DEFAULT_METHOD, SceneFolder
from ..types import NYU40_CEILING, NYU40_FLOOR, ReachMap, ScoreGrid, VoxelMap, WallSet
from . import colors

REQUIRED = ("map", "walls", "walls_cells", "reach", "scores", "surfaces")
"""Artifacts a scene needs before it can be viewed or exported."""


@dataclass(frozen=True)
class FloorImage:
    """An RGBA image lying on the floor: pixel ``[0, 0]`` is the corner at (x_min, y_max)."""

    rgba: np.ndarray
    """(H, W, 4) uint8, row 0 = largest y."""
    x_min_m: float
    y_min_m: float
    width_m: float
    height_m: float

    @property
    def center_xy(self) -> tuple[float, float]:
        return (self.x_min_m + 0.5 * self.width_m, self.y_min_m + 0.5 * self.height_m)


@dataclass(frozen=True)
class SceneContent:
    """Everything the viewer and the GLB export draw of one scene (metres, map frame)."""

    folder: SceneFolder
    config: Config
    voxel_map: VoxelMap
    walls: WallSet
    reach: ReachMap
    scores: ScoreGrid
    surfaces: pd.DataFrame
    floor_z: float
    """Floor height used for every floor layer and pose, metres."""
    ground_truth: GroundTruth | None
    ground_truth_doc: dict[str, Any] | None
    surface_judgement: pd.DataFrame | None
    """Merged surfaces with a ``label`` column (TP/FP) where the scene has ground truth, else None."""
    wall_merges: list[dict] | None = None
    """Per wall, its pieces and gaps (``wall_merges.json``) for a method that merges pieces, else None."""

    @property
    def key(self) -> str:
        return self.folder.key

    def cell_centers(self, ijk: np.ndarray | None = None) -> np.ndarray:
        """(M, 3) float64 centres of map cells (all, or of ``ijk``), metres."""
        return self.voxel_map.centers(ijk)

    def ceiling_mask(self) -> np.ndarray:
        """(M,) bool: map cells labelled ceiling."""
        return self.voxel_map.semantic == NYU40_CEILING

    def floor_mask(self) -> np.ndarray:
        """(M,) bool: map cells labelled floor (the floor layers take their place in the views)."""
        return self.voxel_map.semantic == NYU40_FLOOR

    def cell_rgb(self, source: str = "semantic") -> np.ndarray:
        """(M, 3) uint8 cell colours: ``semantic`` (NYU40 palette) or ``rgb`` (the scan's mean colour)."""
        if source == "rgb":
            if self.voxel_map.rgb_mean is None:
                raise InputError(f"{self.folder.path('map')}: the map has no colours (rgb_mean)")
            return np.clip(np.rint(self.voxel_map.rgb_mean), 0, 255).astype(np.uint8)
        if source != "semantic":
            raise ValueError(f"colour source must be semantic or rgb, got {source!r}")
        return colors.semantic_rgb(self.voxel_map.semantic)

    def floor_layer(self) -> FloorImage:
        """Occupancy and reachable area of the reach map as a floor image."""
        grid = self.reach.grid
        rgba = colors.floor_rgba(self.reach.occupancy, self.reach.reachable())[::-1]
        h, w = grid.shape
        res = float(grid.resolution)
        return FloorImage(
            np.ascontiguousarray(rgba), float(grid.origin_xy[0]), float(grid.origin_xy[1]), w * res, h * res
        )

    def score_plane(self, yaw_index: int | None = None) -> np.ndarray:
        """(H, W) float32 scores, best over the yaws (``None``) or at yaw ``yaw_index``."""
        score = self.scores.score
        if yaw_index is None:
            return score.max(axis=2) if score.shape[2] else np.zeros(score.shape[:2], np.float32)
        if not 0 <= yaw_index < score.shape[2]:
            raise ValueError(f"yaw index {yaw_index} out of range 0..{score.shape[2] - 1}")
        return score[:, :, yaw_index]

    def heat_layer(self, yaw_index: int | None = None) -> FloorImage:
        """The score heat map as a floor image: one pixel per grid point, centred on it."""
        grid, step = self.scores, float(self.scores.step_m)
        vmax = float(grid.score.max()) if grid.score.size else 0.0
        rgba = colors.heat_rgba(self.score_plane(yaw_index), vmax)[::-1]
        h, w = rgba.shape[:2]
        x0 = float(grid.origin_xy[0]) - 0.5 * step
        y0 = float(grid.origin_xy[1]) - 0.5 * step
        return FloorImage(np.ascontiguousarray(rgba), x0, y0, w * step, h * step)

    def floor_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(2,) lower and (2,) upper corner of the reach grid on the floor, metres."""
        grid = self.reach.grid
        lo = np.asarray(grid.origin_xy, dtype=np.float64)
        return lo, lo + np.array(grid.shape[::-1], dtype=np.float64) * float(grid.resolution)


def _judge_surfaces(surfaces: pd.DataFrame, gt: GroundTruth, cfg: Config, scene_id: str) -> pd.DataFrame:
    from ..studies.surfaces_pr import evaluate_surfaces

    return evaluate_surfaces(surfaces, gt, cfg.study, scene_id=scene_id).surfaces


def load_scene_content(folder: SceneFolder, cfg: Config) -> SceneContent:
    """Read a scene's artifacts; a missing one is a one-line :class:`InputError` naming its file."""
    if not folder.dir.is_dir():
        raise InputError(f"{folder.dir}: scene folder not found in the run")
    for name in REQUIRED:
        if not folder.has(name):
            raise InputError(f"{folder.path(name)}: not found (run `projscore score` on the run first)")
    vmap, wall_set, reach = folder.load_map(), folder.load_walls(), folder.load_reach()
    scores, surfaces = folder.load_scores(), folder.load_surfaces()
    floor_z = float(wall_set.floor_z) if math.isfinite(float(wall_set.floor_z)) else float(reach.floor_z)
    gt = doc = judged = None
    if folder.has_ground_truth():
        gt = folder.load_ground_truth()
        doc, _ = folder.load_ground_truth_document()
        judged = _judge_surfaces(surfaces, gt, cfg, folder.scene_id)
    merges = folder.load_wall_merges()
    return SceneContent(
        folder, cfg, vmap, wall_set, reach, scores, surfaces, floor_z, gt, doc, judged, merges
    )


@dataclass(frozen=True)
class MergeDrawing:
    """How a method's walls were put together, as floor-plane segments lifted to ``z`` (metres)."""

    pieces: np.ndarray
    """(n, 2, 3) float64 the walls' pieces."""
    bridged: np.ndarray
    """(m, 2, 3) float64 the gaps joined into a wall."""
    kept: np.ndarray
    """(k, 2, 3) float64 the gaps that separate two walls."""
    gap_labels: tuple[tuple[str, tuple[float, float, float]], ...]
    """Per gap (bridged ones first, then kept), its text (``wall 3: 0.80 m, unscanned``) and middle."""
    summary: str
    """One markdown line per wall with a gap: its pieces and each gap, bridged or kept and why."""


def merge_drawing(merges: list[dict], z_m: float) -> MergeDrawing:
    """The segments and texts of ``wall_merges.json`` (:func:`projscore.wall_model.merge_record`) at height
    ``z_m``."""

    def seg(a, b) -> list[list[float]]:
        return [[float(a[0]), float(a[1]), z_m], [float(b[0]), float(b[1]), z_m]]

    pieces, gaps = [], {True: [], False: []}
    lines = []
    for wall in merges:
        pieces += [seg(p[:2], p[2:]) for p in wall["pieces"]]
        texts = []
        for g in wall["gaps"]:
            width = math.dist(g["a"], g["b"])
            word = "bridged" if g["bridged"] else "kept"
            text = f"wall {wall['id']}: {width:.2f} m, {g['reason']}"
            gaps[bool(g["bridged"])].append((seg(g["a"], g["b"]), text))
            texts.append(f"{width:.2f} m {word} ({g['reason']})")
        if texts:
            lines.append(f"- wall {wall['id']}: {len(wall['pieces'])} pieces; gaps " + ", ".join(texts))

    def arr(rows: list) -> np.ndarray:
        return np.asarray(rows, dtype=np.float64).reshape(-1, 2, 3)

    labels = tuple(
        (text, tuple(float(v) for v in np.mean(s, axis=0))) for s, text in gaps[True] + gaps[False]
    )
    return MergeDrawing(
        pieces=arr(pieces),
        bridged=arr([s for s, _ in gaps[True]]),
        kept=arr([s for s, _ in gaps[False]]),
        gap_labels=labels,
        summary="\n".join(lines) if lines else "no gaps: every wall is one piece",
    )


def scene_folder_of(run_dir: str | Path, scene: str, method: str = DEFAULT_METHOD) -> SceneFolder:
    """The :class:`SceneFolder` of ``DATASET/SCENE`` (the scene id may itself hold ``/``) in a run, as scoring
    ``method`` sees it."""
    dataset, _, scene_id = scene.strip("/").partition("/")
    if not dataset or not scene_id:
        raise InputError(f"--scene: expected DATASET/SCENE, got {scene!r}")
    if not Path(run_dir).is_dir():
        raise InputError(f"{run_dir}: run folder not found")
    return SceneFolder(Path(run_dir), dataset, scene_id, method)
