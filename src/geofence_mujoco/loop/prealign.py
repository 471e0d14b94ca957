"""Pre-alignment: turn in place to the feasible heading that minimises |E| (pure numpy).

The Möbius law needs |E(0)| < delta (Remark "Feasible initial conditions"). From a start
whose heading is infeasible, ``robot.prealign: true`` first turns the robot in place, at
zero forward speed, towards the heading with the smallest |E| at the measured position
(:func:`geofence_mujoco.core.feasibility.heading_window`), and hands over to the law once the
measured heading is within :data:`TOLERANCE_RAD` of it.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field

from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.core.feasibility import heading_window, wrap_angle
from geofence_mujoco.core.wheels import saturate, turn_rate_range_radps
from geofence_mujoco.errors import InfeasibleStartError, ModelError
from geofence_mujoco.loop.controller import Command

TOLERANCE_RAD = math.radians(1.0)
"""Pre-alignment ends when the measured heading is this close to the target [rad]."""
GAIN_PER_S = 8.0
"""Proportional gain of the in-place turn: omega = gain * heading error [1/s]."""
WHEEL_SHARE = 0.5
"""Share of the wheel-speed limit used while turning in place [-]."""
TIMEOUT_S = 10.0
"""Longest allowed pre-alignment [s]."""


def turn_limit_radps(wheel_speed_limit_mps, separation_m):
    """The in-place turn's largest |omega| [rad/s]: the wheels' turn-rate range at v = 0 with
    :data:`WHEEL_SHARE` of the wheel-speed limit. Floats or numpy arrays (broadcast)."""
    return turn_rate_range_radps(0.0, WHEEL_SHARE * wheel_speed_limit_mps, separation_m)


class PrealignTimeoutError(ModelError):
    """The in-place turn did not reach the feasible heading within :data:`TIMEOUT_S`."""


@dataclass
class PrealignLaw:
    """The in-place turn, one control step at a time.

    Args:
        law: the Möbius law whose feasible set the turn aims into.
        separation_m: wheel separation d_w [m].
        wheel_speed_limit_mps: per-wheel limit [m/s].
        period_s: control period [s].
        target_rad: the heading to aim at until a measurement gives one (the start's best).
    """

    law: MobiusLaw
    separation_m: float
    wheel_speed_limit_mps: float
    period_s: float
    target_rad: float
    steps: int = field(default=0, init=False)
    """Control steps spent turning so far."""

    @property
    def time_s(self) -> float:
        """Time spent turning [s]."""
        return self.steps * self.period_s

    def command(self, x_m: float, y_m: float, heading_rad: float) -> Command | None:
        """The in-place turn's command for a measured pose (never clamped), or None once aligned.

        Raises:
            PrealignTimeoutError: still not aligned after :data:`TIMEOUT_S`.
        """
        with contextlib.suppress(InfeasibleStartError):  # a noisy measurement at the map's pole
            self.target_rad = heading_window(self.law, x_m, y_m).best_heading_rad
        err = wrap_angle(self.target_rad - heading_rad)
        if abs(err) < TOLERANCE_RAD:
            return None
        self.steps += 1
        if self.time_s > TIMEOUT_S:
            raise PrealignTimeoutError(f"pre-alignment did not reach the feasible heading in {TIMEOUT_S:g} s")
        turn_max = turn_limit_radps(self.wheel_speed_limit_mps, self.separation_m)
        omega = max(-turn_max, min(turn_max, GAIN_PER_S * err))
        return Command(
            saturate(0.0, omega, self.separation_m, self.wheel_speed_limit_mps, "clip"), omega, False
        )
