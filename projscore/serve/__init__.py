"""The HTTP pose service over the live scenes of a run (``projscore serve``), on FastAPI and uvicorn.

:mod:`.models` holds the request and response models (pydantic only: the client imports them without the
scorer); :mod:`.updates` the per-scene append-only log of map updates; :mod:`.state` the scenes held in
memory, each a :class:`~projscore.live.scene.LiveScene` behind a read/write lock with its map version;
:mod:`.app` the FastAPI application.  The HTTP API and its ROS message mapping are in ``docs/serve.md``.
"""
