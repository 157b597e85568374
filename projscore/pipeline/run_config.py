"""``RUN/config.yaml``: the resolved config a run was made with, every key (the ``batch`` section as its
defaults), under a first line ``# config hash: <16 hex> (hash version N)``."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..config import HASH_VERSION, BatchConfig, Config, config_hash, dump_config
from ..io import write_text_atomic
from ..io.scene_folder import run_file


def write_run_config(run_dir: str | Path, cfg: Config) -> str:
    """Write ``RUN/config.yaml`` (the resolved config, every key, with its hash); return the hash.

    The ``batch`` section (how many workers, which scheduler) is written as its
    defaults: it does not change any result, and a later stage that reads this
    file should not inherit another command's worker count.
    """
    cfg = dataclasses.replace(cfg, batch=BatchConfig())
    digest = config_hash(cfg)
    Path(run_dir).mkdir(parents=True, exist_ok=True)
    write_text_atomic(
        run_file(run_dir, "config"),
        f"# config hash: {digest} (hash version {HASH_VERSION})\n" + dump_config(cfg),
    )
    return digest
