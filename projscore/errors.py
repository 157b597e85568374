"""The one exception family of projscore.

Every problem that a user can fix (a bad file, a bad config value, a scene that
cannot be processed) is raised as a :class:`ProjscoreError` whose message is a
single line naming the file or scene and what is wrong.  The CLI prints that
line and exits non-zero; the batch engine records it in the run manifest and
goes on with the other scenes.  Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class ProjscoreError(Exception):
    """Base class: a known, user-fixable problem; ``str(err)`` is one line."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


class InputError(ProjscoreError):
    """A dataset file is missing, truncated, corrupt or of the wrong shape."""


class ConfigError(ProjscoreError):
    """A config file or command-line value is unknown or invalid."""


class SceneError(ProjscoreError):
    """A scene is valid input but cannot be processed (no floor, no walls...)."""


def input_error(path: object, problem: str) -> InputError:
    """Build the canonical ``<path>: <problem>`` input error."""
    return InputError(f"{path}: {problem}")
