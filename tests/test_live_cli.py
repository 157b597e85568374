"""``projscore live`` replays snapshots and says per step whether the live scores equal a full recompute;
the synthetic furnishing stages add objects one step at a time."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from rooms import Box, box_room

from projscore.cli import cli
from projscore.config import Config
from projscore.io.maps import save_voxel_map
from projscore.live.changes import apply_changes, box_shell, diff_maps
from projscore.ndt import build_voxel_map
from projscore.synth.generator import generate_scene, scene_seed
from projscore.synth.snapshots import STRUCTURE_SHAPES, furnishing_stages


@pytest.mark.parametrize("scoring", [None, "whole-walls"])
def test_live_replays_a_snapshot_folder(tmp_path, scoring) -> None:
    base = build_voxel_map(
        box_room(size=(3.6, 3.0, 2.4), spacing=0.04, objects=[Box((0, 0, 0, 0.4, 1.0, 1.8), 10, 9)])
    )
    box = box_shell(base.origin, 0.1, (1.4, 1.2, 0.0), (2.0, 1.8, 0.9), 3, 20)
    maps = [base, apply_changes(base, box)]
    for i, vmap in enumerate(maps):
        save_voxel_map(tmp_path / f"{i:02d}.npz", vmap)
    config = tmp_path / "config.yaml"
    config.write_text("score:\n  step_m: 0.4\n  angles: 8\n")
    res = CliRunner().invoke(
        cli,
        [
            "live",
            "--snapshots",
            str(tmp_path),
            "--near",
            "1.8,1.5",
            "--radius",
            "1.5",
            "--config",
            str(config),
            *([] if scoring is None else ["--scoring", scoring]),
        ],
    )
    assert res.exit_code == 0, res.output
    lines = [line for line in res.output.splitlines() if line.startswith("step")]
    assert len(lines) == 2
    assert all(line.endswith("equals full recompute: yes") for line in lines)
    assert "built (4 walls" in lines[0] and "best (" in lines[1]
    # A box in the middle of the room changes no wall: the update is incremental.
    assert "0 walls changed" in lines[1] and "full rescore" not in lines[1]
    assert f"1 of 1 updates incremental ({scoring or 'paper'})" in res.output


def test_live_needs_one_source(tmp_path) -> None:
    res = CliRunner().invoke(cli, ["live", "--near", "1,1"])
    assert res.exit_code == 1 and "either --snapshots" in res.output
    res = CliRunner().invoke(cli, ["live", "--snapshots", str(tmp_path), "--near", "1,1"])
    assert res.exit_code == 1 and "no map snapshots" in res.output


def test_furnishing_stages_add_objects_and_keep_the_rest() -> None:
    scene = generate_scene("scannet", "scene0005_00", scene_seed(0, "scannet", 5))
    furniture = [o.instance for o in scene.objects if o.shape not in STRUCTURE_SHAPES]
    stages = list(furnishing_stages("scannet", 5, 0, stages=3, ndt_cfg=Config().ndt))
    assert len(stages) == 3
    assert not np.isin(stages[0].instance, furniture).any()
    assert np.isin(furniture, stages[-1].instance).sum() >= len(furniture) - 1  # tiny objects may lose a vote
    # A cell that no added object reaches keeps its statistics exactly.
    change = diff_maps(stages[0], stages[1])
    assert 0 < change.n_cells < len(stages[1])
    keys0 = {tuple(c) for c in stages[0].ijk.tolist()}
    touched = {tuple(c) for c in change.set_ijk.tolist()} | {tuple(c) for c in change.removed_ijk.tolist()}
    assert touched and len(touched & keys0) < len(keys0) // 4
