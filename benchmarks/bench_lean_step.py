"""Benchmark: bare ``mj_step`` rate of a scenario's arena against the robot alone on its scene.

The arena (``PhysicsPlant``'s compiled model: scene, robot, optional wall) should cost what the
robot-only ``models/<preset>/scene.xml`` costs, now that the fence and orbit are drawn by the
renderers and not model geoms (target: within 5 %). For reference it also times the arena with
the two drawn rings put back as 240 non-colliding model geoms, as they were before. All models
start at the scenario's start pose and step with its steady-orbit wheel commands after a warm-up,
interleaved in an order that rotates every repeat, best of ``--repeats`` samples of CPU time, in
one process; ratios are of rates measured in this one run. Writes the figures as JSON.

    python benchmarks/bench_lean_step.py [--steps 2000] [--repeats 60]
        [--scenario scenarios/khepera_experiment.yaml] [--json benchmarks/results/lean_step.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
from dm_control import mjcf

from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.core.wheels import wheel_speeds
from geofence_mujoco.physics.arena import RING_HEIGHT_M, add_box_ring, build_arena, ring_boxes, ring_width_m
from geofence_mujoco.physics.backend import PhysicsPlant, arena_spec
from geofence_mujoco.physics.paths import SCENE_FILE, models_dir
from geofence_mujoco.provenance import versions

REPO = Path(__file__).resolve().parents[1]
TARGET_RATIO = 0.95
"""The arena must step at least this share of the robot-only scene's rate [-]."""


def _with_rings(scenario) -> mujoco.MjModel:
    """The arena with the fence and orbit as 2 x 120 non-colliding model boxes (the old layout)."""
    spec = arena_spec(scenario)
    arena = build_arena(spec)
    marking = arena.default.add("default", dclass="marking")
    marking.geom.set_attributes(contype=0, conaffinity=0, group=2, density=0)
    width = ring_width_m(spec)
    for prefix, center, radius in (
        ("fence_ring_", spec.fence_center_xy_m, spec.fence_radius_m),
        ("orbit_ring_", spec.orbit_center_xy_m, spec.orbit_radius_m),
    ):
        add_box_ring(arena.worldbody, prefix, ring_boxes(center, radius, width, RING_HEIGHT_M), marking)
    return mjcf.Physics.from_mjcf_model(arena).model.ptr


def _rate(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> float:
    """Steps per second of this process's CPU time (not wall time: other processes on a shared
    machine take the CPU away at random, which wall time would count)."""
    start = time.process_time()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return steps / (time.process_time() - start)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default=str(REPO / "scenarios" / "khepera_experiment.yaml"))
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=60)
    parser.add_argument("--json", type=Path, default=REPO / "benchmarks" / "results" / "lean_step.json")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario, ["video.enabled=false"])
    robot = scenario.robot
    dims = robot.dimensions
    omega = robot.speed / scenario.geometry.orbit.radius
    left, right = wheel_speeds(robot.speed, omega, dims.wheel_separation_m)
    ctrl = [left / dims.wheel_radius_m, right / dims.wheel_radius_m]

    plant = PhysicsPlant(scenario)
    scene = mujoco.MjModel.from_xml_path(str(models_dir() / robot.preset / SCENE_FILE))
    models = {"arena": plant.model, "scene": scene, "arena_with_ring_geoms": _with_rings(scenario)}
    datas = {}
    for name, model in models.items():
        data = mujoco.MjData(model)
        data.qpos[:] = plant.data.qpos  # every model: free joint and two wheels, at the start pose
        data.ctrl[:] = ctrl
        mujoco.mj_forward(model, data)
        datas[name] = data
    for name, model in models.items():
        _rate(model, datas[name], args.steps // 10)
    best = dict.fromkeys(models, 0.0)
    order = list(models)
    for repeat in range(args.repeats):
        for name in order[repeat % len(order) :] + order[: repeat % len(order)]:
            best[name] = max(best[name], _rate(models[name], datas[name], args.steps))
    ratio = best["arena"] / best["scene"]
    result = {
        "versions": versions(),
        "scenario": scenario.name,
        "preset": robot.preset,
        "steps": args.steps,
        "repeats": args.repeats,
        "mujoco": mujoco.__version__,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cpus",
        "ngeom": {name: int(model.ngeom) for name, model in models.items()},
        "steps_per_s": {name: round(rate) for name, rate in best.items()},
        "arena_over_scene": ratio,
        "ring_geoms_over_scene": best["arena_with_ring_geoms"] / best["scene"],
        "target_ratio": TARGET_RATIO,
        "meets_target": ratio >= TARGET_RATIO,
        "command": "python benchmarks/bench_lean_step.py " + " ".join(argv),
    }
    for name in models:
        print(f"{name:24s} {result['ngeom'][name]:4d} geoms  best {best[name]:9,.0f} steps/s")
    print(f"arena / scene            {ratio:.3f}  (target >= {TARGET_RATIO})")
    print(f"ring geoms / scene       {result['ring_geoms_over_scene']:.3f}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.json}")
    return 0 if result["meets_target"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
