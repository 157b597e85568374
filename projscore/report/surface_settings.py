"""The surface-settings section of the report: its paragraph, its table and its figures (renders only).

Inputs are the frames of :mod:`projscore.studies.surface_settings`:
:func:`~projscore.studies.surface_settings.choice_changes`,
:func:`~projscore.studies.surface_settings.settings_success`, a
:class:`~projscore.studies.surface_settings.SceneSettings` for the figure of one
home's best surfaces, and the per-wall appearance grids for the luminance and
texture pictures.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..appearance import Appearance  # noqa: E402
from .plots import save_figure  # noqa: E402
from .tables import markdown_table  # noqa: E402

SETTING_COLOURS = {
    "paper": "tab:blue", "appearance": "tab:orange", "surface-classes": "tab:green", "eye-height": "tab:red",
}  # fmt: skip
CLASS_COLOURS = {"wall": "black", "door": "tab:brown", "cabinet": "tab:purple", "bookshelf": "tab:olive",
                 "dresser": "tab:pink", "refrigerator": "tab:cyan", "otherfurniture": "tab:gray"}  # fmt: skip


def _success_at(success: pd.DataFrame | None, radius_m: float) -> pd.DataFrame | None:
    if success is None or success.empty:
        return None
    at = success[np.isclose(success["radius_m"], radius_m)]
    return at[["method", "dataset", "success_pct"]].rename(
        columns={"success_pct": f"success_pct_r{radius_m:g}"}
    )


def surface_settings_section(
    changes: pd.DataFrame,
    success: pd.DataFrame | None = None,
    figure: str | None = None,
    radius_m: float = 2.0,
    truth: pd.DataFrame | None = None,
) -> str:
    """Markdown: one paragraph on the settings, the table of best-surface changes per dataset and method
    (with the success at ``radius_m`` when ``success`` is given, and the share of candidate surfaces on an
    unsuitable finish when ``truth``, :func:`~projscore.studies.surface_settings.appearance_truth` of a
    painted suite, is given) and the figure (a path relative to the report) when given."""
    text = [
        "## Beyond the paper: surface appearance, doors and furniture, viewing height",
        "",
        "Three settings next to `paper`, each a method of the registry: `appearance` judges how a surface"
        " looks (cells darker than the luminance floor or more textured than the texture ceiling cannot"
        " hold the image, and the score is scaled by the image's mean suitability; luminance relative to the"
        " scene's brightest wall colour, from the map's mean colours), `surface-classes` adds closed doors and"
        " the large vertical faces of furniture (wardrobes and cabinets, bookshelves, dressers, refrigerators),"
        " found by the same RANSAC and gap rules, and `eye-height` scales the score down as the image centre"
        " leaves a seated viewer's eye height (1.2 m, 0.3 m tolerance). `changed` counts the scenes whose"
        " best surface is on another wall or moved more than 0.25 m against `paper`; `not_wall` those whose"
        " best surface is a door or furniture face. On homes with painted walls (`synth.paint_walls`),"
        " `unsuitable_pct` is the share of candidate surfaces with more than 15 % of their area on a dark,"
        " strongly coloured or patterned finish (false positives when appearance is judged) and"
        " `best_on_unsuitable` the scenes whose best surface is one. Precision and recall of each setting"
        " are in the method comparison.",
        "",
    ]
    table = changes.copy()
    at = _success_at(success, radius_m)
    if at is not None:
        table = table.merge(at, on=["method", "dataset"], how="left")
    if truth is not None and not truth.empty:
        cols = ["method", "dataset", "unsuitable_pct", "best_on_unsuitable"]
        table = table.merge(truth[cols], on=["method", "dataset"], how="left")
    text.append(markdown_table(table, list(table.columns), digits={"mean_score_m2": 3, "mean_height_m": 2}))
    if figure:
        text += ["", f"![best surfaces of one home under each setting]({figure})"]
    return "\n".join(text) + "\n"


def _draw_lines(ax, walls, colour_by_class: bool, **kw) -> None:
    for w in walls.walls:
        colour = CLASS_COLOURS.get(w.surface_class, "black") if colour_by_class else "0.6"
        ax.plot([w.p0[0], w.p1[0]], [w.p0[1], w.p1[1]], color=colour, **kw)


def plot_best_surfaces(scene, stem: str | Path) -> list[Path]:
    """Top view of one home: each setting's walls (doors and furniture faces coloured by kind) and its best
    pose (dot and heading) and image (thick segment on its surface, labelled with the centre height)."""
    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    base = scene.walls.get("paper") or next(iter(scene.walls.values()))
    _draw_lines(ax, base, False, lw=1.0, zorder=1)
    for walls in scene.walls.values():
        _draw_lines(ax, type(walls)(tuple(w for w in walls.walls if w.surface_class != "wall"),
                                    walls.other_ijk, walls.voxel_size, walls.origin, walls.floor_z),
                    True, lw=2.0, zorder=2)  # fmt: skip
    for i, row in scene.best.iterrows():
        colour = SETTING_COLOURS.get(row["method"], f"C{i}")
        if not row["score"] > 0:
            ax.plot([], [], color=colour, label=f"{row['method']}: nothing scores")
            continue
        c = np.array([[row[f"c{j}{a}"] for a in "xyz"] for j in range(4)])
        off = 0.04 * (i - 1.5)
        ax.plot(c[:2, 0] + off, c[:2, 1] + off, color=colour, lw=5, alpha=0.8, zorder=3,
                label=f"{row['method']}: {row['score']:.2f} m², centre {row['centre_height_m']:.2f} m up"
                f" ({row['surface_class']})")  # fmt: skip
        ax.plot(row["x"], row["y"], "o", color=colour, zorder=4)
        ax.arrow(row["x"], row["y"], 0.4 * np.cos(row["yaw_rad"]), 0.4 * np.sin(row["yaw_rad"]),
                 color=colour, width=0.02, zorder=4)  # fmt: skip
        ax.plot([row["x"], row["centre_x"]], [row["y"], row["centre_y"]], ":", color=colour, zorder=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{scene.dataset}/{scene.scene_id}: best surface under each setting")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8, frameon=False)
    return save_figure(fig, stem)


def plot_appearance_maps(
    maps: Sequence[Appearance], stem: str | Path, title: str = "", luminance_floor: float = 0.35,
    texture_ceiling: float = 0.12,
) -> list[Path]:  # fmt: skip
    """Wall elevations of one scene, one row per wall: relative luminance, texture and the usable mask
    (row up, column along p0 -> p1, 0.1 m cells)."""
    n = max(1, len(maps))
    widths = [max(a.luminance.shape[1], 1) for a in maps] or [1]
    fig, axes = plt.subplots(n, 3, figsize=(12, 0.9 + 1.1 * n), squeeze=False,
                             gridspec_kw={"width_ratios": [1, 1, 1]})  # fmt: skip
    for i, a in enumerate(maps):
        for j, (img, cmap, vmax, name) in enumerate(
            ((a.luminance, "gray", 1.0, "relative luminance"),
             (a.texture, "magma", 2 * texture_ceiling, "texture"),
             (np.where(np.isfinite(a.luminance), a.usable.astype(float), np.nan), "RdYlGn", 1.0, "usable"))
        ):  # fmt: skip
            ax = axes[i, j]
            im = ax.imshow(np.ma.masked_invalid(img), origin="lower", cmap=cmap, vmin=0, vmax=vmax,
                           interpolation="nearest", aspect="equal")  # fmt: skip
            ax.set_xticks([])
            ax.set_yticks([])
            if j == 0:
                ax.set_ylabel(f"wall {i}\n{widths[i] * 0.1:.1f} m", fontsize=7)
            if i == 0:
                ax.set_title(name, fontsize=9)
                fig.colorbar(im, ax=ax, fraction=0.05, pad=0.02)
    fig.suptitle(f"{title} (floor {luminance_floor}, ceiling {texture_ceiling})", fontsize=10)
    return save_figure(fig, stem)


def object_fronts_markdown(objects: pd.DataFrame) -> list[str]:
    """The door and furniture fronts judged against the ground truth's fronts (empty frame: nothing)."""
    if objects is None or objects.empty:
        return []
    return [
        "Door and furniture fronts against the ground truth's fronts (`synth.object_surfaces`): of the"
        " candidate surfaces on segments that are not walls, those on a front with at most 15 % of their area"
        " blocked (precision), and of the fronts with room for the study's image, those some candidate covers"
        " (recall):",
        "",
        markdown_table(objects, list(objects.columns), digits={"precision_pct": 1, "recall_pct": 1}),
        "",
    ]
