"""Where the shipped MJCF models live, for both editable and wheel installs."""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def models_dir() -> Path:
    """Return the folder holding ``khepera4/`` (repo ``models/`` or the wheel's copy)."""
    for candidate in (_PACKAGE_DIR / "_models", _PACKAGE_DIR.parents[1] / "models"):
        if (candidate / "khepera4" / "khepera4.xml").is_file():
            return candidate
    raise FileNotFoundError(
        "cannot find models/khepera4/khepera4.xml next to the package; reinstall geofence-mujoco"
    )
