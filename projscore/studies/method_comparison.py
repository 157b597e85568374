"""Every scoring method of a run side by side, judged on the same ground truth.

For each method with scores in the run (:func:`projscore.studies.loader.run_methods`,
in registry order) and each dataset, one row of :attr:`MethodComparison.table`:

- ``precision_pct``, ``recall_pct``, ``f1_pct`` (and the counts): the
  method's surfaces judged against the ground truth by
  :func:`projscore.studies.surfaces_pr.evaluate_surfaces`.  The ground truth
  does not depend on the method (synthetic homes: the exact description;
  real scans: walls fitted to the wall-labelled points themselves), so a wall a
  method misses is a false negative for it;
- ``success_pct_<r>m`` at :data:`COMPARISON_RADII_M`: the search-radius
  success (paper 4.2, straight-line radius) with the study's own random starts,
  which are the same for every method (they depend on the seed and the dataset
  only, and every method shares the scene's reachability map);
- ``true_success_pct_<r>m``: the share of the same starts whose selected
  rectangle is also free in the ground truth (it matches a ground-truth wall
  and at most ``study.pr_obstructed_fraction`` of it is not free, the rule of a
  true positive).  Success alone counts what a method claims: a method that
  thinks every wall is free succeeds everywhere; this column counts what the
  wall really offers.  NaN for a dataset without ground truth;
- ``finish_precision_pct``, ``finish_recall_pct``, ``finish_f1_pct``: the
  same judgement when the wall's finish counts too (homes with painted walls
  only: a cell is free only where it is also suitable, so a surface on a dark
  or patterned finish is a false positive); NaN without painted ground truth;
- ``driven_m``: the mean driven (geodesic) distance to the selected pose
  within :data:`DRIVEN_RADIUS_M`, over the starts that found one;
- ``ms_per_reachable_pose``: the score stage's time per reachable pose
  (timing.json), the mean over the dataset's scenes.

:attr:`MethodComparison.success` holds each method's whole success curve for
the figure, :attr:`MethodComparison.fp_causes` the false positives by what they
overlap in the ground truth.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np
import pandas as pd

from ..io.scene_folder import DEFAULT_METHOD
from ..methods import METHODS
from .distance import distance_table
from .loader import GroundTruth, RunData, SceneData, load_run, run_methods
from .parallel import Pieces
from .search_radius import success_table
from .surfaces_pr import Judge, ScenePR, fp_causes, free_in_truth, pr_tables

COMPARISON_RADII_M = (0.2, 1.2, 5.0)
"""Search radii whose success the comparison table shows, metres."""
DRIVEN_RADIUS_M = 5.0
"""Search radius of the table's mean driven distance, metres."""

PrOf = Callable[[RunData], list[tuple[str, ScenePR]]]
"""Precision/recall of every judged scene of a loaded run (one method's artifacts)."""


@dataclass(frozen=True)
class MethodComparison:
    """The methods of a run side by side."""

    methods: tuple[str, ...]
    """The compared methods, registry order (``paper`` first)."""
    summaries: dict[str, str]
    """method -> one line on what it changes with respect to ``paper``."""
    table: pd.DataFrame
    """One row per (dataset, method); columns in the module doc."""
    success: pd.DataFrame
    """:func:`success_table` rows of every method, with a ``method`` column (straight-line radius)."""
    fp_causes: pd.DataFrame
    """One row per (dataset, method, cause): ``fp`` false positives and their ``share_pct`` of the method's."""


def _radius_column(r: float) -> str:
    return f"success_pct_{r:g}m"


def _at_radius(table: pd.DataFrame, column: str, radius_m: float) -> pd.Series:
    """``column`` per dataset at the study radius nearest ``radius_m``."""
    out = {}
    for ds, grp in table.groupby("dataset", sort=True):
        radii = grp["radius_m"].to_numpy(np.float64)
        out[ds] = float(grp[column].to_numpy()[int(np.argmin(np.abs(radii - radius_m)))])
    return pd.Series(out, dtype=np.float64)


def _timing(run: RunData) -> pd.Series:
    """dataset -> mean score-stage milliseconds per reachable pose over its scenes (NaN if unknown)."""
    out = {}
    for ds in run.datasets:
        ms = [s.timing.get("ms_per_reachable_pose") for s in run.scenes_of(ds)]
        ms = [float(v) for v in ms if isinstance(v, int | float)]
        out[ds] = float(np.mean(ms)) if ms else float("nan")
    return pd.Series(out, dtype=np.float64)


