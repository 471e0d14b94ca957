"""The ideal unicycle of eq. ``dyn`` (r_dot = v e^{i theta}, theta_dot = omega) as a plant.

Pure numpy. Under the zero-order hold, v and omega are constant over a control period, so
the unicycle moves on a circular arc that is integrated in closed form: exact, which is
better than any fixed-step Runge-Kutta scheme. (v, omega) come from the saturated wheel
speeds, so this backend shares the wheel mapping and saturation with the physics one.
"""

from __future__ import annotations

import math

from geofence_mujoco.wheels import WheelCommand, body_twist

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
        turn = omega * duration_s
        h0 = self._heading
        if abs(turn) > SMALL_TURN_RAD:
            radius = speed / omega
            self._x += radius * (math.sin(h0 + turn) - math.sin(h0))
            self._y -= radius * (math.cos(h0 + turn) - math.cos(h0))
        else:
            mid = h0 + 0.5 * turn
            self._x += speed * duration_s * math.cos(mid)
            self._y += speed * duration_s * math.sin(mid)
        self._heading = h0 + turn
