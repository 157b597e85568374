"""Beyond the paper, as tables: the best surfaces under each surface setting and how the choice moves.

The settings are the methods of :mod:`projscore.methods.surface` next to ``paper``:
``appearance`` (how the surface looks), ``surface-classes`` (doors and furniture
fronts too) and ``eye-height`` (a seated viewer).  Everything here reads a
run's artifacts (each method's ``walls``/``surfaces`` in its scene sub-folder);
the success-vs-radius curves reuse :mod:`projscore.studies.search_radius` per
method.  Precision and recall per method are the method comparison's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..appearance import Appearance, scene_appearance
from ..config import Config
from ..io.scene_folder import SceneFolder, scene_folders
from ..score import wall_colour_grid, wall_grid
from ..types import WallSet
from .search_radius import dataset_selections, radius_scene, success_table
from .ties import above, first_best

SETTINGS: tuple[str, ...] = ("paper", "appearance", "surface-classes", "eye-height")
"""The methods this study compares (``paper`` first: the reference of every change)."""
MOVED_M = 0.25
"""A best surface counts as changed when its wall differs or its image centre moved more than this, metres."""
CORNERS = [f"c{i}{a}" for i in range(4) for a in "xyz"]
BEST_COLUMNS = [
    "dataset", "scene_id", "method", "score", "wall_id", "surface_class", "x", "y", "yaw_rad", *CORNERS,
    "diagonal_m", "centre_x", "centre_y", "centre_height_m",
]  # fmt: skip


def _folders(run_dir: str | Path, method: str) -> list[SceneFolder]:
    return [SceneFolder(f.run_dir, f.dataset, f.scene_id, method) for f in scene_folders(run_dir)]


def best_surfaces(run_dir: str | Path, methods: Sequence[str] = SETTINGS) -> pd.DataFrame:
    """The best pose of every scene under every method that was scored (:data:`BEST_COLUMNS`).

    A scene where a method scores nothing has a row with score 0 and NaN geometry; a method not scored
    for a scene has no row.
    """
    rows = []
    for method in methods:
        for folder in _folders(run_dir, method):
            if not folder.has("surfaces", "walls", "walls_cells"):
                continue
            table = folder.load_surfaces()
            walls = folder.load_walls()
            row = {"dataset": folder.dataset, "scene_id": folder.scene_id, "method": method}
            if table.empty:
                rows.append({**row, "score": 0.0, "wall_id": -1, "surface_class": ""})
                continue
            best = table.iloc[first_best(table["score"].to_numpy())]
            corners = best[CORNERS].to_numpy(np.float64).reshape(4, 3)
            centre = corners.mean(axis=0)
            wall_id = int(best["wall_id"])
            rows.append(
                {
                    **row, **{c: float(best[c]) for c in ("score", "x", "y", "yaw_rad", "diagonal_m", *CORNERS)},
                    "wall_id": wall_id, "surface_class": walls.walls[wall_id].surface_class,
                    "centre_x": centre[0], "centre_y": centre[1], "centre_height_m": centre[2] - walls.floor_z,
                }
            )  # fmt: skip
    return pd.DataFrame(rows, columns=BEST_COLUMNS)


def choice_changes(best: pd.DataFrame, base: str = "paper") -> pd.DataFrame:
    """Per dataset and method: scenes, scenes with a surface, best surfaces that changed against ``base``
    (another wall or the image centre moved more than :data:`MOVED_M`), best surfaces that are not
    walls, and the mean best score and image-centre height."""
    cols = ["dataset", "method", "scenes", "scored", "changed", "not_wall", "mean_score_m2", "mean_height_m"]
    if best.empty:
        return pd.DataFrame(columns=cols)
    ref = best[best["method"] == base].set_index(["dataset", "scene_id"])
    out = []
    for (dataset, method), group in best.groupby(["dataset", "method"], sort=True):
        g = group.set_index(["dataset", "scene_id"])
        r = ref.reindex(g.index)
        moved = np.hypot(g["centre_x"] - r["centre_x"], g["centre_y"] - r["centre_y"])
        moved = np.hypot(moved, g["centre_height_m"] - r["centre_height_m"])
        scored = g["score"] > 0
        changed = (g["wall_id"] != r["wall_id"]) | (scored != (r["score"] > 0)) | (moved > MOVED_M)
        out.append(
            {
                "dataset": dataset, "method": method, "scenes": len(g), "scored": int(scored.sum()),
                "changed": int(changed.sum()),
                "not_wall": int((scored & (g["surface_class"] != "wall")).sum()),
                "mean_score_m2": float(g["score"].mean()),
                "mean_height_m": float(g.loc[scored, "centre_height_m"].mean()) if scored.any() else np.nan,
            }
        )  # fmt: skip
    order = {m: i for i, m in enumerate(SETTINGS)}
    frame = pd.DataFrame(out, columns=cols)
    frame["_o"] = frame["method"].map(lambda m: order.get(m, len(order)))
    return frame.sort_values(["dataset", "_o", "method"]).drop(columns="_o").reset_index(drop=True)


def settings_success(
    run_dir: str | Path, config: Config, methods: Sequence[str] = SETTINGS, metric: str = "euclidean"
) -> pd.DataFrame:
    """Success vs search radius (:func:`~projscore.studies.search_radius.success_table`) per method:
    columns ``method`` + the success table's, the same starts for every method (same seed and datasets)."""
    frames = []
    for method in methods:
        by_dataset: dict[str, list] = {}
        for folder in _folders(run_dir, method):
            if not folder.has("scores", "surfaces"):
                continue
            reach = SceneFolder(folder.run_dir, folder.dataset, folder.scene_id).load_reach()
            scene = radius_scene(folder.scene_id, folder.load_scores(), folder.load_surfaces(), reach)
            by_dataset.setdefault(folder.dataset, []).append(scene)
        for dataset, scenes in sorted(by_dataset.items()):
            sel = dataset_selections(dataset, scenes, config.study, config.seed, metrics=(metric,))
            table = success_table(sel)
            table.insert(0, "method", method)
            frames.append(table)
    if not frames:
        return pd.DataFrame(columns=["method", "dataset", "metric", "radius_m", "success_pct", "n"])
    return pd.concat(frames, ignore_index=True)


