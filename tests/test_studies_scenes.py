"""The pictured synthetic scenes: gathered by the studies (with the scan the adapter reads), drawn by the report."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from helpers.synth_scene import SMALL

from projscore.config import Config
from projscore.datasets import get_adapter
from projscore.report.synth_plots import write_profile_pictures
from projscore.studies.dataset_points import profile_scenes
from projscore.synth.generator import generate_scene
from projscore.synth.suite import make_scene, plan


@pytest.mark.slow
def test_one_scene_per_profile_with_the_scan_the_adapter_reads(tmp_path: Path) -> None:
    root = tmp_path / "synth"
    jobs = plan("morphia", 2, 5) + plan("scannet", 1, 5)
    for job in jobs[:2]:  # only the MORPHIA scenes are written
        make_scene(job, root, SMALL)
    got = profile_scenes(jobs[:2], data_root=root)
    assert [(p.profile, p.scene_id) for p in got] == [("morphia", "apartment_01")]
    assert got[0].scene == generate_scene("morphia", "apartment_01", jobs[0].seed)
    want = get_adapter("morphia").load(root / "morphia", "apartment_01", Config())
    np.testing.assert_array_equal(got[0].points.xyz, want.xyz)
    np.testing.assert_array_equal(got[0].points.semantic, want.semantic)
    plain = profile_scenes(jobs)  # no data root: no scan is read
    assert [(p.profile, p.points) for p in plain] == [("morphia", None), ("scannet", None)]

    with_scan = write_profile_pictures(got, tmp_path / "a")
    without = write_profile_pictures(plain, tmp_path / "b")
    assert [p.name for p in with_scan] == ["morphia_apartment_01.png"]
    assert [p.name for p in without] == ["morphia_apartment_01.png", "scannet_scene0000_00.png"]
    # The scan adds a third panel of the same size as the ray-cast view.
    w3 = cv2.imread(str(with_scan[0])).shape[1]
    w2 = cv2.imread(str(without[0])).shape[1]
    assert 1.3 < w3 / w2 < 1.6
