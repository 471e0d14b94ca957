"""The batch engine on the physics backend: ``mujoco.batch`` runs against the local executor's.

The plant is the scalar plant bit for bit (same start state, same commands: the same path,
:func:`test_the_batch_plant_follows_the_scalar_plant_bit_for_bit`). The controller's vectorised
maths differs from the scalar law in the last bits (as on the kinematic backend), and the
contact dynamics amplify such differences over a run (a 1e-16 difference in a pre-alignment
command grows to ~1e-12 m in 1 s and ~1e-6 m in 3 s, as a 1-ulp change of the start does in the
scalar loop alone): rows agree in every discrete column and within :data:`PHYSICS_TOL_M` in
the others over these short runs (sweeps/README.md "Executors").
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from conftest import scenario_dict
from geofence_mujoco.config.loading import parse_scenario
from geofence_mujoco.core.feasibility import wrap_angle
from geofence_mujoco.physics.backend import PhysicsPlant
from geofence_mujoco.physics.batch_plant import ALL_CPUS, STATE_SPEC, BatchPhysicsPlant
from geofence_mujoco.runs.runner import simulate
from geofence_mujoco.sweep import batch
from geofence_mujoco.sweep.execute import TIMING_COLUMNS, RunTask, run_chunk_tasks, run_task
from geofence_mujoco.sweep.executors import chunk_tasks
from geofence_mujoco.sweep.plan import plan_sweep
from geofence_mujoco.sweep.spec import load_sweep
from test_batch import differences
from test_sweep import write_sweep

PHYSICS_TOL_M = 1e-4
"""Largest difference allowed between a batch and a local value of these 2-3 s physics runs
[m, or relative above 1]: the measured largest is ~1e-6 (module docstring)."""

PRESET_ROBOTS = {
    "khepera4": {"preset": "khepera4", "speed": 0.5},
    "epuck": {"preset": "epuck", "speed": 0.1},
    "turtlebot3_burger": {"preset": "turtlebot3_burger", "speed": 0.18},
}
"""Each preset at a speed under its wheel limit."""


def physics_base(duration_s: float, robot: dict) -> dict:
    """A physics scenario with the robust layer on, noise and the robot ``robot``."""
    return scenario_dict(
        backend="physics",
        duration=duration_s,
        controller={"rate_hz": 100, "robust": {"enabled": True}},
        robot={"wheel_speed_limit": None, "prealign": True, **robot},
        sensors={"position_noise_std": 0.002, "heading_noise_std_deg": 0.5},
    )


def planned(folder, sweep: dict, base: dict) -> list[RunTask]:
    """The feasible runs of a sweep over ``base``, as tasks."""
    plan = plan_sweep(load_sweep(write_sweep(folder, sweep, base)))
    return [RunTask(r.index, r.scenario) for r in plan.runs if r.infeasible is None]


def largest_differences(pairs) -> dict[str, float]:
    """Per float column: the largest |local - batch| over (local, batch) row pairs."""
    out: dict[str, float] = {}
    for local, other in pairs:
        for key, value in local.items():
            got = other.get(key)
            if key in TIMING_COLUMNS or isinstance(value, bool) or not isinstance(value, float):
                continue
            if isinstance(got, float) and math.isfinite(value) and math.isfinite(got):
                out[key] = max(out.get(key, 0.0), abs(value - got))
    return out


def compare(tasks: list[RunTask]) -> tuple[list[dict], dict[int, dict]]:
    """The local rows of ``tasks`` and their batch rows by run index."""
    local = [run_task(task) for task in tasks]
    rows = {row["run"]: row for chunk in chunk_tasks(tasks) for row in run_chunk_tasks(chunk)}
    return local, rows


def assert_rows_agree(tasks: list[RunTask], at_least: int) -> tuple[list[dict], dict[int, dict]]:
    """At least ``at_least`` local rows, each equal to its batch row (within :data:`PHYSICS_TOL_M`
    in the float columns); the rows, as :func:`compare` returns them."""
    local, rows = compare(tasks)
    assert len(local) >= at_least
    mismatches = {row["run"]: differences(row, rows[row["run"]], PHYSICS_TOL_M) for row in local}
    assert not {k: v for k, v in mismatches.items() if v}
    return local, rows


MIXED_SWEEP = {
    "name": "physics-equality",
    "base": "base.yaml",
    "seed": 11,
    "samples": 8,
    "grid": {
        "robot.saturation": ["clip", "scale", "turn_priority"],
        "controller.root": ["small", "large"],
        "geometry.orbit.direction": ["ccw", "cw"],
    },
    "random": {
        "sensors.seed": {"integers": [0, 1_000_000]},
        "sensors.latency_steps": {"choice": [0, 1, 2]},
    },
    "start": {"position": {"region": "disc", "margin": 0.05}, "heading": "uniform"},
}


def test_the_batch_plant_follows_the_scalar_plant_bit_for_bit():
    raw = physics_base(1.0, {"speed": 0.5, "wheel_speed_limit": 0.814, "prealign": True})
    raw["sensors"]["latency_steps"] = 1
    raw["robot"]["start"] = {"x": 0.8, "y": 0.1, "heading_deg": 20.0}
    scenario = parse_scenario(raw)
    cols = simulate(scenario).cols
    plant = BatchPhysicsPlant([scenario, scenario])
    x, y, heading = plant.start_pose()
    for k in range(cols["t"].size):
        assert (x[1], y[1], wrap_angle(heading[1])) == (cols["x"][k], cols["y"][k], cols["heading_rad"][k]), k
        plant.apply(np.full(2, cols["v_left_mps"][k]), np.full(2, cols["v_right_mps"][k]))
        assert not plant.advance().any()
        x, y, heading = plant.pose()


@pytest.mark.parametrize(("at_speed", "settle_s"), [(False, 0.0), (True, 0.0), (False, 0.2), (True, 0.2)])
def test_each_row_starts_in_its_own_scalar_plants_state(at_speed, settle_s):
    """The rows' start states are made one after another on one reused ``MjData``: each must
    still be the state a fresh ``PhysicsPlant`` of its scenario starts in, bit for bit (also
    settled on its contacts first, ``physics.settle``)."""
    raw = physics_base(1.0, {"speed": 0.5, "wheel_speed_limit": 0.814, "prealign": False})
    raw.setdefault("physics", {}).update(start_at_speed=at_speed, settle=settle_s)
    starts = [(0.8, 0.1, 20.0), (-0.3, 0.6, -150.0), (0.2, -0.9, 95.0)]
    scenarios = []
    for x, y, heading_deg in starts:
        raw["robot"]["start"] = {"x": x, "y": y, "heading_deg": heading_deg}
        scenarios.append(parse_scenario(raw))
    plant = BatchPhysicsPlant(scenarios)
    x, y, heading = plant.start_pose()
    for i, scenario in enumerate(scenarios):
        scalar = PhysicsPlant(scenario)
        state = np.empty(mujoco.mj_stateSize(scalar.model, STATE_SPEC))
        mujoco.mj_getState(scalar.model, scalar.data, state, STATE_SPEC)
        assert np.array_equal(plant.batch.state[i], state), i
        assert (x[i], y[i], heading[i]) == scalar.pose(), i
    assert len({tuple(plant.batch.state[i]) for i in range(len(starts))}) == len(starts)


def test_physics_rows_equal_local_rows_with_noise_latency_saturation_roots_directions(tmp_path):
    tasks = planned(tmp_path, MIXED_SWEEP, physics_base(2.0, PRESET_ROBOTS["khepera4"]))
    local, rows = assert_rows_agree(tasks, at_least=24)
    scenarios = {t.index: t.scenario for t in tasks}
    ran = [scenarios[row["run"]] for row in local]
    assert {s.sensors.latency_steps for s in ran} == {0, 1, 2}
    assert {(s.controller.root, s.geometry.orbit.direction) for s in ran} == {
        (root, direction) for root in ("small", "large") for direction in ("ccw", "cw")
    }
    assert any(r["prealigned"] for r in local) and any(not r["prealigned"] for r in local)
    assert all(isinstance(r["robust.course_tau_slip_s"], float) for r in local)  # course compensation ran
    assert max(largest_differences((r, rows[r["run"]]) for r in local).values()) < PHYSICS_TOL_M


def test_the_batch_threads_do_not_change_a_run(tmp_path):
    """``map`` and a one-worker batch sweep step on every CPU (``ALL_CPUS``), a pool worker on one
    thread: each thread steps whole simulations, so the rows are the same bit for bit."""
    tasks = planned(tmp_path, {**MIXED_SWEEP, "samples": 1}, physics_base(1.0, PRESET_ROBOTS["khepera4"]))
    one, every = run_chunk_tasks(tasks, nthread=1), run_chunk_tasks(tasks, nthread=ALL_CPUS)
    strip = [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in one]
    assert len(tasks) >= 6
    assert strip == [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in every]


def test_a_failed_physics_run_is_no_longer_stepped_and_the_others_go_on():
    raw = physics_base(2.0, {"speed": 0.5, "wheel_speed_limit": 0.814, "prealign": False})
    scenario = parse_scenario(raw)
    plant = BatchPhysicsPlant([scenario, scenario])
    plant.apply(np.array([0.3, 0.3]), np.array([0.3, 0.3]))
    plant.failed[0] = True  # as if run 0 had tipped: only run 1 is stepped
    qpos = plant.batch.bind("qpos")[0].copy()
    plant.advance()
    assert np.array_equal(plant.batch.bind("qpos")[0], qpos) and not plant.failed[1]


def test_physics_and_kinematic_runs_go_to_separate_chunks():
    physics = parse_scenario(physics_base(1.0, PRESET_ROBOTS["khepera4"]))
    kinematic = parse_scenario(scenario_dict(duration=1.0, controller={"rate_hz": 100}))
    tasks = [RunTask(i, s) for i, s in enumerate([physics, kinematic, physics])]
    chunks = chunk_tasks(tasks)
    assert sorted(len(c) for c in chunks) == [1, 2]
    assert batch.chunk_shape(physics).max_runs == batch.PHYSICS_CHUNK_RUNS


@pytest.mark.slow
@pytest.mark.parametrize("preset", sorted(PRESET_ROBOTS))
def test_physics_rows_equal_local_rows_for_each_preset(tmp_path, preset):
    sweep = {**MIXED_SWEEP, "samples": 6}
    tasks = planned(tmp_path, sweep, physics_base(3.0, PRESET_ROBOTS[preset]))
    assert_rows_agree(tasks, at_least=12)


@pytest.mark.slow
def test_physics_rows_equal_local_rows_on_geometry_in_general_position(tmp_path):
    sweep = {**MIXED_SWEEP, "samples": 6}
    base = physics_base(3.0, PRESET_ROBOTS["khepera4"])
    base["geometry"]["orbit"].update({"center": [1.5, -0.8], "radius": 0.6})
    base["geometry"]["fence"].update({"center": [1.2, -0.45], "radius": 1.25})
    tasks = planned(tmp_path, sweep, base)
    frames = {t.scenario.law_geometry.frame for t in tasks}
    assert all(f.rotation_rad != 0.0 and f.origin != 0.0 and f.scale_m != 1.0 for f in frames)
    assert_rows_agree(tasks, at_least=12)


@pytest.mark.slow
def test_physics_batch_chunks_on_a_dask_cluster_give_the_same_rows(tmp_path):
    """The batched physics engine's chunks as Dask tasks on a LocalCluster: the same rows as in
    this process (the same chunks, the same MuJoCo state, so bit for bit)."""
    from test_batch import rows_here_and_on_dask
    from test_sweep import untimed

    sweep = {**MIXED_SWEEP, "samples": 3, "grid": {"controller.root": ["small", "large"]}}
    plan = plan_sweep(load_sweep(write_sweep(tmp_path, sweep, physics_base(1.5, {"speed": 0.5}))))
    here, rows = rows_here_and_on_dask(plan, tmp_path)
    assert untimed(rows) == untimed(here)
    assert {r["backend"] for r in rows if r["outcome"] != "infeasible"} == {"physics"}
