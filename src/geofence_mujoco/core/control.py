"""The barrier-Lyapunov turn-rate law of Singh & Jain, in both of its forms.

Pure numpy. Every method accepts scalars or numpy arrays of world poses.

* ``control_law_transformed``: Omega = (1/sigma) [|rho_dot| + kappa <rho, e^{i gamma}> /
  (delta_T^2 - |E|^2)], with E = rho + i sigma e^{i gamma} (``error_transformed_plane``).
* ``control_law_in_actual_plane_parameters_final``: omega(r, theta) = Omega + chi_dot, every
  transformed quantity written through r and theta (``e_gamma_final``, ``chi_dot_final``).
* ``control_law_in_transformed_plane_parameters_final``: omega(rho, gamma) = Omega - xi_dot.
  The paper prints xi_dot = (2 alpha v / (1 - alpha^2)) [|rho| sin(gamma - psi) - sin gamma];
  with gamma the heading of ``tdyn`` (the one ``e_gamma_final`` defines) the factor sgn(Delta)
  is missing, i.e. the printed form has the wrong sign for alpha_l. Here it is
  2 |alpha| v / |1 - alpha^2|, which equals chi_dot for both roots.

Sign conventions (Theorem ``thm_sense_of_rotation``): sigma = +|alpha| for alpha_s and
-|alpha| for alpha_l when the robot circles counter-clockwise; clockwise flips sigma.

Outside the barrier (|E| >= delta_T, reachable only through noise, latency or saturation)
the log barrier is undefined. The law then uses a floored denominator
``max(delta_T^2 - |E|^2, barrier_floor * delta_T^2)``: omega stays finite, still pushes
|E| down (the sign of <rho, e^{i gamma}> is kept), and the step is reported as ``clamped``.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Literal, NamedTuple, get_args

import numpy as np

from geofence_mujoco.core.geometry import GeofenceGeometry
from geofence_mujoco.errors import ModelError

Direction = Literal["ccw", "cw"]
"""Circulation on the orbit: counter-clockwise or clockwise."""
DIRECTIONS: tuple[Direction, ...] = get_args(Direction)
Law = Literal["mobius", "baseline", "cbf"]
"""The turn-rate laws: the Möbius barrier law (this module) or the barrier-free baseline."""
LAWS: tuple[Law, ...] = get_args(Law)

DEFAULT_BARRIER_FLOOR = 1e-3
"""Floor of (delta_T^2 - |E|^2) / delta_T^2 used outside the barrier [-]."""
MAX_BARRIER_FLOOR = 0.5
"""Largest barrier floor [-]: above it the floor would flatten the barrier inside |E| < delta_T/sqrt(2)."""

POLE_GUARD = 1e-12
"""Smallest |1 + alpha r|^2 used in divisions; r = -1/alpha is the map's pole [-]."""


def direction_sign(direction: Direction) -> float:
    """+1 for ``ccw``, -1 for ``cw``: the sign of the orbit's angular rate (eq. ``error``)."""
    return 1.0 if direction == "ccw" else -1.0


def _unit(angle_rad):
    """e^{i angle}: ``cmath`` for a Python float (the control loop), numpy for arrays."""
    return cmath.exp(1j * angle_rad) if isinstance(angle_rad, float) else np.exp(1j * np.asarray(angle_rad))


def _at_least(value, floor: float):
    return max(value, floor) if isinstance(value, float) else np.maximum(value, floor)


def _at_most(value, ceiling: float):
    return min(value, ceiling) if isinstance(value, float) else np.minimum(value, ceiling)


def cos_sin(angle_rad) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of each element with the C library's ``math.cos`` and ``math.sin``: what
    the scalar control loop computes, which numpy's vectorised loops (SVML on AVX-512 builds)
    need not reproduce to the last bit."""
    angles = np.asarray(angle_rad, dtype=float)
    flat = angles.ravel().tolist()
    cos = np.array([math.cos(v) for v in flat], dtype=float).reshape(angles.shape)
    sin = np.array([math.sin(v) for v in flat], dtype=float).reshape(angles.shape)
    return cos, sin


def _mul(a_re, a_im, b_re, b_im):
    """(a_re + i a_im)(b_re + i b_im) in reals, as CPython's complex product (``_Py_c_prod``)."""
    return a_re * b_re - a_im * b_im, a_re * b_im + a_im * b_re


