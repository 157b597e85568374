"""Live scene benchmark: update time vs a full rescore, PSO latency after a cold start, growth tables.

Homes are synthetic (the generator's homes, mesh sampled into labelled points at 0.03 m, NDT at 0.1 m),
scored at 0.2 m and 36 yaws with the default config.  Measured in one run, side by side:

* full rescore: a fresh ``PoseScorer`` (setup) + ``score_grid`` on the same walls and reach map;
* update: ``LiveScene.update`` for adding a 1 x 1 x 1 m obstacle in the most open spot, and for moving a
  chair by 0.3 m (its cells above the floor layer), each checked against a full recompute (bit for bit);
* PSO: a cold start (walls and reach given: the scorer; and from the map: walls, reach and scorer), then
  ``best_pose_pso`` with 1000 evaluations in process on the live scene's scorer (the single-pose scorer,
  twice, then the grid scorer's own path for the same query), in every home, against the grid's
  amortised cost per pose (grid time / positions / yaws);
* update time vs change size (cubes of 0.5, 1.0 and 1.5 m) and home size (about 50, 90 and 200 m^2).

    PYTHONPATH=. .venv/bin/python benchmarks/bench_live.py [--json OUT | --out DIR] [--quick]
    (or ``projscore bench --only live``, one thread)

``--quick`` runs the 90 m^2 home only.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parent))

from check_reference import synthetic_points  # noqa: E402

from projscore.config import Config  # noqa: E402
from projscore.live.changes import CellChanges, box_shell  # noqa: E402
from projscore.live.scene import LiveScene, recompute  # noqa: E402
from projscore.ndt import build_voxel_map  # noqa: E402
from projscore.query import best_pose_pso  # noqa: E402
from projscore.reach import build_reach  # noqa: E402
from projscore.score import PoseScorer, score_grid  # noqa: E402
from projscore.score.single_pose import SinglePoseScorer  # noqa: E402
from projscore.walls import extract_walls  # noqa: E402

HOMES = {"50 m2": ("morphia", 0), "90 m2": ("hypersim", 7), "200 m2": ("hypersim", 3)}
CHAIR = 5


def _open_spot(live: LiveScene) -> tuple[float, float]:
    """Centre of the reachable cell farthest from any obstacle or unknown cell."""
    reach = live.reach
    free = reach.traversable & np.isfinite(reach.cost_m)
    dist = ndimage.distance_transform_edt(free)
    r, c = np.unravel_index(int(np.argmax(dist)), dist.shape)
    x, y = reach.grid.origin_xy + (np.array([c, r]) + 0.5) * reach.grid.resolution
    return float(x), float(y)


def _full_rescore(live: LiveScene, cfg: Config) -> dict:
    t0 = time.perf_counter()
    scorer = PoseScorer(live.walls, live.reach, cfg.score, cfg.projector)
    t1 = time.perf_counter()
    score_grid(scorer, cfg.score)
    t2 = time.perf_counter()
    return {"setup_s": t1 - t0, "grid_s": t2 - t1, "total_s": t2 - t0}


def _exact(live: LiveScene, cfg: Config, alpha: float) -> bool:
    grid, table = recompute(live.vmap, cfg, alpha)
    got = live.score_grid()
    return bool(
        got.score.shape == grid.score.shape
        and (got.score == grid.score).all()
        and (got.wall_id == grid.wall_id).all()
        and live.surfaces().equals(table)
    )


def _cube(live: LiveScene, centre: tuple[float, float], edge: float) -> CellChanges:
    v = live.vmap
    z0 = float(v.floor_z)
    lo = (centre[0] - edge / 2, centre[1] - edge / 2, z0)
    hi = (centre[0] + edge / 2, centre[1] + edge / 2, z0 + edge)
    return box_shell(v.origin, v.voxel_size, lo, hi, 3, 990_001)


def _chair_move(live: LiveScene, step_cells: int = 3) -> tuple[CellChanges, int] | None:
    """A chair's cells above the floor layer moved by ``step_cells`` voxels along x or y, onto free cells."""
    v = live.vmap
    k_floor = int(np.floor((v.floor_z - v.origin[2]) / v.voxel_size))
    occupied = {tuple(c) for c in v.ijk.tolist()}
    for inst in np.unique(v.instance[v.semantic == CHAIR]):
        rows = np.flatnonzero((v.instance == inst) & (v.ijk[:, 2] > k_floor))
        if rows.size < 20:
            continue
        for d in ((step_cells, 0, 0), (-step_cells, 0, 0), (0, step_cells, 0), (0, -step_cells, 0)):
            dest = v.ijk[rows] + np.array(d, dtype=np.int32)
            own = {tuple(c) for c in v.ijk[rows].tolist()}
            if any(tuple(c) in occupied and tuple(c) not in own for c in dest.tolist()):
                continue
            change = CellChanges(
                dest, v.mean[rows] + np.array(d, np.float32) * np.float32(v.voxel_size), v.cov[rows], v.count[rows],
                v.semantic[rows], v.instance[rows], v.ijk[rows][~np.isin(_k(v.ijk[rows]), _k(dest))],
            )  # fmt: skip
            return change, int(inst)
    return None


