"""The studies that read a dataset's labelled points through its adapter.

Two things need the points themselves rather than the run's artifacts:
precision/recall of a real scan, whose ground truth is made from its
full-resolution labelled points
(:func:`projscore.studies.surfaces_pr.ground_truth_from_points`), and the
pictures of synthetic scenes beside their scans.  This is the only studies
module that imports :mod:`projscore.datasets`; the report receives what it
returns and never imports an adapter.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from ..config import Config
from ..datasets import get_adapter
from ..io.scene_folder import SceneFolder
from ..io.walls import load_walls
from ..synth.generator import generate_scene
from ..synth.suite import SceneJob
from .loader import RunData
from .surfaces_pr import ScenePR, run_real_scan_pr
from .synth_scenes import SCAN_PROFILES, ProfileScene, first_of_each_profile


def real_scan_pr(
    run: RunData, roots: Mapping[str, str | Path], config: Config | None = None
) -> list[tuple[str, ScenePR]]:
    """Precision/recall of the run's scenes without synthetic ground truth, from their labelled points.

    ``roots`` maps a run dataset folder name to the dataset root its adapter
    (``summary.json`` ``dataset``) reads; the walls come from the scene's
    walls.json / walls.npz.  Pass the result to
    :func:`projscore.studies.run_studies.compute_studies` as ``extra_pr``.
    """
    cfg = config or run.config
    out = []
    for sc in run.scenes:
        if sc.ground_truth is not None or sc.dataset not in roots:
            continue
        adapter = get_adapter(str(sc.summary.get("dataset", sc.dataset)))
        points = adapter.load(Path(roots[sc.dataset]), sc.scene_id, cfg)
        walls = load_walls(SceneFolder(run.run_dir, sc.dataset, sc.scene_id).dir)
        out.append((sc.dataset, run_real_scan_pr(points, walls, sc.surfaces, cfg.study)))
    return out


def profile_scenes(jobs: Sequence[SceneJob], data_root: Path | None = None) -> list[ProfileScene]:
    """The first job's scene of each profile, in job order.

    With ``data_root`` (the ``synth --out`` folder) the scan profiles carry
    their written scan as the real adapter reads it from ``data_root/<profile>``.
    """
    out = []
    for job in first_of_each_profile(jobs):
        scene = generate_scene(job.profile, job.scene_id, job.seed)
        points = None
        if data_root is not None and job.profile in SCAN_PROFILES:
            points = get_adapter(job.profile).load(Path(data_root) / job.profile, job.scene_id, Config())
        out.append(ProfileScene(job.profile, job.scene_id, scene, points))
    return out
