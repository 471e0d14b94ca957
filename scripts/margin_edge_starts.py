"""Starts at the very edge of the robust window, on physics: how far the plant carries |E|.

The sampled-data margin (``loop.robust.sampled_margin``) is derived for the ideal unicycle
with a command lag. A random start rarely sits at the window's edge, so the containment sweeps
say little about it; this script puts every start there: positions uniform over the outer
half of the fence disc (by area, 0.5 % inside it), both speeds of the evidence, the heading
0.001 deg inside each end of the robust window, 4 s from rest (the launch is where the
plant departs from the model most). It records the largest true |E| / delta_T and fence
containment per run, and the worst run:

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
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.errors import InfeasibleStartError
from geofence_mujoco.loop.assembly import make_law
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


def edge_runs(n_positions: int) -> list[dict]:
    """One row per (position, speed, window end)."""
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
                    scenario = load_scenario(
                        SCENARIO, [*where, f"robot.start.heading_deg={heading!r}", f"duration={DURATION_S}"]
                    )
                    s = run_scenario(scenario, None, progress=False).summary
                    rows.append(
                        {
                            "x_m": x,
                            "y_m": y,
                            "heading_deg": heading,
                            "speed_mps": speed,
                            "max_E_over_delta_T": s.max_E_over_delta_T,
                            "contained": s.contained,
                            "min_fence_margin_m": s.min_fence_margin_m,
                        }
                    )
        print(f"{len(rows)} runs", file=sys.stderr)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="report JSON to write")
    parser.add_argument("--positions", type=int, default=40, help="start positions (default 40)")
    args = parser.parse_args(argv)
    rows = edge_runs(args.positions)
    worst = max(rows, key=lambda r: r["max_E_over_delta_T"])
    report = {
        "scenario": str(SCENARIO.relative_to(REPO)),
        "edge_deg": EDGE_DEG,
        "duration_s": DURATION_S,
        "n_runs": len(rows),
        "n_above_delta_T": sum(r["max_E_over_delta_T"] >= 1.0 for r in rows),
        "n_breaches": sum(not r["contained"] for r in rows),
        "max_E_over_delta_T": worst["max_E_over_delta_T"],
        "worst": worst,
        "runs": rows,
        "versions": versions(),
    }
    args.out.write_text(json.dumps(report, indent=1) + "\n")
    print(
        f"{report['n_runs']} edge starts: {report['n_above_delta_T']} above delta_T, "
        f"{report['n_breaches']} breaches, max |E|/delta_T {report['max_E_over_delta_T']:.4f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