def _k(ijk: np.ndarray) -> np.ndarray:
    s = ijk.astype(np.int64) + (1 << 20)
    return (s[:, 0] << 42) | (s[:, 1] << 21) | s[:, 2]


class _GridScorerPath:
    """The grid scorer's own ``score_pose`` / ``score_position`` (what PSO evaluated before the single-pose
    scorer; ``best_pose_pso`` wraps a bare ``PoseScorer`` in a ``SinglePoseScorer``)."""

    def __init__(self, scorer: PoseScorer) -> None:
        self.reach = scorer.reach
        self.score_pose = scorer.score_pose
        self.score_position = scorer.score_position


def _pso(
    live: LiveScene, cfg: Config, near: tuple[float, float], plain: bool = False, repeat: int = 1
) -> dict:
    """A PSO query of 1000 evaluations near ``near`` (radius 2 m) on the live scene's scorer, ``repeat``
    times (the same query: the median and the fastest are reported; these machines are shared)."""
    times = []
    for _ in range(repeat):
        scorer = _GridScorerPath(live.scorer) if plain else SinglePoseScorer(live.scorer)
        t0 = time.perf_counter()
        res = best_pose_pso(scorer, near, 2.0, cfg.query, cfg.projector, seed=cfg.seed, max_evaluations=1000)
        times.append(time.perf_counter() - t0)
    seconds = float(np.median(times))
    out = {
        "runs_s": times,
        "min_s": min(times),
        "seconds": seconds,
        "evaluations": res.evaluations,
        "ms_per_evaluation": 1000 * seconds / max(1, res.evaluations),
        "score": res.score,
        "pose": [res.x, res.y, res.yaw_rad],
    }
    if not plain:
        out["rays_cast"] = int(scorer.rays_cast)
        out["images_found_hidden"], out["walls_cast_whole"] = (int(v) for v in scorer.stats)
    return out


def home(name: str, cfg: Config, full_report: bool) -> dict:
    profile, index = HOMES[name]
    alpha = cfg.walls.alpha_for(profile)
    vmap = build_voxel_map(synthetic_points(profile, index, cfg.seed), cfg.ndt)
    out: dict = {"home": name, "profile": profile, "index": index, "cells": len(vmap)}
    if full_report:  # cold starts, before anything of this home is built
        t0 = time.perf_counter()
        walls = extract_walls(vmap, cfg.walls, alpha, cfg.seed)
        reach = build_reach(vmap, cfg.reach)
        t1 = time.perf_counter()
        scorer = PoseScorer(walls, reach, cfg.score, cfg.projector)
        t2 = time.perf_counter()
        del scorer, walls, reach
        # Ready for PSO queries: LiveScene without the grid (walls, reach, scorer, query kernels loaded).
        t3 = time.perf_counter()
        ready = LiveScene(vmap, cfg, alpha, score=False)
        t4 = time.perf_counter()
        cold = _pso(ready, cfg, _open_spot(ready))
        out["cold_start"] = {"walls_and_reach_s": t1 - t0, "scorer_s": t2 - t1, "from_map_s": t2 - t0,
                             "live_scene_for_pso_s": t4 - t3, "first_pso": cold}  # fmt: skip
        del ready
    t0 = time.perf_counter()
    live = LiveScene(vmap, cfg, alpha)
    out["live_build_s"] = time.perf_counter() - t0
    out["reachable_m2"] = round(float(live.reach.reachable().sum()) * live.reach.grid.resolution**2, 1)
    out["positions"] = int(np.prod(live.shape))
    out["walls"] = len(live.walls.walls)
    out["full_rescore"] = _full_rescore(live, cfg)
    spot = _open_spot(live)
    out["open_spot"] = spot
    sizes = {}
    for edge in (0.5, 1.0, 1.5):
        change = _cube(live, spot, edge)
        rep = live.update(change)
        sizes[f"{edge:g} m"] = {"cells": rep.cells, "seconds": rep.seconds, "positions_changed": rep.positions_changed,
                                "poses_rescored": rep.poses_rescored, "walls_extracted": rep.walls_extracted,
                                "walls_changed": list(rep.walls_changed), "full_rescore": rep.full_rescore,
                                "times": rep.times}  # fmt: skip
        if edge == 1.0 and full_report:
            out["add_obstacle_exact"] = _exact(live, cfg, alpha)
            out["add_obstacle"] = sizes[f"{edge:g} m"]
        live.update(CellChanges.removal(change.set_ijk))  # back to the home as it was
    out["by_change_size"] = sizes
    if full_report:
        moved = _chair_move(live)
        if moved is not None:
            change, inst = moved
            rep = live.update(change)
            out["move_chair"] = {"instance": inst, "cells": rep.cells, "seconds": rep.seconds,
                                 "positions_changed": rep.positions_changed, "poses_rescored": rep.poses_rescored,
                                 "walls_extracted": rep.walls_extracted, "full_rescore": rep.full_rescore,
                                 "times": rep.times, "exact": _exact(live, cfg, alpha)}  # fmt: skip
    # PSO in every home (its cost against the home's size), after the updates; twice, then the grid
    # scorer's path for the same query (the same poses and result, more work per evaluation).
    out["pso_after_updates"] = _pso(live, cfg, spot)
    out["pso_again"] = _pso(live, cfg, spot, repeat=5)
    out["pso_plain_scorer"] = _pso(live, cfg, spot, plain=True)
    grid = out["full_rescore"]["grid_s"]
    out["grid_ms_per_pose"] = 1000 * grid / (out["positions"] * live.yaws.size)
    full = out["full_rescore"]["total_s"]
    for entry in [*sizes.values(), out.get("move_chair", {})]:
        if entry:
            entry["fraction_of_full_rescore"] = entry["seconds"] / full
    return out


