"""A control-barrier-function safety filter (CBF-QP) on the unicycle: the field's standard law.

Pure numpy. Every method accepts scalars or numpy arrays of world poses. The comparison law
for the Möbius controller: a nominal circular-path guidance law, made safe by a one-input
quadratic program solved in closed form.

Model. x_dot = v cos(theta), y_dot = v sin(theta), theta_dot = omega at constant forward
speed v > 0, with |omega| <= omega_max (the wheels' ``turn_rate_range_radps``; may be inf).
Positions are complex numbers p = x + i y [m], u = e^{i theta}, <a, b> = Re(conj(a) b), and
s = +1 for counter-clockwise, -1 for clockwise circulation (``direction_sign``).

Nominal (vector-field path following). Nelson, Barber, McLain & Beard, "Vector field path
following for miniature air vehicles", IEEE Trans. Robotics 23(3):519-529, 2007, Sec. III
(orbit following): with d = p - c_o = r e^{i phi} the position about the orbit centre, the
desired course is

    chi_d = phi + s (pi/2 + atan(k (r - r_o)))

(Nelson's chi^inf = pi/2, written in the mathematical angle convention, so s = +1 is
counter-clockwise). It points along the orbit on it and turns towards it off it. The turn
rate is the field's feed-forward rate plus a heading gain,

    omega_nom = chi_d_dot + k_theta wrap(chi_d - theta),
    chi_d_dot = v sin(theta - phi) / r + s k v cos(theta - phi) / (1 + k^2 (r - r_o)^2),

so the course error obeys d/dt (theta - chi_d) = -k_theta wrap(theta - chi_d) (exponential)
and, on chi = chi_d, r_dot = -v sin(atan(k (r - r_o))): the orbit attracts. The field is
singular at the orbit centre; r is floored at :data:`CENTRE_GUARD_ORBIT_RADII` r_o in the
feed-forward term.

Barrier: why the turning centre and not the forward look-ahead point. The body barrier
h = R^2 - |p - c_f|^2 has relative degree 2 in omega at fixed speed. The two standard
remedies were weighed against the turn-rate bound:

* the Robotarium's forward look-ahead p + l u has h_l_dot = -2 <q, u> v - 2 l omega <q, i u>:
  the omega coefficient vanishes with the robot heading straight out (q parallel to u),
  where the drift is -2 v |q| < 0; near the fence there is then no finite omega meeting
  the constraint, so the filter needs omega -> inf and cannot be guaranteed under a bound;
* the exponential (high-order) CBF on (h, h_dot) has the same degeneracy (coefficient
  -2 v <p - c_f, i u>, zero on radial headings and everywhere at the fence centre), and its
  set {h >= 0, h_dot + a1 h >= 0} contains poses no bounded turn rate can save.

This module uses the look-ahead family (a) with the point placed *sideways*, at the centre
of the escape turning circle of radius rho (``turn_radius_m``) on the side of the orbit's
circulation (the turning-circle barrier of Squires, Pierpaoli & Egerstedt, "Constructive
barrier certificates with applications to fixed-wing aircraft collision avoidance", IEEE
CCTA 2018):

    p_c = p + s rho i u,   p_c_dot = (v - s rho omega) u,
    h_c = (R_f - rho)^2 - |q|^2,   q = p_c - c_f,

which has relative degree 1. Containment: |p - c_f| <= |q| + rho, so h_c >= 0 keeps the body
inside the fence circle (the fence given is the one kept, already shrunk by any margin).
The CBF condition h_c_dot + gamma (h_c - h_margin) >= 0 reads

    a(x) omega >= b(x),   a = 2 s rho <q, u>,   b = 2 v <q, u> - gamma (h_c - h_margin).

It is feasible on the whole safe set S = {h_c >= h_margin} under the bound: omega = s v / rho
(turn on the escape circle; p_c stands still) gives a omega - b = gamma (h_c - h_margin) >= 0,
so omega_max >= v / rho makes S forward invariant in continuous time (Nagumo), with no
degenerate heading. Where omega_max < v / rho the constraint can conflict with the bound.

QP in closed form. min (omega - omega_nom)^2 s.t. a omega >= b, |omega| <= omega_max: with
one input the feasible set is an interval [lo, hi] (lo = b / a for a > 0, hi = b / a for
a < 0, all of R for a = 0 <= -b), intersected with the bound, and the minimiser is
omega_nom clipped into it. Where it is empty (``conflict``) the command is the bound
endpoint that maximises a omega, i.e. omega_max sign(a) (the safest command; for a = 0 every
command is equally safe and the clipped nominal is kept).

A-priori figures (functions below): the feasible start set is S (``is_feasible_start``,
``heading_window`` in closed form); on S the filtered command obeys
|omega| <= min(omega_max, max(sup |omega_nom|, v / rho)) (``turn_rate_bound_radps``, derived);
``hold_drop_bound_m2`` and ``sampled_floor_m2`` size ``h_margin_m2`` for a sampled loop.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from geofence_mujoco.core.control import DIRECTIONS, Direction, direction_sign
from geofence_mujoco.core.feasibility import arc_intervals, wrap_angle
from geofence_mujoco.core.geometry import Circle
from geofence_mujoco.errors import ModelError

APPROACH_ANGLE_RAD = 0.5 * math.pi
"""chi^inf of the vector field: the course relative to the radial line far from the orbit
[rad] (Nelson et al. 2007, eq. for the orbit field; pi/2 heads straight at the centre)."""

CENTRE_GUARD_ORBIT_RADII = 0.1
"""Floor of r in the feed-forward rate v sin(theta - phi) / r [orbit radii]. The field is
singular at the orbit centre: a start 0.1 r_o from it, heading across it, asked for 366 rad/s
with a floor of 1e-3 r_o. Below the floor the feed-forward is that of the floor (the heading
gain still turns the robot onto the field, which leads out of the disc), and |omega_nom|
stays under 10 v / r_o + k v + k_theta pi (``nominal_bound_radps``)."""

DEFAULT_TURN_RADIUS_SLACK = 1.25
"""Escape-circle radius over the tightest radius v / omega_max when ``turn_radius_m`` is left
out [-]: the escape turn uses 1 / 1.25 = 80 % of the bound, leaving room for the sampled
loop, where h_c can dip a hair below the margin and a slightly faster turn is needed."""

DEFAULT_PATH_GAIN_ORBIT_RADII = 1.0
"""Default k r_o of the vector field (k [1/m] = this / r_o) [-]: one orbit radius off the
orbit the desired course lies half-way (45 deg) between the tangent and the radial line."""


class CbfOutput(NamedTuple):
    """The filtered turn rate and what the filter saw (scalars for scalar poses, else arrays)."""

    omega_radps: float | np.ndarray
    """The command: the QP's minimiser, or the safest bound endpoint in conflict [rad/s]."""
    error_abs: float | np.ndarray
    """Distance from the orbit circle, | |p - c_o| - r_o | [m] (the loop logs it as the
    tracking error; zero on the orbit like the baseline's |e|)."""
    clamped: bool | np.ndarray
    """Same as ``conflict``: the constraint and the bound could not both be met (the loop
    counts it like the Möbius law's barrier floor)."""
    nominal_radps: float | np.ndarray
    """The vector-field law's omega_nom before the filter [rad/s]."""
    active: bool | np.ndarray
    """The barrier constraint binds at the nominal (a omega_nom < b): the filter moved the
    command. A nominal only clipped to the bound is not active (see ``saturated``)."""
    conflict: bool | np.ndarray
    """No |omega| <= omega_max meets a omega >= b."""
    saturated: bool | np.ndarray
    """|omega_nom| > omega_max."""
    h: float | np.ndarray
    """The enforced barrier h_c = (R_f - rho)^2 - |p_c - c_f|^2 [m^2]."""
    fence_margin_m: float | np.ndarray
    """R_f - |p - c_f|, the body's distance inside the fence [m]."""
    constraint_a: float | np.ndarray
    """a(x) of a omega >= b [m^2 s]: a = 2 s rho <q, u>."""
    constraint_b: float | np.ndarray
    """b(x) of a omega >= b [m^2/s]: b = 2 v <q, u> - gamma (h_c - h_margin)."""