def _div_real(a_re, a_im, d):
    """(a_re + i a_im) / d for real d > 0, as CPython divides by complex(d, 0.0) (``_Py_c_quot``)."""
    ratio = 0.0 / d
    denom = d + 0.0 * ratio
    return (a_re + a_im * ratio) / denom, (a_im - a_re * ratio) / denom


def _complex(re: np.ndarray, im: np.ndarray) -> np.ndarray:
    """The complex array re + i im, each part copied exactly."""
    out = np.empty(np.broadcast_shapes(re.shape, im.shape), dtype=complex)
    out.real, out.imag = re, im
    return out


def _sqrt(value):
    return math.sqrt(value) if isinstance(value, float) else np.sqrt(value)


class TransformedState(NamedTuple):
    """A world pose seen in the transformed plane (all in standard units)."""

    rho: complex | np.ndarray
    """Position rho = f(r)."""
    heading_unit: complex | np.ndarray
    """e^{i gamma} (eq. ``e_gamma_final``)."""
    error: complex | np.ndarray
    """E = rho + i sigma e^{i gamma} (eq. ``error_transformed_plane``)."""
    rho_speed: float | np.ndarray
    """|rho_dot| (eq. ``transformed_speed_in_actual_plane_parameters``) [1/s]."""
    chi_dot: float | np.ndarray
    """d chi / dt (eq. ``chi_dot_final``) [rad/s]."""


class LawOutput(NamedTuple):
    """The turn rate and the state it was computed from."""

    omega_radps: float | np.ndarray
    error_abs: float | np.ndarray
    """|E| of the pose the law was given."""
    clamped: bool | np.ndarray
    """True where |E| was at or beyond the barrier floor."""


