"""One projscore process at a time on a run folder: an exclusive lock on ``RUN/.lock``.

The lock is ``fcntl.flock`` on the file, which holds the pid of the process
that has it; the kernel drops it when that process ends in any way (a SIGKILL
too), so a killed run never leaves a stale lock.  A second process gets a
one-line :class:`RunLockedError` naming the first one's pid.  The lock is
re-entrant within a process (a pipeline holds it across its stages, and each
stage takes it again).  On release the file is emptied, so a finished run's
folder holds the same bytes whichever process ran it.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from ..errors import ProjscoreError
from ..io.scene_folder import run_file


class RunLockedError(ProjscoreError):
    """Another process is working on the run folder."""


_HELD: dict[Path, list] = {}
"""Lock file -> [open file, depth] for the locks this process holds."""


@contextlib.contextmanager
def run_lock(run_dir: str | Path) -> Iterator[Path]:
    """Hold the run folder's lock for the ``with`` block (the folder is created if needed)."""
    path = run_file(run_dir, "lock").resolve()
    held = _HELD.get(path)
    if held is not None:
        held[1] += 1
        try:
            yield path
        finally:
            held[1] -= 1
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    fh = open(path, "a+")  # noqa: SIM115 - kept open while the lock is held
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        pid = fh.read().strip() or "unknown"
        fh.close()
        raise RunLockedError(
            f"{Path(run_dir)}: another projscore process (pid {pid}) is working on this run folder; "
            "wait for it to finish or stop it"
        ) from None
    try:
        fh.seek(0)
        fh.truncate()
        fh.write(f"{os.getpid()}\n")
        fh.flush()
        _HELD[path] = [fh, 1]
        yield path
    finally:
        _HELD.pop(path, None)
        with contextlib.suppress(OSError):
            fh.seek(0)
            fh.truncate()
        fh.close()  # closing the file releases the lock
