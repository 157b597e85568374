"""The report's Environment section: the machine and package versions that made it (``environment.json``)."""

from __future__ import annotations

from ..environment import Environment


def environment_markdown(env: Environment) -> list[str]:
    """The lines of the ``## Environment`` section of report.md."""
    versions = ", ".join(f"{name} {version or '(not installed)'}" for name, version in env.packages.items())
    lock = (
        f"`requirements.lock` sha256 `{env.lock_sha256[:16]}`"
        if env.lock_sha256
        else "no `requirements.lock`"
    )
    return [
        "## Environment",
        "",
        f"Made with Python {env.python} on {env.platform}, CPU {env.cpu_model or 'unknown'} "
        f"({env.cpu_simd or 'no vector features recorded'}); {versions}; "
        f"{lock} (all of it in `environment.json`). Other versions or another CPU may change numbers in "
        "their last digits.",
        "",
    ]
