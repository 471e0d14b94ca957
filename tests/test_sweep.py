"""Monte Carlo sweeps: determinism across workers and executors, resume, validation, statistics."""

from __future__ import annotations

import copy
import json
import math

import pytest
import yaml

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.cli import sweep as command
from geofence_mujoco.errors import ConfigError, SimulationError
from geofence_mujoco.runs.runner import run_scenario
from geofence_mujoco.sweep.driver import SweepInterruptedError, run_sweep
from geofence_mujoco.sweep.execute import TIMING_COLUMNS, result_columns
from geofence_mujoco.sweep.executors import LocalExecutor
from geofence_mujoco.sweep.grid import parse_values
from geofence_mujoco.sweep.plan import plan_sweep
from geofence_mujoco.sweep.spec import load_sweep
from geofence_mujoco.sweep.stats import wilson_interval
from geofence_mujoco.sweep.store import ResultStore

KINEMATIC_BASE = scenario_dict(duration=3.0, controller={"rate_hz": 200})
SMALL_SWEEP = {
    "name": "small",
    "base": "base.yaml",
    "seed": 11,
    "samples": 3,
    "grid": {
        "controller.root": ["small", "large"],
        "noise": {
            "none": {"sensors.position_noise_std": 0.0},
            "some": {"sensors.position_noise_std": 0.01, "sensors.heading_noise_std_deg": 1.0},
        },
    },
    "random": {"sensors.seed": {"integers": [0, 10_000]}},
    "start": {"position": {"region": "disc", "margin": 0.05}, "heading": "feasible"},
    "groups": ["controller.root", "noise", ["controller.root", "noise"]],
}


def write_sweep(folder, sweep: dict, base: dict | None = None, name: str = "sweep.yaml"):
    """Write a sweep file and its base scenario (``base.yaml``) into ``folder``."""
    (folder / "base.yaml").write_text(yaml.safe_dump(base or KINEMATIC_BASE), encoding="utf-8")
    path = folder / name
    path.write_text(yaml.safe_dump(sweep, sort_keys=False), encoding="utf-8")
    return path


def untimed(rows):
    """Rows without the wall-clock columns, which differ between identical runs."""
    return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in rows]


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """The small kinematic sweep, its plan, and its rows from one in-process worker."""
    folder = tmp_path_factory.mktemp("small")
    path = write_sweep(folder, SMALL_SWEEP)
    plan = plan_sweep(load_sweep(path))
    outcome = run_sweep(plan, folder / "out1", LocalExecutor(1), progress=False)
    return path, plan, outcome.rows


# --- determinism --------------------------------------------------------------------------


def test_small_sweep_has_a_dozen_runs_and_some_infeasible(small):
    _, plan, rows = small
    assert len(plan.runs) == len(rows) == 12
    assert [r["run"] for r in rows] == list(range(12))
    infeasible = [r for r in rows if r["outcome"] == "infeasible"]
    assert len(infeasible) == plan.n_infeasible > 0
    assert all(r["message"].startswith("no feasible heading") for r in infeasible)
    assert all(r["outcome"] == "contained" for r in rows if r["outcome"] != "infeasible")


@pytest.mark.slow
def test_two_workers_give_the_same_rows_as_one(small, tmp_path):
    _, plan, rows = small
    outcome = run_sweep(plan, tmp_path / "out2", LocalExecutor(2), progress=False)
    assert untimed(outcome.rows) == untimed(rows)


def test_rows_match_each_scenario_run_alone(small):
    _, plan, rows = small
    for run, row in zip(plan.runs, rows, strict=True):
        if run.infeasible is not None:
            continue
        alone = result_columns(run_scenario(run.scenario, None, progress=False).summary.to_dict())
        assert untimed([{k: row[k] for k in alone}]) == untimed([alone])


