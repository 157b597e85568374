"""The scene as one glTF binary (``.glb``): map cells, walls, floor layers, heat map and a chosen pose.

Node names (``map/cells`` (every cell but the floor- and ceiling-labelled ones:
the floor layers take the floor's place), ``map/ceiling``, ``walls/wall_007``, ``walls/other``,
``floor/occupancy``, ``floor/heatmap``, ``pose/robot``, ``pose/frustum``,
``pose/rectangle``, ``pose/content``: the content drawn
:func:`~projscore.viewer.geometry.content_lift_m` in front of the rectangle, out of the
wall's cells) are the same as the viewer's scene tree,
so a file can be inspected node by node in any glTF viewer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from ..io import write_bytes_atomic
from . import geometry
from .content import SceneContent
from .pose import PoseView

OCCUPANCY_LIFT_M = 0.005
HEATMAP_LIFT_M = 0.012


def scene_geometry(content: SceneContent, pose: PoseView | None, ceiling: bool = True) -> dict[str, object]:
    """Node name -> trimesh geometry of everything drawn (in drawing order)."""
    vmap = content.voxel_map
    rgb = content.cell_rgb("rgb" if vmap.rgb_mean is not None else "semantic")
    centers = content.cell_centers()
    ceil, floor = content.ceiling_mask(), content.floor_mask()
    size = float(vmap.voxel_size)
    body = ~ceil & ~floor
    nodes: dict[str, object] = {"map/cells": geometry.cell_boxes(centers[body], rgb[body], size)}
    if ceiling and ceil.any():
        nodes["map/ceiling"] = geometry.cell_boxes(centers[ceil], rgb[ceil], size)
    for i, wall in enumerate(content.walls.walls):
        nodes[f"walls/wall_{i:03d}"] = geometry.wall_box(wall)
    other = content.walls.other_ijk
    if len(other):
        other_centers = content.walls.origin + (other.astype(np.float64) + 0.5) * float(
            content.walls.voxel_size
        )
        grey = np.full((len(other), 3), 120, np.uint8)
        nodes["walls/other"] = geometry.cell_boxes(other_centers, grey, 0.5 * size)
    nodes["floor/occupancy"] = geometry.floor_quad(content.floor_layer(), content.floor_z + OCCUPANCY_LIFT_M)
    nodes["floor/heatmap"] = geometry.floor_quad(content.heat_layer(), content.floor_z + HEATMAP_LIFT_M)
    if pose is not None:
        nodes.update(pose_geometry(content, pose))
    return nodes


def pose_geometry(content: SceneContent, pose: PoseView) -> dict[str, object]:
    """The robot, the projector frustum, the rectangle's outline and the content on the wall."""
    plan, pc = pose.plan, content.config.projector
    x, y, heading = plan.robot_pose
    eye = plan.projector_to_map[:3, 3]
    radius = float(content.reach.robot_radius_m)
    lift = geometry.content_lift_m(content.voxel_map.voxel_size)
    return {
        "pose/robot": geometry.robot(x, y, heading, content.floor_z, radius, float(pc.height_m)),
        "pose/frustum": geometry.line_set(
            geometry.frustum_segments(eye, pose.image_corners_m), geometry.FRUSTUM_RGBA
        ),
        "pose/rectangle": geometry.line_set(
            geometry.outline_segments(plan.rect_corners_m), geometry.RECTANGLE_RGBA
        ),
        "pose/content": geometry.textured_quad(
            geometry.lifted_toward(plan.content_corners_m, eye, lift), pose.content
        ),
    }


def scene_glb(content: SceneContent, pose: PoseView | None, ceiling: bool = True) -> trimesh.Scene:
    """A :class:`trimesh.Scene` with one node per entry of :func:`scene_geometry`."""
    scene = trimesh.Scene()
    for name, geom in scene_geometry(content, pose, ceiling).items():
        scene.add_geometry(geom, node_name=name, geom_name=name)
    return scene


def export_glb(path: str | Path, content: SceneContent, pose: PoseView | None, ceiling: bool = True) -> int:
    """Write the scene to ``path`` (atomically) as a glTF binary; return its size in bytes."""
    data = scene_glb(content, pose, ceiling).export(file_type="glb")
    write_bytes_atomic(path, data)
    return len(data)
