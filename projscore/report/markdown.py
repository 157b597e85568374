"""The text of report.md: our numbers beside the paper's, with a sentence on each difference.

:func:`render_markdown` turns :class:`~projscore.studies.run_studies.StudyResults`
into Markdown; it only picks and formats values of the studies' tables.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..environment import Environment
from ..studies.distance import DISTANCE_LIMIT_M
from ..studies.run_studies import StudyResults
from ..studies.surfaces_pr import PAPER_F1_PCT, PAPER_PRECISION_PCT, PAPER_RECALL_PCT
from ..studies.timing import PAPER_S_PER_POSE
from .environment import environment_markdown
from .methods import methods_markdown
from .realism import realism_markdown
from .surface_settings import object_fronts_markdown, surface_settings_section
from .tables import fmt, markdown_table
from .wall_finding import wall_finding_markdown

PICKED_RADII_M = (0.2, 1.2, 2.0, 4.0, 5.0)
"""Radii of the summary tables of Figure 3a/3b (the largest radius studied is added)."""


def _value_at(table: pd.DataFrame, dataset: str, metric: str, radius: float, col: str) -> float:
    g = table[(table["dataset"] == dataset) & (table["metric"] == metric)]
    if g.empty:
        return math.nan
    i = int(np.argmin(np.abs(g["radius_m"].to_numpy() - radius)))
    return float(g[col].iloc[i])


def _first_radius(table: pd.DataFrame, dataset: str, metric: str, col: str, threshold: float) -> float:
    g = table[(table["dataset"] == dataset) & (table["metric"] == metric)].sort_values("radius_m")
    hit = g[g[col] >= threshold - 1e-9]
    return float(hit["radius_m"].iloc[0]) if len(hit) else math.nan


def _diff(ours: float, paper: float, unit: str, digits: int = 1) -> str:
    if math.isnan(ours):
        return "not measured"
    d = ours - paper
    if abs(d) < 0.5 * 10**-digits:
        return "the same as the paper"
    return f"{abs(d):.{digits}f} {unit} {'above' if d > 0 else 'below'} the paper"


def _radius_text(r: float) -> str:
    return "never within the radii studied" if math.isnan(r) else f"at {r:.1f} m"


def _fig3a_text(res: StudyResults) -> list[str]:
    s = res.success
    lines = [
        "- Paper (straight line): MORPHIA starts just below 90 % and reaches 100 % at 1.2 m; ScanNet approaches "
        "just above 75 %; Hypersim gains most from larger radii."
    ]
    rmax = float(s["radius_m"].max()) if len(s) else 10.0
    gains = {
        ds: _value_at(s, ds, "euclidean", rmax, "success_pct")
        - _value_at(s, ds, "euclidean", 0.2, "success_pct")
        for ds in res.profiles
    }
    ranked = sorted(gains, key=lambda d: -gains[d])
    for ds, prof in res.profiles.items():
        s02 = _value_at(s, ds, "euclidean", 0.2, "success_pct")
        s12 = _value_at(s, ds, "euclidean", 1.2, "success_pct")
        smax = _value_at(s, ds, "euclidean", rmax, "success_pct")
        g12 = _value_at(s, ds, "geodesic", 1.2, "success_pct")
        r100 = _first_radius(s, ds, "euclidean", "success_pct", 100.0)
        head = f"- **{ds}** ({prof} profile): straight-line success {fmt(s02)} % at 0.2 m, {fmt(s12)} % at 1.2 m, {fmt(smax)} % at {rmax:.1f} m; 100 % reached {_radius_text(r100)}."
        if prof == "morphia":
            head += (
                f" The paper's MORPHIA starts just below 90 % and reaches 100 % at 1.2 m: at 0.2 m ours is "
                f"{_diff(s02, 88.0, 'points')} (taking 88 %), and at 1.2 m {_diff(s12, 100.0, 'points')}."
            )
        elif prof == "scannet":
            head += f" The paper's ScanNet approaches just above 75 %: ours at {rmax:.1f} m is {_diff(smax, 76.0, 'points')} (taking 76 %)."
        elif prof == "hypersim":
            rank = ranked.index(ds) + 1
            head += (
                f" The paper's Hypersim gains most from larger radii; ours gains {fmt(gains[ds])} points from 0.2 m "
                f"to {rmax:.1f} m, rank {rank} of our {len(ranked)} datasets."
            )
        else:
            head += " The paper has no such dataset."
        head += (
            f" Measured as driven path the success at 1.2 m is {fmt(g12)} %: a geodesic radius admits only the "
            f"poses the robot can drive to within r (a subset of the straight-line disc; the 8-connected grid path "
            f"is up to about 8 % longer than the true shortest path)."
        )
        lines.append(head)
    return lines


def _fig3b_text(res: StudyResults) -> list[str]:
    d = res.distance
    lines = [
        "- Paper (straight line): MORPHIA approaches 3.0 m and crosses 2.5 m at r = 5.0 m; ScanNet converges to "
        "1.3 m at r = 10 m; Hypersim crosses 2.5 m at r = 4.2 m."
    ]
    rmax = float(d["radius_m"].max()) if len(d) else 10.0
    area = (
        res.timing.set_index("dataset")["mean_reachable_area_m2"]
        if len(res.timing)
        else pd.Series(dtype=float)
    )
    for ds, prof in res.profiles.items():
        dmax = _value_at(d, ds, "euclidean", rmax, "mean_distance_m")
        gmax = _value_at(d, ds, "geodesic", rmax, "mean_distance_m")
        r25 = _first_radius(d, ds, "euclidean", "mean_distance_m", DISTANCE_LIMIT_M)
        a = float(area.get(ds, math.nan))
        head = (
            f"- **{ds}** ({prof} profile): mean straight-line distance {fmt(dmax, 2)} m at {rmax:.1f} m "
            f"(geodesic {fmt(gmax, 2)} m); it reaches 2.5 m {_radius_text(r25)}; mean reachable area {fmt(a)} m²."
        )
        if prof == "morphia":
            head += (
                f" The paper's MORPHIA approaches 3.0 m and crosses 2.5 m at 5.0 m: ours ends "
                f"{_diff(dmax, 3.0, 'm', 2)}"
                + ("" if math.isnan(r25) else f" and crosses {_diff(r25, 5.0, 'm')} in radius")
                + "; at large radii the curve is the mean distance from a start to its scene's best pose, so it grows with room size."
            )
        elif prof == "scannet":
            head += f" The paper's ScanNet converges to 1.3 m at 10 m: ours is {_diff(dmax, 1.3, 'm', 2)}."
        elif prof == "hypersim":
            head += (
                " The paper's Hypersim crosses 2.5 m at about 4.2 m: ours "
                + (
                    f"stays below it up to {rmax:.1f} m (plateau {fmt(dmax, 2)} m)"
                    if math.isnan(r25)
                    else f"crosses {_diff(r25, 4.2, 'm')}"
                )
                + "."
            )
        else:
            head += " The paper has no such dataset."
        lines.append(head)
    return lines


def _pr_text(res: StudyResults) -> list[str]:
    lines = []
    causes: dict[str, tuple[int, int]] = {}
    for ds, r in res.pr:
        if len(r.surfaces):
            fp = r.surfaces[r.surfaces["label"] == "FP"]
            nowall = int((fp["gt_wall"] < 0).sum())
            a, b = causes.get(ds, (0, 0))
            causes[ds] = (a + nowall, b + len(fp) - nowall)
    for _, row in res.pr_datasets.iterrows():
        ds = row["dataset"]
        nowall, obstructed = causes.get(ds, (0, 0))
        lines.append(
            f"- **{ds}**: precision {fmt(row['precision_pct'])} % ({_diff(row['precision_pct'], PAPER_PRECISION_PCT, 'points')}), "
            f"recall {fmt(row['recall_pct'])} % ({_diff(row['recall_pct'], PAPER_RECALL_PCT, 'points')}), "
            f"F1 {fmt(row['f1_pct'])} % ({_diff(row['f1_pct'], PAPER_F1_PCT, 'points')}) over {int(row['scenes'])} scene(s) "
            f"(TP {int(row['tp'])}, FP {int(row['fp'])}; {int(row['found'])} ground-truth regions found, FN {int(row['fn'])}). "
            f"Precision counts surfaces, recall counts free regions (a region with several true positives counts once). "
            f"Of the false positives {obstructed} are more "
            f"than 15 % obstructed or off the wall's real extent and {nowall} lie on no real wall (a wall extracted "
            f"where the ground truth has none); the false negatives are free regions on walls that no true positive covers."
        )
    if not lines:
        lines.append(
            "- No scene of this run has ground truth (synthetic masks or labelled points), so precision/recall was not measured."
        )
    return lines


def _speedup(s_per_pose: float) -> str:
    if not (s_per_pose > 0):
        return "not comparable with"
    return f"{PAPER_S_PER_POSE / s_per_pose:.0f} times faster than"


def _timing_text(res: StudyResults) -> list[str]:
    lines = []
    for _, row in res.timing.iterrows():
        s = row["s_per_pose"]
        lines.append(
            f"- **{row['dataset']}**: {int(row['scenes'])} scenes, mean extent {fmt(row['mean_extent_x_m'])} x "
            f"{fmt(row['mean_extent_y_m'])} m, {int(row['poses'])} grid poses; {fmt(s * 1000, 3)} ms per reachable pose, "
            f"{_speedup(s)} the paper's 15 ms (MORPHIA, the paper's own machine and implementation; "
            f"ours is measured on this run's machine, shared with other work, so it is indicative only)."
        )
    return lines


def _header(res: StudyResults) -> list[str]:
    run = res.run
    n_by_ds = {ds: len(run.scenes_of(ds)) for ds in run.datasets}
    out = [
        "# projscore study report",
        "",
        f"Run `{run.run_dir.name}` ({res.config_label or 'config hash unknown'}); datasets: "
        + ", ".join(f"{ds} ({n} scene(s), {res.profiles[ds]} profile)" for ds, n in n_by_ds.items())
        + f"; seed {run.config.seed}. Every number below is computed from the run's artifacts; the paper's "
        "values are quoted from its section 4. Start poses are drawn per dataset by picking a scene uniformly "
        "and then a reachable cell uniformly; the same starts serve every radius.",
        "",
    ]
    if res.provenance:
        out += ["Where each dataset's scenes come from:", ""]
        out += [f"- **{ds}**: {text}." for ds, text in res.provenance.items()] + [""]
    if run.skipped:
        out += ["Scenes that could not be read (left out):", ""]
        out += [f"- `{k}`: {v}" for k, v in sorted(run.skipped.items())] + [""]
    return out


def _radius_summary(
    res: StudyResults, table: pd.DataFrame, value: str, digits: int | None = None
) -> list[str]:
    """The table's ``value`` per (dataset, metric) at the picked radii, as a Markdown table."""
    pick = [*PICKED_RADII_M, res.run.config.study.radius_max_m]
    summ = table[np.isin(np.round(table["radius_m"], 6), np.round(pick, 6))]
    if not len(summ):
        return []
    wide = summ.pivot_table(index=["dataset", "metric"], columns="radius_m", values=value).reset_index()
    cols = [c for c in wide.columns if not isinstance(c, str)]
    wide.columns = ["dataset", "metric", *[f"r={c:g} m" for c in cols]]
    cell_digits = None if digits is None else {c: digits for c in wide.columns}
    return [markdown_table(wide, list(wide.columns), digits=cell_digits), ""]


