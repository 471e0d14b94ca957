"""Identify a MuJoCo robot preset as a plant: what it does with a held (v, omega) command.

Measures, on the generated model of each preset at the experiment's arena, with every command
scaled from the Khepera IV's (speeds by the preset's wheel-speed limit / 0.814 m/s, turn rates
also by 0.1054 m / its wheel separation, so each wheel sees the same share of its limit):

* steady circles: realised speed and turn rate against the command, and the sideslip (course
  minus heading of the pose site), for several (v, omega);
* a turn-rate step (0 -> 1 rad/s while rolling at 0.5 m/s for the Khepera): the turn rate after
  10, 20, 60 and 150 ms, and ``lag_s``, the first time it reaches 95 % of the step;
* a launch from rest at 0.5 m/s with omega = 0.5 rad/s commanded: how long both wheels stay at
  the same speed (no torque left to turn);
* a straight launch from rest to 90 % of the wheel-speed limit: ``accel_mps2``, the mean
  acceleration of the pose site between 20 % and 80 % of the target speed;

The numbers behind ``geofence_mujoco.robots.plant_facts`` and ``scripts/diagnose_containment.py``. The
report's top level is the Khepera IV's (what the README quotes); ``presets`` holds every
preset's, Khepera included:

    python scripts/plant_identification.py reports/plant_identification.json [--preset NAME ...]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import mujoco
import numpy as np

from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.core.wheels import WheelCommand, wheel_speeds
from geofence_mujoco.physics.backend import PhysicsPlant
from geofence_mujoco.provenance import versions
from geofence_mujoco.robots.presets import PRESET_NAMES, PRESETS

REPO = Path(__file__).resolve().parents[1]
PERIOD_S = 0.01
KHEPERA = PRESETS["khepera4"]
CIRCLES = ((0.5, 0.0), (0.5, 0.5), (0.3, 1.0), (0.7, 0.7), (0.5, 2.0), (0.7, 1.4))
"""Khepera (v [m/s], omega [rad/s]) of the steady circles; scaled per preset (module docstring)."""
LAG_SHARE = 0.95
"""Share of the turn-rate step that defines ``lag_s`` [-]."""


def _scale_speed(preset: str, speed_mps: float) -> float:
    return speed_mps * (PRESETS[preset].wheel_speed_limit_mps / KHEPERA.wheel_speed_limit_mps)


def _scale_turn(preset: str, omega_radps: float) -> float:
    dims = PRESETS[preset]
    return _scale_speed(preset, omega_radps) * (KHEPERA.wheel_separation_m / dims.wheel_separation_m)


def _overrides(preset: str, speed_mps: float) -> list[str]:
    return [
        "video.enabled=false",
        f"robot.preset={preset}",
        "robot.wheel_speed_limit=null",
        f"robot.speed={_scale_speed(preset, speed_mps)!r}",
    ]


def _plant(preset: str) -> PhysicsPlant:
    scenario = REPO / "scenarios" / "khepera_experiment.yaml"
    return PhysicsPlant(load_scenario(scenario, _overrides(preset, 0.5)))


def _hold(plant: PhysicsPlant, preset: str, speed: float, omega: float) -> None:
    left, right = wheel_speeds(speed, omega, PRESETS[preset].wheel_separation_m)
    plant.apply(WheelCommand(left, right, False))


def steady_circle(preset: str, speed: float, omega: float, seconds: float = 6.0) -> dict:
    plant = _plant(preset)
    _hold(plant, preset, speed, omega)
    poses = []
    for _ in range(round(seconds / PERIOD_S)):
        plant.advance(PERIOD_S)
        poses.append(plant.pose())
    p = np.array(poses[len(poses) // 2 :])
    vx, vy = np.gradient(p[:, 0], PERIOD_S), np.gradient(p[:, 1], PERIOD_S)
    turn = np.gradient(np.unwrap(p[:, 2]), PERIOD_S)
    slip = np.angle(np.exp(1j * (np.arctan2(vy, vx) - p[:, 2])))[2:-2]
    realised_speed, realised_turn = float(np.hypot(vx, vy).mean()), float(turn.mean())
    return {
        "speed_mps": speed,
        "omega_radps": omega,
        "speed_share": realised_speed / speed,
        "turn_share": realised_turn / omega if omega else None,
        "sideslip_deg": math.degrees(float(slip.mean())),
        "slip_time_s": float(slip.mean()) / omega if omega else None,
    }


def turn_step(preset: str) -> dict:
    speed, omega = _scale_speed(preset, 0.5), _scale_turn(preset, 1.0)
    plant = _plant(preset)
    _hold(plant, preset, speed, 0.0)
    for _ in range(200):
        plant.advance(PERIOD_S)
    _hold(plant, preset, speed, omega)
    m, d = plant.model, plant.data
    headings = []
    for _ in range(150):
        mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        headings.append(plant.pose()[2])
    rate = np.diff(np.unwrap(headings)) / m.opt.timestep
    at = {f"omega_at_{ms}ms": float(rate[round(ms / 1000 / m.opt.timestep) - 2]) for ms in (10, 20, 60, 150)}
    reached = np.flatnonzero(rate >= LAG_SHARE * omega)
    lag_s = float((reached[0] + 2) * m.opt.timestep) if len(reached) else None
    return {
        "from_radps": 0.0,
        "to_radps": omega,
        "speed_mps": speed,
        **at,
        "peak_radps": float(rate.max()),
        "lag_s": lag_s,
    }


def launch(preset: str) -> dict:
    speed, omega = _scale_speed(preset, 0.5), _scale_turn(preset, 0.5)
    plant = _plant(preset)
    _hold(plant, preset, speed, omega)
    m, d = plant.model, plant.data
    for k in range(1, 1000):
        mujoco.mj_step(m, d)
        left, right = plant.wheel_speeds()
        if right - left > 0.5 * omega * PRESETS[preset].wheel_separation_m:
            return {"speed_mps": speed, "omega_radps": omega, "straight_for_s": k * m.opt.timestep}
    return {"speed_mps": speed, "omega_radps": omega, "straight_for_s": None}


def acceleration(preset: str) -> dict:
    target = 0.9 * PRESETS[preset].wheel_speed_limit_mps
    plant = _plant(preset)
    _hold(plant, preset, target, 0.0)
    m, d = plant.model, plant.data
    site, velocity = plant.model.site(plant.names.pose_site).id, np.zeros(6)
    times, speeds = [], []
    for k in range(1, 1000):
        mujoco.mj_step(m, d)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, velocity, 1)
        times.append(k * m.opt.timestep)
        speeds.append(float(velocity[3]))
        if speeds[-1] >= 0.8 * target:
            break
    t, v = np.array(times), np.array(speeds)
    start = int(np.flatnonzero(v >= 0.2 * target)[0])
    return {"target_mps": target, "accel_mps2": float((v[-1] - v[start]) / (t[-1] - t[start]))}


def identify(preset: str) -> dict:
    return {
        "preset": preset,
        "circles": [
            steady_circle(preset, _scale_speed(preset, v), _scale_turn(preset, w)) for v, w in CIRCLES
        ],
        "turn_step": turn_step(preset),
        "launch": launch(preset),
        "acceleration": acceleration(preset),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--preset", action="append", choices=PRESET_NAMES, help="default: every preset")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    presets = args.preset or list(PRESET_NAMES)
    reports = {p: identify(p) for p in presets}
    report = {**reports.get("khepera4", {}), "presets": reports, "versions": versions()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    print(
        json.dumps(
            {p: {k: r[k] for k in ("turn_step", "acceleration")} for p, r in reports.items()}, indent=1
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