@dataclass(frozen=True)
class SceneSettings:
    """One scene under each setting, for the figure: each method's walls and best surface."""

    dataset: str
    scene_id: str
    walls: dict[str, WallSet]
    """Method -> its walls."""
    best: pd.DataFrame
    """Rows of :func:`best_surfaces` for this scene."""


def scene_settings(
    run_dir: str | Path,
    dataset: str,
    scene_id: str,
    methods: Sequence[str] = SETTINGS,
    best: pd.DataFrame | None = None,
) -> SceneSettings:
    """The walls and best surfaces of one scene under every scored method (``best``: the run's
    :func:`best_surfaces` of ``methods``, when made already)."""
    best = best_surfaces(run_dir, methods) if best is None else best
    best = best[(best["dataset"] == dataset) & (best["scene_id"] == scene_id)].reset_index(drop=True)
    walls = {}
    for method in best["method"]:
        walls[method] = SceneFolder(Path(run_dir), dataset, scene_id, method).load_walls()
    return SceneSettings(dataset, scene_id, walls, best)


def scene_appearance_maps(folder: SceneFolder, config: Config) -> list[Appearance]:
    """Per wall of ``folder``'s walls (with colours: the ``appearance`` method's), its appearance grids
    under ``config.score``, in the scorer's (row up, column along p0 -> p1) layout."""
    walls = folder.load_walls()
    origin = np.asarray(walls.origin, dtype=np.float64)
    grids = [wall_grid(w, origin, walls.voxel_size) for w in walls.walls]
    colours = [wall_colour_grid(w, g, origin, walls.voxel_size) for w, g in zip(walls.walls, grids)]
    sc = config.score
    return scene_appearance(colours, sc.luminance_floor, sc.texture_ceiling, sc.colour_weight)


# ------------------------------------------------------------------ judged against painted ground truth

APPEARANCE_COLUMNS = [
    "dataset", "method", "scenes", "candidates", "matched", "on_unsuitable", "unsuitable_pct",
    "best_on_unsuitable",
]  # fmt: skip


def _painted_faces(
    doc: dict, masks: dict
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]]:
    """(p0, unit direction, unit normal, z_min, suitable mask) of every ground-truth wall with a finish."""
    out = []
    for w in doc.get("walls", []):
        app = w.get("appearance")
        if not app:
            continue
        out.append(_face(w, masks[app["mask_key"]]))
    return out


