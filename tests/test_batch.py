"""The batch engine: the same rows as the local executor, refusals, resume by chunk, Dask chunks."""

from __future__ import annotations

import math

import pytest

from conftest import scenario_dict
from geofence_mujoco.cli import sweep as command
from geofence_mujoco.config.loading import parse_scenario
from geofence_mujoco.sweep import batch
from geofence_mujoco.sweep.driver import SweepInterruptedError, run_sweep
from geofence_mujoco.sweep.execute import TIMING_COLUMNS, RunTask, run_chunk_tasks, run_task
from geofence_mujoco.sweep.executors import BatchExecutor, LocalExecutor, chunk_tasks, resolve_executor
from geofence_mujoco.sweep.plan import plan_sweep
from geofence_mujoco.sweep.spec import load_sweep
from test_sweep import untimed, write_sweep

TOL = 1e-9
"""Largest difference allowed between a batch and a local value [m, or relative above 1]."""

KHEPERA_KINEMATIC = scenario_dict(
    duration=3.0,
    controller={"rate_hz": 100},
    robot={"speed": 0.7, "wheel_speed_limit": 0.814},
    sensors={"position_noise_std": 0.002, "heading_noise_std_deg": 0.5},
)
EQUALITY_SWEEP = {
    "name": "equality",
    "base": "base.yaml",
    "seed": 5,
    "samples": 24,
    "grid": {
        "robot.saturation": ["clip", "scale", "turn_priority"],
        "controller.root": ["small", "large"],
        "controller.robust.enabled": [True, False],
        "robot.prealign": [True, False],
    },
    "random": {
        "sensors.seed": {"integers": [0, 1_000_000]},
        "sensors.latency_steps": {"choice": [0, 1, 2]},
        "geometry.orbit.direction": {"choice": ["ccw", "cw"]},
    },
    "start": {"position": {"region": "disc", "margin": 0.02}, "heading": "uniform"},
}


def differences(local: dict, other: dict, tol: float = TOL) -> list[str]:
    """Columns where two rows differ: numbers beyond ``tol``, anything else at all."""
    if set(local) != set(other):
        return [f"columns {sorted(set(local) ^ set(other))}"]
    out = []
    for key, value in local.items():
        if key in TIMING_COLUMNS:
            continue
        got = other[key]
        if isinstance(value, float) and isinstance(got, float) and not isinstance(value, bool):
            same = value == got or abs(value - got) <= tol * max(1.0, abs(value))
        else:
            same = value == got and type(value) is type(got)
        if not same:
            out.append(f"{key}: {value!r} != {got!r}")
    return out


GENERAL_GEOMETRIES = {
    # The frame's rotation, origin and scale are all non-zero: orbit centres off the origin,
    # fence centres at angles of 130, -127 and 68 degrees from them, orbit radii 0.25-2 m.
    "rotated": {
        "geometry.orbit.center": [1.5, -0.8],
        "geometry.orbit.radius": 0.6,
        "geometry.fence.center": [1.2, -0.45],
        "geometry.fence.radius": 1.25,
        "robot.speed": 0.75,
    },
    "far_and_large": {
        "geometry.orbit.center": [-40.0, 25.0],
        "geometry.orbit.radius": 2.0,
        "geometry.fence.center": [-41.5, 23.0],
        "geometry.fence.radius": 5.2,
        "robot.speed": 0.8,
    },
    "small": {
        "geometry.orbit.center": [0.3, 0.9],
        "geometry.orbit.radius": 0.25,
        "geometry.fence.center": [0.36, 1.05],
        "geometry.fence.radius": 0.5,
        "robot.speed": 0.3,
    },
}
GENERAL_SWEEP = {
    **EQUALITY_SWEEP,
    "name": "general_equality",
    "samples": 12,
    "grid": {
        "geometry": GENERAL_GEOMETRIES,
        "controller.root": ["small", "large"],
        "controller.robust.enabled": [True, False],
        "robot.prealign": [True, False],
    },
    "random": {
        **EQUALITY_SWEEP["random"],
        "robot.saturation": {"choice": ["clip", "scale", "turn_priority"]},
    },
}


