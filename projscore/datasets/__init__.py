"""Dataset adapters: each turns one dataset's files into :class:`LabelledPoints`.

Adapters are registered by name in :data:`ADAPTERS` (a plain dict of import
paths, loaded on first use).  Every adapter's module docstring draws the folder
tree it expects.  All adapters produce metres, +z up, NYU40 labels, and raise
:class:`~projscore.errors.InputError` naming the file and the problem.
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from pathlib import Path

from ..config import Config
from ..errors import ConfigError, input_error
from ..io.artifact_names import ARTIFACTS
from ..types import LabelledPoints

GROUND_TRUTH_FILES = (ARTIFACTS["ground_truth"], ARTIFACTS["ground_truth_masks"])
"""Files a synthetic scene folder may hold beside the data; build-maps copies them into the run."""


class Adapter(ABC):
    """One dataset layout."""

    name: str = ""
    """Registry name, e.g. ``scannet``."""
    profile: str = ""
    """Dataset profile for profile-dependent parameters (alpha): hypersim, scannet, morphia, s3dis."""

    @abstractmethod
    def list_scenes(self, root: Path) -> list[str]:
        """Scene ids found under ``root``, sorted."""

    @abstractmethod
    def scene_dir(self, root: Path, scene_id: str) -> Path:
        """The folder that holds one scene (where ground-truth files would be)."""

    @abstractmethod
    def scene_files(self, root: Path, scene_id: str) -> list[Path]:
        """The input files of one scene (their content fingerprints the scene)."""

    @abstractmethod
    def load(self, root: Path, scene_id: str, config: Config) -> LabelledPoints:
        """Read one scene."""

    def check_root(self, root: Path) -> Path:
        root = Path(root)
        if not root.is_dir():
            raise input_error(root, f"{self.name} dataset root is not a folder")
        return root


ADAPTERS: dict[str, str] = {
    "scannet": "projscore.datasets.scannet:ADAPTER",
    "scannet-export": "projscore.datasets.scannet_export:ADAPTER",
    "s3dis": "projscore.datasets.s3dis:ADAPTER",
    "morphia": "projscore.datasets.morphia:ADAPTER",
    "hypersim": "projscore.datasets.hypersim:ADAPTER",
}
"""Adapter name -> ``module:attribute`` of its :class:`Adapter` instance."""


def get_adapter(name: str) -> Adapter:
    """The adapter registered under ``name``."""
    if name not in ADAPTERS:
        raise ConfigError(f"unknown dataset '{name}'; known: {', '.join(sorted(ADAPTERS))}")
    module, attr = ADAPTERS[name].split(":")
    return getattr(importlib.import_module(module), attr)
