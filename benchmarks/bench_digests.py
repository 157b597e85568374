"""What recording and checking the outputs' digests costs, beside the stage work of a finished run.

``python benchmarks/bench_digests.py [--run RUN]`` (default: the synthetic suite's run,
``runs/synthetic``) digests every declared output of every finished stage entry of every scene, as the
engine does after a stage writes them and as freshness does before a skip, and reports the time of
one pass beside the stages' own recorded wall time (the manifest's ``seconds``), for sha256 and for
blake2b (the other hashlib digest that would do).  One pass is what a scene's stage costs once when it
is written and once per later freshness check.
"""

from __future__ import annotations

import argparse
import hashlib
import time
from pathlib import Path

from projscore.pipeline.manifest import UP_TO_DATE, RunManifest

BLOCK = 1 << 20


def digest_all(files: list[Path], name: str) -> float:
    t0 = time.perf_counter()
    for path in files:
        h = hashlib.new(name)
        with open(path, "rb") as fh:
            while block := fh.read(BLOCK):
                h.update(block)
        h.hexdigest()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=Path("runs/synthetic"))
    args = parser.parse_args()
    manifest = RunManifest.load(args.run, must_exist=True)
    files: list[Path] = []
    stage_s = 0.0
    for key, stages in manifest.scenes.items():
        dataset, scene = key.split("/", 1)
        scene_dir = args.run / dataset / scene.replace("%", "%25").replace("/", "%2F")
        for entry in stages.values():
            if entry.get("status") not in UP_TO_DATE:
                continue
            stage_s += float(entry.get("seconds") or 0.0)
            files += [scene_dir / f for f in entry.get("outputs") or [] if (scene_dir / f).is_file()]
    total_mb = sum(p.stat().st_size for p in files) / 2**20
    digest_all(files, "sha256")  # warm the page cache, as right after a stage wrote them
    print(
        f"{len(manifest.scenes)} scenes, {len(files)} outputs, {total_mb:.1f} MiB; stages' own time {stage_s:.1f} s"
    )
    for name in ("sha256", "blake2b"):
        seconds = min(digest_all(files, name) for _ in range(3))
        print(
            f"{name:8s} one pass {seconds:.3f} s ({total_mb / seconds:.0f} MiB/s): "
            f"{100 * seconds / stage_s:.3f} % of the stages' time"
        )


if __name__ == "__main__":
    main()