def _radius_section(res: StudyResults) -> list[str]:
    st = res.run.config.study
    out = [
        "## Search radius (paper 4.2, Figure 3a)",
        "",
        "![Figure 3a](fig3a_success.png)",
        "",
        f"Success = the best-scoring grid pose within the radius has a rectangle diagonal of at least "
        f"{st.success_diagonal_m:.3f} m (2 x 15.1 in); {st.samples_per_radius} start poses per radius.",
        "",
    ]
    return out + _radius_summary(res, res.success, "success_pct") + _fig3a_text(res) + [""]


def _distance_section(res: StudyResults) -> list[str]:
    out = [
        "## Driven distance (paper 4.3, Figure 3b)",
        "",
        "![Figure 3b](fig3b_distance.png)",
        "",
        "Mean distance from the start to the selected pose (starts with no scoring pose within the radius left out); "
        "the paper aims for at most 2.5 m.",
        "",
    ]
    return out + _radius_summary(res, res.distance, "mean_distance_m", digits=2) + _fig3b_text(res) + [""]


COUNT_DIGITS = {"scenes": 0, "surfaces": 0, "tp": 0, "fp": 0, "found": 0, "fn": 0}


def _pr_tables(res: StudyResults) -> list[str]:
    if not len(res.pr_datasets):
        return []
    counts = ["tp", "fp", "found", "fn", "precision_pct", "recall_pct", "f1_pct"]
    count_names = ["TP", "FP", "regions found", "FN", "precision %", "recall %", "F1 %"]
    digits = {k: v for k, v in COUNT_DIGITS.items() if k != "surfaces"}
    return [
        markdown_table(
            res.pr_datasets.copy(),
            ["dataset", "scenes", *counts],
            ["dataset", "scenes", *count_names],
            digits,
        ),
        "",
        f"Paper: precision {PAPER_PRECISION_PCT} %, recall {PAPER_RECALL_PCT} %, F1 {PAPER_F1_PCT} %.",
        "",
        "Per scene:",
        "",
        markdown_table(
            res.pr_scenes,
            ["dataset", "scene_id", "surfaces", *counts],
            ["dataset", "scene", "surfaces", *count_names],
            {k: v for k, v in COUNT_DIGITS.items() if k != "scenes"},
        ),
        "",
    ]


