"""Run one stage over many scenes: serially, on a local Dask cluster, or on a remote one.

A stage is a :class:`~projscore.pipeline.stage.Stage`: a declaration (inputs,
outputs, config sections, needs) and module-level functions that read one
scene's inputs and write its artifacts (atomically, through ``projscore.io``).
Every scene's artifacts are written only by that scene's own call, so the bytes
do not depend on how many workers ran the stage or in which order.

:func:`run_stage` gives every stage the same behaviour:

* ``workers=1``: in this process; ``workers=N > 1``: a local Dask cluster of N
  single-threaded worker processes, started for the call (set up for throughput:
  :data:`LOCAL_CLUSTER_SETTINGS`, :func:`_start_method`); ``scheduler=ADDRESS``:
  an existing Dask scheduler (its workers must have projscore installed and see
  the run folder at the same path).  One tqdm bar over scenes in every mode.
* Fault isolation: a :class:`ProjscoreError` marks the scene failed with its
  one-line message; any other exception is a bug and fails the scene with
  ``internal error: <last line>`` (the traceback goes to the manifest); a worker
  process that dies (killed, out of memory, segfault) fails the scene it was
  running with a clear message.  The other scenes go on in every case.  A scene
  whose needed stage failed fails too, without running, unless the stage
  ``accepts_failed_needs``.
* Resume (with ``run_dir``): one rule.  A scene is skipped when the run
  manifest (:mod:`projscore.pipeline.manifest`) records it done for the same
  hash of the stage's config sections (:func:`~projscore.pipeline.stage.stage_config_hash`),
  task parameters and input fingerprint, and all its declared outputs exist;
  ``force=True`` redoes everything.  Before a scene starts its entry is saved as
  ``pending``, so a scene whose run was killed half-way is never mistaken for
  done; stale temporaries in the scene folders are removed at the start.  The
  run folder is locked (:mod:`projscore.pipeline.lock`) while a stage runs.

Chunked stages
--------------
A stage whose single scenes are large declares ``chunks``, ``run_chunk`` and
``merge``.  Then the chunks of one scene run as separate jobs (in parallel with
other scenes' jobs) and ``merge`` runs once all parts are there.  A serial run
calls the same three functions in the same order, so the artifacts are
identical as long as ``run_chunk`` is a pure function of its arguments.  Shared
inputs (``prepare``) are loaded once per worker process and scene, not per chunk.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import os
import resource
import sys
import time
import traceback
from collections import OrderedDict, deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from ..config import BatchConfig, Config, config_hash
from ..errors import ConfigError, ProjscoreError
from ..io import clean_stale_temporaries, dumps_json
from .lock import run_lock
from .manifest import UP_TO_DATE, RunManifest, fingerprint_inputs, params_hash, utc_now
from .stage import NeedFailure, SceneTask, Stage, stage_config_hash

__all__ = ["DaskSession", "SceneTask", "Stage", "StageReport", "results_config_hash", "run_stage"]


@dataclass
class StageReport:
    """What happened to each scene of a stage."""

    stage: str
    done: dict[str, dict[str, Any]] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    error_types: dict[str, str] = field(default_factory=dict)
    """Class name of each failed scene's error (``SceneError``, ``InputError``, ...)."""

    @property
    def ok(self) -> bool:
        return not self.failed

    def summary(self) -> str:
        text = f"{self.stage}: {len(self.done)} done, {len(self.failed)} failed, {len(self.skipped)} skipped"
        if self.failed:
            text += " (failed: " + ", ".join(sorted(self.failed)) + ")"
        return text

    def failures(self) -> dict[str, NeedFailure]:
        """Failed scene key -> what a dependent stage is told about it."""
        return {
            key: NeedFailure(self.stage, error, self.error_types.get(key, "ProjscoreError"))
            for key, error in self.failed.items()
        }


