"""Where the shipped MJCF models live, for both editable and wheel installs."""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parents[1]

SCENE_FILE = "scene.xml"
"""The robot-independent scene in ``models/`` (and each robot's own scene in ``models/<preset>/``)."""


def models_dir() -> Path:
    """Return the ``models/`` folder (the repo's or the wheel's copy) holding ``scene.xml``."""
    for candidate in (_PACKAGE_DIR / "_models", _PACKAGE_DIR.parents[1] / "models"):
        if (candidate / SCENE_FILE).is_file():
            return candidate
    raise FileNotFoundError(f"cannot find models/{SCENE_FILE} next to the package; reinstall geofence-mujoco")


def robot_xml_path(preset: str) -> Path:
    """The robot-only MJCF file of ``preset``: ``models/<preset>/<preset>.xml``."""
    return models_dir() / preset / f"{preset}.xml"
