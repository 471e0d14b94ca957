"""How far the physics robot strays from the local margin's nominal path, against its tube.

The local margin (``loop.local_margin``) takes its bounds over the positions of a nominal
rollout, widened by ``TUBE_M``. That widening is an allowance, not a bound. This script
measures what it has to cover. It replans ``sweeps/margin_evidence_local.yaml`` (the same
starts as the committed results), takes the runs the local margin accepted (the starts the
global margin refuses), and runs each on physics with the sweep's noise, from rest as the
sweep does, until its true |E| has fallen to the global margin's level e_g (at most
:data:`DURATION_S`). Over that stretch it records:

* the largest distance from a true position to the region's nominal path (its sample
  positions, up to the region's end) [m];
* whether the true |rho - 1| stayed within the region's bound (what the margin used);
* how long the true and the nominal path took to fall to e_g (the largest excess of the true
  time, the largest ratio on bands of 1 s or more, and how much longer the region's path is
  than the true band, at least; the region's own exit sample, where |E| plus the local margin
  falls to e_g, is later than the nominal path's fall to e_g);
* for the runs whose true |E| went above delta_T: when it peaked, and its largest value when
  the same run starts at speed (``physics.start_at_speed: true``, no launch from rest).

    python scripts/local_margin_tube.py reports/local_margin_tube.json
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
from pathlib import Path

import numpy as np

from geofence_mujoco.loop.assembly import make_law, nominal_path, robust_parts, robust_setup
from geofence_mujoco.loop.local_margin import TUBE_M
from geofence_mujoco.provenance import versions
from geofence_mujoco.runs.runner import simulate
from geofence_mujoco.sweep.plan import plan_sweep
from geofence_mujoco.sweep.spec import load_sweep

REPO = Path(__file__).resolve().parents[1]
SWEEP = REPO / "sweeps" / "margin_evidence_local.yaml"
DURATION_S = 15.0
"""Longest physics run per start [s]: past the nominal path's longest band time (about 5 s)."""


def measure(run) -> dict:
    """The deviation of one accepted run's true path from its nominal one (module docstring)."""
    scenario = run.scenario
    setup = robust_setup(scenario)
    law = make_law(scenario, setup)
    region = setup.local
    hold_s = scenario.control_period_s
    n_region = round(region.region_time_s / hold_s) + 1
    path = nominal_path(scenario, law, robust_parts(scenario))
    nominal = np.array([p[:3] for p in itertools.islice(path, n_region)])
    nominal_error = np.abs(law.transformed_state(*nominal.T).error)
    nominal_below = np.flatnonzero(nominal_error <= region.level_error_abs)
    nominal = nominal[:, :2]
    sim = simulate(dataclasses.replace(scenario, duration=DURATION_S))
    error = sim.cols["E_abs"]
    below = np.flatnonzero(error <= region.level_error_abs)
    end = int(below[0]) if below.size else len(error) - 1
    true_xy = np.column_stack([sim.cols["x"][: end + 1], sim.cols["y"][: end + 1]])
    gaps = np.hypot(*(true_xy[:, None, :] - nominal[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    rho = law.transformed_state(true_xy[:, 0], true_xy[:, 1], np.zeros(len(true_xy))).rho
    peak = int(np.argmax(error))
    at_speed = None
    if error[peak] >= law.delta_T:
        physics = dataclasses.replace(scenario.physics, start_at_speed=True)
        rerun = simulate(dataclasses.replace(scenario, duration=DURATION_S, physics=physics))
        at_speed = float(rerun.cols["E_abs"].max() / law.delta_T)
    return {
        "run": run.index,
        "peak_time_s": float(peak * hold_s),
        "max_E_over_delta_T_at_speed": at_speed,
        "E0_over_delta_T": float(error[0] / law.delta_T),
        "band_time_nominal_s": float(nominal_below[0] * hold_s) if nominal_below.size else None,
        "exit_time_s": region.band_time_s,
        "band_time_true_s": float(end * hold_s) if below.size else None,
        "region_time_s": region.region_time_s,
        "max_deviation_m": float(gaps.max()),
        "pole_distance_true_max": float(np.max(np.abs(rho - 1.0))),
        "pole_distance_region": region.pole_distance_max,
        "max_E_over_delta_T": float(error.max() / law.delta_T),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="report JSON to write")
    args = parser.parse_args(argv)
    plan = plan_sweep(load_sweep(SWEEP))
    runs = [r for r in plan.runs if r.infeasible is None and robust_setup(r.scenario).local is not None]
    rows = [measure(r) for r in runs]
    deviation = np.array([r["max_deviation_m"] for r in rows])
    covered = sum(r["pole_distance_true_max"] <= r["pole_distance_region"] for r in rows)
    reached = [r for r in rows if None not in (r["band_time_true_s"], r["band_time_nominal_s"])]
    above = [r for r in rows if r["max_E_over_delta_T"] >= 1.0]
    report = {
        "sweep": str(SWEEP.relative_to(REPO)),
        "n_runs": len(rows),
        "tube_m": TUBE_M,
        "max_deviation_m": float(deviation.max()),
        "deviation_quantiles_m": {q: float(np.quantile(deviation, float(q))) for q in ("0.5", "0.9", "1.0")},
        "region_covered": int(covered),
        "reached_level": len(reached),
        "longest_band_time_true_s": max((r["band_time_true_s"] for r in reached), default=None),
        "longest_band_time_nominal_s": max((r["band_time_nominal_s"] for r in reached), default=None),
        "band_time_excess_max_s": max(
            (r["band_time_true_s"] - r["band_time_nominal_s"] for r in reached), default=None
        ),
        "band_time_ratio_max_long": max(
            (
                r["band_time_true_s"] / r["band_time_nominal_s"]
                for r in reached
                if r["band_time_nominal_s"] >= 1.0
            ),
            default=None,
        ),
        "region_time_over_true_band_min": min(
            (r["region_time_s"] / r["band_time_true_s"] for r in reached if r["band_time_true_s"] > 0),
            default=None,
        ),
        "above_delta_T": len(above),
        "above_delta_T_latest_peak_s": max((r["peak_time_s"] for r in above), default=None),
        "above_delta_T_max_at_speed": max((r["max_E_over_delta_T_at_speed"] for r in above), default=None),
        "duration_s": DURATION_S,
        "runs": rows,
        "versions": versions(),
    }
    args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    print(
        f"{len(rows)} runs accepted by the local margin only: largest deviation from the nominal path "
        f"{report['max_deviation_m']:.4f} m (tube {TUBE_M:g} m); true |rho - 1| within the region's "
        f"bound in {covered}; reached e_g in {len(reached)} (true <= {report['longest_band_time_true_s']} s, "
        f"nominal <= {report['longest_band_time_nominal_s']:.3g} s)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
