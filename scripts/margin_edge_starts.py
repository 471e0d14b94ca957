"""Starts at the very edge of the robust window, on physics: how far the plant carries |E|.

The sampled-data margin (``loop.robust.sampled_margin``) is derived for the ideal unicycle
with a command lag. A random start rarely sits at the window's edge, so the containment sweeps
say little about it; this script puts every start there: positions uniform over the outer
half of the fence disc (by area, 0.5 % inside it), both speeds of the evidence, the heading
0.001 deg inside each end of the robust window, 4 s from rest (the launch is where the
plant departs from the model most). It records the largest true |E| / delta_T and fence
containment per run, and the worst run. Every start runs three times: from rest, as ``run``
does; from rest after :data:`SETTLE_S` on its contacts (``physics.settle``); and with
``physics.start_at_speed: true`` (the robot already rolling at v and turning at the first
command, the paper's unicycle), which removes the launch and nothing else. The report
also holds an open-loop launch probe: the drive's heading deficit (the body's heading minus
the integral of the commanded turn rate) over a launch along the speed ramp at constant
curvature, the thing the margin's unicycle-with-lag model does not have:

    python scripts/margin_edge_starts.py reports/margin_edge_starts.json [--positions 40]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.core.feasibility import heading_window, wrap_angle
from geofence_mujoco.core.wheels import WheelCommand, wheel_speeds
from geofence_mujoco.errors import InfeasibleStartError
from geofence_mujoco.loop.assembly import make_law, ramp_accel_mps2, robust_parts, scenario_plant_facts
from geofence_mujoco.physics.backend import PhysicsPlant
from geofence_mujoco.provenance import versions
from geofence_mujoco.runs.runner import run_scenario

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "khepera_experiment.yaml"
SPEEDS_MPS = (0.5, 0.7)
"""The evidence sweep's speeds [m/s]."""
EDGE_DEG = 0.001
"""How far inside each end of the robust window the start heading is [deg]."""
DURATION_S = 4.0
"""Run length [s]: the launch and the first second of turning."""
SEED = 20261217
SETTLE_S = 0.2
"""``physics.settle`` of the settled launch [s]: the robot is still on its contacts by then."""
LAUNCH_MODES = {
    "from_rest": [],
    "settled": [f"physics.settle={SETTLE_S}"],
    "at_speed": ["physics.start_at_speed=true"],
}
"""The launches every start runs with (extra overrides): as ``run`` starts, settled on the
contacts first, and already rolling."""
PROBE_CURVATURES_PER_M = (0.0, 0.5, 1.0, 2.0)
"""Curvatures of the open-loop launch probe [1/m]: straight, the orbit's (1/r_d = 1) and either side."""
PROBE_DURATION_S = 1.5
"""Length of each probe: the ramp (under 0.4 s) and a second at speed [s]."""


def edge_runs(n_positions: int) -> list[dict]:
    """One row per (position, speed, window end); each row holds both launches."""
    rng = np.random.default_rng(SEED)
    base = load_scenario(SCENARIO)
    fence = base.geometry.fence
    rows = []
    for _ in range(n_positions):
        angle = rng.uniform(-math.pi, math.pi)
        r = fence.radius * math.sqrt(rng.uniform(0.5, 1.0)) * 0.995
        x, y = fence.center[0] + r * math.cos(angle), fence.center[1] + r * math.sin(angle)
        for speed in SPEEDS_MPS:
            where = [
                f"robot.start.x={x!r}",
                f"robot.start.y={y!r}",
                f"robot.speed={speed}",
                "robot.saturation=scale",
            ]
            law = make_law(load_scenario(SCENARIO, where))
            try:
                window = heading_window(law, x, y)
            except InfeasibleStartError:
                continue
            for low, high in window.intervals_deg():
                for heading in (low + EDGE_DEG, high - EDGE_DEG):
                    row = {"x_m": x, "y_m": y, "heading_deg": heading, "speed_mps": speed}
                    pose = [f"robot.start.heading_deg={heading!r}", f"duration={DURATION_S}"]
                    for mode, extra in LAUNCH_MODES.items():
                        scenario = load_scenario(SCENARIO, [*where, *extra, *pose])
                        s = run_scenario(scenario, None, progress=False).summary
                        row[mode] = {
                            "max_E_over_delta_T": s.max_E_over_delta_T,
                            "contained": s.contained,
                            "min_fence_margin_m": s.min_fence_margin_m,
                        }
                    rows.append(row)
        print(f"{len(rows)} runs", file=sys.stderr)
    return rows