def _pr_section(res: StudyResults) -> list[str]:
    st = res.run.config.study
    out = [
        "## Quality of found surfaces (paper 4.4)",
        "",
        "![precision and recall](pr.png)",
        "",
        "Candidates are the rectangles of poses scoring above the median of the non-zero scores, merged per wall by "
        f"greedy non-maximum suppression (IoU > {st.pr_merge_iou}); a surface is a false positive when more than "
        f"{100 * st.pr_obstructed_fraction:.0f} % of it is obstructed or not real wall in the ground truth, and a "
        "free ground-truth region with room for a 30.2 in 16:9 image that no true positive covers is a false "
        "negative. The paper's values come from three human valuers on seven real MORPHIA homes; ours are an "
        "automatic judgement against ground truth, so they measure the same thing by a stricter, repeatable rule.",
        "",
    ]
    return out + _pr_tables(res) + _pr_text(res) + [""]


TIMING_COLUMNS = {
    "dataset": "dataset",
    "scenes": "scenes",
    "mean_extent_x_m": "mean x extent m",
    "mean_extent_y_m": "mean y extent m",
    "mean_reachable_area_m2": "mean reachable m²",
    "poses": "grid poses",
    "s_per_pose": "s per reachable pose",
    "paper_s_per_pose": "paper s per pose",
}
"""timing.csv column -> report.md header."""


