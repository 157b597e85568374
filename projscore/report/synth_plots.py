"""Pictures of synthetic scenes: a labelled top view and a ray-cast view of the mesh (PNG).

The top view draws the rooms' wall faces (outer walls thicker), doors, doorways
and windows, every object's footprint coloured and named by class, and shades
each wall by its ground-truth free fraction.  The rendered view ray casts the
scene mesh with Open3D from a free position in the largest room, coloured by
NYU40 class and shaded by the angle of incidence.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import open3d as o3d  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from ..io import atomic_path  # noqa: E402
from ..studies.synth_scenes import ProfileScene  # noqa: E402
from ..synth.ground_truth import scene_truth  # noqa: E402
from ..synth.mesh import SceneMesh, build_mesh  # noqa: E402
from ..synth.scene import SceneDescription  # noqa: E402
from ..synth.writers import camera_trajectories, class_colours  # noqa: E402


def render_view(
    sm: SceneMesh,
    position_m: np.ndarray,
    yaw_rad: float,
    pitch_rad: float = -0.2,
    width_px: int = 320,
    height_px: int = 240,
    hfov_rad: float = math.radians(80.0),
) -> np.ndarray:
    """(H, W, 3) uint8 image of the mesh from a pinhole camera; class colours, incidence shading."""
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(sm.mesh.vertices, dtype=np.float32)),
        o3d.core.Tensor(np.asarray(sm.mesh.faces, dtype=np.uint32)),
    )
    f = 0.5 * width_px / math.tan(0.5 * hfov_rad)
    u = np.arange(width_px) + 0.5 - 0.5 * width_px
    v = 0.5 * height_px - (np.arange(height_px) + 0.5)
    uu, vv = np.meshgrid(u, v)
    cy, sy, cp, sp = math.cos(yaw_rad), math.sin(yaw_rad), math.cos(pitch_rad), math.sin(pitch_rad)
    forward = np.array([cp * cy, cp * sy, sp])
    right = np.array([sy, -cy, 0.0])
    up = np.cross(right, forward)
    d = forward[None] * f + uu.reshape(-1, 1) * right[None] + vv.reshape(-1, 1) * up[None]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rays = np.hstack([np.repeat(np.asarray(position_m, dtype=np.float64)[None], len(d), 0), d]).astype(
        np.float32
    )
    hit = scene.cast_rays(o3d.core.Tensor(rays))
    prim = hit["primitive_ids"].numpy().astype(np.int64)
    normals = hit["primitive_normals"].numpy()
    ok = prim != np.iinfo(np.uint32).max
    img = np.full((len(d), 3), 255, dtype=np.float64)
    col = class_colours(sm.face_semantic[prim[ok]], sm.face_instance[prim[ok]]).astype(np.float64)
    shade = 0.45 + 0.55 * np.abs(np.sum(normals[ok] * d[ok], axis=1))
    img[ok] = col * shade[:, None]
    return np.clip(img, 0, 255).astype(np.uint8).reshape(height_px, width_px, 3)


def render_points(
    xyz: np.ndarray,
    rgb: np.ndarray,
    position_m: np.ndarray,
    yaw_rad: float,
    pitch_rad: float = -0.2,
    width_px: int = 320,
    height_px: int = 240,
    hfov_rad: float = math.radians(80.0),
    splat_m: float = 0.06,
) -> np.ndarray:
    """(H, W, 3) uint8 z-buffered splat image of points (N, 3) with colours (N, 3) from a pinhole camera."""
    cy, sy, cp, sp = math.cos(yaw_rad), math.sin(yaw_rad), math.cos(pitch_rad), math.sin(pitch_rad)
    forward = np.array([cp * cy, cp * sy, sp])
    right = np.array([sy, -cy, 0.0])
    up = np.cross(right, forward)
    rel = np.asarray(xyz, dtype=np.float64) - np.asarray(position_m)
    z = rel @ forward
    front = z > 0.1
    rel, z, rgb = rel[front], z[front], np.asarray(rgb)[front]
    f = 0.5 * width_px / math.tan(0.5 * hfov_rad)
    col = np.floor(0.5 * width_px + f * (rel @ right) / z).astype(np.int64)
    row = np.floor(0.5 * height_px - f * (rel @ up) / z).astype(np.int64)
    # Splats about ``splat_m`` wide, so that a surface sampled every few cm looks closed and hides what is behind.
    size = np.clip(np.ceil(f * splat_m / z), 1, 8).astype(np.int64)
    depth = np.full(height_px * width_px, np.inf)
    owner = np.full(height_px * width_px, -1, np.int64)
    offsets = [(dr, dc) for dr in range(8) for dc in range(8)]
    for pass_ in (0, 1):
        for dr, dc in offsets:
            sel = (size > dr) & (size > dc)
            r, c = row[sel] + dr - size[sel] // 2, col[sel] + dc - size[sel] // 2
            ok = (r >= 0) & (r < height_px) & (c >= 0) & (c < width_px)
            pix = r[ok] * width_px + c[ok]
            zz = z[sel][ok]
            if pass_ == 0:
                np.minimum.at(depth, pix, zz)
            else:
                win = zz <= depth[pix]
                owner[pix[win]] = np.flatnonzero(sel)[ok][win]
    img = np.full((height_px * width_px, 3), 255, dtype=np.uint8)
    hit = owner >= 0
    img[hit] = rgb[owner[hit]]
    return img.reshape(height_px, width_px, 3)


def _view_pose(scene: SceneDescription) -> tuple[np.ndarray, float]:
    """A free position in the largest room, far from its centre, looking at the centre."""
    room = max(scene.rooms, key=lambda r: r.area_m2())
    one = SceneDescription(
        scene.scene_id, scene.profile, scene.seed, scene.ceiling_height_m, (room,), scene.faces,
        scene.openings, scene.objects,
    )  # fmt: skip
    pos, _ = camera_trajectories(one, np.random.default_rng(scene.seed), 60)
    centre = np.asarray(room.polygon).mean(0)
    if not pos:
        return np.array([centre[0], centre[1], 1.6]), 0.0
    p = pos[0]
    far = p[np.argmax(np.linalg.norm(p[:, :2] - centre, axis=1))].copy()
    far[2] = 1.7
    yaw = math.atan2(centre[1] - far[1], centre[0] - far[0])
    return far, yaw


def draw_top_view(ax, scene: SceneDescription) -> None:
    """Rooms, walls shaded by free fraction, openings and labelled object footprints."""
    truths = {t.face.id: t for t in scene_truth(scene)}
    for room in scene.rooms:
        poly = np.asarray(room.polygon)
        ax.add_patch(Polygon(poly, closed=True, facecolor="#f4f1ea", edgecolor="none", zorder=0))
        c = poly.mean(0)
        ax.text(c[0], c[1], room.kind, ha="center", va="center", fontsize=7, color="#999999", zorder=1)
    cmap = plt.get_cmap("RdYlGn")
    for f in scene.faces:
        frac = float(truths[f.id].mask.mean()) if truths[f.id].mask.size else 0.0
        ax.plot(*np.array([f.p0, f.p1]).T, color=cmap(frac), lw=3.5 if f.exterior else 2.2, zorder=2)
    for op in scene.openings:
        c, d = np.asarray(op.center_xy), np.asarray(op.direction)
        seg = np.array([c - d * op.width_m / 2, c + d * op.width_m / 2])
        colour = {"window": "#3b8fd9", "door": "#8a5a2b", "doorway": "#ffffff"}[op.kind]
        ax.plot(*seg.T, color=colour, lw=4.0, zorder=3, solid_capstyle="butt")
    base = class_colours(np.arange(41), np.zeros(41, np.int64)) / 255.0
    for o in scene.objects:
        if o.shape in ("pane",):
            continue
        fp = o.footprint()
        ax.add_patch(
            Polygon(fp, closed=True, facecolor=base[o.nyu40], edgecolor="k", lw=0.4, alpha=0.9, zorder=4)
        )
        if o.shape != "door_leaf":
            c = fp.mean(0)
            ax.text(c[0], c[1], o.name, fontsize=4.5, ha="center", va="center", zorder=5)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.tick_params(labelsize=6)


def scene_figure(scene: SceneDescription, path: Path, title: str = "", points=None) -> None:
    """Write a PNG with the top view and one rendered view of ``scene``.

    With ``points`` (:class:`~projscore.types.LabelledPoints` as an adapter read
    the written scan) a third panel shows that scan from the same camera,
    coloured by its labels, so noise, holes and wrong labels are visible.
    """
    sm = build_mesh(scene)
    pos, yaw = _view_pose(scene)
    img = render_view(sm, pos, yaw)
    n = 2 if points is None else 3
    ratios = [1.15, 1] if points is None else [1.15, 1, 1]
    fig, axes = plt.subplots(1, n, figsize=(5 * n, 4.6), gridspec_kw={"width_ratios": ratios})
    if points is not None:
        colours = class_colours(points.semantic.astype(np.int64), points.instance.astype(np.int64))
        axes[2].imshow(render_points(points.xyz, colours, pos, yaw))
        axes[2].set_axis_off()
        axes[2].set_title(
            f"the scan as the {points.source} adapter reads it ({len(points)} points)", fontsize=7
        )
    draw_top_view(axes[0], scene)
    axes[0].plot(pos[0], pos[1], marker="^", color="k", ms=6, zorder=6)
    axes[0].arrow(
        pos[0], pos[1], 0.6 * math.cos(yaw), 0.6 * math.sin(yaw), head_width=0.12, color="k", zorder=6
    )
    axes[0].set_title("top view (walls: red = blocked, green = free projection area)", fontsize=7)
    axes[1].imshow(img)
    axes[1].set_axis_off()
    axes[1].set_title("ray-cast view (triangle = camera)", fontsize=7)
    area = sum(r.area_m2() for r in scene.rooms)
    fig.suptitle(
        title
        or f"{scene.profile}: {scene.scene_id}, {len(scene.rooms)} rooms, {area:.0f} m², "
        f"{len(scene.objects)} objects",
        fontsize=9,
    )
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)


def write_profile_pictures(scenes: Sequence[ProfileScene], folder: Path) -> list[Path]:
    """One PNG per profile scene as ``folder/<profile>_<scene_id>.png``; return the paths.

    ``scenes`` come from :func:`projscore.studies.synth_scenes.profile_scenes`;
    a scene that carries its scan's points gets the third panel.
    """
    written = []
    for ps in scenes:
        path = Path(folder) / f"{ps.profile}_{ps.scene_id}.png"
        scene_figure(ps.scene, path, points=ps.points)
        written.append(path)
    return written