WORKER_DIED = (
    "worker process died while running this scene (killed, out of memory or crashed); "
    "rerun the stage to retry it"
)
LOCAL_ALLOWED_FAILURES = 0
"""Dask's own retries after a worker death on a local cluster (its count also blames queued jobs)."""
WORKER_DEATH_RETRIES = 1
"""A job whose worker died is run once more before its scene counts as failed."""
INTERRUPT_CLOSE_S = 2.0
"""After Ctrl-C, how long the client and the local cluster may take to close (their workers are killed)."""
SCHEDULER_TIMEOUT_S = 10.0
"""How long to wait for a remote scheduler to answer, and for it to have at least one worker (x6)."""
PREPARED_PER_WORKER = 2
"""Scenes whose prepared inputs a worker process keeps (chunks of two scenes may interleave on it)."""


# ------------------------------------------------------------------ worker side


def _peak_rss_mb() -> float:
    # ru_maxrss is in KiB on Linux (bytes on macOS).
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    scale = 1024 * 1024 if os.uname().sysname == "Darwin" else 1024
    return round(rss * scale / 2**20, 1)


def _last_line(err: BaseException) -> str:
    return traceback.format_exception_only(type(err), err)[-1].strip()


def _guarded(call: Callable[[], Any]) -> dict[str, Any]:
    """Run ``call``; never raise: return value or the one-line error (and traceback for bugs)."""
    t0, cpu0 = time.perf_counter(), time.process_time()
    out: dict[str, Any] = {"ok": False, "value": None, "error": None, "error_type": None, "traceback": None}
    try:
        out["value"] = call()
        out["ok"] = True
    except ProjscoreError as err:
        out["error"] = str(err)
        out["error_type"] = type(err).__name__
    except Exception as err:  # a bug in the stage: keep the traceback for the manifest
        out["error"] = f"internal error: {_last_line(err)}"
        out["error_type"] = "InternalError"
        out["traceback"] = traceback.format_exc()
    out["seconds"] = time.perf_counter() - t0
    out["cpu_seconds"] = time.process_time() - cpu0
    out["peak_rss_mb"] = _peak_rss_mb()
    return out


def _check_outputs(stage: Stage, task: SceneTask, info: Any) -> dict[str, Any]:
    if info is None:
        info = {}
    if not isinstance(info, dict):
        raise TypeError(f"stage {stage.name} returned {type(info).__name__}, expected dict")
    missing = stage.missing_outputs(task)
    if missing:
        raise RuntimeError(f"stage finished without writing {', '.join(missing)}")
    return info


_PREPARED: OrderedDict[tuple, Any] = OrderedDict()
"""This process's prepared inputs, by (stage, scene, config, parameters, input fingerprint)."""


def _prepared(stage: Stage, task: SceneTask, config: Config, fingerprint: str | None) -> tuple:
    """The extra argument of the stage's functions: ``(prepare(task, config),)``, or ``()`` without prepare."""
    if stage.prepare is None:
        return ()
    key = (
        stage.name,
        task.key,
        config_hash(config),
        params_hash(task.params),
        fingerprint,
        task.failed_needs,
    )
    if key not in _PREPARED:
        value = stage.prepare(task, config)
        _PREPARED[key] = value
        while len(_PREPARED) > PREPARED_PER_WORKER:
            _PREPARED.popitem(last=False)
    _PREPARED.move_to_end(key)
    return (_PREPARED[key],)


def _forget_prepared(stage: Stage, task: SceneTask) -> None:
    for key in [k for k in _PREPARED if k[0] == stage.name and k[1] == task.key]:
        del _PREPARED[key]


