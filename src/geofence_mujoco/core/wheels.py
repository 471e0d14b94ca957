"""Unicycle <-> differential-drive mapping and wheel-speed saturation.

Pure numpy. The mapping is eq. ``khepera`` of the paper: v_r = v + (d_w / 2) omega,
v_l = v - (d_w / 2) omega. Per-wheel limits change what the robot really does; three ways
of bringing an out-of-range command inside the limit are offered because which one keeps
the fence best is an empirical question:

* ``clip``: each wheel clipped on its own (changes both v and omega, and the curvature);
* ``scale``: both wheels divided by one factor (keeps the curvature omega / v);
* ``turn_priority``: omega kept, forward speed lowered (omega only cut when even v = 0
  cannot realise it).
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple, get_args

from geofence_mujoco.errors import ModelError

Saturation = Literal["clip", "scale", "turn_priority"]
SATURATIONS: tuple[Saturation, ...] = get_args(Saturation)


class WheelCommand(NamedTuple):
    """Wheel surface speeds sent to the robot."""

    v_left_mps: float
    v_right_mps: float
    saturated: bool
    """True if the requested command exceeded the limit and was modified."""


def wheel_speeds(speed_mps: float, omega_radps: float, separation_m: float) -> tuple[float, float]:
    """(v_left, v_right) of a unicycle command (eq. ``khepera``) [m/s]."""
    half = 0.5 * separation_m * omega_radps
    return speed_mps - half, speed_mps + half


def body_twist(v_left_mps: float, v_right_mps: float, separation_m: float) -> tuple[float, float]:
    """(v, omega) realised by two wheel speeds: the inverse of :func:`wheel_speeds`."""
    return 0.5 * (v_left_mps + v_right_mps), (v_right_mps - v_left_mps) / separation_m


def saturate(
    speed_mps: float,
    omega_radps: float,
    separation_m: float,
    limit_mps: float,
    strategy: Saturation,
) -> WheelCommand:
    """Map (v, omega) to wheel speeds whose magnitudes do not exceed ``limit_mps``."""
    v_left, v_right = wheel_speeds(speed_mps, omega_radps, separation_m)
    if abs(v_left) <= limit_mps and abs(v_right) <= limit_mps:
        return WheelCommand(v_left, v_right, False)
    if strategy == "clip":
        return WheelCommand(_clip(v_left, limit_mps), _clip(v_right, limit_mps), True)
    if strategy == "scale":
        factor = limit_mps / max(abs(v_left), abs(v_right))
        return WheelCommand(v_left * factor, v_right * factor, True)
    if strategy == "turn_priority":
        half = _clip(0.5 * separation_m * omega_radps, limit_mps)
        speed = math.copysign(min(abs(speed_mps), limit_mps - abs(half)), speed_mps)
        return WheelCommand(speed - half, speed + half, True)
    raise ModelError(f"must be one of {list(SATURATIONS)}", quantity="strategy", value=strategy)


def _clip(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))
