"""The ablations of ``paper``: each turns off one part of the method with one config switch."""

from __future__ import annotations

from .base import Method

NO_SEMANTICS = Method(
    "no-semantics",
    "every vertical planar structure is a wall candidate (pictures, doors, TVs, windows, cabinet fronts)",
    {"walls": {"semantics": False}},
)
NO_OCCLUSION = Method(
    "no-occlusion",
    "no visibility test: wall cells behind obstacles are usable",
    {"score": {"occlusion": False}},
)
NO_THIN_SET = Method(
    "no-thin-set",
    "Algorithm 1 without the B_thin refit: the thick RANSAC set is the wall surface",
    {"walls": {"thin_refit": False}},
)
NO_ANGLE = Method("no-angle", "no incidence-angle term in the score", {"score": {"angle_term": False}})
NO_DISTANCE = Method(
    "no-distance",
    "no distance term in the score (as with an auto-focus projector: no focus range either)",
    {"score": {"autofocus": True}},
)