class CbfHeadingWindow(NamedTuple):
    """The headings with h_c >= h_margin at one position (world frame)."""

    intervals_rad: tuple[tuple[float, float], ...]
    """Disjoint [lo, hi] intervals inside [-pi, pi]; empty if no heading is feasible."""
    best_heading_rad: float
    """The heading maximising h_c: tangent about the fence centre in the orbit's sense."""
    max_h_m2: float
    """h_c at that heading [m^2]."""
    width_rad: float
    """Total angular width of the window [rad]."""

    def contains(self, heading_rad: float) -> bool:
        """True if ``heading_rad`` lies in the window."""
        if self.width_rad >= 2.0 * math.pi:
            return True
        return abs(wrap_angle(heading_rad - self.best_heading_rad)) <= 0.5 * self.width_rad


def _finite_positive(value: float, quantity: str, unit: str) -> None:
    if not (isinstance(value, numbers.Real) and math.isfinite(value) and value > 0.0):
        raise ModelError(f"must be a finite number > 0 [{unit}]", quantity=quantity, value=value)


def _out(value, scalar: bool, kind=float):
    return kind(value) if scalar else value


def solve_filter(omega_nom, a, b, omega_max_radps=math.inf):
    """The closed-form CBF-QP: min (omega - omega_nom)^2 s.t. a omega >= b, |omega| <= omega_max.

    Returns (omega, active, conflict) as arrays (broadcast of the inputs). See the module
    docstring: omega_nom clipped into {a omega >= b} intersected with the bound, or in
    conflict omega_max sign(a) (for a = 0, the nominal clipped to the bound).
    """
    omega_nom, a, b, w = np.broadcast_arrays(omega_nom, a, b, np.asarray(omega_max_radps, dtype=float))
    positive, negative = a > 0.0, a < 0.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = b / a  # only read where a != 0
    lo = np.where(positive, np.maximum(ratio, -w), -w)
    hi = np.where(negative, np.minimum(ratio, w), w)
    conflict = (lo > hi) | ((b > 0.0) & ~(positive | negative))
    active = a * omega_nom < b
    omega = np.minimum(np.maximum(omega_nom, lo), hi)
    if conflict.any():
        safest = np.where(positive, w, np.where(negative, -w, np.clip(omega_nom, -w, w)))
        omega = np.where(conflict, safest, omega)
    return omega, active, conflict


