"""The controller interface: each law's command, the loop on hand-made parts, one turn-rate range."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.config.loading import load_scenario, parse_scenario
from geofence_mujoco.core.baseline import BaselineLaw
from geofence_mujoco.core.wheels import WheelCommand, body_twist, saturate, turn_rate_range_radps
from geofence_mujoco.envs import GeofenceEnv
from geofence_mujoco.loop.assembly import make_controller, make_law, make_sensor, scenario_plant_facts
from geofence_mujoco.loop.closed_loop import PHASE_LAW, ClosedLoop
from geofence_mujoco.loop.controller import Command, LawController
from geofence_mujoco.loop.kinematic import UnicyclePlant, arc, carry_over_latency
from geofence_mujoco.loop.prealign import WHEEL_SHARE, turn_limit_radps
from geofence_mujoco.loop.robust import RobustLaw

POSES = [(-0.9, -0.6653, -1.05), (0.3, 0.4, 2.0), (1.1, -0.2, -2.9), (0.0, -1.02, 0.1)]
"""Measured poses (x [m], y [m], heading [rad]) the commands are compared on."""
ENCODERS = [(0.0, 0.0), (0.12, 0.2), (0.45, 0.52), (0.6, 0.3)]
"""Wheel speeds (left, right) [m/s] the encoders report before each of :data:`POSES`."""
ROBUST_KHEPERA = ("controller.kappa=0.5", "sensors.latency_steps=2", "robot.saturation=turn_priority")


def _saturated(scenario, speed, omega) -> WheelCommand:
    dims = scenario.robot.dimensions
    return saturate(
        speed, omega, dims.wheel_separation_m, dims.wheel_speed_limit_mps, scenario.robot.saturation
    )


@pytest.mark.parametrize("law_name", ["mobius", "baseline"])
def test_a_plain_law_commands_its_turn_rate_at_its_speed_saturated(law_name):
    scenario = load_scenario(
        SCENARIOS / "khepera_experiment.yaml",
        [f"controller.law={law_name}", "controller.robust.enabled=false", "robot.saturation=scale"],
    )
    law = make_law(scenario)
    controller = make_controller(scenario, law)
    assert isinstance(controller, LawController)
    reference = law if law_name == "mobius" else controller.law
    assert isinstance(reference, BaselineLaw) == (law_name == "baseline")
    for pose, encoders in zip(POSES, ENCODERS, strict=True):
        out = reference.omega(*pose)
        omega = float(out.omega_radps)
        expected = Command(_saturated(scenario, scenario.robot.speed, omega), omega, bool(out.clamped))
        assert controller.command(pose, encoders) == expected
        controller.sent(expected.wheels)
    assert controller.course_tau_slip_s is None


def _robust_reference(scenario, law, ramp_mps2, history, sent, pose, encoders):
    """The robust layer's command computed step by step: the encoders' speed, the pose carried
    along the last ``latency_steps`` sent twists and half a hold of the last one, the law at
    the encoder speed, the ramped forward speed, the saturation."""
    dt = scenario.control_period_s
    latency = scenario.sensors.latency_steps
    speed = 0.5 * (encoders[0] + encoders[1])
    x, y, h = pose
    for v, w in history[-latency:]:
        x, y, h = arc(x, y, h, v, w, dt)
    x, y, h = arc(x, y, h, *sent, 0.5 * dt)
    out = law.omega(x, y, h, speed)
    omega = float(out.omega_radps)
    forward = min(law.speed_mps, speed + ramp_mps2 * dt)
    return Command(_saturated(scenario, forward, omega), omega, bool(out.clamped))


def test_the_robust_law_predicts_over_the_latency_and_ramps_from_the_encoder_speed():
    scenario = load_scenario(
        SCENARIOS / "khepera_experiment.yaml",
        [*ROBUST_KHEPERA, "controller.robust.course_compensation=false"],
    )
    law = make_law(scenario)
    controller = make_controller(scenario, law)
    assert isinstance(controller, RobustLaw) and controller.latency_compensation and controller.speed_feedback
    ramp = controller.ramp_accel_mps2
    assert 0.0 < ramp < math.inf
    separation = scenario.robot.dimensions.wheel_separation_m
    history, sent = [], (law.speed_mps, 0.0)
    for pose, encoders in zip(POSES, ENCODERS, strict=True):
        expected = _robust_reference(scenario, law, ramp, history, sent, pose, encoders)
        command = controller.command(pose, encoders)
        assert command == expected
        held = WheelCommand(command.wheels.v_left_mps * 0.9, command.wheels.v_right_mps, False)
        controller.sent(held)
        sent = body_twist(held.v_left_mps, held.v_right_mps, separation)
        history.append(sent)
    assert controller.course_tau_slip_s is None


def test_the_robust_law_without_encoders_evaluates_the_law_at_its_speed():
    scenario = load_scenario(SCENARIOS / "khepera_experiment.yaml", ROBUST_KHEPERA)
    law = make_law(scenario)
    fresh, told = make_controller(scenario, law), make_controller(scenario, law)
    v = law.speed_mps
    assert fresh.command(POSES[1], None) == told.command(POSES[1], (v, v))
    assert fresh.command(POSES[2], None) != make_controller(scenario, law).command(POSES[2], (0.0, 0.0))
    assert fresh.course_tau_slip_s == scenario_plant_facts(scenario).slip_time_s != 0.0


class ConstantController:
    """A hand-made controller: always the same wheel command; records what it was told."""

    def __init__(self, wheels: WheelCommand, omega_radps: float) -> None:
        self._command = Command(wheels, omega_radps, False)
        self.encoders: list[tuple[float, float] | None] = []
        self.sent_commands: list[WheelCommand] = []

    def command(self, measured_pose, encoder_speeds) -> Command:
        self.encoders.append(encoder_speeds)
        return self._command

    def sent(self, wheels: WheelCommand) -> None:
        self.sent_commands.append(wheels)

    @property
    def course_tau_slip_s(self) -> float:
        return 0.0125


def test_the_closed_loop_drives_a_hand_made_controller_on_the_exact_arc():
    scenario = parse_scenario(scenario_dict(duration=0.2))
    separation = 0.1
    wheels = WheelCommand(0.1, 0.2, False)
    controller = ConstantController(wheels, 1.0)
    plant = UnicyclePlant(0.0, 0.0, 0.0, separation)
    n_steps, dt = 25, 0.01
    loop = ClosedLoop(plant, make_sensor(scenario, n_steps), controller, n_steps=n_steps, dt_s=dt)
    result = loop.run()
    assert controller.sent_commands == [wheels] * n_steps
    assert controller.encoders == [(0.0, 0.0)] + [(0.1, 0.2)] * (n_steps - 1)
    speed, omega = body_twist(0.1, 0.2, separation)
    x, y, h = arc(0.0, 0.0, 0.0, speed, omega, n_steps * dt)
    assert plant.pose() == pytest.approx((x, y, h), abs=1e-12)
    cols = result.columns
    assert len(cols["t"]) == n_steps and np.all(cols["phase"] == PHASE_LAW)
    assert np.all(cols["v_left_mps"] == 0.1) and np.all(cols["omega_cmd"] == 1.0)
    assert result.course_tau_slip_s == 0.0125 and result.prealign_time_s == 0.0


def test_the_turn_rate_range_is_what_the_wheels_realise_at_the_forward_speed():
    rng = np.random.default_rng(11)
    limit, separation = rng.uniform(0.1, 2.0, 200), rng.uniform(0.03, 0.5, 200)
    speed = limit * rng.uniform(0.0, 1.3, 200)
    ranges = turn_rate_range_radps(speed, limit, separation)
    assert np.all(ranges[speed >= limit] == 0.0) and np.all(ranges[speed < limit] > 0.0)
    for v, lim, d, w in zip(speed, limit, separation, ranges, strict=True):
        if v >= lim:
            continue
        assert not saturate(v, w * (1 - 1e-9), d, lim, "clip").saturated
        assert saturate(v, w * (1 + 1e-6), d, lim, "clip").saturated
    single = turn_rate_range_radps(0.5, 0.814, 0.1054)
    assert type(single) is float and single == ranges.dtype.type(2.0 * (0.814 - 0.5) / 0.1054)


def test_the_prealignment_limit_is_bit_identical_on_arrays_and_floats():
    rng = np.random.default_rng(12)
    limit, separation = rng.uniform(0.05, 3.0, 500), rng.uniform(0.02, 0.6, 500)
    assert np.array_equal(turn_limit_radps(limit, separation), 2.0 * WHEEL_SHARE * limit / separation)
    assert turn_limit_radps(0.814, 0.1054) == 2.0 * WHEEL_SHARE * 0.814 / 0.1054


def test_carrying_over_the_latency_composes_arcs():
    pose = (0.3, -0.2, 1.0)
    assert carry_over_latency(*pose, [], 0.01) == pose
    twice = carry_over_latency(*pose, [(0.5, 0.8), (0.5, 0.8)], 0.01)
    assert twice == pytest.approx(arc(*pose, 0.5, 0.8, 0.02), abs=1e-14)
    turned = carry_over_latency(*pose, [(0.5, 0.8), (0.4, -1.0)], 0.01)
    assert turned == arc(*arc(*pose, 0.5, 0.8, 0.01), 0.4, -1.0, 0.01)


def test_the_environment_remembers_the_commands_sent_over_the_latency():
    scenario = load_scenario(
        SCENARIOS / "gym_khepera.yaml", ["backend=kinematic", "sensors.latency_steps=2", "duration=1"]
    )
    env = GeofenceEnv(scenario)
    env.reset(seed=3)
    start = env.sent_twist
    assert env.sent_twists == (start, start)
    twists = []
    for omega in (0.5, -1.0, 2.0):
        env.step(np.array([omega], np.float32))
        twists.append(env.sent_twist)
        assert math.isclose(twists[-1][1], omega, rel_tol=1e-6)
    assert env.sent_twists == tuple(twists[-2:])
