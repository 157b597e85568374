"""Meshes and line sets of the scene as :mod:`trimesh` objects, shared by the viewer and the GLB export."""

from __future__ import annotations

import math

import numpy as np
import trimesh
from PIL import Image

from ..types import Wall
from .content import FloorImage

WALL_THICKNESS_M = 0.03
WALL_RGBA = (150, 160, 190, 255)
ROBOT_RGBA = (40, 40, 48, 255)
FRUSTUM_RGBA = (250, 200, 30, 255)
RECTANGLE_RGBA = (255, 60, 200, 255)

_UNIT_BOX = trimesh.creation.box(extents=(1.0, 1.0, 1.0))


def cell_boxes(centers: np.ndarray, rgb: np.ndarray, size_m: float) -> trimesh.Trimesh:
    """One mesh of axis-aligned cubes of edge ``size_m`` at (M, 3) ``centers``, coloured (M, 3) ``rgb``."""
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    verts = _UNIT_BOX.vertices[None] * size_m + centers[:, None]  # (M, 8, 3)
    nv = len(_UNIT_BOX.vertices)
    faces = _UNIT_BOX.faces[None] + (np.arange(len(centers)) * nv)[:, None, None]
    rgba = np.concatenate([np.asarray(rgb, np.uint8), np.full((len(centers), 1), 255, np.uint8)], axis=1)
    return trimesh.Trimesh(
        verts.reshape(-1, 3),
        faces.reshape(-1, 3),
        vertex_colors=np.repeat(rgba, nv, axis=0),
        process=False,
    )


def wall_transform(wall: Wall) -> np.ndarray:
    """(4, 4) frame of a wall box: x along p0 -> p1, y the normal, z up; origin at the box centre."""
    p0, p1 = np.asarray(wall.p0, dtype=np.float64), np.asarray(wall.p1, dtype=np.float64)
    angle = math.atan2(p1[1] - p0[1], p1[0] - p0[0])
    mid = 0.5 * (p0 + p1)
    out = trimesh.transformations.rotation_matrix(angle, (0.0, 0.0, 1.0))
    out[:3, 3] = (mid[0], mid[1], 0.5 * (wall.z_min + wall.z_max))
    return out


def wall_box(wall: Wall, rgba: tuple[int, int, int, int] = WALL_RGBA) -> trimesh.Trimesh:
    """A thin box over the wall segment from ``z_min`` to ``z_max``."""
    extents = (max(wall.length_m, 1e-3), WALL_THICKNESS_M, max(wall.z_max - wall.z_min, 1e-3))
    box = trimesh.creation.box(extents=extents, transform=wall_transform(wall))
    box.visual.face_colors = rgba
    return box


def textured_quad(corners: np.ndarray, image_rgb: np.ndarray) -> trimesh.Trimesh:
    """A two-sided quad over (4, 3) corners (bottom-left, bottom-right, top-right, top-left of the image)."""
    corners = np.asarray(corners, dtype=np.float64).reshape(4, 3)
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    material = trimesh.visual.material.PBRMaterial(
        baseColorTexture=Image.fromarray(np.ascontiguousarray(image_rgb)),
        doubleSided=True,
        metallicFactor=0.0,
        roughnessFactor=1.0,
    )
    return trimesh.Trimesh(
        corners,
        np.array([[0, 1, 2], [0, 2, 3]]),
        visual=trimesh.visual.TextureVisuals(uv=uv, material=material),
        process=False,
    )


def floor_corners(layer: FloorImage, z_m: float) -> np.ndarray:
    """(4, 3) bottom-left, bottom-right, top-right, top-left of a floor image at height ``z_m``."""
    x0, y0, x1, y1 = (
        layer.x_min_m,
        layer.y_min_m,
        layer.x_min_m + layer.width_m,
        layer.y_min_m + layer.height_m,
    )
    return np.array([[x0, y0, z_m], [x1, y0, z_m], [x1, y1, z_m], [x0, y1, z_m]])


def floor_quad(layer: FloorImage, z_m: float) -> trimesh.Trimesh:
    """A floor image as a textured quad at height ``z_m`` (nearest-pixel look kept by upsampling)."""
    rgba = layer.rgba
    scale = max(1, 512 // max(rgba.shape[:2]))
    rgba = np.repeat(np.repeat(rgba, scale, axis=0), scale, axis=1)
    return textured_quad(floor_corners(layer, z_m), rgba)


def robot(
    x: float, y: float, heading_rad: float, floor_z: float, radius_m: float, mast_m: float
) -> trimesh.Trimesh:
    """The robot: a base disc of ``radius_m``, a mast up to the projector and a nose toward the heading."""
    base = trimesh.creation.cylinder(radius=radius_m, height=0.25, sections=32)
    base.apply_translation((0.0, 0.0, 0.125))
    mast = trimesh.creation.cylinder(radius=0.03, height=mast_m, sections=12)
    mast.apply_translation((0.0, 0.0, 0.5 * mast_m))
    nose = trimesh.creation.box(extents=(0.5 * radius_m, 0.08, 0.08))
    nose.apply_translation((0.9 * radius_m, 0.0, 0.25))
    body = trimesh.util.concatenate([base, mast, nose])
    pose = trimesh.transformations.rotation_matrix(heading_rad, (0.0, 0.0, 1.0))
    pose[:3, 3] = (x, y, floor_z)
    body.apply_transform(pose)
    body.visual.face_colors = ROBOT_RGBA
    return body


def lifted_toward(corners: np.ndarray, eye: np.ndarray, lift_m: float) -> np.ndarray:
    """(4, 3) a planar quad moved ``lift_m`` along its normal toward ``eye`` (out of the wall's cells)."""
    quad = np.asarray(corners, dtype=np.float64).reshape(4, 3)
    normal = np.cross(quad[1] - quad[0], quad[3] - quad[0])
    normal /= np.linalg.norm(normal)
    if float(normal @ (np.asarray(eye, dtype=np.float64) - quad.mean(axis=0))) < 0:
        normal = -normal
    return quad + lift_m * normal


def content_lift_m(voxel_size_m: float) -> float:
    """How far the content is drawn in front of its rectangle: past the faces of the wall's cells."""
    return 1.5 * float(voxel_size_m)


def frustum_segments(eye: np.ndarray, image_corners: np.ndarray) -> np.ndarray:
    """(8, 2, 3) segments: eye to each lit corner, and the lit quad's outline."""
    eye = np.asarray(eye, dtype=np.float64).reshape(3)
    quad = np.asarray(image_corners, dtype=np.float64).reshape(4, 3)
    rays = np.stack([np.broadcast_to(eye, (4, 3)), quad], axis=1)
    loop = np.stack([quad, np.roll(quad, -1, axis=0)], axis=1)
    return np.concatenate([rays, loop])


def outline_segments(corners: np.ndarray) -> np.ndarray:
    """(4, 2, 3) segments of a closed quad."""
    quad = np.asarray(corners, dtype=np.float64).reshape(4, 3)
    return np.stack([quad, np.roll(quad, -1, axis=0)], axis=1)


def line_set(segments: np.ndarray, rgba: tuple[int, int, int, int]) -> trimesh.path.Path3D:
    """A :class:`trimesh.path.Path3D` of (n, 2, 3) segments in one colour."""
    segments = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3)
    path = trimesh.load_path(segments)
    path.colors = np.tile(np.asarray(rgba, np.uint8), (len(path.entities), 1))
    return path