@dataclass(frozen=True)
class CbfLaw:
    """Vector-field orbit following behind a turning-circle CBF-QP filter.

    Attributes:
        fence: the circle the body must stay in (already shrunk by any fence margin).
        orbit: the desired circle; it must lie inside the safe set (see ``__post_init__``).
        speed_mps: constant forward speed v [m/s], > 0.
        direction: ``"ccw"`` or ``"cw"`` circulation; the escape circle is on the same side.
        path_gain_per_m: k of the vector field [1/m], > 0; None gives 1 / r_o.
        heading_gain_per_s: k_theta [1/s], > 0: the course error decays as e^{-k_theta t}.
        barrier_gain_per_s: gamma, the linear class-K gain of h_c_dot >= -gamma (h_c - h_m) [1/s].
        turn_radius_m: rho, radius of the escape turning circle [m], 0 < rho < R_f. None gives
            :data:`DEFAULT_TURN_RADIUS_SLACK` v / omega_max (omega_max must then be finite).
        omega_max_radps: the turn-rate bound [rad/s], > 0, inf allowed. The constraint is
            feasible on the whole safe set when omega_max >= v / rho (``guaranteed``).
        h_margin_m2: the sampled-data tightening h_c >= h_margin [m^2], in [0, (R_f - rho)^2).
    """

    fence: Circle
    orbit: Circle
    speed_mps: float
    direction: Direction = "ccw"
    path_gain_per_m: float | None = None
    heading_gain_per_s: float = 2.0
    barrier_gain_per_s: float = 1.0
    turn_radius_m: float | None = None
    omega_max_radps: float = math.inf
    h_margin_m2: float = 0.0

    def __post_init__(self) -> None:
        _finite_positive(self.speed_mps, "speed_mps", "m/s")
        if self.direction not in DIRECTIONS:
            raise ModelError(f"must be one of {list(DIRECTIONS)}", quantity="direction", value=self.direction)
        if self.path_gain_per_m is None:
            object.__setattr__(self, "path_gain_per_m", DEFAULT_PATH_GAIN_ORBIT_RADII / self.orbit.radius_m)
        _finite_positive(self.path_gain_per_m, "path_gain_per_m", "1/m")
        _finite_positive(self.heading_gain_per_s, "heading_gain_per_s", "1/s")
        _finite_positive(self.barrier_gain_per_s, "barrier_gain_per_s", "1/s")
        if not (isinstance(self.omega_max_radps, numbers.Real) and self.omega_max_radps > 0.0):
            raise ModelError(
                "must be a number > 0 or inf [rad/s]", quantity="omega_max_radps", value=self.omega_max_radps
            )
        if self.turn_radius_m is None:
            if not math.isfinite(self.omega_max_radps):
                raise ModelError(
                    "must be given when omega_max_radps is inf (the escape circle needs a radius) [m]",
                    quantity="turn_radius_m",
                    value=None,
                )
            object.__setattr__(
                self, "turn_radius_m", DEFAULT_TURN_RADIUS_SLACK * self.speed_mps / self.omega_max_radps
            )
        _finite_positive(self.turn_radius_m, "turn_radius_m", "m")
        if self.turn_radius_m >= self.fence.radius_m:
            raise ModelError(
                f"must be below the fence radius {self.fence.radius_m:g} m (no escape circle fits)",
                quantity="turn_radius_m",
                value=self.turn_radius_m,
            )
        room2 = (self.fence.radius_m - self.turn_radius_m) ** 2
        if not (isinstance(self.h_margin_m2, numbers.Real) and 0.0 <= self.h_margin_m2 < room2):
            raise ModelError(
                f"must be in [0, (R_f - rho)^2 = {room2:.6g}) [m^2]",
                quantity="h_margin_m2",
                value=self.h_margin_m2,
            )
        offset_m = abs(self.orbit.center - self.fence.center)
        gap_m = self.fence.radius_m - self.orbit.radius_m - offset_m
        if gap_m <= 0.0:
            raise ModelError(
                f"must lie inside the fence: fence radius - orbit radius - centre distance = {gap_m:.4g} m",
                quantity="orbit",
                value={"center": list(self.orbit.center_xy_m), "radius": self.orbit.radius_m},
            )
        # On the orbit (heading along it) p_c runs on |p_c - c_o| = |r_o - rho|.
        escape_gap_m = self.safe_radius_m - abs(self.orbit.radius_m - self.turn_radius_m) - offset_m
        if escape_gap_m <= 0.0:
            raise ModelError(
                f"must lie inside the safe set: on the orbit the escape circle (radius rho = "
                f"{self.turn_radius_m:.4g} m) leaves the fence by {-escape_gap_m:.4g} m; lower turn_radius_m "
                "or h_margin_m2",
                quantity="orbit",
                value={"center": list(self.orbit.center_xy_m), "radius": self.orbit.radius_m},
            )

    @property
    def sign(self) -> float:
        """s: +1 counter-clockwise, -1 clockwise."""
        return direction_sign(self.direction)

    @property
    def safe_radius_m(self) -> float:
        """sqrt((R_f - rho)^2 - h_margin): h_c >= h_margin iff |p_c - c_f| <= this [m]."""
        return math.sqrt((self.fence.radius_m - self.turn_radius_m) ** 2 - self.h_margin_m2)

    @property
    def guaranteed(self) -> bool:
        """omega_max >= v / rho: the constraint is feasible on the whole safe set."""
        return self.omega_max_radps * self.turn_radius_m >= self.speed_mps

    def nominal(self, x_m, y_m, heading_rad, speed_mps: float | None = None):
        """omega_nom of the vector field (module docstring) [rad/s], as an array."""
        v = self.speed_mps if speed_mps is None else speed_mps
        s, r_o, k = self.sign, self.orbit.radius_m, self.path_gain_per_m
        cx, cy = self.orbit.center_xy_m
        dx, dy = np.subtract(x_m, cx), np.subtract(y_m, cy)
        r = np.hypot(dx, dy)
        phi = np.arctan2(dy, dx)
        psi = np.subtract(heading_rad, phi)
        off = k * (r - r_o)
        feed_forward = v * np.sin(psi) / np.maximum(r, CENTRE_GUARD_ORBIT_RADII * r_o)
        feed_forward += (s * k * v) * np.cos(psi) / (1.0 + off * off)
        # chi_d - theta = s (pi/2 + atan(off)) - psi, wrapped to [-pi, pi)
        course_error = (s * (APPROACH_ANGLE_RAD + np.arctan(off)) - psi + np.pi) % (2.0 * np.pi) - np.pi
        return feed_forward + self.heading_gain_per_s * course_error

    def barrier(self, x_m, y_m, heading_rad):
        """(h_c [m^2], <q, u> [m]) of world poses, q = p_c - c_f, u = e^{i theta}, as arrays."""
        cos_t, sin_t = np.cos(heading_rad), np.sin(heading_rad)
        lateral = self.sign * self.turn_radius_m
        fx, fy = self.fence.center_xy_m
        qx = np.subtract(x_m, fx) - lateral * sin_t
        qy = np.subtract(y_m, fy) + lateral * cos_t
        h = (self.fence.radius_m - self.turn_radius_m) ** 2 - (qx * qx + qy * qy)
        return h, qx * cos_t + qy * sin_t

    def constraint(self, x_m, y_m, heading_rad, speed_mps: float | None = None):
        """(a, b, h_c) of the CBF condition a omega >= b at world poses (module docstring)."""
        v = self.speed_mps if speed_mps is None else speed_mps
        h, along = self.barrier(x_m, y_m, heading_rad)
        a = (2.0 * self.sign * self.turn_radius_m) * along
        b = (2.0 * v) * along - self.barrier_gain_per_s * (h - self.h_margin_m2)
        return a, b, h

    def omega(self, x_m, y_m, heading_rad, speed_mps: float | None = None) -> CbfOutput:
        """The filtered turn rate at world poses [rad/s], with the filter's diagnostics.

        ``speed_mps``: the speed the robot really has (default the law's v); the nominal's
        feed-forward and the barrier's drift are evaluated at it.
        """
        scalar = np.ndim(x_m) == 0 and np.ndim(y_m) == 0 and np.ndim(heading_rad) == 0
        nominal = self.nominal(x_m, y_m, heading_rad, speed_mps)
        a, b, h = self.constraint(x_m, y_m, heading_rad, speed_mps)
        omega, active, conflict = solve_filter(nominal, a, b, self.omega_max_radps)
        ox, oy = self.orbit.center_xy_m
        fx, fy = self.fence.center_xy_m
        error_abs = np.abs(np.hypot(np.subtract(x_m, ox), np.subtract(y_m, oy)) - self.orbit.radius_m)
        fence_margin = self.fence.radius_m - np.hypot(np.subtract(x_m, fx), np.subtract(y_m, fy))
        saturated = np.abs(nominal) > self.omega_max_radps
        return CbfOutput(
            omega_radps=_out(omega, scalar),
            error_abs=_out(error_abs, scalar),
            clamped=_out(conflict, scalar, bool),
            nominal_radps=_out(nominal, scalar),
            active=_out(active, scalar, bool),
            conflict=_out(conflict, scalar, bool),
            saturated=_out(saturated, scalar, bool),
            h=_out(h, scalar),
            fence_margin_m=_out(fence_margin, scalar),
            constraint_a=_out(a, scalar),
            constraint_b=_out(b, scalar),
        )


