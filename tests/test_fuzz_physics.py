"""Issue 17's physics and validation classes: a robot that cannot stand, divergence reports,
inputs that are not regular files, numpy numbers and section paths, one-line messages."""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.cli import main
from geofence_mujoco.errors import ConfigError, SimulationError
from geofence_mujoco.physics.backend import MAX_TILT_DEG, PhysicsPlant
from geofence_mujoco.report import a_priori
from geofence_mujoco.runner import make_plant, simulate
from geofence_mujoco.scenario import load_scenario
from geofence_mujoco.simulation import ClosedLoop, check_start, make_law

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
        (["robot.start.x=-1.05", "robot.start.y=0.0"], "robot.start", "body disc"),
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
def test_tip_over_ends_the_run_with_exit_3(tmp_path, capsys):
    overrides = [
        "robot.speed=5", "robot.wheel_speed_limit=100", "physics.timestep=0.01",
        "robot.wheel_radius=0.001", "robot.mass=1000", "duration=1.5",
    ]  # fmt: skip
    sets = [arg for item in overrides for arg in ("--set", item)]
    code = main(["run", str(KHEPERA), *sets, "--no-video", "--no-progress", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 3
    assert "tipped over" in err.splitlines()[-1]
    assert "Traceback" not in err


def test_wheel_off_the_floor_ends_the_run_and_keeps_only_earlier_rows():
    scenario = _khepera("physics.start_at_speed=true", "robot.speed=50", "robot.wheel_speed_limit=100")
    sim = simulate(scenario)
    assert sim.summary.status == "simulation_error"
    assert "wheel left the floor" in sim.summary.error
    assert sim.summary.min_fence_margin_m > -5.0


def test_check_warns_about_a_turn_that_tips_or_slides_the_robot():
    fast = a_priori(_khepera("robot.speed=5", "robot.wheel_speed_limit=100"))
    assert any("tips" in w for w in fast.robot_warnings)
    assert any("slide" in w for w in fast.robot_warnings)
    assert a_priori(_khepera()).robot_warnings == ()


def test_upright_runs_lean_far_less_than_the_tip_limit():
    scenario = _khepera()
    plant = make_plant(scenario)
    assert isinstance(plant, PhysicsPlant)
    law = make_law(scenario)
    loop = ClosedLoop(scenario, law, plant, prealign=check_start(scenario, law))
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
    loop = ClosedLoop(scenario, law, plant, prealign=False)
    with pytest.raises(SimulationError) as info:
        while not loop.done:
            loop.step()
    assert "t = 0.050 s" in str(info.value)
    rows = info.value.partial.columns
    assert len(rows["t"]) == 5
    assert np.all(np.abs(rows["x"]) < 2.0)