def _whole_scene(stage: Stage, task: SceneTask, config: Config) -> dict[str, Any]:
    """Worker job: the fingerprint of the inputs, then the whole stage for one scene."""
    fingerprint = fingerprint_inputs(stage.input_paths(task))

    def call() -> dict[str, Any]:
        try:
            extra = _prepared(stage, task, config, fingerprint)
            chunks = list(stage.chunks(task, config, *extra)) if stage.chunked else []
            if chunks:  # serial path of a chunked stage: the same calls, in order, in one process
                parts = [stage.run_chunk(task, config, c, *extra) for c in chunks]
                return _check_outputs(stage, task, stage.merge(task, config, parts, *extra))
            return _check_outputs(stage, task, stage.run(task, config, *extra))
        finally:
            _forget_prepared(stage, task)

    out = _guarded(call)
    out["input_fingerprint"] = fingerprint
    return out


def _plan_job(stage: Stage, task: SceneTask, config: Config) -> dict[str, Any]:
    """Worker job: fingerprint and chunk list of one scene (``value`` = list of chunks)."""
    fingerprint = fingerprint_inputs(stage.input_paths(task))

    def call() -> list[Any]:
        return list(stage.chunks(task, config, *_prepared(stage, task, config, fingerprint)))

    out = _guarded(call)
    out["input_fingerprint"] = fingerprint
    return out


def _chunk_job(stage: Stage, task: SceneTask, config: Config, chunk: Any, fingerprint: str | None) -> dict:
    return _guarded(
        lambda: stage.run_chunk(task, config, chunk, *_prepared(stage, task, config, fingerprint))
    )


def _merge_job(
    stage: Stage, task: SceneTask, config: Config, fingerprint: str | None, *parts: dict[str, Any]
) -> dict[str, Any]:
    values = [p["value"] for p in parts]

    def call() -> dict[str, Any]:
        try:
            extra = _prepared(stage, task, config, fingerprint)
            return _check_outputs(stage, task, stage.merge(task, config, values, *extra))
        finally:
            _forget_prepared(stage, task)

    return _guarded(call)


# ------------------------------------------------------------------ parent side


def _json_safe(info: dict[str, Any]) -> dict[str, Any]:
    try:
        return json.loads(dumps_json(info))
    except (TypeError, ValueError):
        return {str(k): repr(v) for k, v in info.items()}


