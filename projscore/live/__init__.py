"""A scene kept in memory while its map changes: scores that follow map updates, and live queries.

:mod:`.changes` holds the cell-change record between two voxel maps; :mod:`.raycast` the batched ray
tests and the geometric dependency of (position, wall cell) rays on changed cells; :mod:`.scene` the
:class:`~.scene.LiveScene` API (load once, ``update(changes)``, ``query(near, radius)``).
"""
