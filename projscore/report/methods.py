"""The methods section of the report: a table and a figure per dataset, and one sentence per method.

Renders a :class:`~projscore.studies.method_comparison.MethodComparison`; every
number in the sentences is read from its tables.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from ..io.scene_folder import DEFAULT_METHOD
from ..studies.method_comparison import COMPARISON_RADII_M, DRIVEN_RADIUS_M, MethodComparison
from ..studies.surface_causes import FP_CAUSES
from .plots import plt, save_figure
from .tables import fmt, markdown_table

METHOD_COLOURS = (
    "black", "tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive",
    "tab:cyan", "tab:gray",
)  # fmt: skip
CAUSE_ORDER = FP_CAUSES

_COLUMNS = {
    "method": "method",
    "precision_pct": "precision %",
    "recall_pct": "recall %",
    "f1_pct": "F1 %",
    "finish_f1_pct": "F1 % with finish",
    **{f"success_pct_{r:g}m": f"success {r:g} m %" for r in COMPARISON_RADII_M},
    **{f"true_success_pct_{r:g}m": f"true success {r:g} m %" for r in COMPARISON_RADII_M},
    "driven_m": f"driven m ({DRIVEN_RADIUS_M:g} m)",
    "ms_per_reachable_pose": "ms per reachable pose",
}


def method_colours(methods: tuple[str, ...]) -> dict[str, str]:
    """One colour per method in registry order (``paper`` black)."""
    return {m: METHOD_COLOURS[i % len(METHOD_COLOURS)] for i, m in enumerate(methods)}


def figure_stem(dataset: str) -> str:
    return f"methods_{dataset}"


# ----------------------------------------------------------------- figure


def _success_panel(ax, cmp: MethodComparison, dataset: str, colours: Mapping[str, str]) -> None:
    curves = cmp.success[cmp.success["dataset"] == dataset]
    for m in cmp.methods:
        c = curves[curves["method"] == m].sort_values("radius_m")
        if c.empty:
            continue
        ax.plot(c["radius_m"], c["success_pct"], "--", color=colours[m], lw=1.0, alpha=0.7)
        ax.plot(c["radius_m"], c["true_success_pct"], "-", color=colours[m], lw=1.6, label=m)
    ax.set_xlabel("search radius [m] (straight line)")
    ax.set_ylabel("success [%]")
    ax.set_ylim(-3, 103)
    ax.set_title("success (dashed: claimed; solid: free in ground truth)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")


def _pr_panel(ax, rows: pd.DataFrame, colours: Mapping[str, str]) -> None:
    x = np.arange(3)
    width = 0.8 / max(len(rows), 1)
    for i, (_, r) in enumerate(rows.iterrows()):
        vals = np.nan_to_num(r[["precision_pct", "recall_pct", "f1_pct"]].to_numpy(np.float64))
        ax.bar(x - 0.4 + (i + 0.5) * width, vals, width, color=colours[r["method"]], label=r["method"])
    ax.set_xticks(x, ["precision", "recall", "F1"])
    ax.set_ylabel("[%]")
    ax.set_ylim(0, 105)
    ax.set_title("surfaces against ground truth", fontsize=9)
    ax.grid(axis="y", alpha=0.3)


def _cause_panel(ax, fp: pd.DataFrame, methods: tuple[str, ...]) -> None:
    causes = [c for c in CAUSE_ORDER if c in set(fp["cause"])] + sorted(set(fp["cause"]) - set(CAUSE_ORDER))
    bottom = np.zeros(len(methods))
    cmap = plt.get_cmap("tab10")
    for j, cause in enumerate(causes):
        vals = np.array(
            [fp[(fp["method"] == m) & (fp["cause"] == cause)]["fp"].sum() for m in methods], float
        )
        ax.bar(np.arange(len(methods)), vals, 0.7, bottom=bottom, color=cmap(j), label=cause)
        bottom += vals
    ax.set_xticks(np.arange(len(methods)), methods, rotation=35, ha="right", fontsize=7)
    ax.set_ylabel("false positives")
    ax.set_title("false positives by what they cover", fontsize=9)
    if causes:
        ax.legend(fontsize=7)
    ax.grid(axis="y", alpha=0.3)


def plot_method_dataset(cmp: MethodComparison, dataset: str, out_dir: str | Path) -> list[Path]:
    """The figure of one dataset: success vs radius, precision/recall/F1 and false positives by cause per method."""
    colours = method_colours(cmp.methods)
    fig, axes = plt.subplots(1, 3, figsize=(14.5, 4.2))
    _success_panel(axes[0], cmp, dataset, colours)
    _pr_panel(axes[1], cmp.table[cmp.table["dataset"] == dataset], colours)
    fp = cmp.fp_causes[cmp.fp_causes["dataset"] == dataset]
    if fp.empty:  # no cause known: all false positives in one bar per method
        rows = cmp.table[cmp.table["dataset"] == dataset]
        fp = pd.DataFrame({"method": rows["method"], "cause": "any", "fp": rows["fp"].fillna(0)})
    _cause_panel(axes[2], fp, cmp.methods)
    fig.suptitle(f"{dataset}: methods side by side", fontsize=11)
    return save_figure(fig, Path(out_dir) / figure_stem(dataset))


def method_datasets(cmp: MethodComparison) -> list[str]:
    """The datasets of the comparison, one figure each, in order."""
    return sorted(set(cmp.table["dataset"]))


# ----------------------------------------------------------------- text


def _mean(values: pd.Series) -> float:
    v = values.to_numpy(np.float64)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else math.nan


def _added_fp_cause(cmp: MethodComparison, method: str) -> str:
    """What the false positives a method has beyond ``paper``'s mostly cover, from the cause counts."""
    fp = cmp.fp_causes
    if fp.empty:
        t = cmp.table
        n, n_paper = (int(t[t["method"] == m]["fp"].sum()) for m in (method, DEFAULT_METHOD))
        return f"{n} false positives against paper's {n_paper}"
    mine = fp[fp["method"] == method].groupby("cause")["fp"].sum()
    paper = fp[fp["method"] == DEFAULT_METHOD].groupby("cause")["fp"].sum()
    added = mine.sub(paper, fill_value=0).sort_values(ascending=False, kind="stable")
    if added.empty or added.iloc[0] <= 0:
        return f"it has no more false positives than paper of any cause ({int(mine.sum())} against {int(paper.sum())})"
    top = [f"{c} (+{int(n)})" for c, n in added.items() if n > 0][:2]
    return "the false positives it adds over paper's cover mostly " + " and ".join(top)