class _Run:
    """Bookkeeping of one stage run in the parent: report, manifest, progress bar."""

    def __init__(self, stage: Stage, config: Config, manifest: RunManifest | None, bar: tqdm) -> None:
        self.stage = stage
        self.config_hash = stage_config_hash(stage, config)
        self.manifest = manifest
        self.bar = bar
        self.report = StageReport(stage.name)

    def _base(self, task: SceneTask) -> dict[str, Any]:
        return {
            "config_hash": self.config_hash,
            "params_hash": params_hash(task.params),
            "outputs": list(self.stage.output_files()),
        }

    def up_to_date(self, task: SceneTask) -> bool:
        """The one freshness rule: outputs exist and (sections, parameters, inputs) hash as recorded."""
        if self.manifest is None or task.failed_needs:
            return False
        entry = self.manifest.get(task.key, self.stage.name)
        base = self._base(task)
        # Cheap checks first; the fingerprint reads every input byte.
        if (
            entry is None
            or entry.get("status") not in UP_TO_DATE
            or entry.get("config_hash") != base["config_hash"]
            or entry.get("params_hash") != base["params_hash"]
            or self.stage.missing_outputs(task)
        ):
            return False
        return self.manifest.is_up_to_date(
            task.key,
            self.stage.name,
            config_hash=base["config_hash"],
            input_fingerprint=fingerprint_inputs(self.stage.input_paths(task)),
            params_hash=base["params_hash"],
        )

    def select(
        self, tasks: Sequence[SceneTask], failed_needs: Mapping[str, Sequence[NeedFailure]], force: bool
    ) -> list[SceneTask]:
        """The tasks to run; the others are recorded as skipped, or failed when a needed stage failed."""
        todo = []
        for task in tasks:
            failures = _failed_needs(self.stage, task, failed_needs, self.manifest)
            if failures and not self.stage.accepts_failed_needs:
                self.finish(task, _not_run(failures), save=False)
                continue
            task = dataclasses.replace(task, failed_needs=failures)
            if not force and self.up_to_date(task):
                self.skip(task)
            else:
                todo.append(task)
        return todo

    def skip(self, task: SceneTask) -> None:
        self.report.skipped[task.key] = "up to date"
        if self.manifest is not None:
            entry = dict(self.manifest.get(task.key, self.stage.name) or {})
            entry.update(status="skipped", skipped_at=utc_now())
            self.manifest.set(task.key, self.stage.name, entry)
        self.bar.update(1)

    def start(self, tasks: Sequence[SceneTask]) -> None:
        """Mark ``tasks`` pending and save, before any of them may write an artifact."""
        if self.manifest is None or not tasks:
            return
        for task in tasks:
            self.manifest.set(
                task.key,
                self.stage.name,
                {"status": "pending", "started_at": utc_now(), **self._base(task)},
            )
        self.manifest.save()

    def finish(self, task: SceneTask, outcome: dict[str, Any], *, save: bool) -> None:
        seconds = round(float(outcome.get("seconds") or 0.0), 3)
        if outcome["ok"]:
            info = dict(outcome["value"] or {})
            info.setdefault("seconds", seconds)
            self.report.done[task.key] = info
        else:
            self.report.failed[task.key] = outcome["error"]
            self.report.error_types[task.key] = outcome.get("error_type") or "InternalError"
        if self.manifest is not None:
            entry = {
                **self._base(task),
                "status": "done" if outcome["ok"] else "failed",
                "input_fingerprint": outcome.get("input_fingerprint"),
                "seconds": seconds,
                "cpu_seconds": round(float(outcome.get("cpu_seconds") or 0.0), 3),
                "peak_rss_mb": outcome.get("peak_rss_mb"),
                "error": None if outcome["ok"] else outcome["error"],
                "error_type": None if outcome["ok"] else self.report.error_types[task.key],
                "traceback": outcome.get("traceback"),
                "info": _json_safe(outcome["value"] or {}) if outcome["ok"] else {},
                "finished_at": utc_now(),
            }
            self.manifest.set(task.key, self.stage.name, entry)
            if save:
                self.manifest.save()
        self.bar.set_postfix_str(task.key, refresh=False)
        self.bar.update(1)

    def flush(self) -> None:
        if self.manifest is not None:
            self.manifest.save()


def _run_serial(run: _Run, todo: list[SceneTask], stage: Stage, config: Config) -> None:
    for i, task in enumerate(todo):
        if i == 0:
            run.start([task])
        outcome = _whole_scene(stage, task, config)
        run.finish(task, outcome, save=False)
        # One manifest write per scene: this scene's result together with the next one's start.
        if i + 1 < len(todo):
            run.start([todo[i + 1]])
        else:
            run.flush()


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
def _dask_client(n_workers: int, address: str | None, stage_module: str | None = None) -> Iterator[Any]:
    import dask
    from dask.distributed import Client, LocalCluster

    if address:
        try:
            client = Client(address, timeout=SCHEDULER_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError) as err:
            raise ProjscoreError(
                f"cannot connect to the Dask scheduler at {address}: {_last_line(err)}"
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
                _stop_local_workers(cluster)
                raise
            finally:
                _close(client, interrupted)
        finally:
            _close(cluster, interrupted)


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
                _dask_client(self.workers, self.scheduler, self.stage_module)
            )
        return self._client

    def __enter__(self) -> DaskSession:
        self._stack.__enter__()
        return self

    def __exit__(self, *exc: Any) -> bool | None:
        return self._stack.__exit__(*exc)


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


def _input_bytes(stage: Stage, task: SceneTask) -> int:
    """Total size of a task's input files (0 for missing ones)."""
    return sum(p.stat().st_size for p in stage.input_paths(task) if p.is_file())