def test_plan_is_deterministic_and_paired(small):
    path, plan, _ = small
    again = plan_sweep(load_sweep(path))
    assert again.digest == plan.digest
    assert [r.params for r in again.runs] == [r.params for r in plan.runs]
    by_cell = {}
    for run in plan.runs:
        by_cell.setdefault(run.cell, []).append(dict(run.params))
    for j in range(3):
        starts = {(p["robot.start.x"], p["robot.start.y"]) for p in (by_cell[c][j] for c in by_cell)}
        seeds = {by_cell[c][j]["sensors.seed"] for c in by_cell}
        assert len(starts) == 1 and len(seeds) == 1
    noise_cells = [by_cell[c][0] for c in (0, 1)]
    assert noise_cells[0]["robot.start.heading_deg"] == noise_cells[1]["robot.start.heading_deg"]


def test_unpaired_sweep_draws_every_run_afresh(tmp_path):
    path = write_sweep(tmp_path, {**SMALL_SWEEP, "paired": False})
    plan = plan_sweep(load_sweep(path))
    starts = {dict(r.params)["robot.start.x"] for r in plan.runs}
    assert len(starts) == len(plan.runs)


@pytest.mark.slow
def test_dask_executor_gives_the_same_rows_as_local(small, tmp_path):
    distributed = pytest.importorskip("distributed")
    from geofence_mujoco.sweep.executors import DaskExecutor

    _, plan, rows = small
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        executor = DaskExecutor(cluster.scheduler_address, workers=2)
        try:
            outcome = run_sweep(plan, tmp_path / "dask", executor, progress=False)
        finally:
            executor.close()
    assert untimed(outcome.rows) == untimed(rows)


# --- resume -------------------------------------------------------------------------------


def interrupt_after(plan, out, n: int) -> list[int]:
    """Run ``plan`` into ``out`` and stop it like Ctrl-C after ``n`` executed runs."""
    seen: list[int] = []

    def stop(row):
        seen.append(row["run"])
        if len(seen) == n:
            raise KeyboardInterrupt

    with pytest.raises(SweepInterruptedError):
        run_sweep(plan, out, LocalExecutor(1), progress=False, on_row=stop)
    return seen


@pytest.mark.slow
def test_interrupted_sweep_resumes_without_redoing_finished_runs(small, tmp_path):
    _, plan, rows = small
    out = tmp_path / "resume"
    first = interrupt_after(plan, out, 4)
    assert ResultStore(out).done() == set(first) | {r.index for r in plan.runs if r.infeasible}
    assert not (out / "report.md").exists()

    second: list[int] = []
    outcome = run_sweep(plan, out, LocalExecutor(2), progress=False, on_row=lambda r: second.append(r["run"]))
    feasible = [r.index for r in plan.runs if r.infeasible is None]
    assert outcome.n_executed == len(second) == len(feasible) - 4
    assert sorted(first + second) == feasible
    assert untimed(outcome.rows) == untimed(rows)
    assert (out / "results.parquet").exists() and not (out / "parts").exists()

    third = run_sweep(plan, out, LocalExecutor(1), progress=False, on_row=pytest.fail)
    assert third.n_executed == 0 and third.n_resumed == 12


def test_report_only_reports_what_an_interrupted_sweep_saved(small, tmp_path, capsys):
    path, plan, _ = small
    out = tmp_path / "partial"
    args = [str(path), "--out", str(out), "--no-progress", "--report-only"]
    assert command.main(args) == 2
    assert "holds no saved runs" in capsys.readouterr().err
    interrupt_after(plan, out, 3)
    saved = ResultStore(out).done()
    assert command.main(args) == 0
    report = json.loads((out / "report.json").read_text())
    assert not report["complete"] and report["n_saved"] == len(saved) < report["n_planned"]
    assert report["overall"]["n_runs"] == 3
    assert ResultStore(out).done() == saved


