"""``paper``: the paper's method (Algorithm 1 walls on the 3D semantic map, the score of 3.1.3)."""

from __future__ import annotations

from .base import Method

PAPER = Method("paper", "the paper's method: walls from the 3D semantic NDT map, full score")
