"""``preview.png`` of ``projscore warp``: the wall as the projector sees it, with the content on it.

The image plane is the projector's frame (its full resolution, drawn at the
projector's aspect ratio).  Drawn in order: the thin cells of the target wall
(light grey squares), the thin cells of the other walls (darker grey), the
other occupied cells in view (B_other, small dark red points: furniture,
pictures, anything that is not wall), the warped frame blended on top (where
the content is), the target rectangle's outline (green) and the projector image
border.  Cells behind the target wall's plane are left out and wall cells
are painted far to near, a cheap stand-in for occlusion.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from ..io import atomic_path  # noqa: E402
from ..projector import ProjectionPlan, project_points, warp_content  # noqa: E402
from ..types import Wall, WallSet  # noqa: E402


def wall_cell_quads(wall: Wall, origin: np.ndarray, voxel_size: float) -> np.ndarray:
    """(n, 4, 3) the wall-plane squares of a wall's thin cells (one voxel edge wide and high)."""
    p0 = np.asarray(wall.p0, dtype=np.float64)
    d = np.asarray(wall.p1, dtype=np.float64) - p0
    t = d / np.linalg.norm(d)
    centres = np.asarray(origin) + (np.asarray(wall.thin_ijk, dtype=np.float64) + 0.5) * voxel_size
    u = (centres[:, :2] - p0) @ t
    z = centres[:, 2]
    h = 0.5 * voxel_size
    quads = []
    for du, dz in ((-h, -h), (h, -h), (h, h), (-h, h)):
        xy = p0 + np.outer(u + du, t)
        quads.append(np.column_stack([xy, z + dz]))
    return np.stack(quads, axis=1)


def _front_of_target(points: np.ndarray, plan: ProjectionPlan, margin_m: float) -> np.ndarray:
    """(N,) bool: points on the projector's side of the target wall plane (others are hidden by it)."""
    c = plan.surface_corners_m
    normal = np.cross(c[1] - c[0], c[3] - c[0])
    normal /= np.linalg.norm(normal)
    eye = plan.projector_to_map[:3, 3]
    if (eye - c[0]) @ normal < 0:
        normal = -normal
    return (points - c[0]) @ normal > -margin_m


def _draw_scene(ax, plan: ProjectionPlan, walls: WallSet, wall_id: int) -> None:
    """Wall cells far to near (painter's order), then the other occupied cells in view."""
    w, h = plan.projector_size_px
    vs = walls.voxel_size
    quads, colours = [], []
    for i, wall in enumerate(walls.walls):
        q = wall_cell_quads(wall, walls.origin, vs)
        if i != wall_id and len(q):
            q = q[_front_of_target(q.mean(axis=1), plan, 0.5 * vs)]
        quads.append(q)
        colours += ["#d9d9d9" if i == wall_id else "#6f6f6f"] * len(q)
    if quads:
        allq = np.concatenate(quads)
        colours_arr = np.array(colours)
        if len(allq):
            px, depth = project_points(allq.reshape(-1, 3), plan.projector_to_map, plan.k_matrix)
            px, depth = px.reshape(-1, 4, 2), depth.reshape(-1, 4)
            ok = np.all(depth > 0, axis=1)
            ok &= (px[..., 0].max(1) > -0.5) & (px[..., 0].min(1) < w)
            ok &= (px[..., 1].max(1) > -0.5) & (px[..., 1].min(1) < h)
            order = np.argsort(-depth.mean(axis=1)[ok], kind="stable")
            sel_px, sel_col = px[ok][order], colours_arr[ok][order]
            # Edges in the face colour close the anti-aliasing seams between neighbouring cells.
            ax.add_collection(
                PolyCollection(sel_px, facecolors=sel_col, edgecolors=sel_col, linewidths=0.4, zorder=1)
            )
    other = np.asarray(walls.other_ijk)
    if len(other):
        centres = np.asarray(walls.origin) + (other.astype(np.float64) + 0.5) * vs
        centres = centres[_front_of_target(centres, plan, 0.5 * vs)]
        px, depth = project_points(centres, plan.projector_to_map, plan.k_matrix)
        keep = (depth > 0) & (px[:, 0] >= -0.5) & (px[:, 0] < w) & (px[:, 1] >= -0.5) & (px[:, 1] < h)
        ax.scatter(px[keep, 0], px[keep, 1], s=6, c="#b22222", linewidths=0, zorder=2, label="other cells")


def render_warp_preview(
    path: str | Path,
    plan: ProjectionPlan,
    warped: np.ndarray,
    walls: WallSet | None = None,
    wall_id: int = -1,
    title: str = "",
    dpi: int = 100,
) -> None:
    """Write the preview PNG (atomically, no timestamp in the metadata)."""
    w, h = plan.projector_size_px
    fig_w = 9.6
    fig, ax = plt.subplots(figsize=(fig_w, fig_w * h / w + 0.5))
    ax.set_facecolor("black")
    if walls is not None:
        _draw_scene(ax, plan, walls, wall_id)
    img = np.asarray(warped)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    step = max(1, int(round(w / 960)))  # half resolution is plenty for a preview
    small = img[::step, ::step, :3][..., ::-1].astype(np.float32) / 255.0  # BGR (OpenCV) -> RGB
    # Where the content is (black content pixels included): the warp of an all-ones image.
    ones = np.ones((plan.content_size_px[1], plan.content_size_px[0]), np.float32)
    lit = warp_content(ones, plan)[::step, ::step].astype(np.float32)
    rgba = np.dstack([small, 0.85 * lit])
    ax.imshow(rgba, extent=(-0.5, w - 0.5, h - 0.5, -0.5), interpolation="nearest", zorder=3)
    rect = np.vstack([plan.rect_corners_px, plan.rect_corners_px[:1]])
    ax.plot(rect[:, 0], rect[:, 1], color="#2ca02c", lw=1.5, zorder=4, label="target rectangle")
    ax.plot([-0.5, w - 0.5, w - 0.5, -0.5, -0.5], [-0.5, -0.5, h - 0.5, h - 0.5, -0.5], color="white", lw=1)
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("projector u (px)")
    ax.set_ylabel("projector v (px)")
    ax.set_title(
        title
        or f"pan {np.degrees(plan.pan_rad):.1f} deg, tilt {np.degrees(plan.tilt_rad):.1f} deg, "
        f"{plan.mm_per_px:.2f} mm/px"
    )
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, metadata={"Software": None})
    plt.close(fig)