@pytest.mark.slow
def test_changed_definition_is_refused_then_restarted(small, tmp_path, capsys):
    path, _, _ = small
    out = tmp_path / "changed"
    assert command.main([str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    capsys.readouterr()
    args = [str(path), "--out", str(out), "--workers", "1", "--no-progress", "--set", "samples=2"]
    assert command.main(args) == 2
    err = capsys.readouterr().err
    assert "different sweep definition" in err and len(err.strip().splitlines()) == 1
    assert command.main([*args, "--restart"]) == 0
    assert json.loads((out / "report.json").read_text())["n_planned"] == 8


# --- command line -------------------------------------------------------------------------


def test_cli_writes_results_report_and_plots(tmp_path, capsys):
    path = write_sweep(tmp_path, SMALL_SWEEP)
    out = tmp_path / "cli"
    assert command.main([str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    stdout = capsys.readouterr().out
    assert "small: 12 runs" in stdout and "infeasible" in stdout
    products = ("results.parquet", "report.md", "report.json", "margin_hist.png", "start_map.png")
    for name in (*products, "sweep.json"):
        assert (out / name).is_file(), name
    report = json.loads((out / "report.json").read_text())
    assert report["complete"] and report["n_planned"] == 12
    overall = report["overall"]
    assert overall["n_samples"] == 12
    assert overall["n_infeasible"] + overall["n_runs"] == 12
    assert overall["containment_ci95"] == list(wilson_interval(overall["n_contained"], overall["n_runs"]))
    by_root = report["groups"][0]
    assert by_root["by"] == ["controller.root"]
    assert [r["group"]["controller.root"] for r in by_root["rows"]] == ["small", "large"]
    assert sum(r["n_samples"] for r in by_root["rows"]) == 12
    assert len(report["groups"][2]["rows"]) == 4
    assert "## By controller.root x noise" in (out / "report.md").read_text()


def test_check_plans_without_writing(tmp_path, capsys):
    path = write_sweep(tmp_path, SMALL_SWEEP)
    out = tmp_path / "never"
    assert command.main([str(path), "--out", str(out), "--check"]) == 0
    assert "12 runs (4 cells x 3 samples)" in capsys.readouterr().out
    assert not out.exists()


def test_breach_exits_1_and_is_listed(tmp_path, capsys):
    sweep = {
        "base": "base.yaml",
        "seed": 1,
        "samples": 6,
        "set": {"controller.law": "baseline"},
        "start": {"position": {"region": "annulus", "inner": 1.4, "outer": 1.55}, "heading": "uniform"},
    }
    path = write_sweep(tmp_path, sweep)
    out = tmp_path / "breach"
    assert command.main([str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 1
    report = json.loads((out / "report.json").read_text())
    assert report["outcomes"]["breach"] == report["breaches"]["count"] > 0
    assert report["overall"]["min_margin_m"] < 0.0
    assert "## Breaches" in (out / "report.md").read_text()


def test_simulation_error_exits_3(tmp_path, monkeypatch, capsys):
    import geofence_mujoco.sweep.execute as execute

    def diverge(scenario, out_dir, **kwargs):
        if scenario.name.endswith("-000001"):
            raise SimulationError("non-finite robot pose at t = 0.100 s")
        return run_scenario(scenario, out_dir, **kwargs)

    monkeypatch.setattr(execute, "run_scenario", diverge)
    start = {"position": "disc", "heading": "feasible", "redraw": 50}
    path = write_sweep(tmp_path, {"base": "base.yaml", "samples": 3, "start": start})
    out = tmp_path / "diverged"
    args = [str(path), "--out", str(out), "--workers", "1", "--no-progress", "--executor", "local"]
    assert command.main(args) == 3
    report = json.loads((out / "report.json").read_text())
    assert report["outcomes"]["simulation_error"] == 1 and report["overall"]["n_failed"] == 1


def test_missing_dask_is_one_clear_line(tmp_path, monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a)
    )
    path = write_sweep(tmp_path, SMALL_SWEEP)
    assert command.main([str(path), "--executor", "dask", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "pip install geofence-mujoco[cluster]" in err and len(err.strip().splitlines()) == 1


# --- invalid sweeps -----------------------------------------------------------------------


def with_(**changes):
    sweep = copy.deepcopy(SMALL_SWEEP)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(sweep.get(key), dict):
            sweep[key] = {**sweep[key], **value}
        else:
            sweep[key] = value
    return sweep


INVALID_SWEEPS = [
    (with_(samplse=3), ["samplse", "did you mean 'samples'"]),
    (with_(grid={"robot.sped": [0.3, 0.5]}), ["grid.robot.sped", "did you mean 'robot.speed'"]),
    (with_(grid={"robot.speed": {"from": 0.5, "to": 0.2, "step": 0.1}}), ["grid.robot.speed", "range"]),
    (with_(grid={"robot.speed": {"from": 0.2, "to": 0.5, "stp": 0.1}}), ["did you mean 'step'"]),
    (with_(grid={"robot.speed": {"from": 0.2, "to": 0.5, "step": -0.1}}), ["grid.robot.speed"]),
    (with_(base="missing.yaml"), ["base", "missing.yaml", "file not found"]),
    (
        with_(grid={"robot.saturation": ["clip", "squash"]}),
        ["grid.robot.saturation", "'squash'", "must be one of ['clip', 'scale', 'turn_priority']"],
    ),
    (with_(grid={"controller.kappa": [0.02, -1.0]}), ["grid.controller.kappa", "controller.kappa", "> 0"]),
    (with_(grid={"noise": [0.0, 0.01]}), ["grid.noise", "named axis"]),
    (with_(random={"controller.kappa": {"uniform": [0.5, 0.1]}}), ["random.controller.kappa", "lo < hi"]),
    (with_(random={"controller.kappa": {"uniform": [-1.0, 0.1]}}), ["random.controller.kappa", "> 0"]),
    (with_(random={"sensors.seed": {"gauss": [0, 1]}}), ["random.sensors.seed"]),
    (with_(groups=["nosie"]), ["groups", "did you mean 'noise'"]),
    (with_(start={"position": {"region": "disk"}}), ["start.position.region", "did you mean 'disc'"]),
    (with_(start={"heading": "feasable"}), ["start.heading", "did you mean 'feasible'"]),
    (with_(start={"position": {"region": "disc", "margin": 5.0}}), ["start.position.margin", "fence radius"]),
    (with_(grid={"robot.start.x": [0.1, 0.2]}), ["robot.start.x", "already set by start"]),
    (with_(set={"sensors.seed": 3}), ["sensors.seed", "already set"]),
    (with_(set={"controller.fence_margin": 5.0}), ["controller.fence_margin"]),
    (with_(samples=0), ["samples", ">= 1"]),
    (with_(name="has space"), ["name"]),
    (with_(set={"name": "x"}), ["set.name", "set by the sweep"]),
]


@pytest.mark.parametrize(("sweep", "expected"), INVALID_SWEEPS)
def test_invalid_sweep_exits_2_with_one_line_before_any_run(sweep, expected, tmp_path, capsys, monkeypatch):
    import geofence_mujoco.sweep.execute as execute

    monkeypatch.setattr(execute, "run_scenario", pytest.fail)
    path = write_sweep(tmp_path, sweep)
    out = tmp_path / "out"
    assert command.main([str(path), "--out", str(out), "--workers", "1"]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), captured.err
    for text in expected:
        assert text in lines[0]
    assert "Traceback" not in captured.err and captured.out == ""
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--workers", "0"], "--workers"),
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
        (["--executor", "ray"], "invalid choice"),
        (["--set", "samples"], "--set"),
    ],
)
def test_invalid_options_exit_2(args, expected, tmp_path, capsys):
    path = write_sweep(tmp_path, SMALL_SWEEP)
    assert command.main([str(path), "--out", str(tmp_path / "out"), *args]) == 2
    err = capsys.readouterr().err
    assert expected in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_sweep_file_that_is_not_yaml_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("grid: [unclosed\n", encoding="utf-8")
    assert command.main([str(path), "--out", str(tmp_path / "out")]) == 2
    assert "not valid YAML" in capsys.readouterr().err


# --- infeasible samples -------------------------------------------------------------------


def test_infeasible_headings_are_counted_or_prealigned(tmp_path):
    sweep = {
        "base": "base.yaml",
        "seed": 5,
        "samples": 30,
        "start": {"position": "disc", "heading": "uniform"},
    }
    plan = plan_sweep(load_sweep(write_sweep(tmp_path, sweep)))
    reasons = [r.infeasible for r in plan.runs if r.infeasible]
    assert 0 < len(reasons) < 30
    assert any("is infeasible" in m for m in reasons)

    aligned = plan_sweep(load_sweep(write_sweep(tmp_path, {**sweep, "set": {"robot.prealign": True}})))
    no_window = [m for m in reasons if m.startswith("robot.start (")]
    assert aligned.n_infeasible == len(no_window) < len(reasons)


def test_redraw_replaces_positions_without_feasible_heading(tmp_path):
    sweep = {
        "base": "base.yaml",
        "seed": 5,
        "samples": 20,
        "start": {"position": "disc", "heading": "feasible", "redraw": 50},
    }
    plan = plan_sweep(load_sweep(write_sweep(tmp_path, sweep)))
    assert plan.n_infeasible == 0
    params = [dict(r.params) for r in plan.runs]
    assert sum(p["start_redraws"] for p in params) > 0


# --- grid and statistics ------------------------------------------------------------------


def test_ranges_include_both_ends():
    assert parse_values({"from": 0.1, "to": 0.3, "step": 0.1}, "g") == [0.1, 0.2, 0.3]
    assert parse_values({"from": 0.0, "to": 1.0, "num": 5}, "g") == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert parse_values({"from": 2, "to": 2, "num": 1}, "g") == [2]
    with pytest.raises(ConfigError, match="g = "):
        parse_values({"from": 0.0, "to": 1.0, "step": 0.5, "num": 3}, "g")


WILSON_REFERENCE = [
    # Newcombe, R. G. (1998), "Two-sided confidence intervals for the single proportion:
    # comparison of seven methods", Statistics in Medicine 17, 857-872, Table II, method 3
    # (Wilson score interval without continuity correction), 95 %.
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0000, 0.1611),
    (1, 29, 0.0061, 0.1718),
    # Closed forms of Wilson (1927) with z = 1.959964: k = 0 gives [0, z^2 / (n + z^2)],
    # k = n gives [n / (n + z^2), 1], k = n / 2 is symmetric about 1/2.
    (0, 10, 0.0, 0.2775),
    (10, 10, 0.7225, 1.0),
    (5, 10, 0.2366, 0.7634),
    (95, 100, 0.8882, 0.9785),
]


@pytest.mark.parametrize(("k", "n", "low", "high"), WILSON_REFERENCE)
def test_wilson_interval_matches_published_values(k, n, low, high):
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(low, abs=5e-5) and hi == pytest.approx(high, abs=5e-5)


def test_wilson_interval_edges():
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


# --- physics ------------------------------------------------------------------------------


@pytest.mark.slow
def test_small_physics_sweep_with_two_workers(tmp_path):
    sweep = {
        "base": str(SCENARIOS / "khepera_experiment.yaml"),
        "seed": 2,
        "samples": 4,
        "set": {
            "duration": 2.0,
            "sensors.position_noise_std": 0.002,
            "sensors.heading_noise_std_deg": 0.5,
            "robot.prealign": True,
            # The margin refuses some paper-feasible positions; this test is about the executor.
            "controller.robust.sampled_margin": False,
        },
        "random": {"sensors.seed": {"integers": [0, 1000]}},
        "start": {"position": "disc", "heading": "feasible", "redraw": 20},
    }
    plan = plan_sweep(load_sweep(write_sweep(tmp_path, sweep)))
    assert plan.n_infeasible == 0
    pooled = run_sweep(plan, tmp_path / "two", LocalExecutor(2), progress=False)
    assert {r["backend"] for r in pooled.rows} == {"physics"}
    assert {r["outcome"] for r in pooled.rows} <= {"contained", "breach"}
    alone = result_columns(run_scenario(plan.runs[1].scenario, None, progress=False).summary.to_dict())
    assert untimed([{k: pooled.rows[1][k] for k in alone}]) == untimed([alone])