def _selected_corners(scene: SceneData, rows: pd.DataFrame) -> np.ndarray:
    """(n, 4, 3) corners of the rectangles of the selected poses ``rows`` (x, y, k) of one scene."""
    surf = scene.surfaces
    key = pd.MultiIndex.from_arrays([surf["k"], surf["x"].round(6), surf["y"].round(6)])
    want = pd.MultiIndex.from_arrays([rows["k"].astype(np.int64), rows["x"].round(6), rows["y"].round(6)])
    at = key.get_indexer(want)
    if (at < 0).any():
        raise ValueError(f"{scene.key}: a selected pose has no surfaces.parquet row")
    cols = [f"c{i}{a}" for i in range(4) for a in "xyz"]
    return surf[cols].to_numpy(np.float64)[at].reshape(-1, 4, 3)


def true_success(
    run: RunData,
    selections: pd.DataFrame,
    truth: dict[str, GroundTruth],
    obstructed_fraction: float,
    judge: Judge | None = None,
) -> pd.Series:
    """Per selection row: success whose rectangle is free in the scene's ground truth (False without truth).

    Each distinct selected pose (scene, x, y, k) is judged once.
    """
    judge = judge or Judge(run.config.study)
    out = pd.Series(False, index=selections.index)
    scenes = {(s.dataset, s.scene_id): s for s in run.scenes}
    pose = ["dataset", "scene_id", "x", "y", "k"]
    won = selections[selections["success"]]
    judged = []
    for (ds, scene_id), rows in won.drop_duplicates(pose).groupby(["dataset", "scene_id"]):
        gt = truth.get(f"{ds}/{scene_id}")
        if gt is None:
            continue
        corners = _selected_corners(scenes[ds, scene_id], rows)
        free = free_in_truth(corners, judge.walls(gt), obstructed_fraction)
        judged.append(rows[pose].assign(_free=np.asarray(free, dtype=bool)))
    if judged:
        poses = pd.concat(judged, ignore_index=True)
        at = won.reset_index().merge(poses, on=pose, how="inner").set_index("index")["_free"]
        out.loc[at.index] = at.to_numpy(bool)
    return out


def finish_truth(gt: GroundTruth) -> GroundTruth | None:
    """``gt`` with every wall's free mask limited to where its finish suits an image; None if no wall
    has a known finish."""
    if all(w.suitable is None for w in gt.walls):
        return None
    walls = tuple(
        w if w.suitable is None else dataclasses.replace(w, mask=w.mask & w.suitable) for w in gt.walls
    )
    return dataclasses.replace(gt, walls=walls)


def finish_truths(truth: dict[str, GroundTruth]) -> dict[str, GroundTruth]:
    """:func:`finish_truth` of each ground truth that has a known finish."""
    return {k: f for k, gt in truth.items() if (f := finish_truth(gt)) is not None}


def finish_pr(run: RunData, finish: dict[str, GroundTruth], judge: Judge | None = None) -> pd.DataFrame:
    """Per-dataset precision/recall of a method's run against the finish-judged ground truth."""
    judge = judge or Judge(run.config.study)
    pr = [
        (s.dataset, judge.evaluate(s.surfaces, finish[s.key], scene_id=s.scene_id))
        for s in run.scenes
        if s.key in finish
    ]
    return pr_tables(pr)[1]


