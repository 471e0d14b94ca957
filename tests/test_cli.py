"""The command line: every validation path, exit codes, products, determinism, atomicity."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.cli.app import main
from geofence_mujoco.runs.runlog import CSV_COLUMNS

CHECK_KEYS = {
    "alpha_s", "alpha_l", "alpha", "root", "delta_T", "E0", "feasible", "heading_window_deg",
    "omega_bound", "omega_bound_fits_wheels",
}  # fmt: skip
SUMMARY_KEYS = {
    "scenario", "backend", "seed", "duration_s", "root", "alpha", "delta_T", "E0", "contained",
    "body_contained", "min_fence_margin_m", "min_body_margin_m", "final_orbit_error_m",
    "max_E_over_delta_T", "saturated_fraction", "max_wheel_speed_mps", "wall_time_s",
    "realtime_factor",
}  # fmt: skip


def run_cli(args, capsys):
    code = main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


INVALID = [
    ({"robot": {"speed": -1.0}}, "robot.speed"),
    ({"robot": {"speed": "fast"}}, "robot.speed"),
    ({"robot": {"speed": 0.9, "wheel_speed_limit": 0.814}}, "robot.speed"),
    ({"robot": {"saturation": "squash"}}, "robot.saturation"),
    ({"robot": {"start": {"x": 3.0, "y": 0.0, "heading_deg": 0.0}}}, "robot.start"),
    ({"robot": {"start": {"x": 0.0, "y": 0.0, "heading_deg": 720.0}}}, "robot.start.heading_deg"),
    ({"robot": {"prealign": "yes"}}, "robot.prealign"),
    ({"robot": {"wheel_speed_limit": float("-inf")}}, "robot.wheel_speed_limit"),
    ({"geometry": {"orbit": {"radius": 0.0}}}, "geometry.orbit.radius"),
    ({"geometry": {"orbit": {"direction": "left"}}}, "geometry.orbit.direction"),
    ({"geometry": {"orbit": {"center": [0.0]}}}, "geometry.orbit.center"),
    ({"geometry": {"fence": {"center": [0.0, 0.0]}}}, "concentric"),
    (
        {"geometry": {"fence": {"radius": 1.2}}, "robot": {"start": {"x": 0.0, "y": 0.0}}},
        "intersects",
    ),
    ({"geometry": {"fence": {"radius": 1.2}}}, "robot.start"),
    (
        {
            "geometry": {"fence": {"center": [0.4, 0.0], "radius": 0.4}},
            "robot": {"start": {"x": 0.4, "y": 0.0}},
        },
        "inside the orbit",
    ),
    ({"controller": {"kappa": 0.0}}, "controller.kappa"),
    ({"controller": {"root": "medium"}}, "controller.root"),
    ({"controller": {"rate_hz": -5}}, "controller.rate_hz"),
    ({"controller": {"fence_margin": 0.1, "law": "pid"}}, "controller.law"),
    ({"controller": {"fence_margin": 0.5}}, "controller.fence_margin"),
    ({"controller": {"fence_margin": 5.0}}, "controller.fence_margin"),
    (
        {
            "backend": "physics",
            "robot": {"speed": 0.5, "wheel_speed_limit": 0.814},
            "controller": {"rate_hz": 300},
        },
        "controller.rate_hz",
    ),
    ({"backend": "physics"}, "robot.wheel_speed_limit"),
    ({"backend": "gazebo"}, "backend"),
    ({"duration": 0}, "duration"),
    ({"version": 2}, "version"),
    ({"name": "has space"}, "name"),
    ({"sensors": {"seed": -1}}, "sensors.seed"),
    ({"sensors": {"position_noise_std": -0.1}}, "sensors.position_noise_std"),
    ({"video": {"width": 641}}, "video.width"),
    ({"video": {"fps": 0}}, "video.fps"),
    ({"video": {"camera": "side"}}, "video.camera"),
    ({"video": {"layout": "grid"}}, "video.layout"),
    ({"physics": {"timestep": 0.0}}, "physics.timestep"),
    ({"robto": {}}, "did you mean 'robot'"),
    ({"robot": {"sped": 1.0}}, "did you mean 'speed'"),
]


@pytest.mark.parametrize(("update", "needle"), INVALID, ids=[n for _, n in INVALID])
@pytest.mark.parametrize("command", ["check", "run"])
def test_invalid_scenarios_exit_2_with_one_line_and_write_nothing(
    update, needle, command, write_scenario, tmp_path, capsys
):
    path = write_scenario(scenario_dict(**update))
    out = tmp_path / "out"
    args = [command, path] + (["--out", out, "--no-video"] if command == "run" else [])
    code, _, stderr = run_cli(args, capsys)
    assert code == 2
    assert needle in stderr
    assert len(stderr.strip().splitlines()) == 1
    assert "Traceback" not in stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [path]


def test_missing_required_fields(write_scenario, capsys):
    data = scenario_dict()
    del data["controller"]["kappa"]
    code, _, err = run_cli(["check", write_scenario(data)], capsys)
    assert code == 2 and "controller.kappa" in err and "required" in err
    data = scenario_dict()
    del data["geometry"]
    code, _, err = run_cli(["check", write_scenario(data)], capsys)
    assert code == 2 and "geometry" in err


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("robot: [1, 2\n", "not valid YAML"),
        ("- 1\n- 2\n", "mapping"),
        ("a: !!python/object:os.system x\n", "YAML"),
    ],
)
def test_bad_files(text, needle, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    code, _, err = run_cli(["check", path], capsys)
    assert code == 2 and needle in err
    code, _, err = run_cli(["check", tmp_path / "missing.yaml"], capsys)
    assert code == 2 and "file not found" in err


def test_set_overrides_and_their_errors(write_scenario, capsys):
    path = write_scenario(scenario_dict())
    code, out, _ = run_cli(["check", path, "--json", "--set", "controller.root=large"], capsys)
    assert code == 0 and json.loads(out)["alpha"] == pytest.approx(2.0)
    code, _, err = run_cli(["check", path, "--set", "controller.rooot=large"], capsys)
    assert code == 2 and "did you mean 'root'" in err
    code, _, err = run_cli(["check", path, "--set", "noequals"], capsys)
    assert code == 2 and "--set" in err
    code, _, err = run_cli(["check", path, "--set", "robot.speed.x=1"], capsys)
    assert code == 2 and "robot.speed" in err


def test_check_json_reports_the_paper_figures(capsys):
    code, out, _ = run_cli(["check", SCENARIOS / "paper_example1_small_root.yaml", "--json"], capsys)
    report = json.loads(out)
    assert code == 0
    assert set(report) >= CHECK_KEYS
    assert report["alpha_s"] == pytest.approx(0.5) and report["alpha_l"] == pytest.approx(2.0)
    assert report["delta_T"] == pytest.approx(0.1325, abs=5e-5)
    assert report["E0"] == pytest.approx(0.106, abs=5e-4)
    assert report["feasible"] is True
    ((lo, hi),) = report["heading_window_deg"]
    assert lo < -60 < hi and hi - lo == pytest.approx(17.16, abs=0.01)


def test_infeasible_start_exits_1_and_names_the_window(write_scenario, tmp_path, capsys):
    path = write_scenario(scenario_dict(robot={"start": {"heading_deg": -30.0}}))
    code, out, _ = run_cli(["check", path, "--json"], capsys)
    assert code == 1 and json.loads(out)["feasible"] is False and json.loads(out)["omega_bound"] is None
    code, _, err = run_cli(["run", path, "--out", tmp_path / "o", "--no-video"], capsys)
    assert code == 1
    assert "-70.76" in err and "-53.60" in err and "robot.prealign" in err
    assert not (tmp_path / "o").exists()


def test_run_writes_summary_log_and_plots(write_scenario, tmp_path, capsys):
    path = write_scenario(scenario_dict(duration=5.0))
    out = tmp_path / "run"
    code, stdout, _ = run_cli(["run", path, "--out", out, "--no-video"], capsys)
    assert code == 0 and "stayed inside" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) >= SUMMARY_KEYS
    header = (out / "log.csv").read_text().splitlines()
    assert header[0].split(",") == list(CSV_COLUMNS)
    assert len(header) == 1 + 5 * 500
    for name in ("trajectory.png", "transformed.png", "errors.png", "commands.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.slow
def test_same_seed_same_log_and_other_seed_other_log(write_scenario, tmp_path, capsys):
    path = write_scenario(
        scenario_dict(duration=3.0, sensors={"position_noise_std": 0.002, "heading_noise_std_deg": 0.5})
    )
    logs = []
    for i, seed in enumerate((1, 1, 2)):
        out = tmp_path / f"r{i}"
        assert (
            run_cli(["run", path, "--out", out, "--no-video", "--set", f"sensors.seed={seed}"], capsys)[0]
            == 0
        )
        logs.append((out / "log.csv").read_bytes())
    assert logs[0] == logs[1]
    assert logs[0] != logs[2]


@pytest.mark.slow
def test_failed_run_keeps_the_previous_folder(write_scenario, tmp_path, capsys, monkeypatch):
    path = write_scenario(scenario_dict(duration=1.0))
    out = tmp_path / "run"
    assert run_cli(["run", path, "--out", out, "--no-video"], capsys)[0] == 0
    before = (out / "summary.json").read_bytes()

    def broken(*_args, **_kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr("geofence_mujoco.runs.runner.plot_run", broken)
    code, _, err = run_cli(["run", path, "--out", out, "--no-video", "--set", "duration=2.0"], capsys)
    assert code == 3 and "unexpected RuntimeError: disk full" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert (out / "summary.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "scenario.yaml"]


@pytest.mark.slow
def test_breach_exits_1(write_scenario, tmp_path, capsys):
    """A 1 s measurement latency (500 steps at 500 Hz) defeats the barrier: exit code 1."""
    data = scenario_dict(duration=10.0, sensors={"latency_steps": 500})
    code, stdout, _ = run_cli(["run", write_scenario(data), "--out", tmp_path / "o", "--no-video"], capsys)
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["contained"] is False and summary["min_fence_margin_m"] < 0
    assert code == 1 and "LEFT THE FENCE" in stdout


def test_console_script_and_module_entry_point(tmp_path):
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "geofence_mujoco",
            "check",
            str(SCENARIOS / "paper_example1_small_root.yaml"),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert "alpha_s = 0.5" in result.stdout
    assert math.isclose(float(result.stdout.split("delta_T")[1].split()[0]), 0.132456, rel_tol=1e-5)
