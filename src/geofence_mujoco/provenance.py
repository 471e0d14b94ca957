"""The package versions a generated number was made with.

A physics result is reproducible only with the versions that made it: MuJoCo 4.1.0 moves
results of 4.0.1 in the last digits. Every committed report and the README's generated
blocks therefore record :func:`versions`; ``requirements/lock-py311.txt`` pins the same
versions for a fresh install.
"""

from __future__ import annotations

import os
import platform
from importlib import metadata

NUMERIC_PACKAGES = ("mujoco", "dm-control", "numpy", "gymnasium")
"""The distributions whose versions can change a generated number."""


def versions() -> dict[str, str]:
    """``{"python": "3.11", "mujoco": "4.0.1", ...}``: Python's minor version and :data:`NUMERIC_PACKAGES`.

    A distribution that is not installed is recorded as ``"absent"``.
    """
    found = {"python": ".".join(platform.python_version_tuple()[:2])}
    for name in NUMERIC_PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = "absent"
    return found


def describe(recorded: dict[str, str]) -> str:
    """``Python 3.11, mujoco 4.0.1, dm-control 1.0.52, ...`` for tables and notes."""
    return ", ".join(f"{'Python' if k == 'python' else k} {v}" for k, v in recorded.items())


def machine() -> str:
    """``2 cores, x86_64, Python 3.11.7``: where a timing was measured."""
    return f"{os.cpu_count()} cores, {platform.machine()}, Python {platform.python_version()}"