def _face(rec: dict, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
    """(p0, unit direction, unit normal, z_min, mask) of a ground-truth wall or surface record."""
    p0, p1 = np.asarray(rec["p0"], np.float64), np.asarray(rec["p1"], np.float64)
    d = (p1 - p0) / max(float(np.linalg.norm(p1 - p0)), 1e-12)
    return p0, d, np.array([-d[1], d[0]]), float(rec["z_min_m"]), mask.astype(bool)


def unsuitable_fraction(
    corners: np.ndarray, faces: list, resolution_m: float, plane_tol_m: float = 0.15
) -> float:
    """Share of a rectangle ``corners (4, 3)`` on the False cells of a face's mask (an unsuitable finish; for
    a free mask, blocked) of the nearest face ``(p0, direction, normal, z_min, mask)`` whose plane holds
    every corner within ``plane_tol_m``; NaN when there is none."""
    best, best_off = np.nan, np.inf
    for p0, d, n, z0, mask in faces:
        off = np.abs((corners[:, :2] - p0) @ n)
        if off.max() > plane_tol_m or off.max() >= best_off:
            continue
        u = (corners[:, :2] - p0) @ d
        n_v, n_u = mask.shape
        # Cells the rectangle touches; an edge on a cell boundary (within 1e-9 cells) touches no more.
        iu0, iu1 = int(np.floor(u.min() / resolution_m + 1e-9)), int(np.ceil(u.max() / resolution_m - 1e-9))
        iv0 = int(np.floor((corners[:, 2].min() - z0) / resolution_m + 1e-9))
        iv1 = int(np.ceil((corners[:, 2].max() - z0) / resolution_m - 1e-9))
        iu0, iu1, iv0, iv1 = max(iu0, 0), min(iu1, n_u), max(iv0, 0), min(iv1, n_v)
        if iu1 <= iu0 or iv1 <= iv0:
            continue
        best, best_off = 1.0 - float(mask[iv0:iv1, iu0:iu1].mean()), off.max()
    return best


def unsuitable_fractions(
    corners: np.ndarray, faces: list, resolution_m: float, plane_tol_m: float = 0.15
) -> np.ndarray:
    """(n,) :func:`unsuitable_fraction` of each of ``corners (n, 4, 3)`` (the same arithmetic, at once)."""
    n = len(corners)
    best = np.full(n, np.nan)
    best_off = np.full(n, np.inf)
    for p0, d, nrm, z0, mask in faces:
        rel = corners[:, :, :2] - p0
        off = np.abs(np.matmul(rel, nrm)).max(axis=1)
        u = np.matmul(rel, d)
        n_v, n_u = mask.shape
        z = corners[:, :, 2] - z0
        iu0 = np.maximum(np.floor(u.min(axis=1) / resolution_m + 1e-9).astype(np.int64), 0)
        iu1 = np.minimum(np.ceil(u.max(axis=1) / resolution_m - 1e-9).astype(np.int64), n_u)
        iv0 = np.maximum(np.floor(z.min(axis=1) / resolution_m + 1e-9).astype(np.int64), 0)
        iv1 = np.minimum(np.ceil(z.max(axis=1) / resolution_m - 1e-9).astype(np.int64), n_v)
        take = ~(off > plane_tol_m) & ~(off >= best_off) & (iu1 > iu0) & (iv1 > iv0)
        if not take.any():
            continue
        sat = np.zeros((n_v + 1, n_u + 1), dtype=np.int64)
        sat[1:, 1:] = mask.astype(np.int64).cumsum(0).cumsum(1)
        a, b, c, e = iv0[take], iv1[take], iu0[take], iu1[take]
        count = sat[b, e] - sat[a, e] - sat[b, c] + sat[a, c]
        best[take] = 1.0 - count / ((b - a) * (e - c))
        best_off[take] = off[take]
    return best


def _truth_scenes(run_dir: str | Path, method: str, *artifacts: str, documents: dict | None = None):
    """(folder, ground-truth document, masks) of each of ``method``'s scenes with ground truth and ``artifacts``;
    ``documents`` (scene key -> document and masks) keeps each scene's for the other methods, which only
    read them."""
    documents = {} if documents is None else documents
    for folder in _folders(run_dir, method):
        base = SceneFolder(folder.run_dir, folder.dataset, folder.scene_id)
        if base.has_ground_truth() and folder.has(*artifacts):
            if folder.key not in documents:
                documents[folder.key] = base.load_ground_truth_document()
            doc, masks = documents[folder.key]
            yield folder, doc, masks


def appearance_truth(run_dir: str | Path, config: Config, methods: Sequence[str] = SETTINGS) -> pd.DataFrame:
    """Per dataset and method, on scenes whose ground truth has wall finishes (``synth.paint_walls``):
    candidate surfaces (poses above the median non-zero score, as for precision/recall), those on a painted
    face, those with more than ``study.pr_obstructed_fraction`` of their area on an unsuitable finish
    (a false positive when appearance is judged), and scenes whose best surface is such a one."""
    limit = float(config.study.pr_obstructed_fraction)
    rows = []
    documents: dict = {}
    for method in methods:
        per: dict[str, dict[str, int]] = {}
        for folder, doc, masks in _truth_scenes(run_dir, method, "surfaces", documents=documents):
            faces = _painted_faces(doc, masks)
            if not faces:
                continue
            res = float(doc["resolution_m"])
            table = folder.load_surfaces()
            acc = per.setdefault(folder.dataset, dict.fromkeys(APPEARANCE_COLUMNS[2:], 0))
            acc["scenes"] += 1
            if table.empty:
                continue
            score = table["score"].to_numpy()
            cand = table[above(score, np.median(score[score > 0]))] if (score > 0).sum() > 1 else table
            corners = cand[CORNERS].to_numpy(np.float64).reshape(-1, 4, 3)
            frac = unsuitable_fractions(corners, faces, res)
            acc["candidates"] += len(cand)
            acc["matched"] += int(np.isfinite(frac).sum())
            acc["on_unsuitable"] += int((frac > limit).sum())
            best = table.iloc[first_best(score)][CORNERS].to_numpy(np.float64).reshape(4, 3)
            acc["best_on_unsuitable"] += int(unsuitable_fraction(best, faces, res) > limit)
        for dataset, acc in sorted(per.items()):
            pct = 100.0 * acc["on_unsuitable"] / acc["matched"] if acc["matched"] else np.nan
            rows.append({"dataset": dataset, "method": method, **acc, "unsuitable_pct": pct})
    return pd.DataFrame(rows, columns=APPEARANCE_COLUMNS)


# ------------------------------------------------------------------ doors and furniture fronts against the truth

OBJECT_COLUMNS = [
    "dataset", "method", "scenes", "fronts", "fronts_big_enough", "fronts_found", "candidates_off_walls",
    "on_free_front", "precision_pct", "recall_pct",
]  # fmt: skip


def _front_faces(
    doc: dict, masks: dict
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]]:
    return [_face(s, masks[s["mask_key"]]) for s in doc.get("surfaces", [])]