def local_and_batch_rows(folder, sweep: dict):
    """A sweep's plan, its feasible runs' local rows, and their batch rows by run index."""
    plan = plan_sweep(load_sweep(write_sweep(folder, sweep, KHEPERA_KINEMATIC)))
    tasks = [RunTask(r.index, r.scenario) for r in plan.runs if r.infeasible is None]
    local = [run_task(task) for task in tasks]
    rows = {row["run"]: row for chunk in chunk_tasks(tasks) for row in run_chunk_tasks(chunk)}
    return plan, local, rows


@pytest.fixture(scope="module")
def equality(tmp_path_factory):
    """The equality sweep's plan, and its feasible runs through the local and the batch path."""
    return local_and_batch_rows(tmp_path_factory.mktemp("equality"), EQUALITY_SWEEP)


@pytest.mark.slow
def test_batch_rows_equal_local_rows_with_noise_saturation_both_roots_and_directions(equality):
    plan, local, rows = equality
    assert len(plan.runs) == 576 and len(local) >= 200
    mismatches = {row["run"]: differences(row, rows[row["run"]]) for row in local}
    assert not {k: v for k, v in mismatches.items() if v}
    scenarios = {r.index: r.scenario for r in plan.runs}
    ran = [scenarios[row["run"]] for row in local]
    assert {s.geometry.orbit.direction for s in ran} == {"ccw", "cw"}
    assert {s.controller.root for s in ran} == {"small", "large"}
    assert {s.sensors.latency_steps for s in ran} == {0, 1, 2}
    for strategy in ("clip", "scale", "turn_priority"):
        saturated = [r for r in local if scenarios[r["run"]].robot.saturation == strategy]
        assert any(r["saturated_fraction"] > 0.0 for r in saturated), strategy
    assert any(r["prealigned"] for r in local) and any(not r["prealigned"] for r in local)
    assert all(r["robust.course_tau_slip_s"] is None for r in local)  # no sideslip to learn
    assert "contained" in {r["outcome"] for r in local}


@pytest.mark.slow
def test_batch_rows_equal_local_rows_on_geometries_in_general_position(tmp_path):
    plan, local, rows = local_and_batch_rows(tmp_path, GENERAL_SWEEP)
    mismatches = {row["run"]: differences(row, rows[row["run"]]) for row in local}
    assert not {k: v for k, v in mismatches.items() if v}
    scenarios = {r.index: r.scenario for r in plan.runs}
    ran = [scenarios[row["run"]] for row in local]
    frames = {s.law_geometry.frame for s in ran}
    assert len(frames) == len(GENERAL_GEOMETRIES)
    assert all(f.rotation_rad != 0.0 and f.origin != 0.0 and f.scale_m != 1.0 for f in frames)
    assert {(s.controller.root, s.geometry.orbit.direction) for s in ran} == {
        (root, direction) for root in ("small", "large") for direction in ("ccw", "cw")
    }
    assert {s.sensors.latency_steps for s in ran} == {0, 1, 2}
    assert any(r["saturated_fraction"] > 0.0 for r in local)
    assert any(r["prealigned"] for r in local) and any(not r["prealigned"] for r in local)
    assert "contained" in {r["outcome"] for r in local}


