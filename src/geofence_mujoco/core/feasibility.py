"""Feasible initial conditions: |E(0)| < delta_T (Remark "Feasible initial conditions").

Pure numpy. At a fixed position r, e^{i gamma} = sgn(Delta) (1 + alpha r*) / (1 + alpha r)
e^{i theta} is a unit vector that turns with theta, so E(theta) = rho + i sigma e^{i gamma}
runs once around a circle of radius |alpha| centred at rho:

    |E(theta)|^2 = |rho|^2 + alpha^2 + 2 |alpha| |rho| cos(theta + c).

The feasible headings therefore form one arc (possibly empty, possibly the whole circle),
found in closed form; the heading that minimises |E| is its midpoint.
"""

from __future__ import annotations

import cmath
import math
from typing import NamedTuple

from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.errors import InfeasibleStartError

POLE_DISTANCE_ORBIT_RADII = 1e-3
"""Starts closer than this to the map's pole z~ = -1/alpha (standard frame) are refused [orbit
radii]. There |rho| = |alpha - 1/alpha + d| / d exceeds 1000 |alpha - 1/alpha| (d the
distance), far beyond any feasible |E| < delta_T, and at the pole itself the map is
undefined: evaluated there, |E(0)| came out as 0.002 ("feasible") and the run commanded
omega = 1.5e12 rad/s."""


class HeadingWindow(NamedTuple):
    """Headings with |E| < delta_T at one position (world frame)."""

    intervals_rad: tuple[tuple[float, float], ...]
    """Disjoint [lo, hi] intervals inside [-pi, pi]; empty if no heading is feasible."""
    best_heading_rad: float
    """The heading minimising |E| at this position, in [-pi, pi)."""
    min_error_abs: float
    """min over headings of |E| = ||rho| - |alpha||."""
    width_rad: float
    """Total angular width of the feasible set [rad]."""

    def contains(self, heading_rad: float) -> bool:
        """True if ``heading_rad`` lies in the window."""
        if self.width_rad >= 2.0 * math.pi:
            return True
        return abs(wrap_angle(heading_rad - self.best_heading_rad)) < 0.5 * self.width_rad

    def intervals_deg(self) -> list[list[float]]:
        """The intervals in degrees, for reports."""
        return [[math.degrees(lo), math.degrees(hi)] for lo, hi in self.intervals_rad]


def wrap_angle(angle_rad: float) -> float:
    """Wrap to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def pole_distance(law: MobiusLaw, x_m: float, y_m: float) -> float:
    """Distance of a world position from the map's pole z~ = -1/alpha [orbit radii]."""
    g = law.geometry
    return float(abs(g.frame.to_standard(complex(x_m, y_m)) + 1.0 / g.alpha))


def near_pole_reason(law: MobiusLaw, x_m: float, y_m: float) -> str | None:
    """Why a start at (x, y) is refused for being at the map's pole, or None if it is not."""
    d = pole_distance(law, x_m, y_m)
    if d >= POLE_DISTANCE_ORBIT_RADII:
        return None
    pole = law.geometry.frame.from_standard(-1.0 / law.geometry.alpha)
    return (
        f"robot.start ({x_m:g}, {y_m:g}) lies {d * law.geometry.orbit.radius_m:.3g} m from the pole "
        f"({pole.real:.6g}, {pole.imag:.6g}) of the Möbius map of the {law.geometry.root} root, where "
        "the transformed plane is singular (|E| unbounded); no heading is feasible there: move the "
        f"start at least {POLE_DISTANCE_ORBIT_RADII:g} orbit radii away"
    )


def initial_error(law: MobiusLaw, x_m: float, y_m: float, heading_rad: float) -> float:
    """|E| of a world pose (left side of eq. ``initial_condition_inequality``); inf at the pole."""
    if near_pole_reason(law, x_m, y_m) is not None:
        return math.inf
    return float(abs(law.transformed_state(x_m, y_m, heading_rad).error))


def is_feasible(law: MobiusLaw, x_m: float, y_m: float, heading_rad: float) -> bool:
    """True if the pose satisfies |E| < delta (eq. ``initial_conditions``; delta = law.barrier_delta)."""
    return initial_error(law, x_m, y_m, heading_rad) < law.barrier_delta


def heading_window(law: MobiusLaw, x_m: float, y_m: float, delta: float | None = None) -> HeadingWindow:
    """The set of world headings at (x, y) with |E| < delta, in closed form.

    ``delta`` defaults to the law's barrier (delta_T, or the robust layer's tightened
    delta'); pass ``law.delta_T`` for the paper's feasible set.

    Raises:
        InfeasibleStartError: (x, y) is within :data:`POLE_DISTANCE_ORBIT_RADII` of the
            map's pole (the message says so).
    """
    delta = law.barrier_delta if delta is None else delta
    reason = near_pole_reason(law, x_m, y_m)
    if reason is not None:
        raise InfeasibleStartError(reason)
    # E(theta) = rho + w e^{i theta}: read rho and w off the pose with theta = 0.
    s = law.transformed_state(x_m, y_m, 0.0)
    rho = complex(s.rho)
    w = complex(s.error) - rho
    rho_abs, w_abs = abs(rho), abs(w)
    min_error_abs = abs(rho_abs - w_abs)
    if rho_abs == 0.0:
        full = rho_abs**2 + w_abs**2 < delta**2
        intervals = ((-math.pi, math.pi),) if full else ()
        return HeadingWindow(intervals, 0.0, w_abs, 2.0 * math.pi if full else 0.0)
    # |E|^2 = |rho|^2 + |w|^2 + 2 Re(conj(rho) w e^{i theta}) = ... + 2|rho||w| cos(theta + c)
    c = cmath.phase(rho.conjugate() * w)
    best_heading_rad = wrap_angle(math.pi - c)
    threshold = (delta**2 - rho_abs**2 - w_abs**2) / (2.0 * rho_abs * w_abs)
    if threshold <= -1.0:
        return HeadingWindow((), best_heading_rad, min_error_abs, 0.0)
    if threshold >= 1.0:
        return HeadingWindow(((-math.pi, math.pi),), best_heading_rad, min_error_abs, 2 * math.pi)
    half_width = math.pi - math.acos(threshold)
    return HeadingWindow(
        arc_intervals(best_heading_rad, half_width),
        best_heading_rad,
        min_error_abs,
        2 * half_width,
    )


def arc_intervals(center_rad: float, half_width_rad: float) -> tuple[tuple[float, float], ...]:
    """The arc center +- half_width as one or two intervals inside [-pi, pi]."""
    lo, hi = center_rad - half_width_rad, center_rad + half_width_rad
    if lo < -math.pi:
        return ((-math.pi, hi), (lo + 2.0 * math.pi, math.pi))
    if hi > math.pi:
        return ((-math.pi, hi - 2.0 * math.pi), (lo, math.pi))
    return ((lo, hi),)
