"""`make reproduce DATASETS=...` on real scans: its own run and results folders, provenance in the report."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from projscore.cli.reproduce import command as reproduce

SCANS = ("scene0001_00", "scene0004_00")  # a room with walls to project on, and the glass-walled one


def _two_scans(realdata_scannet: Path, root: Path) -> Path:
    root.mkdir(parents=True)
    for scene in SCANS:
        for part in ("vert", "sem_label", "ins_label", "bbox"):
            shutil.copyfile(realdata_scannet / f"{scene}_{part}.npy", root / f"{scene}_{part}.npy")
    return root


@pytest.mark.slow
def test_a_study_of_real_scans_gets_its_own_folders_and_says_they_are_real(
    realdata_scannet: Path, tmp_path: Path, monkeypatch
) -> None:
    scans = _two_scans(realdata_scannet, tmp_path / "scans")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "two.yaml").write_text("methods: [paper, 2d-map]\n")
    args = ["--datasets", f"scannet-export={scans}", "--workers", "1", "--config", "two.yaml"]
    res = CliRunner().invoke(reproduce, args)
    assert res.exit_code == 0, res.output
    steps = next(line for line in res.output.splitlines() if line.startswith("reproduce: steps: "))
    named = [part.rsplit(" ", 2)[0] for part in steps.removeprefix("reproduce: steps: ").split("; ")]
    assert named == ["build-maps", "scoring", "report", "warp example"]  # no synthetic homes for real scans
    report = (tmp_path / "results" / "scannet-export" / "report.md").read_text()
    assert (tmp_path / "runs" / "scannet-export" / "scannet-export" / "scene0001_00" / "scores.npz").is_file()
    assert (
        not (tmp_path / "results" / "synthetic").exists() and not (tmp_path / "runs" / "synthetic").exists()
    )
    assert not (tmp_path / "datasets").exists()  # no synthetic suite is generated for a real study
    assert (
        "- **scannet-export**: real scans, read by the scannet-export adapter from a folder `scans`."
        in report
    )
    assert "synthetic homes," not in report  # no dataset is called synthetic
    assert "| statistic | scannet-export (real) |" in report  # the realism table of the real scans
    # Both methods, judged against the scans' own labelled points.
    assert (tmp_path / "runs" / "scannet-export" / "scannet-export" / "scene0001_00" / "2d-map").is_dir()
    methods = pd.read_csv(tmp_path / "results" / "scannet-export" / "methods.csv")
    assert list(methods["method"]) == ["paper", "2d-map"]
    assert methods["precision_pct"].notna().all() and methods["true_success_pct_1.2m"].notna().all()
    assert "## Methods side by side" in report
    # The committed reference results of the synthetic suite are never the target of another study.
    res = CliRunner().invoke(reproduce, [*args, "--out", "results/synthetic"])
    assert res.exit_code == 2 and "results/synthetic holds the reference results" in res.output
