"""The public Python API, the typed results and the self-validating scenario."""

from __future__ import annotations

import dataclasses
import json
import runpy
import subprocess
import sys

import numpy as np
import pytest

import geofence_mujoco as gm
from conftest import REPO, scenario_dict
from geofence_mujoco.config.loading import parse_scenario
from geofence_mujoco.robots.presets import PRESETS
from geofence_mujoco.runs.runlog import CSV_COLUMNS

EXPERIMENT = REPO / "scenarios" / "khepera_experiment.yaml"


def test_the_readme_example_runs(capsys, monkeypatch):
    monkeypatch.chdir(REPO)
    runpy.run_path(str(REPO / "examples" / "api_example.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "contained True" in out and "1000 control steps" in out


@pytest.mark.slow
def test_run_returns_a_typed_summary_and_the_log_columns(tmp_path):
    scenario = gm.load_scenario(EXPERIMENT, ["duration=2", "video.enabled=false"])
    result = gm.run(scenario, out=tmp_path / "run")
    assert isinstance(result.summary, gm.RunSummary)
    assert list(result.log) == list(CSV_COLUMNS)
    assert all(len(v) == scenario.n_control_steps for v in result.log.values())
    written = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert written == json.loads(json.dumps(result.summary.to_dict()))
    assert gm.RunSummary.from_dict(written).min_fence_margin_m == result.summary.min_fence_margin_m
    csv = np.genfromtxt(tmp_path / "run" / "log.csv", delimiter=",", names=True)
    np.testing.assert_allclose(csv["fence_margin_m"], result.log["fence_margin_m"], rtol=1e-9)
    assert result.exit_code == 0 and result.out_dir == tmp_path / "run"


def test_to_pandas_gives_the_log():
    pd = pytest.importorskip("pandas")
    result = gm.run(gm.load_scenario(EXPERIMENT, ["duration=1", "backend=kinematic"]))
    frame = result.to_pandas()
    assert isinstance(frame, pd.DataFrame) and list(frame.columns) == list(CSV_COLUMNS)
    assert frame["x"].to_numpy().tolist() == result.log["x"].tolist()


def test_check_matches_check_json(capsys):
    from geofence_mujoco.cli.app import main

    result = gm.check(gm.load_scenario(EXPERIMENT))
    assert main(["check", str(EXPERIMENT), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(json.dumps(result.to_dict(), allow_nan=False))
    assert printed["lambda"] == pytest.approx(0.5) and result.runnable


def test_version_flag_prints_the_package_version():
    out = subprocess.run(
        [sys.executable, "-m", "geofence_mujoco", "--version"], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0 and out.stdout.strip() == f"geofence-mujoco {gm.__version__}"


def test_video_without_out_is_refused():
    with pytest.raises(gm.ConfigError, match="video"):
        gm.run(gm.load_scenario(EXPERIMENT), video=True)


@pytest.mark.parametrize(
    ("section", "change", "field"),
    [
        ("robot", {"speed": -1.0}, "speed"),
        ("robot", {"wheel_radius": -5.0}, "wheel_radius"),
        ("robot", {"preset": "roomba"}, "preset"),
        ("controller", {"root": "medium"}, "root"),
        ("video", {"width": 641}, "width"),
        ("sensors", {"latency_steps": 1.5}, "latency_steps"),
    ],
)
def test_replace_cannot_build_an_invalid_section(section, change, field):
    scenario = gm.load_scenario(EXPERIMENT)
    with pytest.raises(gm.ConfigError, match=field):
        dataclasses.replace(getattr(scenario, section), **change)


def test_replace_cannot_build_an_invalid_scenario():
    scenario = gm.load_scenario(EXPERIMENT)
    with pytest.raises(gm.ConfigError, match="robot.start"):
        dataclasses.replace(
            scenario,
            robot=dataclasses.replace(scenario.robot, start=dataclasses.replace(scenario.robot.start, x=9)),
        )
    fence = dataclasses.replace(scenario.geometry.fence, radius=1.45)  # cuts the orbit
    with pytest.raises(gm.ConfigError, match="geometry.fence"):
        dataclasses.replace(scenario, geometry=dataclasses.replace(scenario.geometry, fence=fence))
    with pytest.raises(gm.ConfigError, match="robot"):
        dataclasses.replace(scenario, robot={"speed": 0.5})


def test_a_preset_sets_the_dimensions_and_explicit_keys_override_it():
    robot = {"speed": 0.1, "wheel_speed_limit": None}
    robot = parse_scenario(scenario_dict(robot={**robot, "preset": "turtlebot3_burger"})).robot
    assert robot.dimensions == PRESETS["turtlebot3_burger"]
    robot = parse_scenario(scenario_dict(robot={"preset": "epuck", "speed": 0.1, "wheel_radius": 0.03})).robot
    assert robot.dimensions.wheel_radius_m == 0.03
    assert robot.dimensions.wheel_separation_m == PRESETS["epuck"].wheel_separation_m
    with pytest.raises(gm.ConfigError, match="robot.speed.*0.1288"):
        parse_scenario(scenario_dict(robot={"preset": "epuck", "speed": 0.5, "wheel_speed_limit": None}))


def test_maths_errors_name_their_quantity_and_the_scenario_layer_names_the_field():
    from geofence_mujoco.core.control import MobiusLaw

    scenario = gm.load_scenario(EXPERIMENT)
    with pytest.raises(gm.ModelError) as caught:
        MobiusLaw(scenario.law_geometry, 0.5, -1.0)
    assert not isinstance(caught.value, gm.ConfigError) and "controller" not in str(caught.value)
    with pytest.raises(gm.ConfigError, match=r"^geometry\.fence"):
        parse_scenario(
            scenario_dict(
                geometry={"fence": {"center": [0.4, 0.0], "radius": 0.4}},
                robot={"start": {"x": 0.4, "y": 0.0, "heading_deg": 0.0}},
            )
        )


def test_a_dimension_the_preset_cannot_take_names_its_key():
    with pytest.raises(gm.ConfigError, match=r"^robot\.wheel_radius = 0\.06: must be below the body height"):
        gm.load_scenario(EXPERIMENT, ["robot.wheel_radius=0.06"])


def test_the_summary_and_the_check_name_the_robot_in_force():
    scenario = gm.load_scenario(
        EXPERIMENT, ["robot.preset=epuck", "robot.wheel_speed_limit=null", "robot.speed=0.1"]
    )
    assert gm.check(scenario).robot == {"preset": "epuck", **dataclasses.asdict(PRESETS["epuck"])}
    kinematic = dataclasses.replace(scenario, backend="kinematic", duration=1.0)
    assert gm.run(kinematic).summary.robot["wheel_speed_limit_mps"] == PRESETS["epuck"].wheel_speed_limit_mps