def method_sentence(cmp: MethodComparison, method: str) -> str:
    """One sentence on what ``method`` changed with respect to ``paper`` and why, from the tables."""
    t = cmp.table
    mine, paper = t[t["method"] == method], t[t["method"] == DEFAULT_METHOD]
    f1, f1p = _mean(mine["f1_pct"]), _mean(paper["f1_pct"])
    claimed, true = _mean(mine["success_pct_1.2m"]), _mean(mine["true_success_pct_1.2m"])
    claimed_p, true_p = _mean(paper["success_pct_1.2m"]), _mean(paper["true_success_pct_1.2m"])
    text = (
        f"**{method}** ({cmp.summaries[method]}): mean F1 {fmt(f1)} % against paper's {fmt(f1p)} %; at 1.2 m it "
        f"claims success from {fmt(claimed)} % of the starts (paper {fmt(claimed_p)} %) and {fmt(true)} % are "
        f"free in the ground truth (paper {fmt(true_p)} %); {_added_fp_cause(cmp, method)}"
    )
    return text + "."


def methods_markdown(cmp: MethodComparison) -> list[str]:
    """The report section: the rules, one table and figure per dataset, the causes, one sentence per method."""
    out = [
        "## Methods side by side",
        "",
        "Every method is scored on the same maps and judged against the same ground truth (synthetic homes: the "
        "exact description; real scans: walls fitted to the wall-labelled points, independently of any method's "
        "walls), with the same random starts. *Success* is the paper's: the pose chosen within the radius shows "
        "an image of the required diagonal on what the method believes is free wall; *true success* also asks the "
        "ground truth that the chosen rectangle is free (the rule of a true positive). Driven distance is the "
        f"mean geodesic distance to the chosen pose within {DRIVEN_RADIUS_M:g} m. *F1 with finish* judges the "
        "same surfaces when the painted walls' finish counts too (a surface on a dark, strongly coloured or "
        "patterned finish is a false positive; homes with painted walls only). Time per reachable pose is each "
        "method's score stage as it ran (timing.json), under whatever load the machine had then and, for the "
        "first scene a worker scores, with the compilation of its kernels; "
        "`benchmarks/bench_methods.py` measures the ratios to paper in alternating rounds.",
        "",
    ]
    for dataset in method_datasets(cmp):
        rows = cmp.table[cmp.table["dataset"] == dataset]
        digits = {"ms_per_reachable_pose": 3, "driven_m": 2}
        out += [f"### {dataset}", "", f"![methods on {dataset}]({figure_stem(dataset)}.png)", ""]
        out += [markdown_table(rows, list(_COLUMNS), list(_COLUMNS.values()), digits), ""]
    if len(cmp.fp_causes):
        wide = cmp.fp_causes.pivot_table(
            index=["dataset", "method"], columns="cause", values="fp", fill_value=0
        )
        wide = wide.reset_index()
        order = {m: i for i, m in enumerate(cmp.methods)}
        wide = wide.sort_values(
            ["dataset", "method"], key=lambda c: c.map(order) if c.name == "method" else c
        )
        causes = [c for c in CAUSE_ORDER if c in wide.columns] + sorted(
            set(wide.columns) - set(CAUSE_ORDER) - {"dataset", "method"}
        )
        out += ["False positives by what they cover in the ground truth:", ""]
        out += [markdown_table(wide, ["dataset", "method", *causes], digits=dict.fromkeys(causes, 0)), ""]
    out += [f"- {method_sentence(cmp, m)}" for m in cmp.methods if m != DEFAULT_METHOD]
    return out + [""]
