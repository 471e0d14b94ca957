"""Benchmark: the batch executor on the physics backend, one invocation.

The sweep is ``sweeps/margin_evidence.yaml`` (Khepera IV on MuJoCo, robust layer and paper
law, 2 mm / 0.5 deg noise) with ``--samples`` per cell and ``--duration`` per run. On its
feasible runs, in ``--rounds`` alternating rounds (a shared machine's load comes and goes):

1. **overhead**: the batch executor with 1 worker (in this process, its batches on every CPU)
   against the bare ``mujoco.batch`` stepping of the same runs on as many threads (the same
   chunks and start states, the same substeps and kinematics per control step, no
   controller): target at most :data:`OVERHEAD_TARGET` x; shown for the whole executor (laws,
   starts, start states built) and for the chunks' loops alone (the rows' ``wall_time_s``);
2. **throughput**: the local executor with ``--workers`` processes against the batch executor,
   in this process (1 worker, every CPU) and as a pool of as many processes (one thread
   each): target at least :data:`THROUGHPUT_TARGET` x for the faster of the two. Its
   *ceiling* is the local time over the bare one-thread stepping spread perfectly over the
   workers: no executor that steps the same physics can do better, so a ceiling under the
   target means the target needs faster physics (a newer MuJoCo), not a faster loop.

Each figure is its best round. The local rows are compared with the batch rows (largest
difference per column; physics amplifies the controller's last-bit differences, see
sweeps/README.md "Executors"). Writes the figures to ``--json`` (default
``benchmarks/results/batch_physics.json``).

    python benchmarks/bench_batch_physics.py [--samples 4] [--duration 10] [--rounds 2] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import mujoco

from geofence_mujoco.physics.backend import substeps
from geofence_mujoco.physics.batch_plant import ALL_CPUS, KINEMATICS_STAGE, BatchPhysicsPlant
from geofence_mujoco.provenance import machine, versions
from geofence_mujoco.sweep.execute import TIMING_COLUMNS, RunTask
from geofence_mujoco.sweep.executors import BatchExecutor, LocalExecutor, chunk_tasks
from geofence_mujoco.sweep.plan import plan_sweep
from geofence_mujoco.sweep.spec import load_sweep

REPO = Path(__file__).resolve().parents[1]
SWEEP = REPO / "sweeps" / "margin_evidence.yaml"
OVERHEAD_TARGET = 1.15
"""Batched physics sweep over bare ``mujoco.batch`` stepping, per run [-] (issue 20)."""
THROUGHPUT_TARGET = 2.0
"""Batch over local executor throughput with the same workers [-] (issue 20)."""


def timed_rows(executor, tasks) -> tuple[float, dict[int, dict]]:
    """Seconds to execute ``tasks`` and their rows by run index."""
    start = time.perf_counter()
    with executor.results(tasks) as results:
        rows = {row["run"]: row for row in results}
    return time.perf_counter() - start, rows


def bare_seconds(tasks, nthread: int) -> float:
    """Seconds to step the runs' chunks on ``mujoco.batch`` alone, on ``nthread`` C threads
    (start states built apart)."""
    total = 0.0
    for chunk in chunk_tasks(tasks):
        scenario = chunk[0].scenario
        plant = BatchPhysicsPlant([t.scenario for t in chunk], nthread)
        nstep = substeps(scenario)
        start = time.perf_counter()
        for _ in range(scenario.n_control_steps):
            plant.batch.step(nstep=nstep, stage=KINEMATICS_STAGE)
        total += time.perf_counter() - start
    return total


def largest_differences(local: dict[int, dict], batch: dict[int, dict]) -> dict[str, float]:
    """Per float column: the largest |local - batch| over the runs both executed alike."""
    out: dict[str, float] = {}
    for run, row in local.items():
        other = batch[run]
        for key, value in row.items():
            got = other.get(key)
            if key in TIMING_COLUMNS or isinstance(value, bool):
                continue
            if isinstance(value, float) and isinstance(got, float):
                out[key] = max(out.get(key, 0.0), abs(value - got))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=4, help="samples per grid cell (12 cells)")
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per run")
    parser.add_argument("--rounds", type=int, default=2, help="alternating timing rounds")
    parser.add_argument("--workers", type=int, default=2, help="processes of the throughput comparison")
    parser.add_argument("--json", type=Path, default=REPO / "benchmarks" / "results" / "batch_physics.json")
    args = parser.parse_args()
    overrides = [f"samples={args.samples}", f"set.duration={args.duration}"]
    plan = plan_sweep(load_sweep(SWEEP, overrides))
    tasks = [RunTask(r.index, r.scenario) for r in plan.runs if r.infeasible is None]
    bare, bare1, batch1, loop1, batch_n, local_n = [], [], [], [], [], []
    local_rows: dict[int, dict] = {}
    batch_rows: dict[int, dict] = {}
    for _ in range(args.rounds):
        bare.append(bare_seconds(tasks, ALL_CPUS))
        bare1.append(bare_seconds(tasks, 1))
        seconds, batch_rows = timed_rows(BatchExecutor(1), tasks)
        batch1.append(seconds)
        loop1.append(sum(row.get("wall_time_s") or 0.0 for row in batch_rows.values()))
        seconds, _ = timed_rows(BatchExecutor(args.workers), tasks)
        batch_n.append(seconds)
        seconds, local_rows = timed_rows(LocalExecutor(args.workers), tasks)
        local_n.append(seconds)
    n = len(tasks)
    overhead = min(batch1) / min(bare)
    loop_overhead = min(loop1) / min(bare)
    in_process, pool = min(local_n) / min(batch1), min(local_n) / min(batch_n)
    throughput = max(in_process, pool)
    ceiling = min(local_n) / (min(bare1) / args.workers)
    diffs = largest_differences(local_rows, batch_rows)
    same_outcome = sum(local_rows[r]["outcome"] == batch_rows[r]["outcome"] for r in local_rows)
    result = {
        "versions": versions(),
        "mujoco": mujoco.__version__,
        "benchmark": "bench_batch_physics",
        "sweep": str(SWEEP.relative_to(REPO)),
        "overrides": overrides,
        "machine": machine(),
        "runs_executed": n,
        "control_steps_per_run": plan.runs[0].scenario.n_control_steps,
        "bare_batch_s_per_run": min(bare) / n,
        "bare_batch_1_thread_s_per_run": min(bare1) / n,
        "batch_1worker_s_per_run": min(batch1) / n,
        "overhead_ratio": overhead,
        "batch_loop_s_per_run": min(loop1) / n,
        "loop_overhead_ratio": loop_overhead,
        "overhead_target": OVERHEAD_TARGET,
        "workers": args.workers,
        "batch_workers_s_per_run": min(batch_n) / n,
        "local_workers_s_per_run": min(local_n) / n,
        "throughput_ratio": throughput,
        "throughput_in_process": in_process,
        "throughput_pool": pool,
        "throughput_target": THROUGHPUT_TARGET,
        "throughput_ceiling": ceiling,
        "rounds_s": {
            "bare": bare,
            "bare_1_thread": bare1,
            "batch_1": batch1,
            "batch_workers": batch_n,
            "local_workers": local_n,
        },
        "same_outcome_runs": same_outcome,
        "largest_difference_vs_local": diffs,
    }
    w = args.workers
    lines = [
        ("machine", result["machine"]),
        ("sweep", f"{n} runs of {result['control_steps_per_run']} steps ({' '.join(overrides)})"),
        ("bare batch", f"{1e3 * min(bare) / n:.2f} ms per run (mujoco.batch stepping only, every CPU)"),
        ("bare, 1 thread", f"{1e3 * min(bare1) / n:.2f} ms per run"),
        ("batch, 1 worker", f"{1e3 * min(batch1) / n:.2f} ms per run (every CPU)"),
        ("batch / bare", f"{overhead:.3f} (target <= {OVERHEAD_TARGET:g}; laws, starts and states included)"),
        ("loop / bare", f"{loop_overhead:.3f} (the chunks' loops alone: wall_time_s of the rows)"),
        (f"local, {w} workers", f"{1e3 * min(local_n) / n:.2f} ms per run"),
        (f"batch, {w} workers", f"{1e3 * min(batch_n) / n:.2f} ms per run (one thread each)"),
        ("local / batch", f"{throughput:.2f} (target >= {THROUGHPUT_TARGET:g}; 1 worker {in_process:.2f}, "
         f"{w} workers {pool:.2f})"),
        ("ceiling", f"{ceiling:.2f} (local / bare stepping over {w} workers: the best any executor can do)"),
        ("rows vs local", f"{same_outcome}/{n} same outcome; largest margin difference "
         f"{diffs.get('min_fence_margin_m', 0.0):.2g} m"),
    ]  # fmt: skip
    for label, value in lines:
        print(f"{label:<20}{value}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(f"-> {args.json}")


if __name__ == "__main__":
    main()
