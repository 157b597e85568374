"""projscore: where should a robot with a pan-tilt projector stand to project on a wall?

Data flows one way: ``datasets`` (adapters) -> ``ndt`` (VoxelMap) -> ``walls`` + ``reach`` -> the
``score`` package (kernels on ``visibility`` and ``rectangle``; driven as the grid, the single pose and
the live rescoring) -> ``query`` / ``projector`` / ``studies`` -> ``report``.  ``methods`` holds each
scoring method's own algorithm, ``io`` every file, ``cli`` every command (``reproduce`` too).
"""

__version__ = "0.1.0"
