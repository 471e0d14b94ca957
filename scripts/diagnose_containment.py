"""Separate the causes of the physics/kinematic gap, one at a time, on the same starts.

For every kappa in {0.005, 0.02, 0.05, 0.1, 0.2, 0.5} and v in {0.3, 0.5, 0.7} (Khepera
experiment geometry, its start, `scale` saturation, no noise, 300 s) it runs the paper's law
(robust layer off) on:

* ``kinematic``: the ideal unicycle of the paper at the same 100 Hz hold;
* ``kinematic+slip``: the same with the tyre behaviour measured on the MuJoCo model added
  (course = heading + tau_slip omega, speed and turn rate short by the measured shares);
* ``physics``: the MuJoCo Khepera IV as shipped;
* ``physics/stiff_drive``: the torque limit and the velocity-servo gain raised 100x and 10x
  (actuator dynamics and torque limit removed);
* ``physics/500Hz``: a 2 ms hold (ZOH period);
* ``physics/axle_pose``: the pose read at the floor under the axle instead of the shell
  centre (pose-site offset and tilt);
* ``physics+speed_feedback``: the law evaluated at the encoder speed (speed mismatch);
* ``physics+course``: the law fed the estimated course (sideslip);

and the whole robust layer (``physics+robust``). It writes a JSON report; the README table
is made from it by ``scripts/containment_tables.py``.

    python scripts/diagnose_containment.py reports/containment_diagnosis.json [--duration 300]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.core.wheels import body_twist
from geofence_mujoco.loop.assembly import ROBUST_PARTS, build_loop, check_start, make_law, start_pose
from geofence_mujoco.loop.kinematic import UnicyclePlant, arc
from geofence_mujoco.physics.arena import ARENA_NAMES
from geofence_mujoco.physics.backend import PhysicsPlant
from geofence_mujoco.provenance import versions

REPO = Path(__file__).resolve().parents[1]
KAPPAS = (0.005, 0.02, 0.05, 0.1, 0.2, 0.5)
SPEEDS_MPS = (0.3, 0.5, 0.7)

SLIP_TIME_S = -0.0095
"""Measured on the model: course - heading = -9.5 ms x omega (plant_identification.py)."""
SPEED_SHARE = 1.0 - 0.0026
"""Measured: the model rolls at 99.74 % of the wheel rim speed."""
TURN_SHARE = 1.0 - 0.0052
"""Measured: the model turns at 99.48 % of the commanded turn rate."""

VARIANTS = (
    "kinematic",
    "kinematic+slip",
    "physics",
    "physics/stiff_drive",
    "physics/500Hz",
    "physics/axle_pose",
    "physics+speed_feedback",
    "physics+course",
    "physics+robust",
)


class SlippingUnicycle(UnicyclePlant):
    """The ideal unicycle with the model's measured sideslip and speed and turn shortfall."""

    def advance(self, duration_s: float) -> None:
        speed, omega = body_twist(self._command.v_left_mps, self._command.v_right_mps, self._separation_m)
        speed, omega = speed * SPEED_SHARE, omega * TURN_SHARE
        bias = SLIP_TIME_S * omega
        x, y, heading = arc(self._x, self._y, self._heading + bias, speed, omega, duration_s)
        self._x, self._y, self._heading = x, y, heading - bias


class AxlePosePlant(PhysicsPlant):
    """The physics plant whose pose is read at the chassis frame (floor under the axle)."""

    def pose(self) -> tuple[float, float, float]:
        body = self.model.body(ARENA_NAMES.robot_body).id
        pos, rot = self.data.xpos[body], self.data.xmat[body]
        return float(pos[0]), float(pos[1]), math.atan2(rot[3], rot[0])