def _timing_section(res: StudyResults) -> list[str]:
    out = [
        "## Parameters (paper Table 1) and timing",
        "",
        markdown_table(res.table1, ["parameter", "value", "unit", "paper"]),
        "",
    ]
    if len(res.timing):
        digits = {"scenes": 0, "poses": 0, "s_per_pose": 6, "paper_s_per_pose": 3}
        out += [markdown_table(res.timing, list(TIMING_COLUMNS), list(TIMING_COLUMNS.values()), digits), ""]
    return out + _timing_text(res) + [""]


SCENE_COLUMNS = {
    "dataset": "dataset",
    "scene_id": "scene",
    "extent_x_m": "x extent m",
    "extent_y_m": "y extent m",
    "reachable_area_m2": "reachable m²",
    "walls": "walls",
    "poses": "grid poses",
    "scoring_poses": "scoring poses",
    "ms_per_pose": "ms per reachable pose",
}
"""scenes.csv column -> report.md header."""


def _scenes_section(res: StudyResults) -> list[str]:
    digits = {"walls": 0, "poses": 0, "scoring_poses": 0, "ms_per_pose": 2}
    table = markdown_table(res.scenes, list(SCENE_COLUMNS), list(SCENE_COLUMNS.values()), digits)
    return ["## Scenes", "", "![gallery](gallery.png)", "", table, ""]


