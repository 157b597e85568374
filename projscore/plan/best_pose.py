"""The best projection pose near a point in one scene: from the precomputed grid or by live PSO."""

from __future__ import annotations

from ..config import Config
from ..errors import ConfigError
from ..io.scene_folder import SceneFolder
from ..query import PoseScorerLike, QueryResult, best_pose_grid, best_pose_pso
from .scene import load_reach_if_present, load_scores, load_walls_reach

PSO_EVALUATIONS = 1000
"""Default budget of score evaluations of a PSO query."""


def live_scorer(folder: SceneFolder, cfg: Config):
    """A :class:`~projscore.score.PoseScorer` of the scene (its walls and reach) under ``cfg``."""
    from ..score import PoseScorer  # numba kernels: compiled only when a live score is asked for

    walls, reach = load_walls_reach(folder)
    return PoseScorer(walls, reach, cfg.score, cfg.projector)


def best_pose_near(
    folder: SceneFolder,
    cfg: Config,
    near_xy: tuple[float, float],
    *,
    radius_m: float | None = None,
    method: str | None = None,
    user_xy: tuple[float, float] | None = None,
    max_evaluations: int = PSO_EVALUATIONS,
    scorer: PoseScorerLike | None = None,
) -> QueryResult:
    """The best pose within ``radius_m`` of ``near_xy`` (defaults: ``cfg.query.radius_m``, ``cfg.query.method``).

    ``method`` ``grid`` reads scores.npz, surfaces.parquet and reach.npz;
    ``pso`` scores live from walls and reach (or with ``scorer``), seeded by
    ``cfg.seed``.  ``user_xy`` keeps a user in the robot camera's view
    (:mod:`projscore.query`).  A result with ``found`` False says why in its
    ``message``.
    """
    radius = cfg.query.radius_m if radius_m is None else float(radius_m)
    method = cfg.query.method if method is None else method
    if method == "grid":
        grid, surfaces = load_scores(folder)
        reach = load_reach_if_present(folder)
        return best_pose_grid(grid, surfaces, near_xy, radius, reach, user_xy, cfg.query, cfg.projector)
    if method != "pso":
        raise ConfigError(f"query method must be grid or pso, got {method!r}")
    if scorer is None:
        scorer = live_scorer(folder, cfg)
    return best_pose_pso(
        scorer, near_xy, radius, cfg.query, cfg.projector, cfg.seed, user_xy, max_evaluations
    )
