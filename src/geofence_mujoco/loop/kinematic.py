"""The ideal unicycle of eq. ``dyn`` (r_dot = v e^{i theta}, theta_dot = omega) as a plant.

Pure numpy. Under the zero-order hold, v and omega are constant over a control period, so
the unicycle moves on a circular arc that is integrated in closed form: exact, which is
better than any fixed-step Runge-Kutta scheme. (v, omega) come from the saturated wheel
speeds, so this backend shares the wheel mapping and saturation with the physics one.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from geofence_mujoco.core.wheels import WheelCommand, body_twist

SMALL_TURN_RAD = 1e-9
"""Below this heading change per step the arc is replaced by its Taylor series [rad]."""


class UnicyclePlant:
    """Ideal unicycle driven through the differential-drive mapping."""

    def __init__(self, x_m: float, y_m: float, heading_rad: float, separation_m: float) -> None:
        self._x, self._y, self._heading = x_m, y_m, heading_rad
        self._separation_m = separation_m
        self._command = WheelCommand(0.0, 0.0, False)

    def pose(self) -> tuple[float, float, float]:
        """True pose (x [m], y [m], heading [rad])."""
        return self._x, self._y, self._heading

    def wheel_speeds(self) -> tuple[float, float]:
        """The held wheel speeds: an ideal drive realises them exactly [m/s]."""
        return self._command.v_left_mps, self._command.v_right_mps

    def apply(self, command: WheelCommand) -> None:
        """Hold ``command`` until the next call."""
        self._command = command

    def advance(self, duration_s: float) -> None:
        """Move along the exact arc of constant (v, omega) for ``duration_s``."""
        speed, omega = body_twist(self._command.v_left_mps, self._command.v_right_mps, self._separation_m)
        self._x, self._y, self._heading = arc(self._x, self._y, self._heading, speed, omega, duration_s)


def arc(
    x_m: float, y_m: float, heading_rad: float, speed_mps: float, omega_radps: float, duration_s: float
) -> tuple[float, float, float]:
    """The pose after ``duration_s`` of constant (v, omega): the exact arc of eq. ``dyn``."""
    turn = omega_radps * duration_s
    if abs(turn) > SMALL_TURN_RAD:
        radius = speed_mps / omega_radps
        return (
            x_m + radius * (math.sin(heading_rad + turn) - math.sin(heading_rad)),
            y_m - radius * (math.cos(heading_rad + turn) - math.cos(heading_rad)),
            heading_rad + turn,
        )
    mid = heading_rad + 0.5 * turn
    return (
        x_m + speed_mps * duration_s * math.cos(mid),
        y_m + speed_mps * duration_s * math.sin(mid),
        heading_rad + turn,
    )


def carry_over_latency(
    x_m: float, y_m: float, heading_rad: float, sent_twists: Iterable[tuple[float, float]], period_s: float
) -> tuple[float, float, float]:
    """Where a pose measured ``len(sent_twists)`` control periods ago has moved since.

    The pose is carried along the arc (:func:`arc`) of each (v [m/s], omega [rad/s]) sent since
    the measurement, oldest first, each held for ``period_s``: the latency prediction of the
    robust layer and of the shield.
    """
    for speed_mps, omega_radps in sent_twists:
        x_m, y_m, heading_rad = arc(x_m, y_m, heading_rad, speed_mps, omega_radps, period_s)
    return x_m, y_m, heading_rad
