"""Fast pose scorer against the reference on random poses of synthetic homes and real scans.

Scenes: seeded synthetic homes of every profile (hypersim, scannet, morphia; built with
:func:`projscore.synth.generator.generate_scene`, their mesh sampled into labelled
points) and the real ScanNet scans in ``../shared/realdata/scannet`` where present.  Each goes
through build_voxel_map -> extract_walls -> build_reach; then on random reachable positions (and a
few unreachable ones) with random yaws, :class:`projscore.score.PoseScorer` and
:class:`projscore.score.reference.ReferenceScorer` must give the same wall, the score within 1e-5
relative and the same rectangle (corners within 1e-9 m).

Run: ``python benchmarks/check_reference.py [--poses 540] [--out DIR]``; exits 1 on any mismatch.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from projscore.config import Config, ReachConfig, ScoreConfig, WallsConfig
from projscore.methods import get_method
from projscore.ndt import build_voxel_map
from projscore.reach import build_reach
from projscore.score import PoseScorer
from projscore.score.reference import ReferenceScorer
from projscore.types import LabelledPoints

PROFILES = ("hypersim", "scannet", "morphia")
REAL_SCENES = ("scene0000_00", "scene0001_00", "scene0002_00", "scene0003_00")
POINT_SPACING_M = 0.03


def realdata_root() -> Path:
    env = os.environ.get("PROJSCORE_REALDATA")
    return (Path(env) if env else Path(__file__).resolve().parents[2] / "shared" / "realdata") / "scannet"


def synthetic_points(profile: str, index: int, seed: int) -> LabelledPoints:
    """Labelled points sampled uniformly (about one per POINT_SPACING_M^2) on a synthetic home's mesh."""
    from projscore.synth.generator import generate_scene, scene_seed
    from projscore.synth.mesh import build_mesh

    sid = f"{profile}_{index:03d}"
    scene = generate_scene(profile, sid, scene_seed(seed, profile, index))
    sm = build_mesh(scene)
    mesh = sm.mesh
    rng = np.random.default_rng(scene_seed(seed, profile, index) + 7)
    n = int(mesh.area / POINT_SPACING_M**2)
    area = np.asarray(mesh.area_faces, dtype=np.float64)
    face = rng.choice(len(area), size=n, p=area / area.sum())
    tri = np.asarray(mesh.triangles)[face]
    a, b = rng.random(n), rng.random(n)
    flip = a + b > 1
    a[flip], b[flip] = 1 - a[flip], 1 - b[flip]
    xyz = tri[:, 0] + a[:, None] * (tri[:, 1] - tri[:, 0]) + b[:, None] * (tri[:, 2] - tri[:, 0])
    return LabelledPoints(xyz, sm.face_semantic[face], sm.face_instance[face], sid, "synthetic")


def real_points(root: Path, scene: str) -> LabelledPoints | None:
    """A ScanNet export scan (``_vert*.npy`` + ``_sem_label*`` + ``_ins_label*``), None if absent."""
    for suffix in ("_all", ""):
        vert = root / f"{scene}_vert{suffix}.npy"
        if vert.is_file():
            v = np.load(vert)
            sem = np.load(root / f"{scene}_sem_label{suffix}.npy")
            ins = np.load(root / f"{scene}_ins_label{suffix}.npy")
            return LabelledPoints(v[:, :3], sem, ins, scene, "scannet")
    return None


def prepare(points: LabelledPoints, cfg: Config, profile: str):
    """Walls (by ``cfg.method``) and reach of a scan."""
    vmap = build_voxel_map(points)
    walls = get_method(cfg.method).extract(vmap, cfg, cfg.walls.alpha_for(profile))
    reach = build_reach(vmap, cfg.reach)
    return walls, reach


