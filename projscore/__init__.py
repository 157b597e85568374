"""projscore: where should a robot with a pan-tilt projector stand to project on a wall?

The pipeline, one module per stage (data flows one way):
``datasets`` (adapters) -> ``ndt`` (VoxelMap) -> ``walls`` + ``reach`` ->
``score`` (uses ``visibility`` and ``rectangle``) -> ``query`` / ``projector`` /
``studies`` -> ``report``.
"""

__version__ = "0.1.0"
