"""The wall-finding table of a run: union coverage, instances covered, one-segment recall, segments per
wall instance, per dataset and per scene, for each method whose walls the run holds.

Real scans are judged on their own labelled points (read from the root their ``summary.json`` names,
or ``--root DATASET=DIR``), synthetic homes on their exact walls.  Run::

    .venv/bin/python benchmarks/bench_wall_finding.py --run RUN --method paper --method whole-walls
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from projscore.config import Config
from projscore.studies.dataset_points import folder_points
from projscore.studies.wall_finding import wall_finding_tables

MEASURES = ("union_coverage", "instances_covered_share", "one_segment_recall", "segments_per_instance")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--method", action="append", help="repeatable (default: paper)")
    parser.add_argument("--root", action="append", default=[], help="DATASET=DIR of a real dataset")
    parser.add_argument("--scenes", action="store_true", help="also print the per-scene rows")
    args = parser.parse_args()
    roots = dict(r.split("=", 1) for r in args.root)
    config = Config()
    table, per_scene = wall_finding_tables(
        args.run, args.method or ["paper"], read_points=lambda f: folder_points(f, config, roots)
    )
    pd.set_option("display.width", 200)
    cols = [
        "dataset",
        "method",
        "scenes",
        "instances",
        "instances_covered",
        "instances_one_segment",
        *MEASURES,
    ]
    print(table[cols].to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    if args.scenes:
        cols = ["dataset", "scene_id", "method", "segments", "instances", *MEASURES]
        print(per_scene[cols].to_string(index=False, float_format=lambda v: f"{v:.3f}"))


if __name__ == "__main__":
    main()
