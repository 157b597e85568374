"""``projscore warmup``: compile the scoring kernels once and keep them in numba's cache (``make setup`` runs it).

numba compiles a kernel on its first use and caches the machine code beside its source.  Without this
step the first PSO query after a fresh set-up waits about a minute for the compiler; after it, seconds.
"""

from __future__ import annotations

import time

import click

from ..errors import SceneError

WARMUP_PROFILE = "scannet"
"""The smallest synthetic home profile: its empty room is scored in a few seconds."""


@click.command("warmup")
def command() -> None:
    """Compile and cache the scoring kernels (grid, single pose, PSO) on an empty synthetic room."""
    from ..config import Config
    from ..live.scene import LiveScene
    from ..synth.snapshots import furnishing_stages

    t0 = time.perf_counter()
    cfg = Config()
    vmap = next(furnishing_stages(WARMUP_PROFILE, 0, cfg.seed, 1, ndt_cfg=cfg.ndt))
    live = LiveScene(vmap, cfg, cfg.walls.alpha_for(WARMUP_PROFILE))  # the grid and one single pose
    probe = live.reach.middle_reachable_xy()
    if probe is None:  # the generator's first scannet room always has floor; a change there would land here
        raise SceneError(f"{vmap.scene_id}: no reachable cell to warm the PSO kernels on")
    res = live.query(probe, 1.0, method="pso", max_evaluations=50)
    click.echo(
        f"warmup: scoring kernels compiled and cached in {time.perf_counter() - t0:.1f} s "
        f"(a PSO query on {vmap.scene_id}: {res.evaluations} evaluations, score {res.score:.2f} m^2)"
    )
