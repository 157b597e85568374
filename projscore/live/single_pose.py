"""Single-pose scoring for live queries (PSO): the scorer's result, with less work per evaluation.

:class:`FastPoseScorer` wraps a :class:`~projscore.score.PoseScorer` (the live scene's: its obstacle scenes
are kept across queries and updated with the map, never rebuilt) and returns the same score, wall and image
as ``PoseScorer.score_pose`` (the pose result is canonical: :mod:`projscore.live.scene`), but

* it drops, before any cell is selected or ray cast, the candidate walls whose score bound for the asked
  yaws is 0 with *every* thin cell usable (outside the field of view at every tilt, or no image fits);
  fewer usable cells never raise the bound, so those walls cannot score;
* it computes the image corners, sizes and distance only when asked (the swarm reads the score of every
  evaluation but the surface of the best one only).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..score import (
    PoseScore,
    PoseScorer,
    YawBest,
    _score_bounds,
    empty_yaw_best,
    new_wall_bounds,
)


class LazyPoseScore:
    """Score and wall of one pose; the rest of :class:`~projscore.score.PoseScore` is computed on first use."""

    __slots__ = ("score", "wall_id", "_scorer", "_pose", "_best", "_full")

    def __init__(self, scorer: PoseScorer, pose: tuple[float, float, float], best: YawBest, j: int) -> None:
        self.score = float(best.score[j])
        self.wall_id = int(best.wall[j])
        self._scorer, self._pose = scorer, pose
        self._best = YawBest(*(np.asarray(a)[j : j + 1].copy() for a in best))
        self._full: PoseScore | None = None

    def full(self) -> PoseScore:
        """The complete :class:`PoseScore` (the one ``PoseScorer.score_pose`` gives)."""
        if self._full is None:
            x, y, _yaw = self._pose
            if self.wall_id < 0:
                self._full = PoseScore(0.0, -1, np.full((4, 3), np.nan), 0.0, 0.0, math.nan, math.nan)
            else:
                s = self._scorer.surfaces(x, y, self._best)
                self._full = PoseScore(
                    self.score, self.wall_id, s["corners"][0].copy(), float(s["area_m2"][0]),
                    float(s["diagonal_m"][0]), float(s["distance_m"][0]), float(s["incidence_rad"][0]),
                )  # fmt: skip
        return self._full

    def __getattr__(self, name: str) -> Any:
        return getattr(self.full(), name)


class FastPoseScorer:
    """``score_pose`` / ``score_position`` of a :class:`PoseScorer` for live queries (see the module doc)."""

    def __init__(self, scorer: PoseScorer) -> None:
        self.scorer = scorer
        self.reach = scorer.reach

    def best_per_yaw(self, x: float, y: float, yaw_rad: np.ndarray) -> YawBest:
        """``PoseScorer.best_per_yaw`` on the walls that can score at these yaws."""
        sc = self.scorer
        yaws = np.asarray(yaw_rad, dtype=np.float64).reshape(-1)
        k = yaws.size
        out = empty_yaw_best(k)
        if k == 0 or not sc.reachable(x, y):
            return out
        cand = sc.candidate_walls(x, y)
        if cand.size == 0:
            return out
        cells = sc.cells
        bounds = new_wall_bounds(cand.size, k)
        _score_bounds(cand, cells.thin, cells, float(x), float(y), sc.projector, yaws, sc.rule, bounds)
        cand = cand[(bounds.score_ub > 0).any(axis=1)]
        if cand.size == 0:
            return out
        # From here on: PoseScorer.best_per_yaw's two rounds, on these walls.
        return sc.best_on_walls(x, y, yaws, cand, out)

    def score_position(self, x: float, y: float, yaw_rad: np.ndarray) -> list[LazyPoseScore]:
        yaws = np.asarray(yaw_rad, dtype=np.float64).reshape(-1)
        best = self.best_per_yaw(x, y, yaws)
        return [LazyPoseScore(self.scorer, (x, y, float(yaws[j])), best, j) for j in range(yaws.size)]

    def score_pose(self, x: float, y: float, yaw_rad: float) -> LazyPoseScore:
        return self.score_position(x, y, np.array([yaw_rad], dtype=np.float64))[0]