def _holds_image(mask: np.ndarray, resolution_m: float, diagonal_m: float) -> bool:
    """Whether the free mask holds an axis-aligned 16:9 image of ``diagonal_m`` (a box filter)."""
    from scipy.ndimage import minimum_filter

    w = int(np.ceil(diagonal_m * 16 / np.hypot(16, 9) / resolution_m))
    h = int(np.ceil(diagonal_m * 9 / np.hypot(16, 9) / resolution_m))
    if mask.shape[0] < h or mask.shape[1] < w:
        return False
    return bool(minimum_filter(mask.astype(np.uint8), size=(h, w), mode="constant", cval=0).any())


def object_surface_truth(
    run_dir: str | Path, config: Config, methods: Sequence[str] = ("surface-classes",)
) -> pd.DataFrame:
    """Per dataset and method, on scenes whose ground truth lists door and furniture fronts
    (``synth.object_surfaces``): candidate surfaces (above the median non-zero score) on segments that are
    not walls, those on a ground-truth front with at most ``study.pr_obstructed_fraction`` of their area
    blocked (precision), and the fronts with room for a ``study.pr_min_diagonal_m`` image that some candidate
    covers (recall)."""
    limit = float(config.study.pr_obstructed_fraction)
    rows = []
    documents: dict = {}
    for method in methods:
        per: dict[str, dict[str, int]] = {}
        for folder, doc, masks in _truth_scenes(run_dir, method, "surfaces", "walls", documents=documents):
            if "surfaces" not in doc:
                continue
            fronts = _front_faces(doc, masks)
            res = float(doc["resolution_m"])
            acc = per.setdefault(folder.dataset, dict.fromkeys(OBJECT_COLUMNS[2:8], 0))
            acc["scenes"] += 1
            big = [_holds_image(f[4], res, config.study.pr_min_diagonal_m) for f in fronts]
            acc["fronts"] += len(fronts)
            acc["fronts_big_enough"] += int(sum(big))
            table = folder.load_surfaces()
            if table.empty:
                continue
            kinds = np.array([w.surface_class for w in folder.load_walls().walls])
            score = table["score"].to_numpy()
            cand = table[above(score, np.median(score[score > 0]))] if (score > 0).sum() > 1 else table
            cand = cand[kinds[cand["wall_id"].to_numpy(np.int64)] != "wall"]
            found = np.zeros(len(fronts), dtype=bool)
            all_corners = cand[CORNERS].to_numpy(np.float64).reshape(-1, 4, 3)
            acc["candidates_off_walls"] += len(all_corners)
            if not fronts:
                continue
            # The front whose plane is nearest (a door leaf has one on each side), for every candidate.
            offset = np.stack(
                [np.abs(np.matmul(all_corners[:, :, :2] - f[0], f[2])).max(axis=1) for f in fronts], axis=1
            )
            nearest = np.argmin(offset, axis=1)
            for j in np.unique(nearest):
                on = nearest == j
                blocked = unsuitable_fractions(all_corners[on], [fronts[j]], res)
                free = np.isfinite(blocked) & (blocked <= limit)
                acc["on_free_front"] += int(free.sum())
                found[j] |= bool(free.any())
            acc["fronts_found"] += int((found & np.array(big, dtype=bool)).sum())
        for dataset, acc in sorted(per.items()):
            prec = (
                100.0 * acc["on_free_front"] / acc["candidates_off_walls"]
                if acc["candidates_off_walls"]
                else np.nan
            )
            rec = (
                100.0 * acc["fronts_found"] / acc["fronts_big_enough"] if acc["fronts_big_enough"] else np.nan
            )
            rows.append(
                {"dataset": dataset, "method": method, **acc, "precision_pct": prec, "recall_pct": rec}
            )
    return pd.DataFrame(rows, columns=OBJECT_COLUMNS)


