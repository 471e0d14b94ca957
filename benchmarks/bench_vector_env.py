"""Benchmark: per-environment step time of the vector environment against one ``env.step``.

:class:`~geofence_mujoco.envs.GeofenceVectorEnv` (N environments, their physics on one
``mujoco.batch.Batch``) and a single :class:`~geofence_mujoco.envs.GeofenceEnv` drive the
default scenario with the steady-orbit turn rate omega = v / r_d for the same number of
control steps, in one process and one invocation, each timed best-of-N to damp this machine's
noise (resets not timed). The vector time is divided by N. The batch is timed on one C thread
(the default, as the sweep's batches) and on all CPUs, and the bare stepping of the same batch
(its substeps and kinematics, no environment) on one thread is timed too: that is the floor
of the one-thread ratio. Target (issue 20): per-env vector step / single step <= 0.5. The
result is printed and written as JSON.

    python benchmarks/bench_vector_env.py [--envs 16] [--steps 400] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from geofence_mujoco.envs import GeofenceEnv, GeofenceVectorEnv
from geofence_mujoco.provenance import machine, versions

REPO = Path(__file__).resolve().parents[1]
TARGET_RATIO = 0.5


def time_steps(env, steps: int, action: np.ndarray) -> float:
    """Seconds for ``steps`` calls of ``env.step(action)`` after a seeded reset."""
    env.reset(seed=0)
    step = env.step
    start = time.perf_counter()
    for _ in range(steps):
        step(action)
    return time.perf_counter() - start


def time_bare(env, steps: int) -> float:
    """Seconds for ``steps`` control periods of the vector env's batch alone (no environment)."""
    env.reset(seed=0)
    plant = env.physics
    start = time.perf_counter()
    for _ in range(steps):
        plant.advance()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "vector_env.json")
    args = parser.parse_args()
    single = GeofenceEnv()
    omega = single.scenario.robot.speed / single.scenario.geometry.orbit.radius
    one = np.array([omega], np.float32)
    batched = {threads: GeofenceVectorEnv(args.envs, nthread=threads) for threads in (1, 0)}
    rows = np.full((args.envs, 1), omega, np.float32)
    names = ("single", "vector_1_thread", "vector_all_cpus", "bare_1_thread")
    times: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(args.repeats):
        times["single"].append(time_steps(single, args.steps, one))
        times["vector_1_thread"].append(time_steps(batched[1], args.steps, rows) / args.envs)
        times["vector_all_cpus"].append(time_steps(batched[0], args.steps, rows) / args.envs)
        times["bare_1_thread"].append(time_bare(batched[1], args.steps) / args.envs)
    us = {name: 1e6 * min(values) / args.steps for name, values in times.items()}
    result = {
        "versions": versions(),
        "scenario": single.scenario.name,
        "envs": args.envs,
        "steps": args.steps,
        "repeats": args.repeats,
        "single_step_us": us["single"],
        "vector_step_us_per_env_1_thread": us["vector_1_thread"],
        "vector_step_us_per_env_all_cpus": us["vector_all_cpus"],
        "ratio_1_thread": us["vector_1_thread"] / us["single"],
        "ratio_all_cpus": us["vector_all_cpus"] / us["single"],
        "bare_batch_us_per_env_1_thread": us["bare_1_thread"],
        "ratio_floor_1_thread": us["bare_1_thread"] / us["single"],
        "target_ratio": TARGET_RATIO,
        "machine": machine(),
    }
    print(f"scenario               {single.scenario.name}, {args.steps} steps, best of {args.repeats}")
    print(f"single env.step        {us['single']:.1f} us")
    for label, key in (("1 thread", "1_thread"), ("all CPUs", "all_cpus")):
        ratio = result[f"ratio_{key}"]
        print(
            f"vector, {label:8s}       {us['vector_' + key]:.1f} us per env ({args.envs} envs)  "
            f"ratio {ratio:.2f} (target <= {TARGET_RATIO})"
        )
    print(
        f"bare batch, 1 thread   {us['bare_1_thread']:.1f} us per env  "
        f"ratio {result['ratio_floor_1_thread']:.2f} (the one-thread floor)"
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(f".{args.out.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, args.out)


if __name__ == "__main__":
    main()