@dataclass(frozen=True)
class MobiusLaw:
    """omega(r, theta) for one geometry, speed, gain and direction.

    Attributes:
        geometry: orbit, (margin-shrunk) fence and root; the fence must enclose the orbit.
        speed_mps: constant forward speed v [m/s], > 0.
        kappa: barrier gain, > 0. It acts in the transformed plane, so the same kappa
            behaves differently for different geometries.
        direction: ``"ccw"`` or ``"cw"`` circulation on the orbit.
        barrier_floor: floor of the barrier denominator, as a fraction of delta^2.
        barrier_radius: the delta of the barrier, delta_T (eq. ``delta_transformed``) when
            None; the robust layer passes a tightened delta' < delta_T.
        max_gain: cap on the barrier gain g = kappa / (delta^2 - |E|^2) [1/s]; the paper's
            law has none (inf). |E| is non-increasing for any g > 0 (``robust`` module).
    """

    geometry: GeofenceGeometry
    speed_mps: float
    kappa: float
    direction: Direction = "ccw"
    barrier_floor: float = DEFAULT_BARRIER_FLOOR
    barrier_radius: float | None = None
    max_gain: float = math.inf

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_mps) and self.speed_mps > 0.0):
            raise ModelError("must be a finite number > 0 [m/s]", quantity="speed_mps", value=self.speed_mps)
        if not (math.isfinite(self.kappa) and self.kappa > 0.0):
            raise ModelError("must be a finite number > 0", quantity="kappa", value=self.kappa)
        if self.direction not in DIRECTIONS:
            raise ModelError(f"must be one of {list(DIRECTIONS)}", quantity="direction", value=self.direction)
        if not (0.0 < self.barrier_floor <= MAX_BARRIER_FLOOR):
            raise ModelError(
                f"must be in (0, {MAX_BARRIER_FLOOR:g}]", quantity="barrier_floor", value=self.barrier_floor
            )
        if self.barrier_radius is not None and not (0.0 < self.barrier_radius <= self.delta_T):
            raise ModelError(
                f"must be in (0, delta_T = {self.delta_T:.6g}]",
                quantity="barrier_radius",
                value=self.barrier_radius,
            )
        if not self.max_gain > 0.0:
            raise ModelError("must be a number > 0 [1/s]", quantity="max_gain", value=self.max_gain)
        self.geometry.require_fence_encloses_orbit()

    @cached_property
    def sigma(self) -> float:
        """sigma of eq. ``sigma``: +-|alpha| by root and direction."""
        sign_root = 1.0 if self.geometry.root == "small" else -1.0
        sign_dir = direction_sign(self.direction)
        return sign_root * sign_dir * abs(self.geometry.alpha)

    @cached_property
    def speed_std(self) -> float:
        """v / r_d: forward speed in the standard frame [orbit radii / s]."""
        return self.speed_mps / self.geometry.orbit.radius_m

    @property
    def delta_T(self) -> float:
        """delta_T of the geometry (eq. ``delta_transformed``): |E| < delta_T keeps the fence."""
        return self.geometry.delta_T

    @property
    def barrier_delta(self) -> float:
        """The delta the barrier and the feasible set use: ``barrier_radius`` or delta_T."""
        return self.delta_T if self.barrier_radius is None else self.barrier_radius

    def transformed_state(
        self,
        x_m: float | np.ndarray,
        y_m: float | np.ndarray,
        heading_rad: float | np.ndarray,
        speed_mps: float | None = None,
    ) -> TransformedState:
        """rho, e^{i gamma}, E, |rho_dot| and chi_dot of world poses.

        ``speed_mps`` is the forward speed the rates are computed for (default the law's v);
        |rho_dot| and chi_dot are linear in it, signed when the robot reverses.
        """
        g = self.geometry
        speed_std = self.speed_std if speed_mps is None else speed_mps / g.orbit.radius_m
        if not (type(x_m) is float and type(y_m) is float and type(heading_rad) is float):
            if np.ndim(x_m) or np.ndim(y_m) or np.ndim(heading_rad):
                return self._transformed_arrays(x_m, y_m, heading_rad, speed_std)
            x_m, y_m, heading_rad = float(x_m), float(y_m), float(heading_rad)
        a = g.alpha
        z = g.frame.to_standard(x_m + 1j * y_m)
        theta_unit = _unit(g.frame.heading_to_standard(heading_rad))
        d = 1.0 + a * z
        d_abs2 = _at_least(d.real * d.real + d.imag * d.imag, POLE_GUARD)
        rho = a * (z + a) * d.conjugate() / d_abs2
        heading_unit = g.sign_delta * d.conjugate() * d.conjugate() * theta_unit / d_abs2
        error = rho + 1j * self.sigma * heading_unit
        rho_speed = abs(a * (1.0 - a * a)) * speed_std / d_abs2
        chi_dot = 2.0 * a * speed_std * (theta_unit * d.conjugate()).imag / d_abs2
        return TransformedState(rho, heading_unit, error, rho_speed, chi_dot)

    def _transformed_arrays(self, x_m, y_m, heading_rad, speed_std: float) -> TransformedState:
        """:meth:`transformed_state` of arrays: for each pose, the bits (signed zeros included)
        that the scalar path computes for it alone.

        numpy's complex ufuncs may round a product differently from Python's complex type (a
        fused multiply-add in a vectorised loop), and its vectorised sin and cos need not be
        the C library's. So the scalar path's complex arithmetic is written out in reals,
        operation by operation as CPython 3.11 does it (:func:`_mul`, :func:`_div_real`, a
        float operand taken as complex(f, 0.0)), and e^{i theta} is the C library's cos and
        sin of each element, as ``cmath.exp`` computes it (:func:`cos_sin`).
        """
        g = self.geometry
        frame = g.frame
        a, sign = g.alpha, g.sign_delta
        factor = frame.to_standard_factor
        x, y, heading = (np.asarray(v, dtype=float) for v in (x_m, y_m, heading_rad))
        w_re, w_im = _mul(0.0, 1.0, y, 0.0)  # 1j * y
        z_re, z_im = _mul(
            (x + w_re) - frame.origin.real, (0.0 + w_im) - frame.origin.imag, factor.real, factor.imag
        )
        t_re, t_im = cos_sin(0.0 + (heading - frame.rotation_rad))  # cmath.exp(1j * theta)
        az_re, az_im = _mul(a, 0.0, z_re, z_im)
        d_re, d_im = 1.0 + az_re, 0.0 + az_im
        d_abs2 = np.maximum(d_re * d_re + d_im * d_im, POLE_GUARD)
        rho = _div_real(*_mul(*_mul(a, 0.0, z_re + a, z_im + 0.0), d_re, -d_im), d_abs2)
        c_re, c_im = _mul(*_mul(sign, 0.0, d_re, -d_im), d_re, -d_im)
        unit = _div_real(*_mul(c_re, c_im, t_re, t_im), d_abs2)
        turn_re, turn_im = _mul(*_mul(0.0, 1.0, self.sigma, 0.0), *unit)  # 1j * sigma * e^{i gamma}
        rho_speed = abs(a * (1.0 - a * a)) * speed_std / d_abs2
        chi_dot = 2.0 * a * speed_std * _mul(t_re, t_im, d_re, -d_im)[1] / d_abs2
        return TransformedState(
            _complex(*rho),
            _complex(*unit),
            _complex(rho[0] + turn_re, rho[1] + turn_im),
            rho_speed,
            chi_dot,
        )

    def _transformed_turn_rate(
        self, rho, heading_unit, error, rho_speed
    ) -> tuple[float | np.ndarray, float | np.ndarray, bool | np.ndarray]:
        """Omega of eq. ``control_law_transformed``: floored denominator, capped gain."""
        delta2 = self.barrier_delta * self.barrier_delta
        error_abs2 = error.real * error.real + error.imag * error.imag
        floor = self.barrier_floor * delta2
        gap = delta2 - error_abs2
        clamped = gap < floor
        inner = (rho.conjugate() * heading_unit).real
        gain = self.kappa / _at_least(gap, floor)
        if self.max_gain < math.inf:
            gain = _at_most(gain, self.max_gain)
        big_omega = (rho_speed + gain * inner) / self.sigma
        return big_omega, _sqrt(error_abs2), clamped

    def omega(
        self,
        x_m: float | np.ndarray,
        y_m: float | np.ndarray,
        heading_rad: float | np.ndarray,
        speed_mps: float | None = None,
    ) -> LawOutput:
        """omega(r, theta) (eq. ``control_law_in_actual_plane_parameters_final``) [rad/s].

        ``speed_mps``: the speed the robot really has (default the constant v of the paper).
        With it E_dot = -g <E, e^{i gamma}> e^{i gamma} holds at any speed, also at rest.
        """
        s = self.transformed_state(x_m, y_m, heading_rad, speed_mps)
        big_omega, error_abs, clamped = self._transformed_turn_rate(
            s.rho, s.heading_unit, s.error, s.rho_speed
        )
        return LawOutput(big_omega + s.chi_dot, error_abs, clamped)

    def omega_transformed(self, rho: complex | np.ndarray, gamma_rad: float | np.ndarray) -> LawOutput:
        """omega(rho, gamma) (eq. ``control_law_in_transformed_plane_parameters_final``).

        The xi_dot term carries the sgn(Delta) the printed equation omits (module docstring).
        """
        a = self.geometry.alpha
        heading_unit = _unit(gamma_rad)
        error = rho + 1j * self.sigma * heading_unit
        rho_minus_one = rho - 1.0
        gain = abs(a) * self.speed_std / abs(1.0 - a * a)
        rho_speed = gain * (rho_minus_one.real**2 + rho_minus_one.imag**2)
        xi_dot = 2.0 * gain * (heading_unit * rho_minus_one.conjugate()).imag
        big_omega, error_abs, clamped = self._transformed_turn_rate(rho, heading_unit, error, rho_speed)
        return LawOutput(big_omega - xi_dot, error_abs, clamped)

    def barrier(self, error_abs: float | np.ndarray) -> float | np.ndarray:
        """S = 1/2 ln(delta_T^2 / (delta_T^2 - |E|^2)) (eq. ``Lyapunov_function``); inf outside."""
        delta2 = self.delta_T * self.delta_T
        gap = delta2 - np.asarray(error_abs, dtype=float) ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(gap > 0.0, 0.5 * np.log(delta2 / np.where(gap > 0, gap, 1.0)), np.inf)
