"""The study report of a run: compute the studies from artifacts, write figures, CSV tables and report.md.

:func:`build_report` is what ``projscore report`` calls.  It reads only the
run's artifacts (never recomputes scores), runs the three studies of the
paper's section 4 and the timing summary, and writes into the output folder::

    report.md                  our numbers beside the paper's, a sentence on each difference
    fig3a_success.png/.pdf     success vs search radius (straight line and geodesic)
    fig3b_distance.png/.pdf    mean distance to the selected pose vs search radius
    pr.png/.pdf                precision / recall / F1 per dataset and the paper's
    gallery.png/.pdf           per-scene score heat maps with the chosen surfaces
    fig3a_success.csv fig3b_distance.csv pr_scenes.csv pr_datasets.csv pr_surfaces.csv
    table1.csv scenes.csv timing.csv
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..config import Config
from ..io import write_text_atomic
from ..studies.distance import DISTANCE_LIMIT_M, distance_table
from ..studies.loader import RunData, load_run
from ..studies.search_radius import dataset_selections, radius_scene, success_table
from ..studies.surfaces_pr import (
    PAPER_F1_PCT,
    PAPER_PRECISION_PCT,
    PAPER_RECALL_PCT,
    ScenePR,
    evaluate_surfaces,
    pr_tables,
    run_real_scan_pr,
)
from ..studies.timing import PAPER_S_PER_POSE, dataset_timing, scene_table, table1
from . import plots
from .tables import fmt, markdown_table, write_csv

PAPER_NAMES = plots.PAPER_NAMES


@dataclass
class StudyResults:
    """Every table the report shows."""

    profiles: dict[str, str]
    """dataset -> profile."""
    selections: pd.DataFrame
    success: pd.DataFrame
    distance: pd.DataFrame
    pr: list[tuple[str, ScenePR]]
    pr_scenes: pd.DataFrame
    pr_datasets: pd.DataFrame
    table1: pd.DataFrame
    scenes: pd.DataFrame
    timing: pd.DataFrame
    seconds: dict[str, float] = field(default_factory=dict)


def dataset_profiles(run: RunData) -> dict[str, str]:
    """dataset -> the most common profile of its scenes (ties: alphabetical)."""
    out = {}
    for ds in run.datasets:
        profs = pd.Series([s.profile for s in run.scenes_of(ds)])
        counts = profs.value_counts()
        out[ds] = sorted(counts[counts == counts.max()].index)[0]
    return out


def compute_studies(
    run: RunData, *, extra_pr: Sequence[tuple[str, ScenePR]] = (), weighting: str = "scene"
) -> StudyResults:
    """Run the search-radius, distance, precision/recall and timing studies on a loaded run."""
    cfg = run.config
    secs: dict[str, float] = {}
    t0 = time.perf_counter()
    sels = []
    for ds in run.datasets:
        scenes = [radius_scene(s.scene_id, s.scores, s.surfaces, s.reach) for s in run.scenes_of(ds)]
        sels.append(dataset_selections(ds, scenes, cfg.study, cfg.seed, weighting=weighting))
    selections = pd.concat(sels, ignore_index=True) if sels else pd.DataFrame()
    secs["radius_and_distance"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    pr: list[tuple[str, ScenePR]] = []
    for sc in run.scenes:
        if sc.ground_truth is not None:
            pr.append(
                (sc.dataset, evaluate_surfaces(sc.surfaces, sc.ground_truth, cfg.study, scene_id=sc.scene_id))
            )
    pr += list(extra_pr)
    pr_scenes, pr_datasets = pr_tables(pr)
    secs["precision_recall"] = time.perf_counter() - t0
    scenes = scene_table(run.scenes)
    return StudyResults(
        profiles=dataset_profiles(run),
        selections=selections,
        success=success_table(selections),
        distance=distance_table(selections),
        pr=pr,
        pr_scenes=pr_scenes,
        pr_datasets=pr_datasets,
        table1=table1(cfg, {s.profile for s in run.scenes}),
        scenes=scenes,
        timing=dataset_timing(scenes),
        seconds=secs,
    )


def real_scan_pr(
    run: RunData, roots: Mapping[str, str | Path], config: Config | None = None
) -> list[tuple[str, ScenePR]]:
    """Precision/recall of the run's scenes without synthetic ground truth, from their labelled points.

    ``roots`` maps a run dataset folder name to the dataset root its adapter
    (``summary.json`` ``dataset``) reads; the walls come from the scene's
    walls.json / walls.npz.
    """
    from ..datasets import get_adapter
    from ..io.walls import load_walls

    cfg = config or run.config
    out = []
    for sc in run.scenes:
        if sc.ground_truth is not None or sc.dataset not in roots:
            continue
        adapter = get_adapter(str(sc.summary.get("dataset", sc.dataset)))
        points = adapter.load(Path(roots[sc.dataset]), sc.scene_id, cfg)
        walls = load_walls(run.run_dir / sc.dataset / sc.scene_id)
        out.append((sc.dataset, run_real_scan_pr(points, walls, sc.surfaces, cfg.study)))
    return out


# ----------------------------------------------------------------- text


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


def render_markdown(run: RunData, res: StudyResults) -> str:
    """The text of report.md."""
    cfg_line = ""
    cfg_path = run.run_dir / "config.yaml"
    if cfg_path.exists():
        first = cfg_path.read_text().splitlines()[:1]
        cfg_line = first[0].lstrip("# ").strip() if first else ""
    n_by_ds = {ds: len(run.scenes_of(ds)) for ds in run.datasets}
    out = [
        "# projscore study report",
        "",
        f"Run `{run.run_dir.name}` ({cfg_line or 'config hash unknown'}); datasets: "
        + ", ".join(f"{ds} ({n} scene(s), {res.profiles[ds]} profile)" for ds, n in n_by_ds.items())
        + f"; seed {run.config.seed}. Every number below is computed from the run's artifacts; the paper's "
        "values are quoted from its section 4. Start poses are drawn per dataset by picking a scene uniformly "
        "and then a reachable cell uniformly; the same starts serve every radius.",
        "",
    ]
    if run.skipped:
        out += ["Scenes that could not be read (left out):", ""]
        out += [f"- `{k}`: {v}" for k, v in sorted(run.skipped.items())] + [""]
    st = run.config.study
    rmax = st.radius_max_m
    out += [
        "## Search radius (paper 4.2, Figure 3a)",
        "",
        "![Figure 3a](fig3a_success.png)",
        "",
        f"Success = the best-scoring grid pose within the radius has a rectangle diagonal of at least "
        f"{st.success_diagonal_m:.3f} m (2 x 15.1 in); {st.samples_per_radius} start poses per radius.",
        "",
    ]
    pick = [0.2, 1.2, 2.0, 4.0, 5.0, rmax]
    summ = res.success[np.isin(np.round(res.success["radius_m"], 6), np.round(pick, 6))]
    if len(summ):
        wide = summ.pivot_table(
            index=["dataset", "metric"], columns="radius_m", values="success_pct"
        ).reset_index()
        cols = [c for c in wide.columns if not isinstance(c, str)]
        wide.columns = ["dataset", "metric", *[f"r={c:g} m" for c in cols]]
        out += [markdown_table(wide, list(wide.columns)), ""]
    out += _fig3a_text(res) + [""]
    out += [
        "## Driven distance (paper 4.3, Figure 3b)",
        "",
        "![Figure 3b](fig3b_distance.png)",
        "",
        "Mean distance from the start to the selected pose (starts with no scoring pose within the radius left out); "
        "the paper aims for at most 2.5 m.",
        "",
    ]
    summ = res.distance[np.isin(np.round(res.distance["radius_m"], 6), np.round(pick, 6))]
    if len(summ):
        wide = summ.pivot_table(
            index=["dataset", "metric"], columns="radius_m", values="mean_distance_m"
        ).reset_index()
        cols = [c for c in wide.columns if not isinstance(c, str)]
        wide.columns = ["dataset", "metric", *[f"r={c:g} m" for c in cols]]
        out += [markdown_table(wide, list(wide.columns), digits={c: 2 for c in wide.columns}), ""]
    out += _fig3b_text(res) + [""]
    out += [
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
    if len(res.pr_datasets):
        t = res.pr_datasets.copy()
        out += [
            markdown_table(
                t,
                ["dataset", "scenes", "tp", "fp", "found", "fn", "precision_pct", "recall_pct", "f1_pct"],
                ["dataset", "scenes", "TP", "FP", "regions found", "FN", "precision %", "recall %", "F1 %"],
                digits={"scenes": 0, "tp": 0, "fp": 0, "found": 0, "fn": 0},
            ),
            "",
            f"Paper: precision {PAPER_PRECISION_PCT} %, recall {PAPER_RECALL_PCT} %, F1 {PAPER_F1_PCT} %.",
            "",
            "Per scene:",
            "",
            markdown_table(
                res.pr_scenes,
                [
                    "dataset",
                    "scene_id",
                    "surfaces",
                    "tp",
                    "fp",
                    "found",
                    "fn",
                    "precision_pct",
                    "recall_pct",
                    "f1_pct",
                ],
                [
                    "dataset",
                    "scene",
                    "surfaces",
                    "TP",
                    "FP",
                    "regions found",
                    "FN",
                    "precision %",
                    "recall %",
                    "F1 %",
                ],
                digits={"surfaces": 0, "tp": 0, "fp": 0, "found": 0, "fn": 0},
            ),
            "",
        ]
    out += _pr_text(res) + [""]
    out += [
        "## Parameters (paper Table 1) and timing",
        "",
        markdown_table(res.table1, ["parameter", "value", "unit", "paper"]),
        "",
    ]
    if len(res.timing):
        out += [
            markdown_table(
                res.timing,
                [
                    "dataset",
                    "scenes",
                    "mean_extent_x_m",
                    "mean_extent_y_m",
                    "mean_reachable_area_m2",
                    "poses",
                    "s_per_pose",
                    "paper_s_per_pose",
                ],
                [
                    "dataset",
                    "scenes",
                    "mean x extent m",
                    "mean y extent m",
                    "mean reachable m²",
                    "grid poses",
                    "s per reachable pose",
                    "paper s per pose",
                ],
                digits={"scenes": 0, "poses": 0, "s_per_pose": 6, "paper_s_per_pose": 3},
            ),
            "",
        ]
    out += _timing_text(res) + [""]
    out += ["## Scenes", "", "![gallery](gallery.png)", ""]
    out += [
        markdown_table(
            res.scenes,
            [
                "dataset",
                "scene_id",
                "extent_x_m",
                "extent_y_m",
                "reachable_area_m2",
                "walls",
                "poses",
                "scoring_poses",
                "ms_per_pose",
            ],
            [
                "dataset",
                "scene",
                "x extent m",
                "y extent m",
                "reachable m²",
                "walls",
                "grid poses",
                "scoring poses",
                "ms per reachable pose",
            ],
            digits={"walls": 0, "poses": 0, "scoring_poses": 0, "ms_per_pose": 2},
        ),
        "",
    ]
    return "\n".join(out)


def write_outputs(run: RunData, res: StudyResults, out_dir: str | Path) -> list[Path]:
    """Write every CSV, figure and report.md of ``res`` into ``out_dir``; return the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        write_csv(res.success, out / "fig3a_success.csv"),
        write_csv(res.distance, out / "fig3b_distance.csv"),
        write_csv(res.pr_scenes, out / "pr_scenes.csv"),
        write_csv(res.pr_datasets, out / "pr_datasets.csv"),
        write_csv(res.table1, out / "table1.csv"),
        write_csv(res.scenes, out / "scenes.csv"),
        write_csv(res.timing, out / "timing.csv"),
    ]
    surf = [r.surfaces.assign(dataset=ds, scene_id=r.scene_id) for ds, r in res.pr if len(r.surfaces)]
    if surf:
        df = pd.concat(surf, ignore_index=True)
        df = df[["dataset", "scene_id", *[c for c in df.columns if c not in ("dataset", "scene_id")]]]
        paths.append(write_csv(df, out / "pr_surfaces.csv"))
    paths += plots.plot_success(res.success, res.profiles, out / "fig3a_success")
    paths += plots.plot_distance(res.distance, res.profiles, out / "fig3b_distance")
    paths += plots.plot_pr(res.pr_datasets, out / "pr")
    paths += plots.plot_gallery(
        list(run.scenes), {f"{ds}/{r.scene_id}": r for ds, r in res.pr}, out / "gallery"
    )
    write_text_atomic(out / "report.md", render_markdown(run, res) + "\n")
    paths.append(out / "report.md")
    return paths


def build_report(
    run_dir: str | Path,
    out_dir: str | Path,
    *,
    points_roots: Mapping[str, str | Path] | None = None,
    extra_pr: Sequence[tuple[str, ScenePR]] = (),
) -> Path:
    """Load a run, compute the studies, write the report; return the path of report.md.

    ``points_roots`` (dataset -> dataset root) adds precision/recall of real
    labelled scans from their points (:func:`real_scan_pr`); ``extra_pr``
    adds precomputed scene results.
    """
    run = load_run(run_dir)
    extra = list(extra_pr)
    if points_roots:
        extra += real_scan_pr(run, points_roots)
    res = compute_studies(run, extra_pr=extra)
    write_outputs(run, res, out_dir)
    return Path(out_dir) / "report.md"
