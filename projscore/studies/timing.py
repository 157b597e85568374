"""Table 1 as used by a run, per-pose scoring time and scene sizes (paper 4.1).

The parameters come from the run's resolved ``config.yaml``; scoring times
from each scene's ``timing.json`` (``ms_per_pose``, wherever it is nested, or
``seconds`` / ``poses``); sizes from ``summary.json``, ``reach.npz`` and
``scores.npz``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..config import Config
from .loader import SceneData

PAPER_S_PER_POSE = 0.015
"""The paper's mean scoring time of one pose over the MORPHIA maps, seconds."""
PAPER_ALPHA_M = {"morphia": 0.3, "scannet": 0.3, "hypersim": 0.1}


def table1(config: Config, profiles: Iterable[str]) -> pd.DataFrame:
    """The parameters of the run beside the paper's Table 1 (and its 4.1 / 4.2 text): parameter, value, unit, paper."""
    rows: list[tuple[str, Any, str, Any]] = []
    for prof in sorted(set(profiles)):
        rows.append(
            (f"noise handling alpha ({prof})", config.walls.alpha_for(prof), "m", PAPER_ALPHA_M.get(prof))
        )
    s, p, st, r = config.score, config.projector, config.study, config.reach
    rows += [
        ("optimal distance d_optimal", s.d_opt_m, "m", 3.0),
        ("allowed deviation d_tolerance", s.d_tol_m, "m", 5.0),
        ("minimum wall height for gap detection", config.walls.min_wall_height_gap_m, "m", 0.5),
        ("projector height", p.height_m, "m", 1.2),
        ("aspect ratio", f"{s.aspect_w}:{s.aspect_h}", "", "16:9"),
        ("grid step", s.step_m, "m", 0.2),
        ("yaw angles", s.angles, "", 36),
        ("occupancy slice above floor", f"{r.slice_min_m}-{r.slice_max_m}", "m", "0.1-1.5"),
        ("robot radius", r.robot_radius_m, "m", None),
        ("NDT voxel size", config.ndt.voxel_size_m, "m", None),
        ("projector horizontal field of view", round(math.degrees(p.hfov_rad), 2), "deg", None),
        ("success diagonal (2 x 15.1 in)", st.success_diagonal_m, "m", 0.767),
        (
            "search radii",
            f"{st.radius_min_m}-{st.radius_max_m} by {st.radius_step_m}",
            "m",
            "0.2-10.0 by 0.2",
        ),
        ("start poses per radius", st.samples_per_radius, "", 100),
        ("seed", config.seed, "", None),
    ]
    df = pd.DataFrame(rows, columns=["parameter", "value", "unit", "paper"])
    df["value"] = df["value"].astype(str)
    df["paper"] = df["paper"].map(lambda v: "" if v is None else str(v))
    return df


def _find_key(obj: Any, key: str) -> Any:
    if isinstance(obj, dict):
        if key in obj:
            return obj[key]
        for v in obj.values():
            found = _find_key(v, key)
            if found is not None:
                return found
    return None


def _timed_poses(timing: dict[str, Any], grid_poses: int) -> int:
    """The poses that ``ms_per_pose`` divides by: reachable poses when counted, else every grid pose."""
    v = _find_key(timing, "reachable_poses")
    ms = _find_key(timing, "ms_per_reachable_pose")
    if isinstance(v, int) and v > 0 and isinstance(ms, (int, float)) and ms > 0:
        return v
    return grid_poses


def ms_per_pose(timing: dict[str, Any]) -> float:
    """Scoring milliseconds per reachable pose from a timing.json document (per grid pose when the
    document does not count reachable poses; NaN when it has neither).

    Unreachable poses score 0 at once, so the time per reachable pose is the one to compare with the
    paper's 15 ms per pose."""
    v = _find_key(timing, "ms_per_reachable_pose")
    if not isinstance(v, (int, float)) or isinstance(v, bool) or v <= 0:
        v = _find_key(timing, "ms_per_pose")
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    poses, secs = _find_key(timing, "poses"), _find_key(timing, "seconds")
    if isinstance(poses, (int, float)) and isinstance(secs, (int, float)) and poses > 0:
        return 1000.0 * float(secs) / float(poses)
    return math.nan


def scene_table(scenes: Sequence[SceneData]) -> pd.DataFrame:
    """One row per scene: sizes, grid, scoring poses and time per pose."""
    rows = []
    for sc in scenes:
        lo = np.asarray(sc.summary.get("extent_min_m", [np.nan] * 3), dtype=np.float64)
        hi = np.asarray(sc.summary.get("extent_max_m", [np.nan] * 3), dtype=np.float64)
        h, w, k = sc.scores.score.shape
        res = sc.reach.grid.resolution
        reachable = np.isfinite(sc.reach.cost_m) & sc.reach.traversable
        rows.append(
            {
                "dataset": sc.dataset,
                "scene_id": sc.scene_id,
                "profile": sc.profile,
                "extent_x_m": float(hi[0] - lo[0]),
                "extent_y_m": float(hi[1] - lo[1]),
                "reachable_area_m2": float(reachable.sum()) * res * res,
                "walls": int(len(sc.wall_lines)),
                "positions": h * w,
                "poses": h * w * k,
                "scoring_poses": int((sc.scores.score > 0).sum()),
                "timed_poses": _timed_poses(sc.timing, h * w * k),
                "ms_per_pose": ms_per_pose(sc.timing),
            }
        )
    cols = [
        "dataset",
        "scene_id",
        "profile",
        "extent_x_m",
        "extent_y_m",
        "reachable_area_m2",
        "walls",
        "positions",
        "poses",
        "scoring_poses",
        "timed_poses",
        "ms_per_pose",
    ]
    return (
        pd.DataFrame(rows, columns=cols)
        .sort_values(["dataset", "scene_id"], kind="stable")
        .reset_index(drop=True)
    )


def dataset_timing(scenes: pd.DataFrame) -> pd.DataFrame:
    """Per dataset: scene count, mean sizes, poses and pose-weighted seconds per pose beside the paper's 0.015 s."""
    out = []
    for dataset, g in scenes.groupby("dataset", sort=True):
        timed = g[np.isfinite(g["ms_per_pose"])]
        wsum = float(timed["timed_poses"].sum())
        ms = float((timed["ms_per_pose"] * timed["timed_poses"]).sum() / wsum) if wsum > 0 else math.nan
        out.append(
            {
                "dataset": dataset,
                "profile": ",".join(sorted(set(g["profile"]))),
                "scenes": len(g),
                "mean_extent_x_m": float(g["extent_x_m"].mean()),
                "mean_extent_y_m": float(g["extent_y_m"].mean()),
                "mean_reachable_area_m2": float(g["reachable_area_m2"].mean()),
                "poses": int(g["poses"].sum()),
                "s_per_pose": ms / 1000.0,
                "paper_s_per_pose": PAPER_S_PER_POSE,
            }
        )
    cols = [
        "dataset",
        "profile",
        "scenes",
        "mean_extent_x_m",
        "mean_extent_y_m",
        "mean_reachable_area_m2",
        "poses",
        "s_per_pose",
        "paper_s_per_pose",
    ]
    return pd.DataFrame(out, columns=cols)