def _realism_section(res: StudyResults) -> list[str]:
    if res.realism is None or res.realism.empty:
        return []
    table = res.realism.copy()
    kinds = ["real" if str(p).startswith("real") else "synthetic" for p in table["provenance"]]
    table["dataset"] = [f"{d} ({k})" for d, k in zip(table["dataset"], kinds)]
    refs = table[table["source"] == "reference"]
    out = [
        "## How hard the homes are: the realism table",
        "",
        "Every statistic is computed the same way from each run's artifacts (`projscore realism --run RUN`): "
        "per scene, then its mean over scenes with the range over scenes in brackets. The free share of "
        "band wall is the share of wall cells 0.5-2.0 m above the floor with nothing within 0.6 m in front; "
        "'(map)' estimates it from the voxel map for every dataset, '(ground truth)' is exact and exists for "
        "synthetic homes only. A success is a pose whose rectangle diagonal reaches "
        f"{res.run.config.study.success_diagonal_m:.3f} m.",
        "",
    ]
    if len(refs):
        out += [
            "Real scans, scored with the same config as a reference run of their own: "
            + "; ".join(f"**{d}**: {p}" for d, p in zip(refs["dataset"], refs["provenance"]))
            + ".",
            "",
        ]
    return out + [realism_markdown(table).rstrip("\n"), ""]


def _methods_section(res: StudyResults) -> list[str]:
    if res.methods is None or len(res.methods.methods) < 2:
        return []
    return methods_markdown(res.methods)


def _wall_finding_section(res: StudyResults) -> list[str]:
    methods_table = res.methods.table if res.methods is not None else None
    return wall_finding_markdown(res.wall_finding, methods_table)


def _surface_settings_section(res: StudyResults) -> list[str]:
    st = res.surface_settings
    if st is None:
        return []
    success = res.methods.success if res.methods is not None else None
    figure = "surface_settings.png" if st.scene is not None else None
    out = surface_settings_section(st.changes, success, figure, truth=st.appearance).rstrip("\n").split("\n")
    if st.appearance_maps:
        out += ["", "![wall appearance of the same home](appearance_maps.png)"]
    return [*out, "", *object_fronts_markdown(st.objects)]


def render_markdown(res: StudyResults, environment: Environment | None = None) -> str:
    """The text of report.md (with an Environment section last when ``environment`` is given)."""
    sections = (
        _header, _radius_section, _distance_section, _pr_section, _methods_section, _wall_finding_section,
        _surface_settings_section,
        _realism_section, _timing_section, _scenes_section,
    )  # fmt: skip
    lines = [line for section in sections for line in section(res)]
    return "\n".join(lines + (environment_markdown(environment) if environment is not None else []))
