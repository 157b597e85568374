"""The scene in 3D: an interactive browser viewer (viser) and a glTF binary export (trimesh).

Both read the run only through :class:`~projscore.io.scene_folder.SceneFolder`
(:mod:`.content`), compute poses with the core (:mod:`.pose`) and share the
scene's geometry (:mod:`.geometry`); :mod:`.app` serves the viewer,
:mod:`.export` writes the ``.glb`` and :mod:`.browser` drives the viewer in a
headless Chromium (screenshots, clicks) for the tests and the README images.
"""

from __future__ import annotations

from .content import SceneContent, load_scene_content, scene_folder_of
from .pose import PoseView, find_pose, pose_view

__all__ = ["PoseView", "SceneContent", "find_pose", "load_scene_content", "pose_view", "scene_folder_of"]