def method_rows(
    method: str,
    run: RunData,
    selections: pd.DataFrame,
    pr: Sequence[tuple[str, ScenePR]],
    truth: dict[str, GroundTruth],
    judge: Judge | None = None,
    finish: dict[str, GroundTruth] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(table rows, success curve rows) of one method from its loaded run, selections and judgements;
    ``finish`` is :func:`finish_truth` of each of ``truth`` that has one (made from ``truth`` if None)."""
    judge = judge or Judge(run.config.study)
    if finish is None:
        finish = finish_truths(truth)
    sel = selections[selections["metric"] == "euclidean"]
    obstructed = run.config.study.pr_obstructed_fraction
    sel = sel.assign(true_success=true_success(run, sel, truth, obstructed, judge))
    success = success_table(sel)
    true = sel.groupby(["dataset", "radius_m"], sort=True)["true_success"].mean().mul(100.0)
    true = true.rename("success_pct").reset_index()
    driven = distance_table(selections)
    driven = driven[driven["metric"] == "geodesic"]
    _, pr_ds = pr_tables(pr)
    table = pd.DataFrame({"dataset": run.datasets})
    table.insert(1, "method", method)
    table["scenes"] = [len(run.scenes_of(ds)) for ds in run.datasets]
    prf = pr_ds.set_index("dataset") if len(pr_ds) else pd.DataFrame()
    for col in ("precision_pct", "recall_pct", "f1_pct", "tp", "fp", "fn", "found"):
        table[col] = [float(prf.at[ds, col]) if ds in prf.index else np.nan for ds in run.datasets]
    finished = finish_pr(run, finish, judge)
    fin = finished.set_index("dataset") if len(finished) else pd.DataFrame()
    for col in ("precision_pct", "recall_pct", "f1_pct"):
        table[f"finish_{col}"] = [
            float(fin.at[ds, col]) if ds in fin.index else np.nan for ds in run.datasets
        ]
    judged = {ds for ds in run.datasets if any(f"{ds}/{s.scene_id}" in truth for s in run.scenes_of(ds))}
    for r in COMPARISON_RADII_M:
        table[_radius_column(r)] = table["dataset"].map(_at_radius(success, "success_pct", r))
    for r in COMPARISON_RADII_M:
        at = table["dataset"].map(_at_radius(true, "success_pct", r))
        table[f"true_{_radius_column(r)}"] = at.where(table["dataset"].isin(judged))
    table["driven_m"] = table["dataset"].map(_at_radius(driven, "mean_distance_m", DRIVEN_RADIUS_M))
    table["ms_per_reachable_pose"] = table["dataset"].map(_timing(run))
    curve = success.assign(method=method).merge(
        true.rename(columns={"success_pct": "true_success_pct"}), on=["dataset", "radius_m"], how="left"
    )
    return table, curve


def method_pieces(
    paper: RunData,
    paper_selections: pd.DataFrame,
    paper_pr: Sequence[tuple[str, ScenePR]] | None,
    *,
    selections_of: Callable[[RunData], pd.DataFrame],
    pr_of: PrOf,
    truth: dict[str, GroundTruth] | None = None,
    judge: Judge | None = None,
) -> Pieces[tuple[MethodComparison, list[tuple[str, ScenePR]]]]:
    """Every method with scores in ``paper``'s run beside ``paper``, one piece per method, for
    :func:`.parallel.run_pieces` beside other studies; the answer is the comparison and ``paper``'s
    judged scenes (``paper_pr``, or when None ``pr_of(paper)``, judged in the piece of the default method).

    ``selections_of`` and ``pr_of`` compute a loaded method run's search-radius
    selections and judged scenes the way the paper's were computed; ``truth``
    (``dataset/scene`` -> ground truth) adds to the synthetic scenes' own the
    ground truth of real scans, for the true success columns; ``judge`` keeps what the methods'
    judgements share (the ground truths' free regions).  Every method's run is loaded with
    ``paper``'s reach maps and ground truths (the same files), so that these are read once."""
    judge = judge or Judge(paper.config.study)
    truth = {s.key: s.ground_truth for s in paper.scenes if s.ground_truth is not None} | dict(truth or {})
    finish = finish_truths(truth)
    methods = run_methods(paper.run_dir, list(METHODS)) or [DEFAULT_METHOD]

    def rows_of(m: str) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame, list[tuple[str, ScenePR]]]:
        if m == DEFAULT_METHOD:
            run, sel = paper, paper_selections
            pr = list(paper_pr) if paper_pr is not None else pr_of(paper)
        else:
            run = load_run(paper.run_dir, paper.datasets, method=m, shared_with=paper)
            sel, pr = selections_of(run), pr_of(run)
        table, curve = method_rows(m, run, sel, pr, truth, judge, finish)
        judge.release_surfaces()  # this method's tables are done with: let them go
        return table, curve, fp_causes(pr).assign(method=m), pr if m == DEFAULT_METHOD else []

    def combine(answers: list) -> tuple[MethodComparison, list[tuple[str, ScenePR]]]:
        tables, curves, causes, prs = (list(c) for c in zip(*answers))
        order = {m: i for i, m in enumerate(methods)}
        table = pd.concat(tables, ignore_index=True)
        table = table.sort_values(
            ["dataset", "method"], key=lambda c: c.map(order) if c.name == "method" else c
        )
        fp = pd.concat(causes, ignore_index=True)
        fp = fp[["dataset", "method", "cause", "fp", "share_pct"]]
        comparison = MethodComparison(
            methods=tuple(methods),
            summaries={m: METHODS[m].summary for m in methods},
            table=table.reset_index(drop=True),
            success=pd.concat(curves, ignore_index=True),
            fp_causes=fp.reset_index(drop=True),
        )
        if DEFAULT_METHOD in methods:
            return comparison, prs[methods.index(DEFAULT_METHOD)]
        return comparison, list(paper_pr) if paper_pr is not None else pr_of(paper)

    return Pieces([partial(rows_of, m) for m in methods], combine)
