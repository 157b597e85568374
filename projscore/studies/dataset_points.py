"""The studies that read a dataset's labelled points through its adapter.

Two things need the points themselves rather than the run's artifacts:
precision/recall of a real scan, whose ground truth is made from its
full-resolution labelled points on walls fitted from its wall-labelled points
(:func:`projscore.studies.truth_walls.real_scan_truth`, the same for every
method), and the pictures of synthetic scenes beside their scans.  This is the only studies
module that imports :mod:`projscore.datasets`; the report receives what it
returns and never imports an adapter.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from ..config import Config
from ..datasets import get_adapter
from ..errors import InputError, ProjscoreError
from ..io.scene_folder import SceneFolder
from ..synth.generator import generate_scene
from ..synth.suite import SceneJob
from ..types import LabelledPoints
from .loader import GroundTruth, RunData, SceneData
from .synth_scenes import SCAN_PROFILES, ProfileScene, first_of_each_profile
from .truth_walls import TruthWallOptions, real_scan_truth


def _real_scenes(run: RunData, roots: Mapping[str, str | Path]) -> list[SceneData]:
    """The run's scenes without synthetic ground truth whose dataset has a root in ``roots``."""
    return [sc for sc in run.scenes if sc.ground_truth is None and sc.dataset in roots]


def scene_points(sc: SceneData, roots: Mapping[str, str | Path], config: Config) -> LabelledPoints:
    """A scene's full-resolution labelled points, read by its adapter (``summary.json`` ``dataset``)."""
    adapter = get_adapter(str(sc.summary.get("dataset", sc.dataset)))
    return adapter.load(Path(roots[sc.dataset]), sc.scene_id, config)


def folder_points(
    folder: SceneFolder, config: Config, roots: Mapping[str, str | Path] | None = None
) -> LabelledPoints:
    """A scene folder's full-resolution labelled points, read by the adapter and from the root its
    ``summary.json`` names (``roots``: dataset folder name -> root, to read them from elsewhere)."""
    summary = folder.load_summary() if folder.has("summary") else {}
    root = (roots or {}).get(folder.dataset) or summary.get("source_path")
    if not root:
        raise InputError(
            f"{folder.path('summary')}: no 'source_path' to read the scan's labelled points from"
        )
    return get_adapter(str(summary.get("dataset", folder.dataset))).load(Path(root), folder.scene_id, config)


def scan_points_reader(
    config: Config, roots: Mapping[str, str | Path] | None = None
) -> Callable[[SceneFolder], LabelledPoints | None]:
    """Reads a scene folder's labelled points as :func:`folder_points` does, or gives None where its
    dataset files are not at hand (the wall-finding tables then leave the scene out and count the rest)."""

    def read(folder: SceneFolder) -> LabelledPoints | None:
        try:
            return folder_points(folder, config, roots)
        except ProjscoreError:
            return None

    return read


def real_scan_truths(
    run: RunData,
    roots: Mapping[str, str | Path],
    config: Config | None = None,
    options: TruthWallOptions | None = None,
) -> dict[str, GroundTruth]:
    """``dataset/scene_id`` -> ground truth of each real scan of the run, on walls fitted from its own
    wall-labelled points (:func:`projscore.studies.truth_walls.real_scan_truth`).

    It depends on the points only, not on any method: compute it once and pass
    it to :func:`projscore.studies.run_studies.compute_studies` (``truths``), which judges every method with it.  ``roots`` maps a run dataset
    folder name to the dataset root its adapter reads; ``options`` are the
    fitting choices (the defaults of :class:`TruthWallOptions` when None).
    """
    cfg, opts = config or run.config, options or TruthWallOptions()
    return {sc.key: real_scan_truth(scene_points(sc, roots, cfg), opts) for sc in _real_scenes(run, roots)}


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
