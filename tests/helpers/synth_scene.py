"""A hand-built synthetic scene description and the small synth settings of the tests."""

from __future__ import annotations

import math

from projscore.config import SynthConfig
from projscore.synth.scene import Opening, Room, SceneDescription, SceneObject, WallFace

SMALL = SynthConfig(image_width_px=48, image_height_px=36, frames_per_camera=6, morphia_points_per_m2=150.0)


def hand_scene() -> SceneDescription:
    """A 4 x 3 x 2.5 m room: a picture (south), a sofa (north), a chair turned 45 deg (east), a window (west)."""
    h = 2.5
    corners = [(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)]
    faces = tuple(
        WallFace(i, 0, corners[i], corners[(i + 1) % 4], 0.2, 0.0, h, i + 1, True) for i in range(4)
    )
    room = Room(0, "living", tuple(corners), 5, 6)
    window = Opening("window", (-0.1, 1.5), (0.0, -1.0), 1.0, 0.9, 2.1, 0.2, 10)
    objects = (
        SceneObject(7, 11, "picture", "box", (1.5, 0.015, 1.5), (1.0, 0.02, 0.6), 0.0, 0, 0),
        SceneObject(8, 6, "sofa", "sofa", (2.0, 2.5, 0.4), (2.0, 0.9, 0.8), math.pi, 0, 2),
        SceneObject(9, 5, "chair", "chair", (3.5, 1.5, 0.45), (0.5, 0.5, 0.9), math.pi / 4, 0, -1),
        SceneObject(10, 9, "window", "pane", (-0.1, 1.5, 1.5), (0.99, 0.03, 1.19), -math.pi / 2, 0, 3),
    )
    return SceneDescription("hand", "scannet", 0, h, (room,), faces, (window,), objects)
