"""Time of ``projscore report`` on a scored run: this checkout against an earlier revision, in one run.

The earlier revision (``--before``, default ``ffbf63b``, the report before
its studies shared work between methods) is extracted with ``git archive``
into a temporary folder; then both versions write the report of ``--run``
into their own output folders, alternating over ``--rounds`` rounds so that
each ratio is taken on the same machine load.  Per version: wall-clock and
CPU (user + system) seconds of the child process; the ratio before / after
of each, median over rounds.  The two output folders are compared file by
file: every file must be byte-identical (the report's timing columns come
from the run's timing.json, the same for both).  The run folder is only read.

Run: ``python benchmarks/bench_report.py --run runs/synthetic [--before REV] [--after REV] [--rounds 3]
[--out DIR]`` (``--after``: a later revision instead of this checkout)
(writes ``DIR/bench_report.json``).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def extract_revision(rev: str, into: Path) -> Path:
    """The tree of ``rev`` of this repository, extracted under ``into``."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev], check=True, capture_output=True).stdout
    into.mkdir(parents=True, exist_ok=True)
    tar_path = into / "tree.tar"
    tar_path.write_bytes(archive)
    tree = into / "tree"
    with tarfile.open(tar_path) as tar:
        tar.extractall(tree, filter="data")
    return tree


def time_report(code: Path, run_dir: Path, out_dir: Path) -> dict[str, float]:
    """Wall-clock and CPU seconds of ``projscore report`` from the checkout ``code``."""
    env = {**os.environ, "PYTHONPATH": str(code)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "projscore", "report", "--run", str(run_dir), "--out", str(out_dir)],
        check=True,
        cwd=code,
        env=env,
        stdout=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu}


def compare_outputs(a: Path, b: Path) -> list[str]:
    """Files that are not byte-identical between two report folders (or are in one only)."""
    names = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    names |= {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    differ = []
    for name in sorted(names):
        pa, pb = a / name, b / name
        if not (pa.is_file() and pb.is_file()):
            differ.append(f"{name} (only in one)")
        elif pa.read_bytes() != pb.read_bytes():
            differ.append(str(name))
    return differ


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, required=True, help="A scored run folder (only read).")
    ap.add_argument("--before", default="ffbf63b", help="The earlier revision to compare with.")
    ap.add_argument("--after", default="", help="A later revision instead of this checkout.")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("."))
    args = ap.parse_args()
    rounds = []
    with tempfile.TemporaryDirectory(prefix="bench_report_") as tmp:
        tmp_dir = Path(tmp)
        before_code = extract_revision(args.before, tmp_dir / "before")
        after_code = extract_revision(args.after, tmp_dir / "after") if args.after else REPO
        for r in range(args.rounds):
            order = [("before", before_code), ("after", after_code)]
            if r % 2:
                order.reverse()
            row: dict[str, dict[str, float]] = {}
            for name, code in order:
                row[name] = time_report(code, args.run.resolve(), tmp_dir / f"{name}-{r}")
                print(
                    f"round {r + 1} {name}: {row[name]['wall_s']:.1f} s wall, {row[name]['cpu_s']:.1f} s CPU"
                )
            rounds.append(row)
        differ = compare_outputs(tmp_dir / "before-0", tmp_dir / "after-0")
    result = {
        "run": str(args.run),
        "before": args.before,
        "after": args.after or "this checkout",
        "rounds": rounds,
        "wall_ratio": statistics.median(r["before"]["wall_s"] / r["after"]["wall_s"] for r in rounds),
        "cpu_ratio": statistics.median(r["before"]["cpu_s"] / r["after"]["cpu_s"] for r in rounds),
        "files_that_differ": differ,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_report.json").write_text(json.dumps(result, indent=2) + "\n")
    print(
        f"report before/after: wall {result['wall_ratio']:.2f}x, CPU {result['cpu_ratio']:.2f}x; "
        f"files that differ: {', '.join(differ) if differ else 'none'}"
    )


if __name__ == "__main__":
    main()
