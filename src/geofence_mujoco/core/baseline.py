"""A barrier-free circular-orbit law, the comparison baseline for the Möbius controller.

Pure numpy. This is the standard Lyapunov law of the circular-motion literature the paper
builds on (Sepulchre, Paley and Leonard; Jain et al.): with s = +1 for counter-clockwise and
-1 for clockwise motion, e = (r - c_d) + i s r_d e^{i theta} is the centre of the circle the
robot is turning on, minus the orbit centre (eq. ``error``), V = |e|^2 / 2, and

    omega = s (v / r_d) (1 + k <e, e^{i theta}>),   V_dot = -v k <e, e^{i theta}>^2 <= 0.

It converges to the orbit from any pose, but nothing in it knows about the fence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geofence_mujoco.core.control import DIRECTIONS, Direction, LawOutput, direction_sign
from geofence_mujoco.core.geometry import Circle
from geofence_mujoco.errors import ModelError


@dataclass(frozen=True)
class BaselineLaw:
    """omega(r, theta) without a barrier.

    Attributes:
        orbit: desired circle.
        speed_mps: forward speed v [m/s], > 0.
        gain_per_m: k [1/m], > 0; |e| decays with time constant about 2 / (v k).
        direction: ``"ccw"`` or ``"cw"``.
    """

    orbit: Circle
    speed_mps: float
    gain_per_m: float
    direction: Direction = "ccw"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_mps) and self.speed_mps > 0.0):
            raise ModelError("must be a finite number > 0 [m/s]", quantity="speed_mps", value=self.speed_mps)
        if not (math.isfinite(self.gain_per_m) and self.gain_per_m > 0.0):
            raise ModelError(
                "must be a finite number > 0 [1/m]", quantity="gain_per_m", value=self.gain_per_m
            )
        if self.direction not in DIRECTIONS:
            raise ModelError(f"must be one of {list(DIRECTIONS)}", quantity="direction", value=self.direction)

    def omega(self, x_m, y_m, heading_rad) -> LawOutput:
        """Turn rate [rad/s]; ``error_abs`` is |e| [m] and nothing is ever clamped."""
        s = direction_sign(self.direction)
        unit = np.exp(1j * np.asarray(heading_rad))
        e = (x_m + 1j * y_m) - self.orbit.center + 1j * s * self.orbit.radius_m * unit
        along = (e.conjugate() * unit).real
        omega = s * self.speed_mps / self.orbit.radius_m * (1.0 + self.gain_per_m * along)
        if np.ndim(omega) == 0:
            return LawOutput(float(omega), float(abs(e)), False)
        return LawOutput(omega, np.abs(e), np.zeros(np.shape(omega), dtype=bool))