def is_feasible_start(law: CbfLaw, x_m, y_m, heading_rad):
    """Whether poses lie in the safe set, h_c >= h_margin, and the constraint can be met there.

    With ``law.guaranteed`` (omega_max >= v / rho) the second condition always holds on the
    safe set and the set is forward invariant in continuous time; without it a pose can pass
    here and still meet a conflict later. A bool for scalars, else an array.
    """
    a, b, h = law.constraint(x_m, y_m, heading_rad)
    _, _, conflict = solve_filter(0.0, a, b, law.omega_max_radps)
    ok = (h >= law.h_margin_m2) & ~conflict
    return bool(ok) if np.ndim(ok) == 0 else ok


def heading_window(law: CbfLaw, x_m: float, y_m: float) -> CbfHeadingWindow:
    """The world headings at (x, y) with h_c >= h_margin, in closed form.

    With d = p - c_f = |d| e^{i phi}: |q|^2 = |d|^2 + rho^2 - 2 s rho |d| sin(theta - phi), so
    h_c >= h_margin iff cos(theta - phi - s pi/2) >= tau, tau = (|d|^2 + rho^2 - R_s^2) /
    (2 rho |d|), R_s = ``law.safe_radius_m``: one arc centred on the tangent heading
    phi + s pi/2 (empty for tau > 1, everything for tau <= -1). Under ``law.guaranteed`` every
    heading in it is a feasible start; otherwise check ``is_feasible_start`` too.
    """
    rho, s = law.turn_radius_m, law.sign
    d = complex(x_m, y_m) - law.fence.center
    d_abs = abs(d)
    room2 = (law.fence.radius_m - rho) ** 2
    best = wrap_angle(math.atan2(d.imag, d.real) + s * 0.5 * math.pi) if d_abs > 0.0 else 0.0
    max_h = room2 - (d_abs - rho) ** 2 if d_abs > 0.0 else room2 - rho * rho
    tau = (d_abs * d_abs + rho * rho - law.safe_radius_m**2) / (2.0 * rho * d_abs) if d_abs > 0.0 else None
    if tau is None:
        full = rho <= law.safe_radius_m
    elif tau > 1.0:
        return CbfHeadingWindow((), best, max_h, 0.0)
    else:
        full = tau <= -1.0
    if full:
        return CbfHeadingWindow(((-math.pi, math.pi),), best, max_h, 2.0 * math.pi)
    if tau is None:
        return CbfHeadingWindow((), best, max_h, 0.0)
    half = math.acos(tau)
    return CbfHeadingWindow(arc_intervals(best, half), best, max_h, 2.0 * half)


