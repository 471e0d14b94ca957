"""Identify the MuJoCo Khepera IV as a plant: what it does with a held (v, omega) command.

Measures, on the shipped model at the experiment's arena:

* steady circles: realised speed and turn rate against the command, and the sideslip (course
  minus heading of the pose site), for several (v, omega);
* a turn-rate step (0 -> 1 rad/s while rolling at 0.5 m/s): the turn rate after 10, 20, 60
  and 150 ms;
* a launch from rest at 0.5 m/s with omega = 0.5 rad/s commanded: how long both wheels stay
  at the same speed (no torque left to turn).

The numbers behind ``geofence_mujoco.plants`` and ``scripts/diagnose_containment.py``:

    python scripts/plant_identification.py reports/plant_identification.json
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import mujoco
import numpy as np

from geofence_mujoco.physics.backend import PhysicsPlant
from geofence_mujoco.scenario import load_scenario
from geofence_mujoco.wheels import WheelCommand, wheel_speeds

REPO = Path(__file__).resolve().parents[1]
PERIOD_S = 0.01
CIRCLES = ((0.5, 0.0), (0.5, 0.5), (0.3, 1.0), (0.7, 0.7), (0.5, 2.0), (0.7, 1.4))


def _plant() -> PhysicsPlant:
    return PhysicsPlant(
        load_scenario(REPO / "scenarios" / "khepera_experiment.yaml", ["video.enabled=false"])
    )


def _hold(plant: PhysicsPlant, speed: float, omega: float) -> None:
    left, right = wheel_speeds(speed, omega, 0.1054)
    plant.apply(WheelCommand(left, right, False))


def steady_circle(speed: float, omega: float, seconds: float = 6.0) -> dict:
    plant = _plant()
    _hold(plant, speed, omega)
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


def turn_step() -> dict:
    plant = _plant()
    _hold(plant, 0.5, 0.0)
    for _ in range(200):
        plant.advance(PERIOD_S)
    _hold(plant, 0.5, 1.0)
    m, d = plant.model, plant.data
    headings = []
    for _ in range(150):
        mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        headings.append(plant.pose()[2])
    rate = np.diff(np.unwrap(headings)) / m.opt.timestep
    at = {f"omega_at_{ms}ms": float(rate[round(ms / 1000 / m.opt.timestep) - 2]) for ms in (10, 20, 60, 150)}
    return {"from_radps": 0.0, "to_radps": 1.0, "speed_mps": 0.5, **at, "peak_radps": float(rate.max())}


def launch() -> dict:
    plant = _plant()
    _hold(plant, 0.5, 0.5)
    m, d = plant.model, plant.data
    for k in range(1, 1000):
        mujoco.mj_step(m, d)
        left, right = plant.wheel_speeds()
        if right - left > 0.5 * 0.5 * 0.1054:
            return {"speed_mps": 0.5, "omega_radps": 0.5, "straight_for_s": k * m.opt.timestep}
    return {"speed_mps": 0.5, "omega_radps": 0.5, "straight_for_s": None}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    report = {
        "circles": [steady_circle(v, w) for v, w in CIRCLES],
        "turn_step": turn_step(),
        "launch": launch(),
    }
    Path(argv[0]).parent.mkdir(parents=True, exist_ok=True)
    Path(argv[0]).write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