def format_result(result: dict) -> str:
    lines = []
    main = next(h for h in result["homes"] if "cold_start" in h)
    full = main["full_rescore"]
    lines.append(f"90 m^2 home ({main['profile']} {main['index']}, {main['reachable_m2']} m^2 reachable, "
                 f"{main['positions']} positions x 36 yaws, {main['walls']} walls)")  # fmt: skip
    lines.append(
        f"  full rescore: {full['total_s']:.3f} s (scorer setup {full['setup_s']:.3f} s + grid {full['grid_s']:.3f} s)"
    )
    a = main["add_obstacle"]
    lines.append(f"  add 1x1x1 m obstacle: {a['seconds']:.3f} s = {100 * a['fraction_of_full_rescore']:.1f} % of full "
                 f"({a['positions_changed']} positions changed; exact: {main['add_obstacle_exact']})")  # fmt: skip
    if "move_chair" in main:
        m = main["move_chair"]
        lines.append(f"  move a chair 0.3 m: {m['seconds']:.3f} s = {100 * m['fraction_of_full_rescore']:.1f} % of full "
                     f"({m['cells']} cells, {m['positions_changed']} positions changed; exact: {m['exact']})")  # fmt: skip
    c = main["cold_start"]
    lines.append(
        f"  cold start: scorer from walls + reach {c['scorer_s']:.3f} s; from the map (walls, reach, scorer) {c['from_map_s']:.3f} s"
    )
    lines.append(
        f"  cold start of a LiveScene for PSO (score=False) {c['live_scene_for_pso_s']:.3f} s, then its first PSO query"
        f" {c['first_pso']['seconds']:.3f} s ({c['first_pso']['evaluations']} evaluations)"
    )
    for key in ("pso_after_updates", "pso_again", "pso_plain_scorer"):
        p = main[key]
        extra = f"; {p['rays_cast']} rays" if "rays_cast" in p else ""
        lines.append(
            f"  PSO ({key}): {p['evaluations']} evaluations in {p['seconds']:.3f} s ({p['ms_per_evaluation']:.3f} ms each"
            f" = {p['ms_per_evaluation'] / main['grid_ms_per_pose']:.1f} x the grid's {main['grid_ms_per_pose']:.3f} ms per pose{extra})"
        )
    lines.append("")
    lines.append(
        "PSO, 1000 evaluations within 2 m of the most open spot (s): the first query, then 5 more (median, fastest);"
        " the grid scorer's path for the same query"
    )
    lines.append(
        "| home | grid ms/pose | first s | median s | fastest s | x grid (median) | grid scorer's path s | same pose |"
    )
    lines.append("|---|---|---|---|---|---|---|---|")
    for h in result["homes"]:
        a, b, p = h["pso_after_updates"], h["pso_again"], h["pso_plain_scorer"]
        lines.append(
            f"| {h['home']} | {h['grid_ms_per_pose']:.3f} | {a['seconds']:.3f} | {b['seconds']:.3f} | {b['min_s']:.3f} | "
            f"{b['ms_per_evaluation'] / h['grid_ms_per_pose']:.1f} | {p['seconds']:.3f} | "
            f"{a['pose'] == p['pose'] and a['score'] == p['score']} |"
        )
    lines.append("")
    lines.append("update time (s) [fraction of that home's full rescore] adding a cube at the most open spot")
    lines.append("| home | full rescore s | " + " | ".join(result["homes"][0]["by_change_size"]) + " |")
    lines.append("|---|---|" + "---|" * len(result["homes"][0]["by_change_size"]))
    for h in result["homes"]:
        cells = [
            f"{v['seconds']:.3f} [{100 * v['fraction_of_full_rescore']:.1f} %]"
            for v in h["by_change_size"].values()
        ]
        lines.append(
            f"| {h['home']} ({h['reachable_m2']} m^2 reachable) | {h['full_rescore']['total_s']:.2f} | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=None, help="Folder for bench_live.json.")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    cfg = Config()
    names = ["90 m2"] if args.quick else ["90 m2", "50 m2", "200 m2"]
    result = {"homes": [home(name, cfg, full_report=(name == "90 m2")) for name in names]}
    result["homes"].sort(key=lambda h: h["reachable_m2"])
    text = format_result(result)
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        args.json = args.out / "bench_live.json"
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2, default=float))


if __name__ == "__main__":
    main()
