"""Issue 17's physics and validation classes: a robot that cannot stand, divergence reports,
inputs that are not regular files, numpy numbers and section paths, one-line messages."""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.cli.app import main
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.errors import ConfigError, SimulationError
from geofence_mujoco.loop.assembly import build_loop, check_start, make_law, robust_setup
from geofence_mujoco.physics.backend import MAX_TILT_DEG, PhysicsPlant
from geofence_mujoco.runs.check_report import a_priori
from geofence_mujoco.runs.runner import make_plant, simulate

KHEPERA = SCENARIOS / "khepera_experiment.yaml"
SHORT = ["duration=0.5", "video.enabled=false"]


def _khepera(*overrides: str):
    return load_scenario(KHEPERA, [*SHORT, *overrides])


# --- row 7: a robot that cannot stand, or does not fit ---------------------------------------


@pytest.mark.parametrize(
    ("overrides", "field", "words"),
    [
        (["robot.body_radius=0.001"], "robot.body_radius", "carries the wheels"),
        (["robot.body_radius=10"], "robot.body_radius", "smaller than the fence's radius"),
        (["robot.wheel_separation=0.02", "robot.body_radius=0.03"], "robot.wheel_separation", "sideways"),
        (["robot.wheel_separation=0.023", "robot.body_radius=0.015"], "robot.body_radius", "casters"),
    ],
)
def test_robot_that_cannot_stand_or_fit_is_refused(overrides, field, words):
    with pytest.raises(ConfigError) as info:
        _khepera(*overrides)
    assert info.value.field == field
    assert words in str(info.value)


def test_smallest_accepted_body_stands():
    scenario = _khepera("robot.wheel_separation=0.03", "robot.body_radius=0.0205")
    sim = simulate(scenario)
    assert sim.summary.status == "ok"


def test_kinematic_start_may_put_the_body_across_the_fence():
    scenario = load_scenario(SCENARIOS / "paper_example1_small_root.yaml", ["duration=0.1"])
    assert scenario.robot.dimensions.body_radius_m > 0.0311


@pytest.mark.slow
def test_falling_robot_ends_the_run_with_exit_3(tmp_path, capsys):
    overrides = [
        "robot.speed=5", "robot.wheel_speed_limit=100", "physics.timestep=0.01",
        "robot.wheel_radius=0.001", "robot.mass=1000", "duration=1.5",
        "controller.robust.sampled_margin=false",  # 5 m/s on this drive leaves no sampled-data barrier
    ]  # fmt: skip
    sets = [arg for item in overrides for arg in ("--set", item)]
    code = main(["run", str(KHEPERA), *sets, "--no-video", "--no-progress", "--out", str(tmp_path / "r")])
    out, err = capsys.readouterr()
    assert code == 3
    assert "STOPPED by a simulation error" in out and "stayed inside the fence;" not in out
    last = err.splitlines()[-1]
    assert last.startswith("simulation error: ") and ("tipped over" in last or "left the floor" in last)
    assert "Traceback" not in err


def test_wheel_off_the_floor_ends_the_run_and_keeps_only_earlier_rows():
    # 50 m/s leaves no sampled-data barrier on this drive (the hold term is inf): margin off
    scenario = _khepera(
        "physics.start_at_speed=true",
        "robot.speed=50",
        "robot.wheel_speed_limit=100",
        "controller.robust.sampled_margin=false",
    )
    sim = simulate(scenario)
    assert sim.summary.status == "simulation_error"
    assert "wheel left the floor" in sim.summary.error
    assert sim.summary.min_fence_margin_m > -5.0


def test_check_warns_about_a_turn_that_tips_or_slides_the_robot():
    fast = a_priori(
        _khepera("robot.speed=5", "robot.wheel_speed_limit=100", "controller.robust.sampled_margin=false")
    )
    assert any("tips" in w for w in fast.robot_warnings)
    assert any("slide" in w for w in fast.robot_warnings)
    assert a_priori(_khepera()).robot_warnings == ()


def test_upright_runs_lean_far_less_than_the_tip_limit():
    scenario = _khepera()
    plant = make_plant(scenario)
    assert isinstance(plant, PhysicsPlant)
    law = make_law(scenario)
    loop = build_loop(scenario, plant, law=law, prealign=check_start(scenario, law))
    while not loop.done:
        loop.step()
        assert plant.tilt_deg() < MAX_TILT_DEG / 10.0


# --- row 8: divergence reports its own time, and only rows before it ---------------------


def _diverge_at(monkeypatch, step: int) -> None:
    advance = PhysicsPlant.advance
    calls = {"n": 0}

    def broken(self, duration_s):
        calls["n"] += 1
        if calls["n"] == step:
            self.data.qvel[:] = np.nan
        advance(self, duration_s)

    monkeypatch.setattr(PhysicsPlant, "advance", broken)


def test_divergence_names_the_step_it_happened_in(monkeypatch):
    _diverge_at(monkeypatch, 31)
    sim = simulate(_khepera())
    assert sim.summary.status == "simulation_error"
    assert "t = 0.310 s" in sim.summary.error
    assert "mjWARN_BADQVEL" in sim.summary.error
    assert len(sim.cols["t"]) == 31
    assert sim.summary.duration_s == pytest.approx(0.31)
    assert sim.summary.min_fence_margin_m == pytest.approx(float(np.min(sim.cols["fence_margin_m"])))
    assert math.isfinite(sim.summary.min_fence_margin_m) and sim.summary.min_fence_margin_m > 0.0