def compare_scene(walls, reach, cfg: Config, n_positions: int, n_yaws: int, rng) -> dict:
    """Score ``n_positions`` random positions x ``n_yaws`` random yaws with both scorers; count agreement."""
    fast = PoseScorer(walls, reach, cfg.score, cfg.projector)
    ref = ReferenceScorer(walls, reach, cfg.score, cfg.projector)
    cells = np.argwhere(reach.reachable())
    g = reach.grid
    n_in = min(len(cells), max(1, n_positions - 1))
    pick = cells[rng.choice(len(cells), size=n_in, replace=False)]
    pos = g.origin_xy + (pick[:, ::-1] + rng.uniform(0.05, 0.95, (n_in, 2))) * g.resolution
    lo = g.origin_xy
    hi = lo + np.array(g.shape[::-1]) * g.resolution
    pos = np.vstack([pos, rng.uniform(lo, hi, (n_positions - n_in, 2))])  # any position, mostly unreachable
    out = {"poses": 0, "agree": 0, "scored": 0, "mismatches": [], "fast_s": 0.0, "ref_s": 0.0}
    for x, y in pos:
        yaws = rng.uniform(-math.pi, math.pi, n_yaws)
        t0 = time.perf_counter()
        a = fast.score_position(x, y, yaws)
        t1 = time.perf_counter()
        b = ref.score_position(x, y, yaws)
        out["fast_s"] += t1 - t0
        out["ref_s"] += time.perf_counter() - t1
        for yaw, pa, pb in zip(yaws, a, b):
            out["poses"] += 1
            same = pa.wall_id == pb.wall_id and math.isclose(pa.score, pb.score, rel_tol=1e-5, abs_tol=1e-12)
            if same and pa.wall_id >= 0:
                same = bool(np.allclose(pa.corners, pb.corners, rtol=0.0, atol=1e-9))
                out["scored"] += 1
            out["agree"] += int(same)
            if not same:
                out["mismatches"].append(
                    {"x": float(x), "y": float(y), "yaw_rad": float(yaw), "fast": [pa.wall_id, pa.score],
                     "reference": [pb.wall_id, pb.score]}
                )  # fmt: skip
    return out


def scenes(seed: int, synthetic_per_profile: int):
    """(name, profile, points) of every scene to check; real scans only where present."""
    for profile in PROFILES:
        for i in range(synthetic_per_profile):
            yield f"synthetic/{profile}_{i:03d}", profile, lambda p=profile, i=i: synthetic_points(p, i, seed)
    root = realdata_root()
    for name in REAL_SCENES:
        if any((root / f"{name}_vert{s}.npy").is_file() for s in ("_all", "")):
            yield f"scannet/{name}", "scannet", lambda n=name: real_points(root, n)


def run(
    total_poses: int = 540, yaws_per_position: int = 6, synthetic_per_profile: int = 2, method: str = "paper"
) -> dict:
    cfg = Config(walls=WallsConfig(max_walls=400), reach=ReachConfig(), score=ScoreConfig(raycast_threads=1))
    cfg = get_method(method).configure(cfg)
    rng = np.random.default_rng(cfg.seed)
    todo = list(scenes(cfg.seed, synthetic_per_profile))
    per_scene = -(-total_poses // (len(todo) * yaws_per_position))
    result = {"scenes": [], "poses": 0, "agree": 0, "scored": 0}
    for name, profile, make in todo:
        walls, reach = prepare(make(), cfg, profile)
        r = compare_scene(walls, reach, cfg, per_scene, yaws_per_position, rng)
        r.update(scene=name, walls=len(walls.walls))
        result["scenes"].append(r)
        for key in ("poses", "agree", "scored"):
            result[key] += r[key]
        print(
            f"{name:28s} {r['walls']:3d} walls: {r['agree']}/{r['poses']} agree ({r['scored']} scored > 0); "
            f"reference {1000 * r['ref_s'] / r['poses']:.1f} ms/pose, fast {1000 * r['fast_s'] / r['poses']:.3f}",
            flush=True,
        )
    return result


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=540, help="Poses in total over all scenes.")
    ap.add_argument("--yaws", type=int, default=6, help="Random yaws per position.")
    ap.add_argument("--synthetic", type=int, default=2, help="Synthetic homes per profile.")
    ap.add_argument(
        "--method", default="paper", help="Scoring method whose walls and switches both scorers use."
    )
    ap.add_argument("--out", type=Path, default=None, help="Folder for check_reference.json.")
    args = ap.parse_args(argv)
    result = run(args.poses, args.yaws, args.synthetic, args.method)
    print(f"total: {result['agree']}/{result['poses']} poses agree ({result['scored']} with a surface)")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "check_reference.json").write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    sys.exit(0 if result["agree"] == result["poses"] else 1)


if __name__ == "__main__":
    main()
