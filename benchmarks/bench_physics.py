"""Benchmark: a 60 s physics run (controller, noise, logging) against bare ``mj_step``.

Both use the same compiled arena and the same simulated time, in one process and one
invocation; each is timed best-of-N to damp this machine's noise. The ratio is what the
README quotes (target: full run <= 2x bare physics).

    python benchmarks/bench_physics.py [--repeats 5] [--scenario scenarios/khepera_noisy.yaml]

It writes ``benchmarks/results/physics.json``, which the README's benchmark table quotes.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import mujoco

from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.core.wheels import WheelCommand
from geofence_mujoco.loop.assembly import build_loop, check_start, make_law, robust_setup
from geofence_mujoco.physics.backend import PhysicsPlant
from geofence_mujoco.provenance import versions
from geofence_mujoco.runs.runlog import write_csv
from geofence_mujoco.runs.runner import finish_simulation

REPO = Path(__file__).resolve().parents[1]


def bare_physics(scenario, *, turning: bool) -> float:
    """Seconds for mj_step over the scenario's duration, one call per physics step.

    ``turning``: hold the steady-orbit wheel speeds v -+ (d_w / 2) v / r_d (the motion the
    controlled run mostly makes; contacts cost more while turning), else drive straight.
    """
    plant = PhysicsPlant(scenario)
    model, data = plant.model, plant.data
    n = round(scenario.duration / scenario.physics.timestep)
    robot = scenario.robot
    half = (
        0.5 * robot.dimensions.wheel_separation_m * robot.speed / scenario.geometry.orbit.radius
        if turning
        else 0.0
    )
    plant.apply(WheelCommand(robot.speed - half, robot.speed + half, False))
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    return time.perf_counter() - start


def full_run(scenario, out_dir: Path) -> float:
    """Seconds for plant build + closed loop + derived columns + summary + log.csv."""
    start = time.perf_counter()
    setup = robust_setup(scenario)
    law = make_law(scenario, setup)
    plant = PhysicsPlant(scenario)
    loop = build_loop(scenario, plant, law=law, setup=setup, prealign=check_start(scenario, law)).run()
    sim = finish_simulation(scenario, law, setup, loop, plant.warnings, None)
    write_csv(out_dir / "log.csv", sim.cols)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(REPO / "scenarios" / "khepera_noisy.yaml"))
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", type=Path, default=REPO / "benchmarks" / "results" / "physics.json")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario, ["duration=60"])
    with tempfile.TemporaryDirectory() as tmp:
        bare, straight, full = [], [], []
        for _ in range(args.repeats):
            bare.append(bare_physics(scenario, turning=True))
            straight.append(bare_physics(scenario, turning=False))
            full.append(full_run(scenario, Path(tmp)))
    steps = round(scenario.duration / scenario.physics.timestep)
    print(
        f"scenario            {scenario.name}, 60 s, {steps} physics steps, "
        f"{scenario.n_control_steps} control steps"
    )
    print(
        f"bare mj_step loop   best {min(bare):.3f} s  ({steps / min(bare):,.0f} steps/s, steady-orbit wheels)"
    )
    print(f"  (driving straight  best {min(straight):.3f} s)")
    print(f"full run            best {min(full):.3f} s  (controller, noise, logging, summary, log.csv)")
    print(f"ratio full / bare   {min(full) / min(bare):.2f}  (target <= 2.0)")
    print(f"  (vs straight       {min(full) / min(straight):.2f})")
    result = {
        "versions": versions(),
        "scenario": scenario.name,
        "duration_s": scenario.duration,
        "repeats": args.repeats,
        "machine": f"{platform.machine()}, {os.cpu_count()} cpus",
        "mujoco": mujoco.__version__,
        "bare_s": min(bare),
        "bare_straight_s": min(straight),
        "full_s": min(full),
        "full_over_bare": min(full) / min(bare),
        "full_over_straight": min(full) / min(straight),
        "target": 2.0,
        "command": "python benchmarks/bench_physics.py",
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