def mixed_shape_tasks() -> list[RunTask]:
    """12 tasks of 12 loop shapes (duration, rate, latency, robust layer), speeds and starts mixed."""
    tasks = []
    for i in range(12):
        raw = scenario_dict(
            duration=[1.0, 2.0, 3.0][i % 3],
            controller={"rate_hz": [50, 100][i // 3 % 2], "robust": {"enabled": i // 6 == 1}},
            robot={
                "speed": [0.3, 0.5, 0.7, 0.6][i % 4],
                "wheel_speed_limit": 0.814,
                "prealign": True,
                "start": {
                    "x": 0.95 * math.cos(0.5 * i),
                    "y": 0.95 * math.sin(0.5 * i),
                    "heading_deg": -60.0 + 25.0 * i,
                },
            },
            sensors={"position_noise_std": 0.002, "heading_noise_std_deg": 0.5, "seed": i},
        )
        tasks.append(RunTask(i, parse_scenario(raw)))
    return tasks


@pytest.mark.slow
def test_mixed_shapes_in_one_call_give_the_rows_of_each_run_alone():
    tasks = mixed_shape_tasks()
    assert len({batch.loop_shape(t.scenario) for t in tasks}) == 12
    rows = run_chunk_tasks(tasks)
    assert [row["run"] for row in rows] == list(range(12))
    for task, row in zip(tasks, rows, strict=True):
        (alone,) = run_chunk_tasks([task])
        assert differences(alone, row) == [], task.index
        assert differences(run_task(task), row) == [], task.index
    assert len({row["final_orbit_error_m"] for row in rows}) == 12


def test_a_run_the_engine_cannot_finish_is_redone_by_the_scalar_loop():
    # Pre-alignment that cannot finish in 10 s: the local loop stops with a partial log.
    raw = scenario_dict(
        duration=11.0,
        controller={"rate_hz": 50},
        robot={
            "speed": 0.0009,
            "wheel_speed_limit": 0.001,
            "prealign": True,
            "start": {"heading_deg": 150.0},
        },
    )
    task = RunTask(3, parse_scenario(raw))
    (row,) = run_chunk_tasks([task])
    assert row["outcome"] == "simulation_error" and "pre-alignment" in row["message"]
    assert not differences(run_task(task), row)


def test_infeasible_start_is_a_row_like_run_task():
    raw = scenario_dict(robot={"start": {"heading_deg": 150.0}})
    task = RunTask(0, parse_scenario(raw))
    assert run_chunk_tasks([task]) == [run_task(task)]
    assert run_task(task)["outcome"] == "infeasible"


def test_physics_and_baseline_are_refused_naming_the_field():
    physics = parse_scenario(
        scenario_dict(backend="physics", robot={"wheel_speed_limit": 0.814, "speed": 0.5})
    )
    baseline = parse_scenario(scenario_dict(controller={"law": "baseline"}))
    kinematic = parse_scenario(scenario_dict())
    physics_baseline = parse_scenario(
        scenario_dict(
            backend="physics",
            controller={"law": "baseline"},
            robot={"wheel_speed_limit": 0.814, "speed": 0.5},
        )
    )
    assert "backend = 'physics'" in str(batch.refusal(physics))  # the map's engine: kinematic only
    assert batch.refusal(physics, physics=True) is None  # the sweep's: physics too
    assert "controller.law = 'baseline'" in str(batch.refusal(baseline))
    assert "controller.law = 'baseline'" in str(batch.refusal(physics_baseline, physics=True))
    assert batch.refusal(kinematic) is None
    assert resolve_executor("auto", [kinematic, kinematic]) == "batch"
    assert resolve_executor("auto", [kinematic, physics]) == "batch"
    assert resolve_executor("auto", [physics, physics_baseline]) == "local"
    assert resolve_executor("local", [kinematic]) == "local"


def test_physics_baseline_sweep_with_batch_exits_2_with_one_line(tmp_path, capsys):
    path = write_sweep(
        tmp_path,
        {"base": "base.yaml", "samples": 2},
        scenario_dict(
            backend="physics",
            controller={"law": "baseline"},
            robot={"wheel_speed_limit": 0.814, "speed": 0.5},
        ),
    )
    out = tmp_path / "out"
    assert command.main([str(path), "--executor", "batch", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--executor" in err and "controller.law = 'baseline'" in err
    assert not out.exists()


@pytest.mark.slow
def test_interrupted_batch_sweep_resumes_by_chunk(tmp_path, monkeypatch):
    monkeypatch.setattr(batch, "CHUNK_RUNS", 5)
    sweep = {**EQUALITY_SWEEP, "samples": 1, "grid": {"robot.saturation": ["clip", "scale"]}}
    sweep["start"] = {"position": {"region": "disc", "margin": 0.05}, "heading": "feasible"}
    sweep["samples"] = 12
    plan = plan_sweep(load_sweep(write_sweep(tmp_path, sweep, KHEPERA_KINEMATIC)))
    whole = run_sweep(plan, tmp_path / "whole", BatchExecutor(1), progress=False).rows
    seen = []

    def stop(row):
        seen.append(row["run"])
        if len(seen) == 7:
            raise KeyboardInterrupt

    out = tmp_path / "resumed"
    with pytest.raises(SweepInterruptedError):
        run_sweep(plan, out, BatchExecutor(1), progress=False, on_row=stop)
    outcome = run_sweep(plan, out, BatchExecutor(1), progress=False)
    assert outcome.n_resumed == 7 + plan.n_infeasible
    assert outcome.n_executed == len(plan.runs) - plan.n_infeasible - 7
    assert untimed(outcome.rows) == untimed(whole)
    local = run_sweep(plan, tmp_path / "local", LocalExecutor(1), progress=False).rows
    assert all(not differences(a, b) for a, b in zip(local, whole, strict=True))


def rows_here_and_on_dask(plan, folder) -> tuple[list[dict], list[dict]]:
    """The batch executor's rows of ``plan`` in this process, and as Dask tasks on a LocalCluster."""
    distributed = pytest.importorskip("distributed")
    from geofence_mujoco.sweep.executors import DaskExecutor

    here = run_sweep(plan, folder / "here", BatchExecutor(1), progress=False).rows
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        executor = DaskExecutor(cluster.scheduler_address, workers=1, chunks=True)
        try:
            rows = run_sweep(plan, folder / "dask", executor, progress=False).rows
        finally:
            executor.close()
    return here, rows


@pytest.mark.slow
def test_batch_chunks_on_a_dask_cluster_give_the_same_rows(tmp_path):
    sweep = {**EQUALITY_SWEEP, "samples": 4, "grid": {"controller.root": ["small", "large"]}}
    plan = plan_sweep(load_sweep(write_sweep(tmp_path, sweep, KHEPERA_KINEMATIC)))
    here, rows = rows_here_and_on_dask(plan, tmp_path)
    assert untimed(rows) == untimed(here)
    assert math.isfinite(sum(r.get("min_fence_margin_m") or 0.0 for r in rows))


def test_rounding_sensitive_runs_are_redone_by_the_scalar_loop(tmp_path):
    # The paper's law without a wheel limit, pushed across its barrier by heavy noise, asks for
    # turns of many radians per hold: such a run's path depends on the last bit of arithmetic.
    base = scenario_dict(
        duration=2.0,
        controller={"rate_hz": 100},
        sensors={"position_noise_std": 0.01, "heading_noise_std_deg": 1.0},
    )
    sweep = {**EQUALITY_SWEEP, "samples": 12, "grid": {}, "random": {"sensors.seed": {"integers": [0, 1000]}}}
    sweep["start"] = {"position": {"region": "disc", "margin": 0.05}, "heading": "feasible"}
    plan = plan_sweep(load_sweep(write_sweep(tmp_path, sweep, base)))
    tasks = [RunTask(r.index, r.scenario) for r in plan.runs if r.infeasible is None]
    local = [run_task(task) for task in tasks]
    aliased = [r for r in local if r["max_abs_omega_cmd_radps"] * 0.01 > batch.ALIASED_TURN_RAD]
    assert aliased and len(aliased) < len(local)
    rows = run_chunk_tasks(tasks)
    assert all(not differences(a, b) for a, b in zip(local, rows, strict=True))
