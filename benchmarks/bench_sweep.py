"""Benchmark: one physics sweep with 1 and with 2 workers, against ``run_scenario`` alone.

The sweep is ``--runs`` physics runs of 30 s on the Khepera experiment geometry (random
feasible starts, 2 mm / 0.5 deg noise). In one invocation it times, on the same planned
scenarios: ``run_scenario`` called directly in this process on ``--direct`` of them (half
before and half after the sweeps, to average out the drift of a shared machine), and the
whole sweep (execution, saving, report, plots) with 1 worker (in this process) and with
``--workers`` workers (``spawn`` pool, start-up included). Planning is timed once and shown
apart. Targets: speed-up >= 1.8 on 2 cores; the 1-worker sweep's time per run within 1.2x
of ``run_scenario`` alone.

    python benchmarks/bench_sweep.py [--runs 200] [--workers 2] [--direct 200]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import yaml

from geofence_mujoco.runner import run_scenario
from geofence_mujoco.sweep.driver import run_sweep
from geofence_mujoco.sweep.executors import LocalExecutor
from geofence_mujoco.sweep.plan import plan_sweep
from geofence_mujoco.sweep.spec import load_sweep

REPO = Path(__file__).resolve().parents[1]
DURATION_S = 30.0
SPEEDUP_TARGET = 1.8
OVERHEAD_TARGET = 1.2


def write_sweep(folder: Path, runs: int) -> Path:
    """The benchmark sweep file, ``runs`` samples of one cell."""
    sweep = {
        "name": "bench_sweep",
        "base": str(REPO / "scenarios" / "khepera_experiment.yaml"),
        "seed": 1,
        "samples": runs,
        "set": {
            "duration": DURATION_S,
            "sensors.position_noise_std": 0.002,
            "sensors.heading_noise_std_deg": 0.5,
        },
        "random": {"sensors.seed": {"integers": [0, 2**31 - 1]}},
        "start": {"position": {"region": "disc"}, "heading": "feasible", "redraw": 1000},
    }
    path = folder / "bench_sweep.yaml"
    path.write_text(yaml.safe_dump(sweep, sort_keys=False), encoding="utf-8")
    return path


def time_alone(runs) -> list[float]:
    """Seconds of ``run_scenario`` (no files) for each planned run, in this process."""
    seconds = []
    for run in runs:
        start = time.perf_counter()
        run_scenario(run.scenario, None, progress=False)
        seconds.append(time.perf_counter() - start)
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200, help="runs in the sweep")
    parser.add_argument("--workers", type=int, default=2, help="workers of the parallel sweep")
    parser.add_argument("--direct", type=int, default=None, help="runs timed alone (default: all)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        start = time.perf_counter()
        plan = plan_sweep(load_sweep(write_sweep(folder, args.runs)))
        planning = time.perf_counter() - start
        direct = [r for r in plan.runs if r.infeasible is None][: args.direct or len(plan.runs)]
        half = len(direct) // 2
        alone = time_alone(direct[:half])
        timings = {}
        for workers in (1, args.workers):
            start = time.perf_counter()
            outcome = run_sweep(plan, folder / f"w{workers}", LocalExecutor(workers), progress=False)
            timings[workers] = time.perf_counter() - start
            assert outcome.n_executed == len(plan.runs) - plan.n_infeasible
        alone += time_alone(direct[half:])
    n = len(plan.runs)
    per_run_alone = statistics.fmean(alone)
    per_run_sweep = timings[1] / n
    parallel = timings[args.workers]
    lines = [
        ("machine", f"{os.cpu_count()} cores"),
        ("sweep", f"{n} physics runs of {DURATION_S:g} s, {plan.n_infeasible} infeasible"),
        ("planning", f"{planning:.2f} s ({1e3 * planning / n:.2f} ms per run, not in the times below)"),
        (
            "run_scenario alone",
            f"{per_run_alone:.3f} s per run (mean of {len(alone)}, this process; "
            f"{statistics.fmean(alone[:half]):.3f} before, {statistics.fmean(alone[half:]):.3f} after)",
        ),
        ("sweep, 1 worker", f"{timings[1]:.2f} s ({per_run_sweep:.3f} s per run)"),
        (f"sweep, {args.workers} workers", f"{parallel:.2f} s ({parallel / n:.3f} s per run)"),
        ("speed-up", f"{timings[1] / parallel:.2f} (target >= {SPEEDUP_TARGET})"),
        ("sweep / alone", f"{per_run_sweep / per_run_alone:.3f} per run (target <= {OVERHEAD_TARGET})"),
    ]
    for label, value in lines:
        print(f"{label:<20}{value}")


if __name__ == "__main__":
    main()
