"""Rerun a map's judged runs (starts inside the window of the scenario's law) with the scalar loop.

``map`` judges the runs that start with a heading inside the feasible window; this script
reruns exactly those with the loop of ``run`` (no pre-alignment, as the map) and writes each
one's smallest fence margin and largest |E| / delta_T, so that a judged breach of a map can be
named and checked:

    python scripts/map_judged_runs.py scenarios/khepera_experiment.yaml \\
        reports/maps/khepera_experiment_physics --resolution 20 --headings 8 --set duration=20

With ``--set physics.settle=0.2 --name judged_runs_settled.json`` the same runs start settled on
their contacts (docs/evidence.md, the launch).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.config.schema import StartSpec
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.errors import InfeasibleStartError
from geofence_mujoco.loop.assembly import build_loop, make_law, robust_setup
from geofence_mujoco.provenance import versions
from geofence_mujoco.runs.runlog import derive_columns
from geofence_mujoco.runs.runner import make_plant
from geofence_mujoco.sweep import containment_map

REPORT_NAME = "judged_runs.json"


def judged_runs(scenario, resolution: int, headings: int) -> list[dict]:
    """One row per judged run of the map's plan (one seed: the scenario's)."""
    plan = containment_map.plan_map(scenario, resolution, headings, 1)
    law = plan.shared.law
    rows = []
    for iy, ix in zip(*np.nonzero(plan.inside), strict=True):
        x, y = float(plan.x_m[ix]), float(plan.y_m[iy])
        try:
            window = heading_window(law, x, y)
        except InfeasibleStartError:
            continue
        for heading in plan.headings_rad:
            if not window.contains(float(heading)):
                continue
            start = StartSpec(x=x, y=y, heading_deg=math.degrees(float(heading)))
            one = dataclasses.replace(scenario, robot=dataclasses.replace(scenario.robot, start=start))
            one_law = make_law(one, robust_setup(one))
            cols = derive_columns(
                one, one_law, build_loop(one, make_plant(one), law=one_law, prealign=False).run()
            )
            rows.append(
                {
                    "x_m": x,
                    "y_m": y,
                    "heading_deg": start.heading_deg,
                    "E0_over_delta_T": abs(complex(one_law.transformed_state(x, y, float(heading)).error))
                    / one_law.delta_T,
                    "delta_robust_over_delta_T": one_law.barrier_delta / one_law.delta_T,
                    "start_fence_margin_m": float(cols["fence_margin_m"][0]),
                    "min_fence_margin_m": float(np.min(cols["fence_margin_m"])),
                    "max_E_over_delta_T": float(np.max(cols["E_abs"])) / one_law.delta_T,
                }
            )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", type=Path, help="the map's scenario")
    parser.add_argument("map_dir", type=Path, help="the map's folder (the report is written there)")
    parser.add_argument("--resolution", type=int, required=True, help="the map's --resolution")
    parser.add_argument("--headings", type=int, required=True, help="the map's --headings")
    parser.add_argument("--set", dest="overrides", action="append", default=[], help="the map's --set values")
    parser.add_argument(
        "--name", default=REPORT_NAME, help=f"report file name in map_dir (default {REPORT_NAME})"
    )
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario, args.overrides)
    rows = judged_runs(scenario, args.resolution, args.headings)
    breaches = [r for r in rows if r["min_fence_margin_m"] <= 0.0]
    report = {
        "scenario": str(args.scenario),
        "overrides": args.overrides,
        "resolution": args.resolution,
        "headings": args.headings,
        "n_judged": len(rows),
        "n_breaches": len(breaches),
        "breaches": breaches,
        "runs": rows,
        "versions": versions(),
    }
    (args.map_dir / args.name).write_text(json.dumps(report, indent=1) + "\n")
    print(f"{len(rows)} judged runs, {len(breaches)} left the fence -> {args.map_dir / args.name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