def launch_probe(speed_mps: float, curvature_per_m: float, settle_s: float = 0.0) -> dict:
    """Open loop on the experiment's robot: from rest (settled on its contacts for ``settle_s``),
    the forward speed rises along the robust layer's ramp to ``speed_mps`` at constant curvature
    (omega = curvature x speed); the largest heading deficit against the integral of the
    commanded omega, the largest lead (the body turning more than commanded), and the deficit
    at the end."""
    scenario = load_scenario(SCENARIO, [f"robot.speed={speed_mps}", f"physics.settle={settle_s}"])
    accel = ramp_accel_mps2(scenario_plant_facts(scenario), robust_parts(scenario))
    separation = scenario.robot.dimensions.wheel_separation_m
    plant = PhysicsPlant(scenario)
    dt = scenario.control_period_s
    sign = math.copysign(1.0, curvature_per_m or 1.0)
    heading0 = plant.pose()[2]
    commanded, previous, unwrapped, worst, lead = heading0, heading0, heading0, 0.0, 0.0
    for k in range(round(PROBE_DURATION_S / dt)):
        v = min(speed_mps, accel * (k + 1) * dt)
        omega = curvature_per_m * v
        plant.apply(WheelCommand(*wheel_speeds(v, omega, separation), False))
        plant.advance(dt)
        commanded += omega * dt
        heading = plant.pose()[2]
        unwrapped += wrap_angle(heading - previous)
        previous = heading
        worst = max(worst, sign * (commanded - unwrapped))
        lead = max(lead, sign * (unwrapped - commanded))
    return {
        "speed_mps": speed_mps,
        "curvature_per_m": curvature_per_m,
        "settle_s": settle_s,
        "ramp_accel_mps2": accel,
        "duration_s": PROBE_DURATION_S,
        "max_heading_deficit_rad": worst,
        "max_heading_lead_rad": lead,
        "final_heading_deficit_rad": sign * (commanded - unwrapped),
    }


def _tally(rows: list[dict], mode: str) -> dict:
    """Counts and the worst run of one launch mode."""
    worst = max(rows, key=lambda r: r[mode]["max_E_over_delta_T"])
    return {
        "n_above_delta_T": sum(r[mode]["max_E_over_delta_T"] >= 1.0 for r in rows),
        "n_breaches": sum(not r[mode]["contained"] for r in rows),
        "max_E_over_delta_T": worst[mode]["max_E_over_delta_T"],
        "worst": {**{k: worst[k] for k in ("x_m", "y_m", "heading_deg", "speed_mps")}, **worst[mode]},
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="report JSON to write")
    parser.add_argument("--positions", type=int, default=40, help="start positions (default 40)")
    args = parser.parse_args(argv)
    rows = edge_runs(args.positions)
    report = {
        "scenario": str(SCENARIO.relative_to(REPO)),
        "edge_deg": EDGE_DEG,
        "duration_s": DURATION_S,
        "n_runs": len(rows),
        **{mode: _tally(rows, mode) for mode in LAUNCH_MODES},
        "launch_probe": [
            launch_probe(v, c, settle)
            for settle in (0.0, SETTLE_S)
            for v in SPEEDS_MPS
            for c in PROBE_CURVATURES_PER_M
        ],
        "runs": rows,
        "versions": versions(),
    }
    args.out.write_text(json.dumps(report, indent=1) + "\n")
    for mode in LAUNCH_MODES:
        t = report[mode]
        print(
            f"{report['n_runs']} edge starts, {mode}: {t['n_above_delta_T']} above delta_T, "
            f"{t['n_breaches']} breaches, max |E|/delta_T {t['max_E_over_delta_T']:.4f}"
        )
    for p in report["launch_probe"]:
        print(
            f"launch probe v {p['speed_mps']:g} m/s, curvature {p['curvature_per_m']:g} 1/m, settled "
            f"{p['settle_s']:g} s: largest "
            f"heading deficit {p['max_heading_deficit_rad']:.4f} rad, "
            f"at the end {p['final_heading_deficit_rad']:.4f} rad"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
