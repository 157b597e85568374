"""The scenes of a run as the service holds them: a live scene per scene, its map version and its lock.

A scene is loaded on first use: ``LiveScene.from_map_file`` on its ``map.npz``, then every entry of its
update log (:mod:`.updates`) replayed in order, so that after a restart it serves the same map version and
the same answers.  Queries hold the scene's read lock (any number at once); an update holds the write
lock while it is checked, applied and logged, so no query sees it half-applied or before it is durable.
Writers are preferred: a waiting update stops new queries from starting.
"""

from __future__ import annotations

import base64
import dataclasses
import math
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config
from ..errors import InputError, ProjscoreError, SceneError
from ..io.scene_folder import SceneFolder, scene_id_of
from ..live.changes import CellChanges, apply_changes, diff_maps
from ..live.scene import LiveScene, UpdateReport
from ..projector import plan_projection, test_pattern, warp_content
from ..query import QueryResult
from ..single_pose import SinglePoseScorer
from .updates import UpdateLog, file_sha256

SERVED_METHODS = ("paper",)
"""Scoring methods a live scene can be built for today."""


class SceneNotFound(ProjscoreError):
    """The scene id names no scene of the run."""


class NotServable(ProjscoreError):
    """A request the service understands but cannot answer (a scoring method it does not serve)."""


class SceneUnavailable(ProjscoreError):
    """The scene cannot be served as it is (its update log is not this map's, or it is being rebuilt)."""


class PsoTimeout(ProjscoreError):
    """A PSO query ran past the service's time limit."""


class ReadWriteLock:
    """Many readers or one writer; a waiting writer blocks new readers (no writer starvation)."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._readers = 0
        self._writer = False
        self._writers_waiting = 0

    @contextmanager
    def read(self) -> Iterator[None]:
        with self._cond:
            while self._writer or self._writers_waiting:
                self._cond.wait()
            self._readers += 1
        try:
            yield
        finally:
            with self._cond:
                self._readers -= 1
                if self._readers == 0:
                    self._cond.notify_all()

    @contextmanager
    def write(self) -> Iterator[None]:
        with self._cond:
            self._writers_waiting += 1
            while self._writer or self._readers:
                self._cond.wait()
            self._writers_waiting -= 1
            self._writer = True
        try:
            yield
        finally:
            with self._cond:
                self._writer = False
                self._cond.notify_all()


class DeadlineScorer:
    """A live scorer whose ``score_*`` calls raise :class:`PsoTimeout` once ``deadline`` (perf_counter)
    has passed; every other attribute is the wrapped scorer's, so a PSO run gives the same answer."""

    def __init__(self, scorer: Any, deadline: float, limit_s: float) -> None:
        self._scorer, self._deadline, self._limit_s = scorer, deadline, limit_s

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._scorer, name)
        if not (name.startswith("score_") and callable(attr)):
            return attr

        def timed(*args: Any, **kwargs: Any) -> Any:
            if time.perf_counter() > self._deadline:
                raise PsoTimeout(
                    f"PSO ran past the time limit of {self._limit_s:g} s; ask with a smaller max_evaluations or radius"
                )
            return attr(*args, **kwargs)

        return timed


def check_method(method: str) -> None:
    """NotServable for a scoring method the live scene cannot be built for; InputError for an unknown one."""
    from ..methods import METHODS

    if method in SERVED_METHODS:
        return
    if method in METHODS:
        raise NotServable(
            f"scoring method {method!r} is not yet servable (served: {', '.join(SERVED_METHODS)})"
        )
    raise InputError(f"unknown scoring method {method!r} (known: {', '.join(METHODS)})")


@dataclasses.dataclass(frozen=True)
class PlanAnswer:
    """The projection plan for one pose of a served scene."""

    version: int
    pose: tuple[float, float, float]
    score: float
    wall_id: int
    plan: Any
    """:class:`projscore.projector.ProjectionPlan`."""
    warped_png: bytes | None


