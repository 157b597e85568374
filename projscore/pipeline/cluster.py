"""The Dask side of the batch engine: local clusters set up for throughput, remote schedulers, Ctrl-C.

:class:`DaskSession` holds one client for one or more stages: a local cluster of
single-threaded worker processes (:data:`LOCAL_CLUSTER_SETTINGS`, forked from a
server that has imported the stage already on Linux: :func:`_start_method`) or
an existing scheduler.  After Ctrl-C the local workers are killed at once
(:func:`_stop_local_workers`).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import traceback
from collections.abc import Iterator
from typing import Any

from ..errors import ProjscoreError

LOCAL_ALLOWED_FAILURES = 0
"""Dask's own retries after a worker death on a local cluster (its count also blames queued jobs)."""
INTERRUPT_CLOSE_S = 2.0
"""After Ctrl-C, how long the client and the local cluster may take to close (their workers are killed)."""
SCHEDULER_TIMEOUT_S = 10.0
"""How long to wait for a remote scheduler to answer, and for it to have at least one worker (x6)."""


def last_line(err: BaseException) -> str:
    """The last line of an exception's text (``Type: message``)."""
    return traceback.format_exception_only(type(err), err)[-1].strip()


LOCAL_CLUSTER_SETTINGS: dict[str, Any] = {
    "distributed.scheduler.allowed-failures": LOCAL_ALLOWED_FAILURES,
    # Dask sets MALLOC_TRIM_THRESHOLD_ in its workers; that turns off glibc's adaptive mmap
    # threshold and makes numpy-heavy stages ~1.6x slower than in this process (measured).
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    # The statistical profiler samples the running job's stack every 10 ms and takes the GIL to do
    # it: scoring three synthetic scenes took ~7 % longer with it (measured, benchmarks/README.md).
    "distributed.worker.profile.enabled": False,
    # Housekeeping timers wake every process (the scheduler and nannies run in this one): at their
    # defaults an idle 2-worker cluster used ~10 % of one core, ~1.5 % at these (measured over 10 s).
    "distributed.admin.tick.interval": "1s",  # only times event-loop stalls for a log warning
    "distributed.admin.system-monitor.interval": "5s",  # dashboard figures
    "distributed.worker.memory.monitor-interval": "1s",  # memory limits still act within a second
}
"""Dask settings of the local cluster (a remote cluster keeps its own)."""


def _start_method(stage_module: str | None) -> dict[str, Any]:
    """Start local workers by forking a clean server process that has imported the stage already.

    ``spawn`` (Dask's default) makes each worker import projscore, Open3D and numba itself and
    run a full interpreter shutdown at the end; the fork server imports them once, in a process
    with no threads of ours, and its children start ready and exit at once.
    """
    import multiprocessing

    if not sys.platform.startswith("linux") or "forkserver" not in multiprocessing.get_all_start_methods():
        return {}  # elsewhere Dask's spawn: forking after Open3D has been imported is Linux-tested only
    import dask
    from distributed.utils import get_mp_context

    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
        ctx = get_mp_context()  # Dask's own preload list is set here, once per process ...
    # ... and ours replaces it (it has no effect once the server runs, e.g. a second cluster).
    # Each child still runs the main script again, as spawned ones do: the projscore entry point
    # imports only the command it runs (projscore.cli), so that is cheap.
    if stage_module and stage_module != "__main__":
        ctx.set_forkserver_preload(["distributed", stage_module])
    _start_fork_server()
    return {"distributed.worker.multiprocessing-method": "forkserver"}