def _run_dask(run: _Run, todo: list[SceneTask], stage: Stage, config: Config, client: Any) -> None:
    """Run the jobs on Dask, at most one per worker thread, each sent to an idle worker.

    Dask blames every job a dying worker holds; with one job per worker thread
    only the scene that was actually running is blamed, and a job lost with a
    worker is run once more (``WORKER_DEATH_RETRIES``) before its scene fails.
    """
    from dask.distributed import as_completed

    chunked = stage.chunked
    # Largest scenes first (input bytes as the cost estimate): the last scene to start is then a small
    # one, so workers finish together.  Each scene's artifacts do not depend on the order.
    todo = sorted(todo, key=lambda task: -_input_bytes(stage, task))
    queue: deque[tuple] = deque(("plan" if chunked else "whole", task) for task in todo)
    kind_of: dict[Any, tuple] = {}
    scene_state: dict[str, dict[str, Any]] = {}
    finished: set[str] = set()
    deaths: dict[str, list[str]] = {}
    # The config goes with every job (it is small): scattered data would die with the last worker
    # holding it, and every later job would fail with it.
    stage_config = config

    placed: dict[Any, str] = {}
    busy: dict[str, int] = {}  # worker address -> jobs given to it and not yet back

    def free_workers() -> list[str]:
        """One entry per idle worker thread, least busy workers first."""
        free = []
        for addr, n in sorted(client.nthreads().items(), key=lambda item: busy.get(item[0], 0)):
            free.extend([addr] * max(0, n - busy.get(addr, 0)))
        return free

    def submit(job: tuple, worker: str) -> Any:
        kind, task = job[0], job[1]
        name = f"{run.stage}-{kind}-{task.key}-{os.urandom(4).hex()}".replace("/", ":")
        # Each job goes to an idle worker of our choice, so no job waits behind another on a worker
        # that may die; if that worker is gone by then, any other may take it.
        where = {"key": name, "pure": False, "workers": [worker], "allow_other_workers": True}
        if kind == "whole":
            fut = client.submit(_whole_scene, stage, task, stage_config, **where)
        elif kind == "plan":
            fut = client.submit(_plan_job, stage, task, stage_config, **where)
        elif kind == "chunk":
            fingerprint = scene_state[task.key].get("input_fingerprint")
            fut = client.submit(_chunk_job, stage, task, stage_config, job[2], fingerprint, **where)
        else:  # merge: the parts stay on the workers until merge needs them
            fingerprint = scene_state[task.key].get("input_fingerprint")
            fut = client.submit(_merge_job, stage, task, stage_config, fingerprint, *job[2], **where)
        kind_of[fut] = job
        placed[fut] = worker
        busy[worker] = busy.get(worker, 0) + 1
        return fut

    def fill(ac: Any) -> bool:
        """Submit queued jobs to idle workers; True if the manifest was saved (new scenes started)."""
        free = free_workers() if queue else []
        if queue and not free and not kind_of:  # every worker is restarting after a death
            try:
                client.wait_for_workers(1, timeout=6 * SCHEDULER_TIMEOUT_S)
            except (OSError, TimeoutError):
                raise ProjscoreError(
                    f"stage {run.stage}: no Dask worker came back after a worker died"
                ) from None
            free = free_workers()
        new = []
        while queue and len(new) < len(free):
            job = queue.popleft()
            if job[1].key not in finished:
                new.append(job)
        started = [job[1] for job in new if job[0] in ("whole", "plan")]
        run.start(started)
        for job, worker in zip(new, free):
            ac.add(submit(job, worker))
        return bool(started) and run.manifest is not None

    def finish(task: SceneTask, outcome: dict[str, Any]) -> None:
        finished.add(task.key)
        scene_state.pop(task.key, None)  # drops the chunk futures, so their parts leave the workers
        run.finish(task, outcome, save=False)

    def handle(job: tuple, fut: Any, outcome: dict[str, Any]) -> None:
        kind, task = job[0], job[1]
        if kind == "whole":
            finish(task, outcome)
            return
        state = scene_state.setdefault(task.key, {"seconds": 0.0, "peak_rss_mb": 0.0})
        _accumulate(state, outcome)
        if kind == "plan":
            state["input_fingerprint"] = outcome.get("input_fingerprint")
        if not outcome["ok"] or kind == "merge":
            finish(task, {**outcome, **_totals(state)})
        elif kind == "plan" and not outcome["value"]:  # no chunks: run the scene whole
            scene_state.pop(task.key)
            queue.appendleft(("whole", task))
        elif kind == "plan":
            chunks = outcome["value"]
            state.update(parts=[None] * len(chunks), left=len(chunks))
            for i in reversed(range(len(chunks))):
                queue.appendleft(("chunk", task, chunks[i], i))
        else:  # a chunk: keep its future (the part stays on its worker) until the merge
            state["parts"][job[3]] = fut
            state["left"] -= 1
            if state["left"] == 0:
                queue.appendleft(("merge", task, list(state["parts"])))

    # Results are fetched as soon as a job ends: a result left on a worker that dies later is lost.
    ac = as_completed(loop=client.loop, with_results=True, raise_errors=False)
    fill(ac)
    for fut, result in ac:
        job = kind_of.pop(fut)
        worker = placed.pop(fut)
        busy[worker] -= 1
        task = job[1]
        n_finished = len(finished)
        if task.key not in finished:  # else: a chunk of a scene that has failed already
            err = _job_error(fut, result)
            if err is None:
                handle(job, fut, result)
            elif _is_lost(err) and len(deaths.get(task.key, ())) < WORKER_DEATH_RETRIES:
                # The scene may only have shared a dying worker (or lost its result with it): once more.
                deaths.setdefault(task.key, []).append(_last_line(err))
                queue.appendleft(job)
            else:
                if _is_lost(err):
                    error = WORKER_DIED
                else:  # the job never returned: e.g. the stage cannot be imported on the worker
                    error = f"internal error: {_last_line(err)} (running stage {stage.name} on a Dask worker)"
                detail = "; ".join([*deaths.get(task.key, []), _last_line(err)])  # Dask's own words
                handle(
                    job,
                    fut,
                    {
                        "ok": False,
                        "value": None,
                        "error": error,
                        "error_type": "InternalError",
                        "traceback": detail,
                        "seconds": 0.0,
                    },
                )
        del fut, result
        saved = fill(ac)
        if len(finished) > n_finished and not saved:
            run.flush()
    run.flush()


