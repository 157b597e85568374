"""``projscore warmup``: compile the scoring kernels once and keep them in numba's cache (``make setup`` runs it).

numba compiles a kernel on its first use and caches the machine code beside its source.  Without this
step the first PSO query after a fresh set-up waits about a minute for the compiler; after it, seconds.
The grid's kernels are compiled in a second process while this one compiles the single pose's (PSO's):
on two cores the warm-up takes about half as long.
"""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import click

from ..errors import SceneError

WARMUP_PROFILE = "scannet"
"""The smallest synthetic home profile: its empty room is scored in a few seconds."""


def _warmup_room():
    """The warm-up's room (an empty synthetic room of :data:`WARMUP_PROFILE`) and the default config."""
    from ..config import Config
    from ..synth.snapshots import furnishing_stages

    cfg = Config()
    return next(furnishing_stages(WARMUP_PROFILE, 0, cfg.seed, 1, ndt_cfg=cfg.ndt)), cfg


def _compile_grid_kernels() -> None:
    """Score the warm-up room's position grid (the kernels of ``projscore score``), in a process of its own."""
    from ..methods import get_method
    from ..reach import build_reach
    from ..score import PoseScorer, score_grid

    vmap, cfg = _warmup_room()
    method = get_method("paper")
    cfg = method.configure(cfg)
    walls = method.extract(vmap, cfg, cfg.walls.alpha_for(WARMUP_PROFILE))
    score_grid(PoseScorer(walls, build_reach(vmap, cfg.reach), cfg.score, cfg.projector), cfg.score)


@click.command("warmup")
def command() -> None:
    """Compile and cache the scoring kernels (grid, single pose, PSO) on an empty synthetic room."""
    from ..live.scene import LiveScene

    t0 = time.perf_counter()
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        grid = pool.submit(_compile_grid_kernels)
        vmap, cfg = _warmup_room()
        live = LiveScene(vmap, cfg, cfg.walls.alpha_for(WARMUP_PROFILE), score=False)  # one single pose
        probe = live.reach.middle_reachable_xy()
        # The generator's first scannet room always has floor; a change there would land here.
        if probe is None:
            raise SceneError(f"{vmap.scene_id}: no reachable cell to warm the PSO kernels on")
        res = live.query(probe, 1.0, method="pso", max_evaluations=50)
        try:
            grid.result()
        except BrokenProcessPool as err:  # killed (out of memory, a signal): say so in one line
            raise click.ClickException(f"the process compiling the grid's kernels died ({err})") from None
    live.score_all()  # from the cache the other process filled: everything a LiveScene runs is compiled
    click.echo(
        f"warmup: scoring kernels compiled and cached in {time.perf_counter() - t0:.1f} s "
        f"(a PSO query on {vmap.scene_id}: {res.evaluations} evaluations, score {res.score:.2f} m^2)"
    )