def test_divergence_error_carries_the_rows_before_it(monkeypatch):
    _diverge_at(monkeypatch, 5)
    scenario = _khepera()
    plant = make_plant(scenario)
    law = make_law(scenario)
    loop = build_loop(scenario, plant, law=law, prealign=False)
    with pytest.raises(SimulationError) as info:
        while not loop.done:
            loop.step()
    assert "t = 0.050 s" in str(info.value)
    rows = info.value.partial.columns
    assert len(rows["t"]) == 5
    assert np.all(np.abs(rows["x"]) < 2.0)


# --- row 19: inputs that are not regular files ---------------------------------------------


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_fifo_scenario_is_refused_without_blocking(tmp_path, capsys):
    fifo = tmp_path / "scenario.yaml"
    os.mkfifo(fifo)
    assert main(["check", str(fifo)]) == 2
    err = capsys.readouterr().err
    assert "not a regular file" in err and err.count("\n") == 1


def test_folder_scenario_is_refused_as_not_a_file(tmp_path):
    with pytest.raises(ConfigError, match="not a regular file"):
        load_scenario(tmp_path)


# --- row 18 (part): numpy numbers, section paths -------------------------------------------


@pytest.mark.parametrize("value", [np.float32(0.25), np.float64(0.25), np.float16(0.25)])
def test_numpy_floats_are_numbers(value):
    robot = dataclasses.replace(_khepera().robot, speed=value)
    assert robot.speed == 0.25 and type(robot.speed) is float


@pytest.mark.parametrize("value", [np.int64(7), np.int8(7), np.uint16(7)])
def test_numpy_ints_are_numbers(value):
    sensors = dataclasses.replace(_khepera().sensors, seed=value, position_noise_std=value / 1000)
    assert sensors.seed == 7 and type(sensors.seed) is int
    assert sensors.position_noise_std == pytest.approx(0.007)


@pytest.mark.parametrize("value", [np.bool_(True), True, 1j, np.complex64(1)])
def test_bools_and_complex_are_not_numbers(value):
    with pytest.raises(ConfigError, match="robot.speed"):
        dataclasses.replace(_khepera().robot, speed=value)


@pytest.mark.parametrize(
    ("section", "change", "field"),
    [
        ("robot", {"speed": -1}, "robot.speed"),
        ("robot.start", {"x": 1e9}, "robot.start.x"),
        ("controller.robust", {"max_gain": -1}, "controller.robust.max_gain"),
        ("video", {"width": 101}, "video.width"),
        ("geometry.orbit", {"direction": "up"}, "geometry.orbit.direction"),
    ],
)
def test_replace_names_the_dotted_field(section, change, field):
    node = _khepera()
    for part in section.split("."):
        node = getattr(node, part)
    with pytest.raises(ConfigError) as info:
        dataclasses.replace(node, **change)
    assert info.value.field == field


# --- frictions: messages in the user's terms -----------------------------------------------


def test_check_prints_the_comparison_that_holds(capsys):
    delta = f"{robust_setup(_khepera()).delta_robust:.6g}"
    assert main(["check", str(KHEPERA), "--set", "robot.start.heading_deg=150"]) == 1
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("|E(0)|"))
    assert f"INFEASIBLE (>= delta' = {delta})" in line
    assert main(["check", str(KHEPERA)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("|E(0)|"))
    assert f"feasible (< delta' = {delta})" in line


def test_intersecting_fence_is_told_with_centres_radii_and_gap():
    with pytest.raises(ConfigError) as info:
        _khepera("robot.start.x=0.5", "robot.start.y=0.05", "geometry.fence.radius=1.2")
    text = str(info.value)
    assert info.value.field == "geometry.fence"
    assert "lambda" not in text and "'radius': 1.2" in text and "gap" in text and "-0.3 m" in text


def test_concentric_fence_shows_the_centre_given():
    with pytest.raises(ConfigError) as info:
        _khepera(
            "geometry.orbit.center=[0.2,-0.1]", "geometry.fence.center=[0.2,-0.1]",
            "robot.start.x=0.5", "robot.start.y=0.0",
        )  # fmt: skip
    assert info.value.field == "geometry.fence.center"
    assert info.value.value == [0.2, -0.1]


def test_empty_section_means_every_default(write_scenario):
    data = scenario_dict()
    data["sensors"] = None
    data["video"] = None
    scenario = load_scenario(write_scenario(data))
    assert scenario.sensors.seed == 0 and scenario.video.width == 1280
    data["controller"] = None
    with pytest.raises(ConfigError) as info:
        load_scenario(write_scenario(data))
    assert info.value.field == "controller.kappa"


def test_check_warns_about_a_body_that_cannot_fit_between_orbit_and_fence():
    wide = a_priori(_khepera("robot.body_radius=1.5"))
    assert any("crosses the fence at the start" in w for w in wide.robot_warnings)
    assert any("does not fit in the" in w and "gap" in w for w in wide.robot_warnings)
    assert not any("body disc" in w for w in a_priori(_khepera()).robot_warnings)