def nominal_bound_radps(law: CbfLaw, min_centre_distance_m: float | None = None) -> float:
    """sup |omega_nom| over poses at least ``min_centre_distance_m`` from the orbit centre [rad/s].

    |chi_d_dot| <= v / max(r, guard) + k v and |wrap| <= pi, so the bound is
    v / max(r_min, guard) + k v + k_theta pi (derived; r_min defaults to the guard, where it is
    large: the vector field is singular at the orbit centre).
    """
    guard = CENTRE_GUARD_ORBIT_RADII * law.orbit.radius_m
    r_min = guard if min_centre_distance_m is None else max(min_centre_distance_m, guard)
    v = law.speed_mps
    return v / r_min + law.path_gain_per_m * v + law.heading_gain_per_s * math.pi


def turn_rate_bound_radps(law: CbfLaw, min_centre_distance_m: float | None = None) -> float:
    """A bound on |omega| the filtered law commands over the safe set [rad/s] (derived).

    Where the filter is active the command b / a lies between omega_nom and s v / rho (which
    meets the constraint on the safe set), so |omega| <= max(|omega_nom|, v / rho), and the
    bound caps everything: min(omega_max, max(``nominal_bound_radps``, v / rho)). Positions
    closer than ``min_centre_distance_m`` to the orbit centre are excluded from the nominal
    part (default: none excluded, the guard applies).
    """
    escape = law.speed_mps / law.turn_radius_m
    return min(law.omega_max_radps, max(nominal_bound_radps(law, min_centre_distance_m), escape))


