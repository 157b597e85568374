"""A small run folder for the pose service's tests and a real ``projscore serve`` in a subprocess."""

from __future__ import annotations

import dataclasses
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
from rooms import Box, box_room

from projscore.config import Config
from projscore.io.maps import save_voxel_map
from projscore.ndt import build_voxel_map
from projscore.pipeline.run_config import write_run_config

REPO = Path(__file__).resolve().parents[2]
SCENE = "scannet/room"


def small_config() -> Config:
    """The default config on a coarse grid (0.3 m, 12 yaws): a small room scores in about a second."""
    cfg = Config()
    return dataclasses.replace(cfg, score=dataclasses.replace(cfg.score, step_m=0.3, angles=12))


def make_run(run: Path) -> Path:
    """``run/config.yaml`` and ``run/scannet/room/map.npz``: a furnished 4.5 x 3.6 m room at 0.1 m."""
    cfg = small_config()
    objects = [Box((1.5, 3.1, 0.0, 2.7, 3.6, 0.9), 3, 10), Box((0.0, 0.4, 0.0, 0.35, 1.4, 1.9), 10, 11)]
    vmap = build_voxel_map(box_room(size=(4.5, 3.6, 2.4), spacing=0.03, objects=objects), cfg.ndt)
    write_run_config(run, cfg)
    save_voxel_map(run / "scannet" / "room" / "map.npz", vmap)
    return run / "scannet" / "room" / "map.npz"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """``projscore serve --run RUN --port P ...`` in a subprocess, ready when ``/health`` answers."""

    def __init__(self, run: Path, *args: str, token: str | None = None, timeout_s: float = 300.0) -> None:
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = dict(os.environ, PYTHONPATH=str(REPO))
        cmd = [sys.executable, "-m", "projscore", "serve", "--run", str(run), "--port", str(self.port), *args]
        self.proc = subprocess.Popen(
            cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"serve exited with {self.proc.returncode}: {self.proc.stdout.read()}")
            try:
                if httpx.get(f"{self.url}/health", headers=headers, timeout=1.0).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        self.stop()
        raise RuntimeError("serve did not start in time")

    def kill9(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.kill9()
        if self.proc.stdout:
            self.proc.stdout.close()
