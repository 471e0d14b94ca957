"""Benchmark: one physics sweep with 1 and with 2 workers, against ``run_scenario`` alone and bare physics.

The sweep is ``--runs`` physics runs of 30 s on the Khepera experiment geometry (random
feasible starts, 2 mm / 0.5 deg noise). In one invocation it times, on the same planned
scenarios: ``run_scenario`` called directly in this process on ``--direct`` of them (half
before and half after the sweeps, to average out the drift of a shared machine), and the
whole sweep (execution, saving, report, plots) with 1 worker (in this process) and with
``--workers`` workers (``spawn`` pool, start-up included). Planning is timed once and shown
apart. It also times the bare physics of the same runs: ``mj_step`` of each run's compiled
model, one call of ``nstep = control period / timestep`` per control step (as the plant
steps), with the steady-orbit wheel speeds held, so the ratio does not depend on how lean the
model is. ``--profile`` runs the 1-worker sweep under cProfile and prints where its time goes
(mj_step, the rest of the physics plant, the closed loop, derived columns and summary, the
sweep's own hand-off, saving, report and plots). Targets: speed-up >= 1.8 on 2 cores; the
1-worker sweep's time per run within 1.2x of ``run_scenario`` alone and of bare physics.
Writes the figures to ``--json`` (default ``reports/bench_sweep.json``).

    python benchmarks/bench_sweep.py [--runs 200] [--workers 2] [--direct 200] [--profile] [--json PATH]
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import statistics
import tempfile
import time
from pathlib import Path

import yaml

from geofence_mujoco.provenance import versions
from geofence_mujoco.runs.runner import run_scenario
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


def time_bare(runs) -> list[float]:
    """Seconds of bare ``mj_step`` for each run: its model, its duration, steady-orbit wheels."""
    import mujoco

    from geofence_mujoco.core.wheels import WheelCommand
    from geofence_mujoco.physics.backend import PhysicsPlant

    seconds = []
    for run in runs:
        scenario = run.scenario
        plant = PhysicsPlant(scenario)
        robot = scenario.robot
        half = 0.5 * robot.dimensions.wheel_separation_m * robot.speed / scenario.geometry.orbit.radius
        plant.apply(WheelCommand(robot.speed - half, robot.speed + half, False))
        substeps = round(scenario.control_period_s / scenario.physics.timestep)
        model, data = plant.model, plant.data
        start = time.perf_counter()
        for _ in range(scenario.n_control_steps):
            mujoco.mj_step(model, data, nstep=substeps)
        seconds.append(time.perf_counter() - start)
    return seconds


PLANT_METHODS = ("__init__", "advance", "pose", "wheel_speeds", "apply")
"""The physics plant's entry points (none calls another)."""


def profile_sweep(plan, folder: Path) -> dict[str, float]:
    """Seconds per executed run of each part of a 1-worker sweep, from cProfile."""
    profile = cProfile.Profile()
    profile.enable()
    outcome = run_sweep(plan, folder, LocalExecutor(1), progress=False)
    profile.disable()
    stats = pstats.Stats(profile).stats
    n = max(outcome.n_executed, 1)

    def cumulative(path_part: str, names: tuple[str, ...]) -> float:
        return (
            sum(row[3] for (path, _, func), row in stats.items() if path_part in path and func in names) / n
        )

    mj_step = sum(row[3] for (_, _, func), row in stats.items() if "mj_step" in func) / n
    plant = cumulative("physics/backend.py", PLANT_METHODS)
    loop = cumulative("loop/closed_loop.py", ("run",))
    finish = cumulative("runner.py", ("finish_simulation",))
    task = cumulative("sweep/execute.py", ("run_task",))
    sweep = cumulative("sweep/driver.py", ("run_sweep",))
    return {
        "mj_step": mj_step,
        "physics plant beyond mj_step (build, kinematics, health, I/O)": plant - mj_step,
        "closed loop beyond the plant (sensor, law, robust layer, wheels)": loop - plant,
        "derived columns + summary": finish,
        "run_task beyond loop and summary (law setup, result row)": task - loop - finish,
        "sweep beyond run_task (hand-off, saving, report, plots)": sweep - task,
        "whole sweep": sweep,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200, help="runs in the sweep")
    parser.add_argument("--workers", type=int, default=2, help="workers of the parallel sweep")
    parser.add_argument("--direct", type=int, default=None, help="runs timed alone (default: all)")
    parser.add_argument("--profile", action="store_true", help="also profile the 1-worker sweep")
    parser.add_argument("--json", type=Path, default=REPO / "reports" / "bench_sweep.json")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        start = time.perf_counter()
        plan = plan_sweep(load_sweep(write_sweep(folder, args.runs)))
        planning = time.perf_counter() - start
        direct = [r for r in plan.runs if r.infeasible is None][: args.direct or len(plan.runs)]
        half = len(direct) // 2
        bare = time_bare(direct[:half])
        alone = time_alone(direct[:half])
        timings = {}
        for workers in (1, args.workers):
            start = time.perf_counter()
            outcome = run_sweep(plan, folder / f"w{workers}", LocalExecutor(workers), progress=False)
            timings[workers] = time.perf_counter() - start
            assert outcome.n_executed == len(plan.runs) - plan.n_infeasible
        alone += time_alone(direct[half:])
        bare += time_bare(direct[half:])
        parts = profile_sweep(plan, folder / "profiled") if args.profile else {}
    n = len(plan.runs)
    per_run_alone = statistics.fmean(alone)
    executed = n - plan.n_infeasible
    per_run_sweep = timings[1] / executed
    per_run_bare = statistics.fmean(bare)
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
        ("bare mj_step", f"{per_run_bare:.3f} s per run (mean of {len(bare)}, same models and durations)"),
        ("sweep, 1 worker", f"{timings[1]:.2f} s ({per_run_sweep:.3f} s per executed run)"),
        (
            f"sweep, {args.workers} workers",
            f"{parallel:.2f} s ({parallel / executed:.3f} s per executed run)",
        ),
        ("speed-up", f"{timings[1] / parallel:.2f} (target >= {SPEEDUP_TARGET})"),
        ("sweep / alone", f"{per_run_sweep / per_run_alone:.3f} per run (target <= {OVERHEAD_TARGET})"),
        ("sweep / bare", f"{per_run_sweep / per_run_bare:.3f} per run (target <= {OVERHEAD_TARGET})"),
        ("alone / bare", f"{per_run_alone / per_run_bare:.3f} per run"),
    ]
    for label, value in lines:
        print(f"{label:<20}{value}")
    for label, seconds in parts.items():
        print(f"  profile: {label:<48}{1e3 * seconds:8.1f} ms per run")
    result = {
        "versions": versions(),
        "benchmark": "bench_sweep",
        "machine": f"{os.cpu_count()} cores",
        "runs": n,
        "runs_executed": executed,
        "duration_s": DURATION_S,
        "planning_s": planning,
        "alone_s_per_run": per_run_alone,
        "bare_mj_step_s_per_run": per_run_bare,
        "sweep_1_worker_s_per_run": per_run_sweep,
        f"sweep_{args.workers}_workers_s_per_run": parallel / executed,
        "speedup": timings[1] / parallel,
        "sweep_over_alone": per_run_sweep / per_run_alone,
        "sweep_over_bare": per_run_sweep / per_run_bare,
        "alone_over_bare": per_run_alone / per_run_bare,
        "profile_ms_per_run": {k: 1e3 * v for k, v in parts.items()},
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(f"-> {args.json}")


if __name__ == "__main__":
    main()