def _speed_bound_of_turning_centre(law: CbfLaw, omega_bound_radps: float | None) -> float:
    """sup |p_c_dot| = v + rho |omega| [m/s] with |omega| at most the given or derived bound."""
    bound = turn_rate_bound_radps(law) if omega_bound_radps is None else omega_bound_radps
    return law.speed_mps + law.turn_radius_m * bound


def hold_drop_bound_m2(law: CbfLaw, hold_s: float, omega_bound_radps: float | None = None) -> float:
    """Worst case of h_c(t_k) - h_c(t) over one hold of ``hold_s`` from a pose in the safe set [m^2].

    Lipschitz bound, controller-independent: |p_c_dot| <= w = v + rho omega_b, so
    |q(t)| <= |q(t_k)| + w t with |q(t_k)| <= R_f - rho, and the drop is at most
    2 (R_f - rho) w T + (w T)^2. omega_b defaults to ``turn_rate_bound_radps``.
    """
    _finite_positive(hold_s, "hold_s", "s")
    w_t = _speed_bound_of_turning_centre(law, omega_bound_radps) * hold_s
    return 2.0 * (law.fence.radius_m - law.turn_radius_m) * w_t + w_t * w_t


def sampled_floor_m2(law: CbfLaw, hold_s: float, omega_bound_radps: float | None = None) -> float:
    """How far h_c can settle below h_margin in a zero-order-hold loop, worst case [m^2].

    With the constraint met at every sample (h_c_dot(t_k) >= -gamma e_k, e = h_c - h_margin)
    and |h_c_ddot| <= M2 within a hold, e(t_k + tau) >= (1 - gamma tau) e_k - tau^2 M2 / 2, so
    by induction e >= -T M2 / (2 gamma) at all times (needs gamma T <= 1). Held omega:
    h_c_ddot = -2 w_c (w_c + omega <q, i u>), w_c = v - s rho omega, so
    M2 = 2 w (w + omega_b (R_f - rho + w T)). Choosing h_margin_m2 >= this keeps h_c >= 0.
    Assumes no conflict at the samples (``law.guaranteed`` with room to spare).
    """
    _finite_positive(hold_s, "hold_s", "s")
    gamma = law.barrier_gain_per_s
    if gamma * hold_s > 1.0:
        raise ModelError("needs barrier_gain_per_s * hold_s <= 1", quantity="hold_s", value=hold_s)
    bound = turn_rate_bound_radps(law) if omega_bound_radps is None else omega_bound_radps
    w = _speed_bound_of_turning_centre(law, bound)
    m2 = 2.0 * w * (w + bound * (law.fence.radius_m - law.turn_radius_m + w * hold_s))
    return hold_s * m2 / (2.0 * gamma)
