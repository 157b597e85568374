"""Scoring methods by name: how the walls and the pose scores of a scene are computed.

A :class:`Method` turns the run's config into the config it scores with
(:meth:`Method.configure`: the ablations are one switch each of the paper's
method) and extracts the scene's walls from its voxel map
(:meth:`Method.extract`).  The score itself is always
:class:`projscore.score.PoseScorer` on the method's walls, so methods differ
only in what they name.

``paper`` is the paper's method (today's code path, the default).  Its
artifacts stay where they always were; every other method's live in the
scene's method sub-folder (:mod:`projscore.io.scene_folder`).
"""

from __future__ import annotations

from dataclasses import replace

from ..errors import ConfigError
from ..io.scene_folder import SceneFolder
from .ablations import NO_ANGLE, NO_DISTANCE, NO_OCCLUSION, NO_SEMANTICS, NO_THIN_SET
from .base import Method
from .map2d import MAP2D
from .paper import PAPER
from .surface import APPEARANCE, EYE_HEIGHT, SURFACE_CLASS_METHOD
from .whole_walls import WHOLE_WALLS

METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        PAPER,
        MAP2D,
        NO_SEMANTICS,
        NO_OCCLUSION,
        NO_THIN_SET,
        NO_ANGLE,
        NO_DISTANCE,
        APPEARANCE,
        SURFACE_CLASS_METHOD,
        EYE_HEIGHT,
        WHOLE_WALLS,
    )
}
"""Every scoring method by name."""

DEFAULT_METHOD = PAPER.name
"""The study's reference method (config key ``method``)."""
ANSWER_METHOD = WHOLE_WALLS.name
"""The method ``query``, ``warp`` and ``view`` answer with when neither ``--scoring`` nor the config names
one: it finds more of the free wall than ``paper`` on the real scans and loses nothing measured (README)."""


def answer_method(folder: SceneFolder) -> str:
    """The method a scene answers with when none is named: :data:`ANSWER_METHOD` where the run holds its
    walls for the scene, :data:`DEFAULT_METHOD` where it does not."""
    return ANSWER_METHOD if replace(folder, method=ANSWER_METHOD).has("walls") else DEFAULT_METHOD


def get_method(name: str) -> Method:
    """The method called ``name``; :class:`ConfigError` naming the known ones otherwise."""
    try:
        return METHODS[name]
    except KeyError:
        raise ConfigError(
            f"config key 'method': unknown scoring method {name!r} (known: {', '.join(METHODS)})"
        ) from None


__all__ = ["ANSWER_METHOD", "DEFAULT_METHOD", "METHODS", "Method", "answer_method", "get_method"]
