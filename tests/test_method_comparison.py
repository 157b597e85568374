"""Methods side by side: the comparison table, true success and the report section, on hand-built runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers.report_run import make_tiny_run, write_scene

from projscore.report.render import write_report
from projscore.studies.loader import load_run, run_methods
from projscore.studies.run_studies import compute_studies


@pytest.fixture
def tiny_run(tmp_path: Path) -> Path:
    return make_tiny_run(tmp_path)


def _with_method_on_the_door(run: Path, method: str = "2d-map") -> None:
    """``method``'s artifacts for every scene: the same scores, but each rectangle over the door (u 1.5-2.0 m)."""
    for scene in sorted(run.glob("synth-*/*")):
        profile = "morphia" if "morphia" in scene.parent.name else "scannet"
        diagonal = 1.0 if profile == "morphia" else 0.5
        write_scene(scene / method, profile, diagonal, gt=False, u0_m=1.4)


def test_methods_are_found_and_loaded_from_their_sub_folders(tiny_run: Path):
    assert run_methods(tiny_run, ["paper", "2d-map", "no-angle"]) == ["paper"]
    _with_method_on_the_door(tiny_run)
    assert run_methods(tiny_run, ["paper", "2d-map", "no-angle"]) == ["paper", "2d-map"]
    run = load_run(tiny_run, method="2d-map")
    assert run.method == "2d-map" and len(run.scenes) == 3
    # its own surfaces, the shared ground truth
    assert np.allclose(run.scenes[0].surfaces["c1x"], 1.4)
    assert run.scenes[0].ground_truth is not None


def test_true_success_asks_the_ground_truth_and_claimed_success_does_not(tiny_run: Path):
    _with_method_on_the_door(tiny_run)
    cmp = compute_studies(load_run(tiny_run), realism=False).methods
    assert cmp.methods == ("paper", "2d-map")
    t = cmp.table.set_index(["dataset", "method"])
    paper, other = t.loc[("synth-morphia", "paper")], t.loc[("synth-morphia", "2d-map")]
    # Both claim a 1 m image from every start (diagonal 1.0 >= 0.767 m) ...
    assert paper["success_pct_1.2m"] == 100.0 and other["success_pct_1.2m"] == 100.0
    # ... but only paper's rectangle (u 0.5-1.37 m) is free; 2d-map's (u 1.4-2.27 m) is 57 % door.
    assert paper["true_success_pct_1.2m"] == 100.0 and other["true_success_pct_1.2m"] == 0.0
    assert paper["precision_pct"] == 100.0 and other["precision_pct"] == 0.0
    assert other["fp"] > 0 and paper["fp"] == 0
    fp = cmp.fp_causes[(cmp.fp_causes["method"] == "2d-map") & (cmp.fp_causes["fp"] > 0)]
    assert set(fp["cause"]) == {"door"}  # what the ground truth says lies under its rectangles
    # ScanNet-like scene: 0.5 m images never succeed, whatever the wall
    s = t.loc[("synth-scannet", "paper")]
    assert s["success_pct_1.2m"] == 0.0 and s["true_success_pct_1.2m"] == 0.0
    # the same random starts for both methods: the driven distances agree
    assert paper["driven_m"] == other["driven_m"]


def test_report_shows_the_methods_section_only_with_two_methods(tiny_run: Path, tmp_path: Path):
    out = tmp_path / "one"
    write_report(compute_studies(load_run(tiny_run), realism=False), out)
    assert "## Methods side by side" not in (out / "report.md").read_text()
    assert not (out / "methods.csv").exists()
    _with_method_on_the_door(tiny_run)
    out = tmp_path / "two"
    write_report(compute_studies(load_run(tiny_run), realism=False), out)
    text = (out / "report.md").read_text()
    assert "## Methods side by side" in text
    assert "- **2d-map** (" in text and "0.0 % are free in the ground truth (paper 50.0 %)" in text
    assert "the false positives it adds over paper's cover mostly door (+3)" in text
    for name in ("methods.csv", "methods_success.csv", "fp_causes.csv", "methods_synth-morphia.png"):
        assert (out / name).is_file(), name


def test_a_surface_on_an_unsuitable_finish_is_a_false_positive_when_the_finish_counts(tiny_run: Path):
    from projscore.io import read_json, write_json_atomic, write_npz_atomic

    for scene in sorted(tiny_run.glob("synth-morphia/*")):
        doc = read_json(scene / "ground_truth.json")
        masks = dict(np.load(scene / "ground_truth_masks.npz"))
        dark = np.ones_like(masks["wall_0"])
        dark[:, :140] = False  # u 0-1.4 m: a dark finish under paper's images (u 0.5-1.37 m)
        masks["appearance_wall_0"] = dark
        doc["walls"][0]["appearance"] = {"kind": "dark", "mask_key": "appearance_wall_0"}
        write_npz_atomic(scene / "ground_truth_masks.npz", masks)
        write_json_atomic(scene / "ground_truth.json", doc)
    t = compute_studies(load_run(tiny_run), realism=False).methods.table.set_index(["dataset", "method"])
    paper = t.loc[("synth-morphia", "paper")]
    assert paper["precision_pct"] == 100.0 and paper["finish_precision_pct"] == 0.0
    # no painted ground truth: not judged
    assert np.isnan(t.loc[("synth-scannet", "paper")]["finish_f1_pct"])
