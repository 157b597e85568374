"""Beyond the paper: how a surface looks, surfaces that are not walls, where people look.

Each is the paper's method with one setting on (:mod:`projscore.appearance`,
``walls.surface_classes``, ``score.eye_height_m``), so the method comparison
shows each next to ``paper``.
"""

from __future__ import annotations

from .base import Method

SURFACE_CLASSES = ("wall", "door", "cabinet", "bookshelf", "dresser", "refrigerator")
"""The surface kinds of ``surface-classes``: walls, closed doors and the large vertical furniture faces."""

APPEARANCE = Method(
    "appearance",
    "surfaces judged by their look: dark or patterned cells cannot hold the image, the score is scaled by"
    " the image's mean suitability",
    {"walls": {"store_colours": True}, "score": {"appearance": True}},
)
SURFACE_CLASS_METHOD = Method(
    "surface-classes",
    "closed doors and wardrobe, cabinet, bookshelf and refrigerator fronts are surfaces too",
    {"walls": {"surface_classes": SURFACE_CLASSES}},
)
EYE_HEIGHT = Method(
    "eye-height",
    "seated viewers: the score falls as the image centre leaves 1.2 m above the floor by more than 0.3 m",
    {"score": {"eye_height_m": 1.2}},
)
