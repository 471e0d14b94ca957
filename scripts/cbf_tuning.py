"""Tune the CBF-QP comparison law once, on the Khepera experiment, then hold its gains fixed.

The issue asks for a fair comparison: the CBF law's two design numbers, the class-K gain
gamma (``controller.cbf.barrier_gain``) and the escape radius rho (``controller.cbf.turn_radius``,
as a slack over the tightest radius v / omega_max), are chosen on ONE geometry and then left
alone. This script sweeps gamma in :data:`BARRIER_GAINS_PER_S` and the slack in
:data:`TURN_RADIUS_SLACKS` on ``scenarios/khepera_experiment.yaml`` (physics backend, 2 mm /
0.5 deg pose noise, the robust parts that transfer on) from :data:`STARTS` in both directions,
each start turned :data:`WINDOW_EDGE_SHARE` of the way from the barrier's best heading to the
edge of its feasible window, and writes per setting the containment, the closest approach to
the fence, the residual orbit error, the filter's active share and its conflict steps.

The rule (docs/cbf.md): among the settings that keep every run inside
with no conflict step, the smallest mean residual orbit error; ties to the smaller active share.

    python scripts/cbf_tuning.py reports/cbf_tuning.json [--duration 20]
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
from geofence_mujoco.core.cbf import heading_window
from geofence_mujoco.core.wheels import turn_rate_range_radps
from geofence_mujoco.loop.assembly import make_cbf_law
from geofence_mujoco.provenance import versions
from geofence_mujoco.runs.runner import simulate

SCENARIO = Path(__file__).resolve().parent.parent / "scenarios" / "khepera_experiment.yaml"
BARRIER_GAINS_PER_S = (0.25, 0.5, 1.0, 1.5)
"""gamma swept [1/s]; 1.5 1/s is the Khepera plant's heading-gain limit, where the cap binds."""
TURN_RADIUS_SLACKS = (1.1, 1.25, 1.5)
"""rho / (v / omega_max) swept [-]; 1.25 is ``core.cbf.DEFAULT_TURN_RADIUS_SLACK``."""
STARTS = ((-0.27, -1.15), (1.6, 0.0), (0.5, 1.2), (-0.6, 0.3))
"""Start positions [m]: the paper's experiment start, then three spread over the fence."""
DIRECTIONS = ("ccw", "cw")
WINDOW_EDGE_SHARE = 0.7
"""Start heading: best heading + this share of the window's half width [-] (near its edge)."""
NOISE = ("sensors.position_noise_std=0.002", "sensors.heading_noise_std_deg=0.5")
"""The evidence noise: 2 mm per axis, 0.5 deg."""


def start_heading_deg(overrides: list[str], x: float, y: float) -> float | None:
    """A heading near the edge of the CBF window at (x, y), or None where it is empty."""
    scenario = load_scenario(SCENARIO, overrides)
    window = heading_window(make_cbf_law(scenario), x, y)
    if not window.intervals_rad:
        return None
    half = 0.5 * min(window.width_rad, 2.0 * math.pi - 1e-6)
    return math.degrees(window.best_heading_rad + WINDOW_EDGE_SHARE * half)


def run_setting(gamma: float, slack: float, duration_s: float) -> dict:
    """Every start and direction at one (gamma, slack); the setting's figures."""
    base = load_scenario(SCENARIO, [])
    robot = base.robot
    omega_max = turn_rate_range_radps(
        robot.speed, robot.dimensions.wheel_speed_limit_mps, robot.dimensions.wheel_separation_m
    )
    rho = slack * robot.speed / omega_max
    runs = []
    for direction in DIRECTIONS:
        for x, y in STARTS:
            overrides = [
                "controller.law=cbf", f"controller.cbf.barrier_gain={gamma}",
                f"controller.cbf.turn_radius={rho}", f"geometry.orbit.direction={direction}",
                f"duration={duration_s}", f"robot.start.x={x}", f"robot.start.y={y}", *NOISE,
            ]  # fmt: skip
            heading = start_heading_deg(overrides, x, y)
            if heading is None:
                runs.append({"start": [x, y], "direction": direction, "feasible": False})
                continue
            summary = simulate(
                load_scenario(SCENARIO, [*overrides, f"robot.start.heading_deg={heading}"])
            ).summary
            runs.append({
                "start": [x, y, heading], "direction": direction, "feasible": True,
                "contained": summary.contained, "min_fence_margin_m": summary.min_fence_margin_m,
                "final_orbit_error_m": summary.final_orbit_error_m,
                "cbf_active_fraction": summary.cbf_active_fraction,
                "cbf_conflict_steps": summary.cbf_conflict_steps, "cbf_min_h_m2": summary.cbf_min_h_m2,
            })  # fmt: skip
    done = [r for r in runs if r["feasible"]]
    return {
        "barrier_gain_per_s": gamma,
        "turn_radius_slack": slack,
        "turn_radius_m": rho,
        "runs": runs,
        "n_runs": len(done),
        "contained_share": float(np.mean([r["contained"] for r in done])),
        "min_fence_margin_m": float(min(r["min_fence_margin_m"] for r in done)),
        "mean_final_orbit_error_m": float(np.mean([r["final_orbit_error_m"] for r in done])),
        "max_final_orbit_error_m": float(max(r["final_orbit_error_m"] for r in done)),
        "mean_active_fraction": float(np.mean([r["cbf_active_fraction"] for r in done])),
        "conflict_steps": int(sum(r["cbf_conflict_steps"] for r in done)),
        "min_h_m2": float(min(r["cbf_min_h_m2"] for r in done)),
    }


def choose(settings: list[dict]) -> dict:
    """The tuning rule (module docstring)."""
    safe = [s for s in settings if s["contained_share"] == 1.0 and s["conflict_steps"] == 0] or settings
    return min(safe, key=lambda s: (round(s["mean_final_orbit_error_m"], 4), s["mean_active_fraction"]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="report JSON to write")
    parser.add_argument("--duration", type=float, default=20.0, help="seconds per run (default 20)")
    args = parser.parse_args(argv)
    began = time.perf_counter()
    settings = []
    for gamma in BARRIER_GAINS_PER_S:
        for slack in TURN_RADIUS_SLACKS:
            setting = run_setting(gamma, slack, args.duration)
            settings.append(setting)
            print(
                f"gamma {gamma:5.2f} 1/s, slack {slack:4.2f}: contained {setting['contained_share']:.2f}, "
                f"min margin {setting['min_fence_margin_m']:+.4f} m, residual "
                f"{setting['mean_final_orbit_error_m']:.4f} m, active {setting['mean_active_fraction']:.3f}, "
                f"conflicts {setting['conflict_steps']}",
                file=sys.stderr,
            )
    chosen = choose(settings)
    report = {
        "scenario": SCENARIO.name,
        "backend": "physics",
        "noise": list(NOISE),
        "duration_s": args.duration,
        "window_edge_share": WINDOW_EDGE_SHARE,
        "rule": "among settings with every run contained and no conflict step, the smallest mean "
        "residual orbit error (to 0.1 mm); ties to the smaller active share",
        "chosen": {k: chosen[k] for k in ("barrier_gain_per_s", "turn_radius_slack", "turn_radius_m")},
        "settings": settings,
        "wall_time_s": time.perf_counter() - began,
        "versions": versions(),
    }
    args.out.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(f"chosen: {report['chosen']} -> {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