def _job_error(fut: Any, result: Any) -> BaseException | None:
    """Why a finished Dask job has no outcome dict (None: it has one)."""
    if fut.status == "finished" and isinstance(result, dict):
        return None
    if isinstance(result, BaseException):
        return result
    if isinstance(result, tuple) and len(result) == 3 and isinstance(result[1], BaseException):
        return result[1]  # (type, value, traceback) of an erred future
    if fut.status == "error":
        return fut.exception()
    return RuntimeError(f"Dask job ended with status {fut.status}")


def _is_lost(err: BaseException) -> bool:
    """The job's worker died under it, or its result died with the worker."""
    from distributed.client import FutureCancelledError
    from distributed.scheduler import KilledWorker

    return isinstance(err, (KilledWorker, FutureCancelledError)) or type(err).__name__ == "CancelledError"


def _accumulate(state: dict[str, Any], outcome: dict[str, Any]) -> None:
    state["seconds"] = state.get("seconds", 0.0) + float(outcome.get("seconds") or 0.0)
    state["cpu_seconds"] = state.get("cpu_seconds", 0.0) + float(outcome.get("cpu_seconds") or 0.0)
    state["peak_rss_mb"] = max(state.get("peak_rss_mb", 0.0), float(outcome.get("peak_rss_mb") or 0.0))


