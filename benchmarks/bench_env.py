"""Benchmark: ``env.step`` of the Gymnasium environment against the plant's bare control period.

Both drive the same compiled arena from the same start with the steady-orbit turn rate
omega = v / r_d for the same number of control steps, in one process and one invocation;
each is timed best-of-N to damp this machine's noise. The bare loop is what every episode
must pay anyway, ``plant.apply`` + ``plant.advance`` of one control period; ``env.step`` adds
the sensor, the observation, the reward and ``info``. The shielded step (the controller run
alongside, the shield's two predictions) is timed too, for information. Target: plain
env.step / bare <= 1.5. The result is printed and written as JSON for the README.

    python benchmarks/bench_env.py [--steps 3000] [--repeats 5] [--out reports/shield_env_benchmark.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np

from geofence_mujoco.envs import GeofenceEnv, GeofenceShield
from geofence_mujoco.provenance import machine, versions
from geofence_mujoco.runs.runner import make_plant

REPO = Path(__file__).resolve().parents[1]
TARGET_RATIO = 1.5
START = {"x": -0.27, "y": -1.15, "heading_deg": -30.0}
"""The Khepera experiment's start (on the feasible side; any start works)."""


def time_env(env, steps: int, omega: float) -> float:
    """Seconds for ``steps`` calls of ``env.step`` after a reset (reset not timed)."""
    env.reset(seed=0, options={"start": START})
    action = np.array([omega], np.float32)
    step = env.step
    start = time.perf_counter()
    for _ in range(steps):
        step(action)
    return time.perf_counter() - start


def time_bare(env: GeofenceEnv, steps: int, omega: float) -> float:
    """Seconds for ``steps`` control periods of plant.apply + plant.advance, same start."""
    env.reset(seed=0, options={"start": START})
    plant = make_plant(env.scenario)
    command = env.command_for([omega])
    dt = env.dt_s
    apply, advance = plant.apply, plant.advance
    start = time.perf_counter()
    for _ in range(steps):
        apply(command)
        advance(dt)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=REPO / "reports" / "shield_env_benchmark.json")
    args = parser.parse_args()
    env = GeofenceEnv()
    shielded = GeofenceShield(GeofenceEnv())
    omega = env.scenario.robot.speed / env.scenario.geometry.orbit.radius
    bare, stepped, shield = [], [], []
    for _ in range(args.repeats):
        bare.append(time_bare(env, args.steps, omega))
        stepped.append(time_env(env, args.steps, omega))
        shield.append(time_env(shielded, args.steps, omega))
    ratio = min(stepped) / min(bare)
    result = {
        "versions": versions(),
        "scenario": env.scenario.name,
        "steps": args.steps,
        "repeats": args.repeats,
        "bare_us_per_step": 1e6 * min(bare) / args.steps,
        "env_step_us_per_step": 1e6 * min(stepped) / args.steps,
        "ratio": ratio,
        "shielded_step_us_per_step": 1e6 * min(shield) / args.steps,
        "shielded_ratio": min(shield) / min(bare),
        "target_ratio": TARGET_RATIO,
        "machine": machine(),
    }
    print(f"scenario          {env.scenario.name}, {args.steps} control steps, best of {args.repeats}")
    print(f"bare plant step   {result['bare_us_per_step']:.1f} us  (plant.apply + plant.advance)")
    print(f"env.step          {result['env_step_us_per_step']:.1f} us")
    print(f"ratio env / bare  {ratio:.2f}  (target <= {TARGET_RATIO})")
    shield_us, shield_ratio = result["shielded_step_us_per_step"], result["shielded_ratio"]
    print(f"shielded step     {shield_us:.1f} us  (ratio {shield_ratio:.2f}, for information)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(f".{args.out.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    os.replace(tmp, args.out)


if __name__ == "__main__":
    main()
