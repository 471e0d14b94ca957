"""The loop's maths over arrays of runs, each run with its own geometry and law.

Each function is the array form of a scalar one the closed loop calls, written in reals and
in place where that saves temporaries (the kernel spends its time here):

* :func:`transformed` and :func:`turn_rate`: ``control.MobiusLaw.transformed_state`` and
  ``omega`` (barrier floor, gain cap), for per-run laws;
* :func:`best_heading`: ``feasibility.heading_window(...).best_heading_rad``;
* :func:`saturate`: ``wheels.saturate``;
* :func:`arc`: ``kinematic.arc``, the new heading wrapped (:func:`wrap`).

``tests/test_batch_properties.py`` checks every one against its scalar function on random
geometries in general position (rotated, offset, scaled), both roots and both directions.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from geofence_mujoco.core.control import POLE_GUARD
from geofence_mujoco.core.feasibility import POLE_DISTANCE_ORBIT_RADII
from geofence_mujoco.loop.kinematic import SMALL_TURN_RAD
from geofence_mujoco.sweep.batch.params import FrameTerms, LawTerms

TWO_PI = 2.0 * math.pi


class Transformed(NamedTuple):
    """A pose in the transformed plane, in reals (``control.TransformedState``)."""

    d_re: np.ndarray
    """Re of d = 1 + alpha z~."""
    d_im: np.ndarray
    inv_d_abs2: np.ndarray
    """1 / max(|d|^2, POLE_GUARD)."""
    rho_re: np.ndarray
    rho_im: np.ndarray
    heading_re: np.ndarray
    """Re of e^{i gamma}."""
    heading_im: np.ndarray


class TurnRate(NamedTuple):
    """The law's turn rate and the error it saw (``control.LawOutput``, with |E|^2)."""

    omega_radps: np.ndarray
    error_abs2: np.ndarray
    clamped: np.ndarray


class WheelSpeeds(NamedTuple):
    """Wheel speeds after saturation (``wheels.WheelCommand``)."""

    v_left_mps: np.ndarray
    v_right_mps: np.ndarray
    saturated: np.ndarray


class Pose(NamedTuple):
    """Poses after an arc, with the sine and cosine of the (wrapped) heading."""

    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray
    sin_heading: np.ndarray
    cos_heading: np.ndarray


def wrap(angle_rad):
    """``feasibility.wrap_angle`` for arrays, with floor instead of the slower fmod (equal to rounding)."""
    return angle_rad - TWO_PI * np.floor((angle_rad + math.pi) / TWO_PI)


def standard_heading(frame: FrameTerms, sin_h, cos_h):
    """(cos, sin) of the standard-frame heading, from those of the world heading."""
    cos_std = cos_h * frame.cos_rotation + sin_h * frame.sin_rotation
    sin_std = sin_h * frame.cos_rotation - cos_h * frame.sin_rotation
    return cos_std, sin_std


def transformed(frame: FrameTerms, law: LawTerms, x, y, cos_std, sin_std) -> Transformed:
    """d = 1 + alpha z~, 1 / |d|^2, rho and e^{i gamma} of world positions and standard headings.

    With w = alpha z~: rho = (w + alpha^2) conj(d) / |d|^2, whose imaginary part is
    Im(w) (1 - alpha^2) / |d|^2, and e^{i gamma} = sgn(Delta) conj(d)^2 e^{i theta~} / |d|^2.
    """
    dx = x - frame.origin_x_m
    dy = y - frame.origin_y_m
    w_re = dx * law.alpha_factor_re_per_m
    w_re -= dy * law.alpha_factor_im_per_m
    d_im = dx * law.alpha_factor_im_per_m
    d_im += dy * law.alpha_factor_re_per_m
    d_re = w_re + 1.0
    d_re2 = d_re * d_re
    d_im2 = d_im * d_im
    d_abs2 = d_re2 + d_im2
    np.maximum(d_abs2, POLE_GUARD, out=d_abs2)
    inv = np.reciprocal(d_abs2)
    w_re += law.alpha2
    w_re *= d_re
    w_re += d_im2
    rho_re = w_re
    rho_re *= inv
    rho_im = d_im * law.one_minus_alpha2
    rho_im *= inv
    return Transformed(
        d_re, d_im, inv, rho_re, rho_im, *_heading_unit(law, d_re, d_im, d_re2, d_im2, inv, cos_std, sin_std)
    )


def _heading_unit(law: LawTerms, d_re, d_im, d_re2, d_im2, inv, cos_std, sin_std):
    """e^{i gamma} = sgn(Delta) conj(d)^2 e^{i theta~} / |d|^2 as (re, im); uses up ``d_re2``."""
    c2_re = d_re2
    c2_re -= d_im2
    c2_im = d_re * d_im
    c2_im *= -2.0
    s = inv * law.sign_delta
    hu_re = c2_re * cos_std
    hu_re -= c2_im * sin_std
    hu_re *= s
    hu_im = c2_re * sin_std
    hu_im += c2_im * cos_std
    hu_im *= s
    return hu_re, hu_im


def error_abs2(frame: FrameTerms, law: LawTerms, x, y, cos_std, sin_std):
    """|E|^2, E = rho + i sigma e^{i gamma}, of world positions and standard headings."""
    t = transformed(frame, law, x, y, cos_std, sin_std)
    e_re, e_im = t.rho_re - law.sigma * t.heading_im, t.rho_im + law.sigma * t.heading_re
    return e_re * e_re + e_im * e_im


