"""Shared fixtures: scenario mappings written the way a user would write them."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import copy
import math
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"

# The paper's law as printed (robust layer off); tests of the robust layer switch it on.
PAPER_KINEMATIC = {
    "name": "paper_test",
    "backend": "kinematic",
    "duration": 20.0,
    "geometry": {
        "orbit": {"center": [0.0, 0.0], "radius": 1.0, "direction": "ccw"},
        "fence": {"center": [0.5, 0.0], "radius": math.sqrt(2.5)},
    },
    "robot": {
        "start": {"x": -0.9, "y": -0.6653, "heading_deg": -60.0},
        "speed": 1.0,
        "wheel_speed_limit": float("inf"),
    },
    "controller": {"kappa": 0.02, "root": "small", "rate_hz": 500, "robust": {"enabled": False}},
    "video": {"enabled": False},
}


def scenario_dict(**sections) -> dict:
    """A deep copy of the paper scenario with sections updated (nested dicts merged)."""
    data = copy.deepcopy(PAPER_KINEMATIC)
    for key, value in sections.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            _merge(data[key], value)
        else:
            data[key] = value
    return data


def mocap_sensors(noise: bool, latency_steps: int, seed: int) -> dict:
    """The ``sensors`` section of the property tests: 2 mm / 0.5 deg motion-capture noise or none."""
    return {
        "position_noise_std": 0.002 * noise,
        "heading_noise_std_deg": 0.5 * noise,
        "latency_steps": latency_steps,
        "seed": seed,
    }


def _merge(base: dict, update: dict) -> None:
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _merge(base[key], value)
        else:
            base[key] = value


@pytest.fixture
def write_scenario(tmp_path):
    """Write a scenario mapping to a YAML file and return its path."""

    def write(data: dict, name: str = "scenario.yaml") -> Path:
        path = tmp_path / name
        path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
        return path

    return write