def _totals(state: dict[str, Any]) -> dict[str, Any]:
    return {k: state.get(k) for k in ("seconds", "cpu_seconds", "peak_rss_mb", "input_fingerprint")}


def results_config_hash(config: Config) -> str:
    """The config hash of everything but the ``batch`` section (written into the score artifacts).

    How a stage is run (workers, scheduler, chunk rows) never changes what it writes.
    """
    return config_hash(dataclasses.replace(config, batch=BatchConfig()))


def _failed_needs(
    stage: Stage, task: SceneTask, given: Mapping[str, Sequence[NeedFailure]], manifest: RunManifest | None
) -> tuple[NeedFailure, ...]:
    """The needed stages that failed for ``task``: as given (this pipeline run), else as recorded."""
    if task.key in given:
        return tuple(given[task.key])
    if manifest is None:
        return ()
    out = []
    for need in stage.needs:
        entry = manifest.get(task.key, need) or {}
        if entry.get("status") == "failed":
            out.append(NeedFailure(need, str(entry.get("error")), str(entry.get("error_type") or "")))
    return tuple(out)


def _not_run(failures: Sequence[NeedFailure]) -> dict[str, Any]:
    """The outcome of a scene that does not run because a stage it needs failed."""
    first = failures[0]
    return {
        "ok": False,
        "value": None,
        "error": f"not run: {first.stage} failed ({first.error})",
        "error_type": first.error_type,
        "input_fingerprint": None,
        "seconds": 0.0,
    }


def run_stage(
    stage: Stage,
    tasks: Sequence[SceneTask],
    config: Config,
    *,
    run_dir: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = True,
    failed_needs: Mapping[str, Sequence[NeedFailure]] | None = None,
    session: DaskSession | None = None,
) -> StageReport:
    """Run ``stage`` on every task; one bad scene (or a dying worker) never stops the others.

    ``workers`` defaults to ``config.batch.workers`` and ``scheduler`` to
    ``config.batch.scheduler`` (a non-empty address wins over ``workers``).
    With ``run_dir`` the manifest ``run_dir/manifest.json`` is read for
    resuming and updated after every scene, and the run folder is locked;
    without it every task runs.  ``failed_needs`` (scene key -> failures of
    needed stages in this run) overrides what the manifest records; ``session``
    (a :class:`DaskSession`) is the Dask client to share with other stages
    (its workers and scheduler then win over ``workers`` and ``scheduler``).
    """
    tasks = list(tasks)
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise ValueError(f"duplicate scene keys in stage {stage.name}: {', '.join(dup)}")
    n_workers = config.batch.workers if workers is None else int(workers)
    if n_workers < 1:
        raise ConfigError(f"number of workers must be at least 1, got {n_workers}")
    address = (config.batch.scheduler if scheduler is None else scheduler).strip() or None

    with run_lock(run_dir) if run_dir is not None else contextlib.nullcontext():
        manifest = RunManifest.load(run_dir) if run_dir is not None else None
        if manifest is not None:
            manifest.clean_stale_temporaries()
        for task in tasks:
            clean_stale_temporaries(task.scene_dir)
        own = session is None
        with (
            tqdm(total=len(tasks), desc=stage.name, unit="scene", disable=not progress, leave=False) as bar,
            DaskSession(n_workers, address, stage.run.__module__)
            if own
            else contextlib.nullcontext(session) as session,
        ):
            run = _Run(stage, config, manifest, bar)
            todo = run.select(tasks, failed_needs or {}, force)
            try:
                if not todo:
                    run.flush()
                elif session.serial:
                    _run_serial(run, todo, stage, config)
                else:
                    _run_dask(run, todo, stage, config, session.client())
            except KeyboardInterrupt:
                run.flush()  # keep every scene finished so far; the unfinished ones stay "pending"
                raise
    return run.report