# ------------------------------------------------------------------ the section's inputs in one call


@dataclass(frozen=True)
class SurfaceSettingsStudy:
    """What the report's surface-settings section shows (every frame computed from the run's artifacts)."""

    changes: pd.DataFrame
    """:func:`choice_changes` of every scored setting against ``paper``."""
    appearance: pd.DataFrame
    """:func:`appearance_truth` (homes with painted walls only; may be empty)."""
    objects: pd.DataFrame
    """:func:`object_surface_truth` (homes whose ground truth lists door and furniture fronts)."""
    scene: SceneSettings | None
    """The home drawn in the figure: the one where most settings move the best surface (first on ties)."""
    appearance_maps: list[Appearance]
    """That home's per-wall appearance grids (from the ``appearance`` method's walls), [] without them."""


def _has_colours(run_dir: str | Path, key: tuple[str, str]) -> bool:
    """Whether the scene's ``appearance`` walls carry colours (so that its appearance is judged)."""
    folder = SceneFolder(Path(run_dir), key[0], key[1], "appearance")
    if not folder.has("walls", "walls_cells"):
        return False
    return any(w.thin_rgb is not None for w in folder.load_walls().walls)


def _figure_scene(run_dir: str | Path, best: pd.DataFrame, base: str = "paper") -> tuple[str, str] | None:
    """(dataset, scene_id) whose best surface moves under the most settings, among the scenes whose
    appearance is judged when there are any (ties: first in sort order)."""
    if best.empty:
        return None
    moved: dict[tuple[str, str], int] = {}
    ref = best[best["method"] == base].set_index(["dataset", "scene_id"])
    for key, group in best[best["method"] != base].groupby(["dataset", "scene_id"], sort=True):
        if key not in ref.index:
            continue
        r = ref.loc[key]
        moved[key] = int(
            ((group["wall_id"] != r["wall_id"]) | ((group["score"] > 0) != (r["score"] > 0))).sum()
        )
    if not moved:
        return None
    coloured = [k for k in sorted(moved) if _has_colours(run_dir, k)]
    return max(coloured or sorted(moved), key=lambda k: moved[k])


def surface_settings_study(run_dir: str | Path, config: Config) -> SurfaceSettingsStudy | None:
    """The section's frames for a run, None when no setting beyond ``paper`` was scored."""
    best = best_surfaces(run_dir)
    if best.empty or set(best["method"]) <= {"paper"}:
        return None
    at = _figure_scene(run_dir, best)
    scene = scene_settings(run_dir, *at, best=best) if at else None
    maps: list[Appearance] = []
    if at is not None:
        folder = SceneFolder(Path(run_dir), at[0], at[1], "appearance")
        if folder.has("walls", "walls_cells"):
            maps = scene_appearance_maps(folder, config)
    return SurfaceSettingsStudy(
        changes=choice_changes(best),
        appearance=appearance_truth(run_dir, config),
        objects=object_surface_truth(run_dir, config),
        scene=scene,
        appearance_maps=maps,
    )