class ServedScene:
    """One scene of the run: loaded on first use, then queried and updated under its lock."""

    def __init__(self, folder: SceneFolder, config: Config, pso_time_limit_s: float) -> None:
        self.folder = folder
        self.config = config
        self.pso_time_limit_s = float(pso_time_limit_s)
        self.alpha_m = config.walls.alpha_for(folder.dataset)
        self.lock = ReadWriteLock()
        self._load_lock = threading.Lock()
        self.live: LiveScene | None = None
        self.log: UpdateLog | None = None
        self.version = 0

    @property
    def key(self) -> str:
        return self.folder.key

    @property
    def loaded(self) -> bool:
        return self.live is not None

    def ensure_loaded(self) -> None:
        """Build the live scene from ``map.npz`` and replay the update log (once; concurrent callers wait)."""
        if self.live is not None:
            return
        with self._load_lock:
            if self.live is not None:
                return
            path = self.folder.path("map")
            log = UpdateLog(self.folder.dir, file_sha256(path))
            try:
                versions = log.versions()
                changes = [log.read(version) for version in versions]
            except InputError as err:
                raise SceneUnavailable(str(err)) from None
            live = LiveScene.from_map_file(path, self.config, self.alpha_m)
            for change in changes:
                live.update(change)
            self.log, self.version = log, len(versions)
            self.live = live

    def best_pose(
        self,
        near_xy: tuple[float, float],
        radius_m: float,
        user_xy: tuple[float, float] | None,
        search: str,
        max_evaluations: int,
    ) -> tuple[int, QueryResult]:
        """(map version, result) of ``LiveScene.query``; PSO stops with PsoTimeout past the time limit."""
        self.ensure_loaded()
        with self.lock.read():
            live = self._live()
            if search == "grid":
                return self.version, live.query(near_xy, radius_m, user_xy, "grid")
            cfg = self.config
            from ..query import best_pose_pso

            deadline = time.perf_counter() + self.pso_time_limit_s
            scorer = DeadlineScorer(SinglePoseScorer(live.scorer), deadline, self.pso_time_limit_s)
            res = best_pose_pso(
                scorer, near_xy, radius_m, cfg.query, cfg.projector, seed=cfg.seed, user_xy=user_xy,
                max_evaluations=max_evaluations, reach=live.reach,
            )  # fmt: skip
            return self.version, res

    def plan(
        self,
        pose: tuple[float, float, float],
        robot_heading_rad: float | None,
        min_scale: float,
        warped_png: bool,
        png_encode: Callable[[np.ndarray], bytes],
    ) -> PlanAnswer:
        """Pan, tilt and homography for ``pose`` scored on the live scene (a test pattern as content)."""
        self.ensure_loaded()
        cfg = self.config
        x, y, yaw = (float(v) for v in pose)
        with self.lock.read():
            live = self._live()
            ps = live.scorer.score_pose(x, y, yaw)
            if ps.score <= 0 or ps.wall_id < 0:
                raise SceneError(
                    f"{self.key}: pose ({x:.2f}, {y:.2f}, {math.degrees(yaw):.1f} deg) lights no surface (score 0)"
                )
            floor_z = float(live.walls.floor_z)
            floor_z = floor_z if math.isfinite(floor_z) else float(live.reach.floor_z)
            version = self.version
        image = test_pattern(cfg.projector.width_px, cfg.projector.height_px)
        size = (int(image.shape[1]), int(image.shape[0]))
        corners = np.asarray(ps.corners, dtype=np.float64)
        plan = plan_projection(
            (x, y, yaw), corners, cfg.projector, floor_z, size, robot_heading_rad=robot_heading_rad,
            min_scale=min_scale,
        )  # fmt: skip
        png = png_encode(warp_content(image, plan)) if warped_png else None
        return PlanAnswer(version, (x, y, yaw), float(ps.score), int(ps.wall_id), plan, png)

    def update(self, changes: CellChanges) -> tuple[int, UpdateReport]:
        """Apply, then log (durably), one change; returns the new map version and the live scene's report.

        The change is checked first (``apply_changes``), so a bad one leaves the scene as it was.  If the
        live scene fails half-way, it is dropped and rebuilt from the log on next use.
        """
        self.ensure_loaded()
        with self.lock.write():
            return self._apply(changes)

    def update_from_map(self, map_path: Path) -> tuple[int, UpdateReport]:
        """Update to the whole map in ``map_path`` (same grid): the change is its difference to the live map."""
        from ..io.maps import load_voxel_map

        new = load_voxel_map(map_path)
        self.ensure_loaded()
        with self.lock.write():
            return self._apply(diff_maps(self._live().vmap, new))

    def _apply(self, changes: CellChanges) -> tuple[int, UpdateReport]:
        live = self._live()
        apply_changes(live.vmap, changes, self.config.ndt)  # raises InputError on a bad change
        try:
            report = live.update(changes)
            self.log.append(self.version + 1, changes)
        except BaseException:
            self.live = None
            raise
        self.version += 1
        return self.version, report

    def _live(self) -> LiveScene:
        """The live scene (under the lock); SceneUnavailable when a failed update dropped it meanwhile."""
        if self.live is None:
            raise SceneUnavailable(f"{self.key}: the scene is being rebuilt after a failed update; ask again")
        return self.live


class SceneStore:
    """Every scene of a run (a scene is a folder ``RUN/<dataset>/<scene>/`` holding ``map.npz``)."""

    def __init__(self, run_dir: str | Path, config: Config, pso_time_limit_s: float = 2.0) -> None:
        self.run_dir = Path(run_dir)
        if not self.run_dir.is_dir():
            raise InputError(f"{self.run_dir}: run folder not found")
        self.config = config
        self.scenes: dict[str, ServedScene] = {}
        for dataset_dir in sorted(p for p in self.run_dir.iterdir() if p.is_dir()):
            for scene_dir in sorted(p for p in dataset_dir.iterdir() if p.is_dir()):
                folder = SceneFolder(self.run_dir, dataset_dir.name, scene_id_of(scene_dir.name))
                if folder.has("map"):
                    self.scenes[folder.key] = ServedScene(folder, config, pso_time_limit_s)
        if not self.scenes:
            raise InputError(f"{self.run_dir}: no scene with a map.npz (RUN/<dataset>/<scene>/map.npz)")

    def get(self, key: str) -> ServedScene:
        """The scene ``key`` (``DATASET/SCENE``); SceneNotFound for anything else (no path is built from it)."""
        scene = self.scenes.get(key)
        if scene is None:
            shown = key if len(key) <= 80 else key[:77] + "..."
            raise SceneNotFound(f"unknown scene {shown!r}; GET /scenes lists the scenes of the run")
        return scene


def encode_png_base64(png: bytes | None) -> str | None:
    return None if png is None else base64.b64encode(png).decode("ascii")
