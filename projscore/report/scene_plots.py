"""Top-view diagnostic of one scene (``walls.png``): occupancy, reachability, start, walls, B_other.

Drawn from artifacts only (a :class:`WallSet` and/or a :class:`ReachMap`), so a
person can check the walls and reachability stages at a glance: the
occupancy grid (white free, black occupied, grey unknown), the reachable area
shaded by geodesic metres from the start (star), every wall segment as a line
numbered by its id over its thin cells (dots in the wall's colour) with a tick
along its inward normal, and the B_other cells as small grey points.  For a
method that merges pieces (``wall_merges.json``) the piece ends and the gaps,
bridged or kept, with the reason.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from ..io import atomic_path  # noqa: E402
from ..types import FREE, OCCUPIED, ReachMap, WallSet  # noqa: E402


def _cell_xy(walls: WallSet, ijk: np.ndarray) -> np.ndarray:
    return walls.origin[:2] + (np.asarray(ijk)[:, :2] + 0.5) * walls.voxel_size


def _draw_reach(fig, ax, reach: ReachMap) -> None:
    """Occupancy (white free, grey unknown, black occupied), geodesic cost shading and the start (star)."""
    g = reach.grid
    x0, y0 = g.origin_xy
    extent = (x0, x0 + g.shape[1] * g.resolution, y0, y0 + g.shape[0] * g.resolution)
    base = np.full(g.shape, 1.0)  # unknown
    base[reach.occupancy == FREE] = 0.0
    base[reach.occupancy == OCCUPIED] = 2.0
    ax.imshow(
        base,
        origin="lower",
        extent=extent,
        cmap=ListedColormap(["white", "#bdbdbd", "black"]),
        vmin=0,
        vmax=2,
        interpolation="nearest",
    )
    cost = np.where(np.isfinite(reach.cost_m), reach.cost_m, np.nan)
    if np.isfinite(cost).any():
        im = ax.imshow(
            np.ma.masked_invalid(cost),
            origin="lower",
            extent=extent,
            cmap="viridis",
            alpha=0.55,
            interpolation="nearest",
        )
        fig.colorbar(im, ax=ax, fraction=0.04, pad=0.02, label="geodesic distance from start (m)")
    ax.plot(*reach.start_xy, marker="*", color="red", markersize=16, markeredgecolor="white", zorder=6)


def _draw_walls(ax, walls: WallSet) -> None:
    """B_other cells (grey points), then every wall: thin cells, segment, inward normal tick and id."""
    if len(walls.other_ijk):
        oxy = _cell_xy(walls, walls.other_ijk)
        ax.scatter(oxy[:, 0], oxy[:, 1], s=1.5, color="#7f7f7f", alpha=0.5, linewidths=0, zorder=3)
    colours = plt.get_cmap("tab10")
    for i, w in enumerate(walls.walls):
        col = colours(i % 10)
        txy = np.unique(_cell_xy(walls, w.thin_ijk), axis=0)
        ax.scatter(txy[:, 0], txy[:, 1], s=4, color=col, linewidths=0, zorder=4)
        ax.plot([w.p0[0], w.p1[0]], [w.p0[1], w.p1[1]], color=col, linewidth=2.2, zorder=5)
        mid = 0.5 * (np.asarray(w.p0) + np.asarray(w.p1))
        tip = mid + 0.3 * np.asarray(w.normal)
        ax.plot([mid[0], tip[0]], [mid[1], tip[1]], color=col, linewidth=1.2, zorder=5)
        lab = mid + 0.45 * np.asarray(w.normal)
        ax.text(
            lab[0],
            lab[1],
            str(i),
            color=col,
            fontsize=9,
            weight="bold",
            ha="center",
            va="center",
            zorder=7,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": col, "lw": 0.8},
        )


def _draw_merges(ax, walls: WallSet, merges: list[dict]) -> None:
    """How each wall was put together (``wall_merges.json``): a bar across the wall at each end of its
    pieces; each bridged gap dotted in the wall's colour, each kept gap dashed red, with its reason."""
    colours = plt.get_cmap("tab10")
    for i, rec in enumerate(merges):
        col = colours(i % 10)
        normal = np.asarray(walls.walls[i].normal) if i < len(walls.walls) else np.zeros(2)
        for x0, y0, x1, y1 in rec["pieces"]:
            for end in (np.array([x0, y0]), np.array([x1, y1])):
                a, b = end - 0.12 * normal, end + 0.12 * normal
                ax.plot([a[0], b[0]], [a[1], b[1]], color=col, linewidth=1.0, zorder=6)
        for gap in rec["gaps"]:
            a, b = np.asarray(gap["a"]), np.asarray(gap["b"])
            style = (
                {"color": col, "linestyle": ":"} if gap["bridged"] else {"color": "red", "linestyle": "--"}
            )
            ax.plot([a[0], b[0]], [a[1], b[1]], linewidth=2.4, zorder=6, **style)
            at = 0.5 * (a + b) - 0.35 * normal
            word = gap["reason"] if gap["bridged"] else f"kept: {gap['reason']}"
            ax.text(at[0], at[1], word, color=style["color"], fontsize=7, ha="center", va="center", zorder=7)


def plot_scene_topview(
    path: str | Path,
    walls: WallSet | None,
    reach: ReachMap | None,
    title: str = "",
    dpi: int = 110,
    merges: list[dict] | None = None,
) -> None:
    """Write the top-view PNG to ``path`` (atomically, without a timestamp in the metadata); with
    ``merges`` (``wall_merges.json``) also the pieces and gaps of each wall."""
    fig, ax = plt.subplots(figsize=(8, 7))
    if reach is not None:
        _draw_reach(fig, ax, reach)
    if walls is not None:
        _draw_walls(ax, walls)
        if merges:
            _draw_merges(ax, walls, merges)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    n_walls = 0 if walls is None else len(walls.walls)
    ax.set_title(f"{title}  walls: {n_walls}" if title else f"walls: {n_walls}", fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, metadata={"Software": None})
    plt.close(fig)
