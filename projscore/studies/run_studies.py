"""Every study of a run in one call: :func:`compute_studies` -> :class:`StudyResults` (tables, data only).

The search-radius and distance studies (paper 4.2, 4.3), precision/recall of
the found surfaces (4.4) and the timing summary, computed from a loaded run
(:func:`projscore.studies.loader.load_run`).  :mod:`projscore.report` renders
the result as figures, CSV tables and report.md; it computes nothing itself.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import TypeVar

import pandas as pd

from ..io.scene_folder import DEFAULT_METHOD, run_file
from ..methods import METHODS
from .distance import distance_table
from .loader import GroundTruth, RunData, SceneData, load_run, run_methods
from .method_comparison import MethodComparison, method_pieces
from .parallel import Pieces, joined, run_pieces
from .realism import realism_tables
from .search_radius import SharedStarts, dataset_selections, radius_scene, success_table
from .surface_settings import SurfaceSettingsStudy, surface_settings_study
from .surfaces_pr import Judge, ScenePR, pr_tables
from .timing import dataset_timing, scene_table, table1
from .wall_finding import PointsReader, wall_finding_pieces

T = TypeVar("T")


@dataclass(frozen=True)
class StudyResults:
    """Every table the report shows, and the run they were computed from."""

    run: RunData
    """The loaded run (its scenes' score grids are drawn in the gallery)."""
    config_label: str
    """The first line of the run's config.yaml without its ``#`` (``config hash: ...``), "" if none."""
    profiles: dict[str, str]
    """dataset -> profile."""
    selections: pd.DataFrame
    """One row per (dataset, start, radius, metric): the pose selected within the radius."""
    success: pd.DataFrame
    distance: pd.DataFrame
    pr: list[tuple[str, ScenePR]]
    """(dataset, scene result) of every scene with ground truth."""
    pr_scenes: pd.DataFrame
    pr_datasets: pd.DataFrame
    pr_surfaces: pd.DataFrame | None
    """Every judged surface with its dataset and scene_id first; None when no scene has any."""
    table1: pd.DataFrame
    scenes: pd.DataFrame
    timing: pd.DataFrame
    provenance: dict[str, str] = field(default_factory=dict)
    """dataset -> where its scenes come from (real scans, or a synthetic profile and its calibration)."""
    reference_success: pd.DataFrame | None = None
    """The search-radius success of each reference run of real scans (as :attr:`success`), None if none."""
    realism: pd.DataFrame | None = None
    """The realism table (:func:`projscore.studies.realism.realism_tables`): one row per dataset of the
    run, then of each reference run of real scans, with ``source`` (``run`` or ``reference``) and
    ``provenance`` columns; None when not computed."""
    methods: MethodComparison | None = None
    """Every scoring method of the run side by side (None when not computed)."""
    surface_settings: SurfaceSettingsStudy | None = None
    """The appearance, surface-class and viewing-height settings beside paper (None when none was scored)."""
    wall_finding: pd.DataFrame | None = None
    """How well each method's walls find the real walls (:mod:`.wall_finding`): one row per dataset and
    method of the run, then of each reference run of real scans, with ``source`` (``run`` or
    ``reference``); None when not computed."""
    wall_finding_scenes: pd.DataFrame | None = None
    """The same per scene."""
    seconds: dict[str, float] = field(default_factory=dict)
    """Wall-clock seconds of the studies, by study."""


def dataset_profiles(run: RunData) -> dict[str, str]:
    """dataset -> the most common profile of its scenes (ties: alphabetical)."""
    out = {}
    for ds in run.datasets:
        profs = pd.Series([s.profile for s in run.scenes_of(ds)])
        counts = profs.value_counts()
        out[ds] = sorted(counts[counts == counts.max()].index)[0]
    return out


def config_label(run: RunData) -> str:
    """``config hash: ...``: the first line of ``RUN/config.yaml`` without its ``#`` ("" if absent)."""
    path = run_file(run.run_dir, "config")
    if not path.exists():
        return ""
    first = path.read_text().splitlines()[:1]
    return first[0].lstrip("# ").strip() if first else ""


def surfaces_table(pr: Sequence[tuple[str, ScenePR]]) -> pd.DataFrame | None:
    """The judged surfaces of every scene, ``dataset`` and ``scene_id`` first (None if there are none)."""
    surf = [r.surfaces.assign(dataset=ds, scene_id=r.scene_id) for ds, r in pr if len(r.surfaces)]
    if not surf:
        return None
    df = pd.concat(surf, ignore_index=True)
    return df[["dataset", "scene_id", *[c for c in df.columns if c not in ("dataset", "scene_id")]]]


def radius_selections(
    run: RunData, weighting: str = "scene", shared: SharedStarts | None = None
) -> pd.DataFrame:
    """The search-radius study's selections of every dataset of the run (paper 4.2, 4.3); ``shared``
    keeps the starts and distances for the other methods of the run."""
    sels = []
    for ds in run.datasets:
        scenes = [radius_scene(s.scene_id, s.scores, s.surfaces, s.reach) for s in run.scenes_of(ds)]
        sels.append(
            dataset_selections(
                ds, scenes, run.config.study, run.config.seed, weighting=weighting, shared=shared
            )
        )
    return pd.concat(sels, ignore_index=True) if sels else pd.DataFrame()


def ground_truth_pr(
    run: RunData, truths: Mapping[str, GroundTruth] | None = None, judge: Judge | None = None
) -> list[tuple[str, ScenePR]]:
    """Precision/recall of every scene with ground truth: its own (synthetic) or ``truths[dataset/scene]``
    (real scans) (paper 4.4); ``judge`` keeps what the other methods' judgements share."""
    truths = truths or {}
    judge = judge or Judge(run.config.study)
    out = []
    for sc in run.scenes:
        gt = sc.ground_truth if sc.ground_truth is not None else truths.get(sc.key)
        if gt is not None:
            out.append((sc.dataset, judge.evaluate(sc.surfaces, gt, scene_id=sc.scene_id)))
    return out


def _root_folder(scene: SceneData) -> str:
    """The name of the dataset root a scene was read from (its own folder's parent, or the root itself
    for flat layouts such as ScanNet exports)."""
    source = Path(str(scene.summary.get("source_path", "")))
    return source.parent.name if source.name == scene.scene_id else source.name


def dataset_provenance(run: RunData) -> dict[str, str]:
    """dataset -> "synthetic, profile P: <calibration>" when every scene has synthetic ground truth,
    else "real scans ...", naming the dataset root's folder (not its absolute path, which differs per machine)."""
    from ..synth.profiles import CALIBRATION

    out = {}
    for ds in run.datasets:
        scenes = run.scenes_of(ds)
        profile = dataset_profiles(run)[ds]
        if all(s.ground_truth is not None for s in scenes) and profile in CALIBRATION:
            out[ds] = f"synthetic homes, {profile} profile: {CALIBRATION[profile]}"
        else:
            roots = sorted({_root_folder(s) for s in scenes} - {""})
            folders = ", ".join(f"`{r}`" for r in roots)
            out[ds] = f"real scans, read by the {ds} adapter" + (f" from a folder {folders}" if roots else "")
    return out


def realism_with_references(
    run: RunData, reference_runs: Sequence[str | Path] = (), shared: SharedStarts | None = None
) -> pd.DataFrame:
    """The realism table of ``run`` and, below it, of each reference run (real scans to compare with)."""
    tables = []
    for source, run_dir in (("run", run.run_dir), *(("reference", Path(r)) for r in reference_runs)):
        loaded = run if source == "run" else load_run(run_dir)
        table, _ = realism_tables(loaded, shared=shared)
        if table.empty:
            continue
        provenance = dataset_provenance(loaded)
        table.insert(1, "source", source)
        table.insert(2, "provenance", [provenance[d] for d in table["dataset"]])
        tables.append(table)
    return pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()


def wall_finding_of_runs_pieces(
    run: RunData, reference_runs: Sequence[str | Path], read_points: PointsReader | None
) -> Pieces[tuple[pd.DataFrame, pd.DataFrame]]:
    """(per dataset, per scene) wall-finding tables of every scoring method of the run and of each
    reference run, each row with its ``source``, as one piece per scene of each run for
    :func:`.parallel.run_pieces`; real scans are judged on the labelled points ``read_points`` gives
    (:func:`.dataset_points.scan_points_reader`), synthetic homes on their walls."""
    sources, studies = [], []
    for source, run_dir in [("run", run.run_dir), *(("reference", Path(r)) for r in reference_runs)]:
        methods = run_methods(run_dir, list(METHODS)) or [DEFAULT_METHOD]
        datasets = run.datasets if source == "run" else None
        sources.append(source)
        studies.append(wall_finding_pieces(run_dir, methods, read_points, datasets))

    def combine(answers: list[tuple[pd.DataFrame, pd.DataFrame]]) -> tuple[pd.DataFrame, pd.DataFrame]:
        tables = [table.assign(source=source) for source, (table, _) in zip(sources, answers)]
        scenes = [per_scene.assign(source=source) for source, (_, per_scene) in zip(sources, answers)]
        return pd.concat(tables, ignore_index=True), pd.concat(scenes, ignore_index=True)

    return joined(studies, combine)


def _first_or_none(answers: list[T]) -> T | None:
    """The answer of a study of at most one piece (None when it was not asked for)."""
    return answers[0] if answers else None


def compute_studies(
    run: RunData,
    *,
    truths: Mapping[str, GroundTruth] | None = None,
    read_points: PointsReader | None = None,
    weighting: str = "scene",
    reference_runs: Sequence[str | Path] = (),
    realism: bool = True,
    methods: bool = True,
) -> StudyResults:
    """Run the search-radius, distance, precision/recall, timing, realism and method studies on a loaded run.

    ``truths`` (``dataset/scene`` -> ground truth) judges scenes without
    synthetic ground truth: real scans, from their labelled points
    (:func:`projscore.studies.dataset_points.real_scan_truths`), the same truth
    for every scoring method; ``reference_runs`` are scored runs of real scans
    whose realism rows are put beside the run's; ``read_points`` reads the real scans' labelled points
    for the wall-finding measures (without it only synthetic homes are judged there).
    """
    truths = dict(truths or {})
    judge = Judge(run.config.study)

    def pr_of(loaded: RunData) -> list[tuple[str, ScenePR]]:
        return ground_truth_pr(loaded, truths, judge)

    shared = SharedStarts()
    secs: dict[str, float] = {}
    t0 = time.perf_counter()
    selections = radius_selections(run, weighting, shared)
    references = [load_run(r) for r in reference_runs]
    reference_success = (
        pd.concat(
            [success_table(radius_selections(ref, weighting, shared)) for ref in references],
            ignore_index=True,
        )
        if references
        else None
    )
    secs["radius_and_distance"] = time.perf_counter() - t0
    # The other studies in one set of worker processes, the long pieces first.
    t0 = time.perf_counter()
    judged: Pieces[tuple[MethodComparison | None, list[tuple[str, ScenePR]]]] = (
        method_pieces(
            run,
            selections,
            None,
            selections_of=lambda r: radius_selections(r, weighting, shared),
            pr_of=pr_of,
            truth=truths,
            judge=judge,
        )
        if methods
        else Pieces([partial(pr_of, run)], lambda answers: (None, answers[0]))
    )
    settings, realism_table, (comparison, pr), (walls_found, walls_found_scenes) = run_pieces(
        Pieces([partial(surface_settings_study, run.run_dir, run.config)] if methods else [], _first_or_none),
        Pieces(
            [partial(realism_with_references, run, reference_runs, shared)] if realism else [], _first_or_none
        ),
        judged,
        wall_finding_of_runs_pieces(run, reference_runs, read_points),
    )
    secs["studies"] = time.perf_counter() - t0
    pr_scenes, pr_datasets = pr_tables(pr)
    scenes = scene_table(run.scenes)
    return StudyResults(
        run=run,
        config_label=config_label(run),
        profiles=dataset_profiles(run),
        selections=selections,
        success=success_table(selections),
        distance=distance_table(selections),
        pr=pr,
        pr_scenes=pr_scenes,
        pr_datasets=pr_datasets,
        pr_surfaces=surfaces_table(pr),
        table1=table1(run.config, {s.profile for s in run.scenes}),
        scenes=scenes,
        timing=dataset_timing(scenes),
        provenance=dataset_provenance(run),
        reference_success=reference_success,
        realism=realism_table,
        methods=comparison,
        surface_settings=settings,
        wall_finding=walls_found,
        wall_finding_scenes=walls_found_scenes,
        seconds=secs,
    )
