"""Benchmark: per-run cost of the batch executor against the local executor, one invocation.

The sweep is ``sweeps/paper_kinematic.yaml`` (Example 1 on the ideal unicycle: root x speed x
kappa grid, random direction, annulus starts, pre-aligned, 20 s at 200 Hz) with ``--samples``
per cell (default 100: 2,400 runs); ``--noise`` adds 2 mm / 0.5 deg pose noise with a random
seed per run. Planning is timed once and shown apart. Then, on the same planned runs, in this
process, in ``--rounds`` alternating rounds (a shared machine's load comes and goes): the
local executor (1 worker) on ``--local / --rounds`` runs spread evenly over the plan, then the
batch executor (1 worker) on every run; each executor's time per run is its best round. The
local rows are checked against the batch rows of the same runs (1e-9). Target: the batch
executor's time per run at least 100x below the local one's. Writes the figures to
``--json`` (default ``reports/bench_batch.json``).

    python benchmarks/bench_batch.py [--samples 100] [--local 120] [--rounds 3] [--noise] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

from geofence_mujoco.provenance import machine, versions
from geofence_mujoco.sweep.execute import TIMING_COLUMNS, RunTask
from geofence_mujoco.sweep.executors import BatchExecutor, LocalExecutor
from geofence_mujoco.sweep.plan import plan_sweep
from geofence_mujoco.sweep.spec import load_sweep

REPO = Path(__file__).resolve().parents[1]
SWEEP = REPO / "sweeps" / "paper_kinematic.yaml"
RATIO_TARGET = 100.0
TOL = 1e-9


def timed_rows(executor, tasks) -> tuple[float, dict[int, dict]]:
    """Seconds to execute ``tasks`` and their rows by run index."""
    start = time.perf_counter()
    with executor.results(tasks) as results:
        rows = {row["run"]: row for row in results}
    return time.perf_counter() - start, rows


def worst_difference(local: dict[int, dict], batch: dict[int, dict]) -> float:
    """Largest difference over the numeric columns (relative above 1); inf if anything else differs."""
    worst = 0.0
    for run, row in local.items():
        other = batch[run]
        if set(row) != set(other):
            return math.inf
        for key, value in row.items():
            if key in TIMING_COLUMNS:
                continue
            got = other[key]
            if isinstance(value, float) and isinstance(got, float):
                if value != got:
                    worst = max(worst, abs(value - got) / max(1.0, abs(value)))
            elif value != got:
                return math.inf
    return worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100, help="samples per grid cell (24 cells)")
    parser.add_argument("--local", type=int, default=120, help="runs timed with the local executor")
    parser.add_argument("--rounds", type=int, default=3, help="alternating timing rounds")
    parser.add_argument("--noise", action="store_true", help="add 2 mm / 0.5 deg pose noise")
    parser.add_argument("--json", type=Path, default=REPO / "reports" / "bench_batch.json")
    args = parser.parse_args()
    overrides = [f"samples={args.samples}"]
    if args.noise:
        overrides += [
            "set.sensors.position_noise_std=0.002",
            "set.sensors.heading_noise_std_deg=0.5",
            "random.sensors.seed={integers: [0, 1000000000]}",
        ]
    start = time.perf_counter()
    plan = plan_sweep(load_sweep(SWEEP, overrides))
    planning = time.perf_counter() - start
    tasks = [RunTask(r.index, r.scenario) for r in plan.runs if r.infeasible is None]
    step = max(1, len(tasks) // args.local)
    sample = tasks[::step][: args.local]
    local_rounds, batch_rounds, local_rows = [], [], {}
    for r in range(args.rounds):
        part = sample[r :: args.rounds]
        seconds, rows = timed_rows(LocalExecutor(1), part)
        local_rounds.append(seconds / len(part))
        local_rows.update(rows)
        seconds, batch_rows = timed_rows(BatchExecutor(1), tasks)
        batch_rounds.append(seconds / len(tasks))
    per_local, per_batch = min(local_rounds), min(batch_rounds)
    batch_s = per_batch * len(tasks)
    worst = worst_difference(local_rows, batch_rows)
    n_steps = plan.runs[0].scenario.n_control_steps
    result = {
        "versions": versions(),
        "benchmark": "bench_batch",
        "sweep": str(SWEEP.relative_to(REPO)),
        "overrides": overrides,
        "machine": machine(),
        "runs": len(plan.runs),
        "runs_executed": len(tasks),
        "control_steps_per_run": n_steps,
        "planning_s": planning,
        "local_runs_timed": len(sample),
        "local_s_per_run": per_local,
        "batch_s_per_run": per_batch,
        "local_s_per_run_rounds": local_rounds,
        "batch_s_per_run_rounds": batch_rounds,
        "batch_total_s": batch_s,
        "ratio": per_local / per_batch,
        "ratio_target": RATIO_TARGET,
        "max_difference_vs_local": worst,
    }
    lines = [
        ("machine", result["machine"]),
        ("sweep", f"{len(plan.runs)} runs of {n_steps} steps ({len(tasks)} run; {' '.join(overrides)})"),
        ("planning", f"{planning:.2f} s ({1e3 * planning / len(plan.runs):.2f} ms per run, not below)"),
        (
            "local executor",
            f"{1e3 * per_local:.2f} ms per run (best of {args.rounds} rounds, "
            f"{len(sample)} runs in all, 1 worker)",
        ),
        (
            "batch executor",
            f"{1e3 * per_batch:.3f} ms per run (best of {args.rounds} rounds of "
            f"{len(tasks)} runs: {batch_s:.2f} s, 1 worker)",
        ),
        ("local / batch", f"{per_local / per_batch:.1f} per run (target >= {RATIO_TARGET:g})"),
        ("rows vs local", f"max difference {worst:.2g} over {len(sample)} runs (tolerance {TOL:g})"),
    ]
    for label, value in lines:
        print(f"{label:<16}{value}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(f"-> {args.json}")


if __name__ == "__main__":
    main()
