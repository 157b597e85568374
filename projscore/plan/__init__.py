"""Answers for one scene of a run: the best pose near a point, and the projector plan for a pose.

Each function loads the artifacts it needs through :mod:`projscore.io`, calls
the core (:mod:`projscore.query`, :mod:`projscore.score`,
:mod:`projscore.projector`) and returns a result object; the commands
``projscore query`` and ``projscore warp`` only parse options, call one of
them and print.

* :mod:`.scene`: the scene folder of a run and its walls, reach and scores;
* :mod:`.best_pose`: :func:`~.best_pose.best_pose_near` (grid lookup or PSO);
* :mod:`.warp`: :class:`~.warp.WarpResult`, :func:`~.warp.warp_for_pose`,
  :func:`~.warp.warp_near`;
* :mod:`.outputs`: the files of ``projscore warp`` (content image in, five files out).
"""
