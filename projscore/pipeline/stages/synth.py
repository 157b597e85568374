"""synth stage: one generated synthetic scene (its "scene" is ``OUT/<profile>/<scene_id>``).

The run folder is the synthetic dataset root ``OUT``: its manifest
(``OUT/manifest.json``) records each generated scene, with the scene's seed and
index as task parameters and the ``synth`` config section as its hash, so a
rerun skips scenes that are already there and up to date.
"""

from __future__ import annotations

from pathlib import Path

from ...config import Config
from ...io.scene_folder import SceneFolder
from ...synth.suite import SceneJob, make_scene
from ..engine import DaskSession, StageReport, run_stage
from ..stage import SceneTask, Stage


def synth_tasks(jobs: list[SceneJob], out: Path) -> list[SceneTask]:
    """One task per scene to generate under ``out``."""
    return [
        SceneTask(
            dataset=job.profile,
            scene_id=job.scene_id,
            scene_dir=SceneFolder(Path(out), job.profile, job.scene_id).dir,
            params=(("index", job.index), ("seed", job.seed)),
        )
        for job in jobs
    ]


def run(task: SceneTask, config: Config) -> dict:
    """Generate one scene and write its files in the profile's native layout."""
    job = SceneJob(task.dataset, int(task.param("index")), task.scene_id, int(task.param("seed")))
    return make_scene(job, Path(task.scene_dir).parent.parent, config.synth)


STAGE = Stage(
    name="synth",
    run=run,
    outputs=("ground_truth", "ground_truth_masks", "synthetic_scene.json"),
    config_sections=("synth",),  # the scene's own seed is a task parameter
)


def run_synth(
    jobs: list[SceneJob],
    out: str | Path,
    config: Config,
    *,
    workers: int = 1,
    force: bool = False,
    progress: bool = True,
    session: DaskSession | None = None,
) -> StageReport:
    """Generate every job not already up to date under ``out`` (``workers`` > 1: a local Dask cluster)."""
    tasks = synth_tasks(jobs, Path(out))
    return run_stage(
        STAGE, tasks, config, run_dir=out, workers=workers, force=force, progress=progress, session=session
    )