def turn_rate(frame: FrameTerms, law: LawTerms, x, y, heading, speed_std, unit=None) -> TurnRate:
    """omega(r, theta) of ``MobiusLaw.omega`` for per-run laws, at standard speeds ``speed_std``.

    ``unit``: (cos, sin) of the standard-frame heading when the caller has them.
    """
    if unit is None:
        th = heading - frame.rotation_rad
        cos_std, sin_std = np.cos(th), np.sin(th)
    else:
        cos_std, sin_std = unit
    t = transformed(frame, law, x, y, cos_std, sin_std)
    sigma = law.sigma
    e_re = t.rho_re - sigma * t.heading_im
    e_im = t.rho_im + sigma * t.heading_re
    e_abs2 = e_re * e_re
    e_abs2 += e_im * e_im
    gain, clamped = _barrier_gain(law, e_abs2)
    inner = t.rho_re * t.heading_re
    inner += t.rho_im * t.heading_im
    gain *= inner
    rate = speed_std * t.inv_d_abs2
    big = law.rate_gain * rate
    big += gain
    big *= law.inv_sigma
    turn = sin_std * t.d_re
    turn -= cos_std * t.d_im
    turn *= rate
    turn *= law.two_alpha
    big += turn
    return TurnRate(big, e_abs2, clamped)


def _barrier_gain(law: LawTerms, e_abs2):
    """kappa / max(delta^2 - |E|^2, floor), capped; and where the floor was reached."""
    gap = law.barrier_delta2 - e_abs2
    floor = law.barrier_floor2
    clamped = gap < floor
    np.maximum(gap, floor, out=gap)
    gain = law.kappa / gap
    if law.gain_capped:
        np.minimum(gain, law.max_gain_per_s, out=gain)
    return gain, clamped


def best_heading(frame: FrameTerms, law: LawTerms, x, y):
    """``heading_window(...).best_heading_rad`` for arrays, and where it is defined (off the pole)."""
    dx, dy = x - frame.origin_x_m, y - frame.origin_y_m
    zx = dx * frame.factor_re_per_m - dy * frame.factor_im_per_m
    zy = dx * frame.factor_im_per_m + dy * frame.factor_re_per_m
    inv_a = 1.0 / law.alpha
    ok = (zx + inv_a) ** 2 + zy * zy >= POLE_DISTANCE_ORBIT_RADII**2
    t = transformed(frame, law, x, y, frame.cos_rotation, -frame.sin_rotation)
    w_re, w_im = -law.sigma * t.heading_im, law.sigma * t.heading_re
    c = np.arctan2(t.rho_re * w_im - t.rho_im * w_re, t.rho_re * w_re + t.rho_im * w_im)
    best = np.where((t.rho_re == 0.0) & (t.rho_im == 0.0), 0.0, wrap(math.pi - c))
    return best, ok


def saturate(speed, omega, half_sep, limit, strategy: str, unlimited: bool = False) -> WheelSpeeds:
    """``wheels.saturate`` for arrays; ``unlimited``: no run has a wheel limit."""
    half = half_sep * omega
    v_left, v_right = speed - half, speed + half
    if unlimited:
        return WheelSpeeds(v_left, v_right, np.zeros(v_left.shape, dtype=bool))
    saturated = ~((np.abs(v_left) <= limit) & (np.abs(v_right) <= limit))
    if not saturated.any():
        return WheelSpeeds(v_left, v_right, saturated)
    if strategy == "clip":
        new_left, new_right = np.clip(v_left, -limit, limit), np.clip(v_right, -limit, limit)
    elif strategy == "scale":
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = limit / np.maximum(np.abs(v_left), np.abs(v_right))
        new_left, new_right = v_left * factor, v_right * factor
    else:
        clipped = np.clip(half, -limit, limit)
        fwd = np.copysign(np.minimum(np.abs(speed), limit - np.abs(clipped)), speed)
        new_left, new_right = fwd - clipped, fwd + clipped
    return WheelSpeeds(
        np.where(saturated, new_left, v_left), np.where(saturated, new_right, v_right), saturated
    )


def arc(x, y, h, sin_h, cos_h, speed, omega, duration) -> Pose:
    """``kinematic.arc`` for arrays, the new heading wrapped to [-pi, pi) (sin and cos are
    cheaper there); ``sin_h`` and ``cos_h`` are those of ``h``."""
    turn = omega * duration
    h_new = wrap(h + turn)
    sin_new, cos_new = np.sin(h_new), np.cos(h_new)
    radius = speed / omega
    x_new = sin_new - sin_h
    x_new *= radius
    x_new += x
    y_new = cos_new - cos_h
    y_new *= radius
    np.subtract(y, y_new, out=y_new)
    np.abs(turn, out=turn)
    small = ~(turn > SMALL_TURN_RAD)
    if small.any():
        mid = h + 0.5 * (omega * duration)
        step = speed * duration
        x_new = np.where(small, x + step * np.cos(mid), x_new)
        y_new = np.where(small, y + step * np.sin(mid), y_new)
    return Pose(x_new, y_new, h_new, sin_new, cos_new)


def arc_pose(x, y, h, speed, omega, duration):
    """(x, y, heading) after :func:`arc` from poses without cached sine and cosine."""
    pose = arc(x, y, h, np.sin(h), np.cos(h), speed, omega, duration)
    return pose.x_m, pose.y_m, pose.heading_rad


def distance2(x, y, cx, cy):
    """|(x, y) - (cx, cy)|^2."""
    dx = x - cx
    dx *= dx
    dy = y - cy
    dy *= dy
    dx += dy
    return dx
