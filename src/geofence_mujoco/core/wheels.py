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
from dataclasses import dataclass
from typing import Literal, NamedTuple, get_args

import numpy as np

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


def turn_rate_range_radps(speed_mps, wheel_speed_limit_mps, separation_m):
    """Largest |omega| both wheels realise while the robot keeps forward speed v [rad/s].

    From eq. ``khepera``, v + (d_w / 2) |omega| <= limit, so |omega| <= 2 (limit - v) / d_w;
    0 where v >= limit. Takes floats (returns a float) or numpy arrays (broadcast).
    """
    headroom = np.maximum(np.subtract(wheel_speed_limit_mps, speed_mps), 0.0)
    rate = 2.0 * headroom / separation_m
    return float(rate) if np.ndim(rate) == 0 else rate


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


@dataclass(frozen=True)
class Drive:
    """A differential drive as the controller sees it: wheel separation, per-wheel limit and
    the saturation strategy that brings an out-of-range command inside the limit."""

    separation_m: float
    wheel_speed_limit_mps: float
    saturation: Saturation

    def command(self, speed_mps: float, omega_radps: float) -> WheelCommand:
        """The saturated wheel command of (v, omega) (:func:`saturate`)."""
        return saturate(
            speed_mps, omega_radps, self.separation_m, self.wheel_speed_limit_mps, self.saturation
        )

    def twist(self, command: WheelCommand) -> tuple[float, float]:
        """(v [m/s], omega [rad/s]) that ``command`` realises (:func:`body_twist`)."""
        return body_twist(command.v_left_mps, command.v_right_mps, self.separation_m)


def _clip(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))
