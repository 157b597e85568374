"""A Python client of ``projscore serve``: plain httpx and the service's response models (no scorer loaded).

``ServeClient(url, token=None)`` calls every route of the service and returns its pydantic response
models; an error answer raises :class:`ServeError` with the service's one-line message and status.
:func:`query_result` turns a best-pose answer back into the in-process :class:`projscore.query.QueryResult`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import httpx

from .errors import ProjscoreError
from .serve.models import (
    BestPoseResponse,
    HealthResponse,
    PlanResponse,
    ScenesResponse,
    UpdateResponse,
)

_CHANGE_FIELDS = (
    "set_ijk",
    "set_mean",
    "set_cov",
    "set_count",
    "set_semantic",
    "set_instance",
    "removed_ijk",
)


class ServeError(ProjscoreError):
    """An error answer of the service (``status`` is its HTTP status)."""

    def __init__(self, message: str, status: int) -> None:
        super().__init__(message)
        self.status = status


def _tolist(value: Any) -> Any:
    return value.tolist() if hasattr(value, "tolist") else value


class ServeClient:
    """The service at ``url`` (``http://127.0.0.1:8700``); ``token`` is sent as the bearer token."""

    def __init__(self, url: str, token: str | None = None, timeout_s: float = 60.0) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.url = url.rstrip("/")
        self.http = httpx.Client(base_url=self.url, headers=headers, timeout=timeout_s)

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> ServeClient:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def _call(self, method: str, path: str, **kwargs: Any) -> Any:
        return self._send(method, path, **kwargs).json()

    def _send(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        try:
            response = self.http.request(method, path, **kwargs)
        except httpx.HTTPError as err:
            raise ServeError(f"{self.url}{path}: {type(err).__name__}: {err}", 0) from None
        if response.status_code >= 400:
            try:
                message = response.json()["error"]
            except (ValueError, KeyError, TypeError):
                message = (
                    response.text.strip().splitlines()[0] if response.text.strip() else response.reason_phrase
                )
            raise ServeError(f"{self.url}{path}: {response.status_code} {message}", response.status_code)
        return response

    def health(self) -> HealthResponse:
        return HealthResponse.model_validate(self._call("GET", "/health"))

    def scenes(self) -> ScenesResponse:
        return ScenesResponse.model_validate(self._call("GET", "/scenes"))

    def metrics(self) -> str:
        """The Prometheus text of ``GET /metrics``."""
        return self._send("GET", "/metrics").text

    def best_pose(
        self,
        scene: str,
        near_xy: tuple[float, float],
        radius_m: float | None = None,
        *,
        user_xy: tuple[float, float] | None = None,
        search: str | None = None,
        method: str | None = None,
        max_evaluations: int = 1000,
    ) -> BestPoseResponse:
        """The best pose within ``radius_m`` of ``near_xy`` (``search``: grid or pso; default: the service's
        ``query.method``; ``radius_m`` default: its ``query.radius_m``; ``method``: the scoring method,
        default the scene's ``answer_method``, named in the answer)."""
        body: dict[str, Any] = {
            "near": {"x": float(near_xy[0]), "y": float(near_xy[1])},
            "max_evaluations": int(max_evaluations),
        }
        if method is not None:
            body["method"] = method
        if search is not None:
            body["search"] = search
        if radius_m is not None:
            body["radius_m"] = float(radius_m)
        if user_xy is not None:
            body["user"] = {"x": float(user_xy[0]), "y": float(user_xy[1])}
        return BestPoseResponse.model_validate_json(
            self._send("POST", f"/scenes/{scene}/best-pose", json=body).content
        )

    def plan(
        self,
        scene: str,
        pose: tuple[float, float, float],
        *,
        robot_heading_rad: float | None = None,
        min_scale: float = 1.0,
        warped_png: bool = False,
        method: str | None = None,
    ) -> PlanResponse:
        """Pan, tilt and the homography for base pose ``(x m, y m, yaw rad)`` (``method``: the scoring
        method, default the scene's ``answer_method``)."""
        body: dict[str, Any] = {
            "pose": {"x": float(pose[0]), "y": float(pose[1]), "yaw": float(pose[2])},
            "min_scale": float(min_scale),
            "warped_png": bool(warped_png),
        }
        if method is not None:
            body["method"] = method
        if robot_heading_rad is not None:
            body["robot_heading_rad"] = float(robot_heading_rad)
        return PlanResponse.model_validate(self._call("POST", f"/scenes/{scene}/plan", json=body))

    def update_cells(self, scene: str, changes: Any) -> UpdateResponse:
        """Send a map change: a :class:`projscore.live.changes.CellChanges` or any object with its fields."""
        body = {name: _tolist(getattr(changes, name)) for name in _CHANGE_FIELDS}
        floor_z = getattr(changes, "floor_z", None)
        if floor_z is not None:
            body["floor_z"] = float(floor_z)
        return UpdateResponse.model_validate(self._call("POST", f"/scenes/{scene}/updates", json=body))

    def update_map(self, scene: str, map_npz: str | Path | bytes) -> UpdateResponse:
        """Send a whole new ``map.npz`` (a path or its bytes) of the scene's grid."""
        data = map_npz if isinstance(map_npz, bytes) else Path(map_npz).read_bytes()
        headers = {"Content-Type": "application/octet-stream"}
        return UpdateResponse.model_validate(
            self._call("POST", f"/scenes/{scene}/updates", content=data, headers=headers)
        )


def query_result(answer: BestPoseResponse):
    """The :class:`projscore.query.QueryResult` of a best-pose answer (the in-process query's object)."""
    import numpy as np

    from .query import QueryResult

    r = answer.result

    def num(value: float | None) -> float:
        return math.nan if value is None else float(value)

    return QueryResult(
        found=r.found, x=r.x_m, y=r.y_m, yaw_rad=r.yaw_rad, robot_heading_rad=r.robot_heading_rad,
        score=r.score, wall_id=r.wall_id,
        corners=None if r.corners_m is None else np.asarray(r.corners_m, dtype=np.float64),
        area_m2=num(r.area_m2), diagonal_m=num(r.diagonal_m), distance_m=num(r.distance_m), method=r.method,
        evaluations=r.evaluations, seconds=r.seconds, near_xy=(r.near_xy[0], r.near_xy[1]), radius_m=r.radius_m,
        user_xy=None if r.user_xy is None else (r.user_xy[0], r.user_xy[1]),
        user_distance_m=num(r.user_distance_m), message=r.message,
    )  # fmt: skip
