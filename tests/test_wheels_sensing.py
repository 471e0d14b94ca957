"""Wheel mapping (eq. khepera), the three saturation strategies, and the pose sensor."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from geofence_mujoco.core.wheels import SATURATIONS, body_twist, saturate, wheel_speeds
from geofence_mujoco.loop.sensing import PoseSensor, SensorModel

D = 0.1054
LIMIT = 0.814


def test_khepera_mapping_and_inverse():
    vl, vr = wheel_speeds(0.5, 2.0, D)
    assert (vl, vr) == pytest.approx((0.5 - 0.1054, 0.5 + 0.1054))
    assert body_twist(vl, vr, D) == pytest.approx((0.5, 2.0))


def test_inside_the_limit_nothing_changes():
    for strategy in SATURATIONS:
        cmd = saturate(0.5, 1.0, D, LIMIT, strategy)
        assert not cmd.saturated
        assert (cmd.v_left_mps, cmd.v_right_mps) == pytest.approx(wheel_speeds(0.5, 1.0, D))


@settings(max_examples=200, deadline=None)
@given(st.floats(0.01, 0.8), st.floats(-60, 60), st.sampled_from(SATURATIONS))
def test_saturated_wheels_never_exceed_the_limit(speed, omega, strategy):
    cmd = saturate(speed, omega, D, LIMIT, strategy)
    assert abs(cmd.v_left_mps) <= LIMIT + 1e-12
    assert abs(cmd.v_right_mps) <= LIMIT + 1e-12
    vl, vr = wheel_speeds(speed, omega, D)
    assert cmd.saturated == (max(abs(vl), abs(vr)) > LIMIT)


def test_strategies_keep_what_they_promise():
    speed, omega = 0.5, 10.0  # right wheel would need 1.027 m/s
    clip = saturate(speed, omega, D, LIMIT, "clip")
    assert (clip.v_left_mps, clip.v_right_mps) == pytest.approx((0.5 - 0.527, LIMIT))
    scale = saturate(speed, omega, D, LIMIT, "scale")
    v, w = body_twist(scale.v_left_mps, scale.v_right_mps, D)
    assert w / v == pytest.approx(omega / speed)
    assert max(abs(scale.v_left_mps), abs(scale.v_right_mps)) == pytest.approx(LIMIT)
    turn = saturate(speed, omega, D, LIMIT, "turn_priority")
    v, w = body_twist(turn.v_left_mps, turn.v_right_mps, D)
    assert w == pytest.approx(omega)
    assert v == pytest.approx(LIMIT - 0.5 * D * omega)
    spin = saturate(speed, 100.0, D, LIMIT, "turn_priority")
    assert body_twist(spin.v_left_mps, spin.v_right_mps, D) == pytest.approx((0.0, 2 * LIMIT / D))


def test_unknown_strategy_names_the_field():
    with pytest.raises(ValueError, match="strategy"):
        saturate(0.5, 100.0, D, LIMIT, "squash")


def test_noise_has_the_configured_standard_deviation_and_is_seeded():
    model = SensorModel(position_noise_std_m=0.002, heading_noise_std_rad=math.radians(0.5), seed=7)
    n = 20000
    sensor = PoseSensor(model, n)
    measured = np.array([sensor.measure(k, 1.0, 2.0, 0.3) for k in range(n)])
    err = measured - np.array([1.0, 2.0, 0.3])
    assert err[:, 0].std() == pytest.approx(0.002, rel=0.03)
    assert err[:, 1].std() == pytest.approx(0.002, rel=0.03)
    assert err[:, 2].std() == pytest.approx(math.radians(0.5), rel=0.03)
    assert abs(err.mean(axis=0)).max() < 1e-4
    again = PoseSensor(model, n)
    assert [again.measure(k, 1.0, 2.0, 0.3) for k in range(5)] == [tuple(m) for m in measured[:5]]
    other = PoseSensor(SensorModel(0.002, math.radians(0.5), seed=8), n)
    assert other.measure(0, 1.0, 2.0, 0.3) != tuple(measured[0])


def test_latency_delays_the_pose_by_whole_steps():
    sensor = PoseSensor(SensorModel(latency_steps=2), 10)
    seen = [sensor.measure(k, float(k), 0.0, 0.0)[0] for k in range(6)]
    assert seen == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]


@pytest.mark.parametrize("kwargs", [{"position_noise_std_m": -1.0}, {"latency_steps": -1}])
def test_bad_sensor_models_are_rejected(kwargs):
    with pytest.raises(ValueError):
        SensorModel(**kwargs)