def _start_fork_server() -> None:
    """Start the fork server (if not running) as Dask would start a worker, but deaf to Ctrl-C.

    Its environment has Dask's pre-spawn variables (``OMP_NUM_THREADS=1`` and the like), which
    libraries read once, when the server imports them.  SIGINT is ignored by it and so by its
    worker children: Ctrl-C reaches the whole process group, this process kills the workers
    (:func:`_stop_local_workers`), and a server hearing it mid-import would print a traceback.
    """
    import multiprocessing.forkserver
    import signal
    import threading

    import dask

    if threading.current_thread() is not threading.main_thread():
        return  # signal dispositions can only be changed from the main thread; Dask starts it later
    # Set here as Dask's nanny sets them here itself a moment later, for good (a variable the user
    # has set wins), so there is nothing to restore.
    pre_spawn = dask.config.get("distributed.nanny.pre-spawn-environ")
    os.environ.update({k: os.environ.get(k, str(v)) for k, v in pre_spawn.items() if v is not None})
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        multiprocessing.forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def dask_client(n_workers: int, address: str | None, stage_module: str | None = None) -> Iterator[Any]:
    import dask
    from dask.distributed import Client, LocalCluster

    if address:
        try:
            client = Client(address, timeout=SCHEDULER_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError) as err:
            raise ProjscoreError(
                f"cannot connect to the Dask scheduler at {address}: {last_line(err)}"
            ) from None
        try:
            try:
                client.wait_for_workers(1, timeout=6 * SCHEDULER_TIMEOUT_S)
            except (OSError, TimeoutError):
                raise ProjscoreError(f"the Dask scheduler at {address} has no workers") from None
            yield client
        finally:
            client.close()
        return
    # The settings hold for the cluster's whole life: a worker that died is restarted with them too.
    with dask.config.set(LOCAL_CLUSTER_SETTINGS), dask.config.set(_start_method(stage_module)):
        # Started empty, with its client, and then scaled: a Ctrl-C while the workers start meets no
        # half-made client (whose clean-up would wait 60 s).
        cluster = LocalCluster(
            n_workers=0,
            processes=True,
            threads_per_worker=1,
            dashboard_address=None,
            # No dashboard; its small HTTP server on a free port, not the busy default 8787.
            scheduler_kwargs={"dashboard_address": ":0"},
            silence_logs=logging.CRITICAL,  # a killed worker is reported per scene, not as log noise
        )
        interrupted = False
        quiet: dict[str, int] = {}
        try:
            client = Client(cluster, set_as_default=False)
            try:
                cluster.scale(n_workers)
                try:
                    client.wait_for_workers(n_workers, timeout=6 * SCHEDULER_TIMEOUT_S)
                except TimeoutError:
                    raise ProjscoreError(
                        f"the local Dask cluster did not start {n_workers} workers within "
                        f"{6 * SCHEDULER_TIMEOUT_S:.0f} s"
                    ) from None
                yield client
            except KeyboardInterrupt:
                interrupted = True
                # The scheduler (in this process) logs each closed worker stream with its traceback at
                # INFO, from its own thread, until it is closed: after Ctrl-C the interrupt is the news.
                quiet = _quiet_dask_logs()
                _stop_local_workers(cluster)
                raise
            finally:
                _close(client, interrupted)
        finally:
            _close(cluster, interrupted)
            for name, level in quiet.items():
                logging.getLogger(name).setLevel(level)


class DaskSession:
    """One Dask client for several stages (a pipeline), started when a stage first has work for it.

    Use as a context manager; it closes the client (and a local cluster) at the end, after
    Ctrl-C as :func:`run_stage` does.
    """

    def __init__(self, workers: int, scheduler: str | None, stage_module: str | None = None) -> None:
        self.workers = int(workers)
        self.scheduler = (scheduler or "").strip() or None
        self.stage_module = stage_module
        self._stack = contextlib.ExitStack()
        self._client: Any = None

    @property
    def serial(self) -> bool:
        return self.scheduler is None and self.workers == 1

    def client(self) -> Any:
        if self._client is None:
            self._client = self._stack.enter_context(
                dask_client(self.workers, self.scheduler, self.stage_module)
            )
        return self._client

    def __enter__(self) -> DaskSession:
        self._stack.__enter__()
        return self

    def __exit__(self, *exc: Any) -> bool | None:
        return self._stack.__exit__(*exc)


def _quiet_dask_logs() -> dict[str, int]:
    """Raise every ``distributed`` logger to CRITICAL; returns the levels to restore."""
    names = ["distributed"] + [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
    levels = {name: logging.getLogger(name).level for name in names}
    for name in names:
        logging.getLogger(name).setLevel(logging.CRITICAL)
    return levels


def _close(closing: Any, interrupted: bool) -> None:
    """Close a Dask client or cluster; after Ctrl-C quickly and quietly (the interrupt is the news)."""
    if not interrupted:
        closing.close()
        return
    with contextlib.suppress(Exception):
        closing.close(timeout=INTERRUPT_CLOSE_S)


def _stop_local_workers(cluster: Any) -> None:
    """Kill a local cluster's worker processes now and do not restart them (after Ctrl-C).

    A worker inside a long call that holds the GIL (numba, Open3D) answers no request to close, so
    Dask would wait seconds for it; every artifact is written atomically (a killed job leaves only a
    temporary, removed by the next run), and the manifest marks unfinished scenes ``pending``.
    The fork server's children are killed too: workers still starting are not yet in
    ``cluster.workers``.
    """
    import signal

    pids = set()
    for nanny in list(cluster.workers.values()):
        with contextlib.suppress(Exception):
            nanny.close_gracefully(reason="interrupted")  # a nanny closing gracefully restarts nothing
        pids.add(getattr(nanny, "pid", None))
    pids |= _fork_server_children()
    for pid in pids - {None}:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


def _fork_server_children() -> set[int]:
    """Process ids of the fork server's children (this process's local workers), if it runs."""
    import multiprocessing.forkserver

    import psutil  # a dependency of distributed

    server = getattr(multiprocessing.forkserver._forkserver, "_forkserver_pid", None)
    if not server:
        return set()
    try:
        return {child.pid for child in psutil.Process(server).children()}
    except psutil.Error:
        return set()