def scenario_for(variant: str, kappa: float, speed: float, duration: float):
    robust = {
        "physics+speed_feedback": "speed_feedback",
        "physics+course": "course_compensation",
    }
    sets = [
        f"controller.kappa={kappa}",
        f"robot.speed={speed}",
        "robot.saturation=scale",
        f"duration={duration}",
        "video.enabled=false",
    ]
    if variant == "physics+robust":
        pass
    elif variant in robust:
        sets += [f"controller.robust.{p}={'true' if p == robust[variant] else 'false'}" for p in ROBUST_PARTS]
    else:
        sets.append("controller.robust.enabled=false")
    if variant.startswith("kinematic"):
        sets.append("backend=kinematic")
    if variant == "physics/500Hz":
        sets.append("controller.rate_hz=500")
    return load_scenario(REPO / "scenarios" / "khepera_experiment.yaml", sets)


def plant_for(variant: str, scenario):
    x, y, heading = start_pose(scenario)
    if variant == "kinematic":
        return UnicyclePlant(x, y, heading, scenario.robot.dimensions.wheel_separation_m), None
    if variant == "kinematic+slip":
        return SlippingUnicycle(x, y, heading, scenario.robot.dimensions.wheel_separation_m), None
    if variant == "physics/axle_pose":
        return AxlePosePlant(scenario), None
    plant = PhysicsPlant(scenario)
    if variant != "physics/stiff_drive":
        return plant, None
    m = plant.model
    saved = (m.actuator_forcerange.copy(), m.actuator_gainprm.copy(), m.actuator_biasprm.copy())
    m.actuator_forcerange[:] *= 100.0
    m.actuator_gainprm[:, 0] *= 10.0
    m.actuator_biasprm[:, 2] *= 10.0
    return plant, saved


def run_one(variant: str, kappa: float, speed: float, duration: float) -> dict:
    scenario = scenario_for(variant, kappa, speed, duration)
    law = make_law(scenario)
    check_start(scenario, law)
    plant, saved = plant_for(variant, scenario)
    try:
        cols = build_loop(scenario, plant, law=law, prealign=False).run().columns
    finally:
        if saved is not None:
            m = plant.model
            m.actuator_forcerange[:], m.actuator_gainprm[:], m.actuator_biasprm[:] = saved
    geo = scenario.geometry
    z = cols["x"] + 1j * cols["y"]
    orbit_error = np.abs(z - complex(*geo.orbit.center)) - geo.orbit.radius
    margin = geo.fence.radius - np.abs(z - complex(*geo.fence.center))
    error = np.abs(law.transformed_state(cols["x"], cols["y"], cols["heading_rad"]).error)
    last = slice(int(0.9 * len(z)), None)
    return {
        "variant": variant,
        "kappa": kappa,
        "speed_mps": speed,
        "contained": bool(margin.min() > 0.0),
        "min_fence_margin_m": float(margin.min()),
        "residual_m": float(np.abs(orbit_error[last]).max()),
        "max_E_over_delta_T": float(error.max() / law.delta_T),
        "omega_std_last_radps": float(np.std(cols["omega_cmd"][last])),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="JSON report to write")
    parser.add_argument("--duration", type=float, default=300.0, help="seconds per run (default 300)")
    args = parser.parse_args(argv)
    rows = []
    start = time.perf_counter()
    cases = [(v, k, s) for v in VARIANTS for k in KAPPAS for s in SPEEDS_MPS]
    for i, (variant, kappa, speed) in enumerate(cases, start=1):
        rows.append(run_one(variant, kappa, speed, args.duration))
        r = rows[-1]
        print(
            f"[{i}/{len(cases)}] {variant:24s} kappa {kappa:<6g} v {speed:g}: residual "
            f"{r['residual_m']:.4f} m, max |E|/delta_T {r['max_E_over_delta_T']:.3f}, "
            f"margin {r['min_fence_margin_m']:+.4f} m ({time.perf_counter() - start:.0f} s)",
            file=sys.stderr,
            flush=True,
        )
    report = {
        "versions": versions(),
        "description": "scripts/diagnose_containment.py: paper law unless a variant says +robust",
        "duration_s": args.duration,
        "geometry": "scenarios/khepera_experiment.yaml, its start, scale saturation, no noise",
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
