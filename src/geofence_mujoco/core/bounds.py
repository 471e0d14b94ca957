"""Post-design bounds of Theorem ``thm6`` for a given initial pose.

Pure numpy. With S(0) the barrier at the start, Theta = sqrt(1 - e^{-2 S(0)}), which
simplifies to |E(0)| / delta_T, and nu_{+-Theta} = |alpha| +- Theta delta_T for alpha_s
(``convex_combination_radii_positive`` / ``_negative``; roles swap for alpha_l).

Two details differ from the printed theorem, both deliberate:

* Where sigma divides, |sigma| is used: sigma < 0 for alpha_l and for clockwise motion, and
  a bound on |omega| must be positive.
* The printed denominators delta_T^2 (1 - Theta)^2 are kept as ``omega_max`` (the paper's
  bound); the derivation gives delta_T^2 - |E|^2 >= delta_T^2 (1 - Theta^2), a tighter but
  still valid bound, reported as ``omega_max_tight``.
"""

from __future__ import annotations

from typing import NamedTuple

from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.errors import ModelError


class Thm6Bounds(NamedTuple):
    """Bounds that hold for all t >= 0 under the continuous law (Theorem ``thm6``)."""

    theta_ratio: float
    """Theta = |E(0)| / delta_T, in [0, 1)."""
    error_abs_max: float
    """delta_T Theta (eq. ``strict_bound_error``)."""
    rho_abs_min: float
    """Lower end of eq. ``strict_bound_rho``."""
    rho_abs_max: float
    """Upper end of eq. ``strict_bound_rho``."""
    big_omega_max_radps: float
    """Bound on |Omega| (``stric_bound_Omega_1`` / ``_2``) [rad/s]."""
    omega_max_radps: float
    """Bound on |omega| as printed (``strict_bound_omega_1`` / ``_2``) [rad/s]."""
    omega_max_tight_radps: float
    """The same with (1 - Theta^2) in the denominator [rad/s]."""
    position_center_xy_m: tuple[float, float]
    """Centre of the disc of eq. ``r_bound_new`` (world frame) [m]."""
    position_radius_m: float
    """Radius of that disc [m]."""


def thm6_bounds(law: MobiusLaw, x_m: float, y_m: float, heading_rad: float) -> Thm6Bounds:
    """Evaluate Theorem ``thm6`` for a feasible start pose.

    For the robust layer's law the barrier term uses its delta' and is capped at its
    ``max_gain``; |E| and the position disc do not depend on the barrier.

    Raises:
        ValueError: the pose is not feasible (|E(0)| >= delta_T), where no bound exists.
    """
    g = law.geometry
    a = g.alpha
    delta = g.delta_T
    error0 = float(abs(law.transformed_state(x_m, y_m, heading_rad).error))
    if error0 >= delta:
        raise ModelError(
            f"|E(0)| = {error0:.6g} >= delta_T = {delta:.6g}: Theorem thm6 needs a feasible start"
        )
    theta_ratio = error0 / delta
    # nu_Theta, the bound that matters for the fence (upper for alpha_s, lower for alpha_l).
    nu = (1.0 - theta_ratio) * abs(a) + theta_ratio * g.fence_image_radius
    rho_min, rho_max = abs(a) - theta_ratio * delta, abs(a) + theta_ratio * delta
    sigma_abs = abs(law.sigma)
    speed_gain = law.speed_std / sigma_abs * abs(a / (1.0 - a * a))
    barrier_delta = law.barrier_delta
    if error0 >= barrier_delta:
        raise ModelError(
            f"|E(0)| = {error0:.6g} >= the robust barrier delta' = {barrier_delta:.6g}: "
            "Theorem thm6 needs a feasible start"
        )
    barrier_ratio = error0 / barrier_delta

    def barrier_term(denominator: float) -> float:
        gain = min(law.kappa / (barrier_delta * barrier_delta * denominator), law.max_gain)
        return gain * rho_max / sigma_abs

    loose, tight = (1.0 - barrier_ratio) ** 2, 1.0 - barrier_ratio**2
    big_omega_max = speed_gain * (1.0 + rho_max) ** 2 + barrier_term(loose)
    turn_part = speed_gain * ((1.0 + sigma_abs + rho_max) ** 2 - sigma_abs**2)
    center_std = -(a * a - nu * nu) / (a * (1.0 - nu * nu))
    radius_std = abs(nu * (1.0 - a * a) / (a * (1.0 - nu * nu)))
    center = g.frame.from_standard(complex(center_std))
    return Thm6Bounds(
        theta_ratio=theta_ratio,
        error_abs_max=delta * theta_ratio,
        rho_abs_min=rho_min,
        rho_abs_max=rho_max,
        big_omega_max_radps=big_omega_max,
        omega_max_radps=turn_part + barrier_term(loose),
        omega_max_tight_radps=turn_part + barrier_term(tight),
        position_center_xy_m=(center.real, center.imag),
        position_radius_m=radius_std * g.orbit.radius_m,
    )


def pole_distance_bound(alpha_abs: float, error_abs_max: float, pole_distance_max: float | None) -> float:
    """q >= |rho - 1| over |E| <= e: 1 + |alpha| + e (|rho| <= |alpha| + e), or the smaller
    ``pole_distance_max`` where the region is known to be smaller in position.

    rho = 1 is the image of the point at infinity (rho - 1 = (alpha^2 - 1) / (1 + alpha r),
    eq. ``position_trnsformed_plane``), so q is how far the region reaches from it: every rate
    of the law and the map's Lipschitz constant grow with q.
    """
    whole = 1.0 + alpha_abs + error_abs_max
    return whole if pole_distance_max is None else min(whole, pole_distance_max)


class RegionRates(NamedTuple):
    """Worst-case rates of the law's parts over the region |E| <= e (:func:`region_rates`).

    All in the transformed plane's standard units (lengths in orbit radii) except where a
    unit says otherwise.
    """

    error_abs_max: float
    """e, the |E| the region reaches."""
    rho_abs_max: float
    """|alpha| + e >= |rho| there (|rho| <= |E| + |sigma|)."""
    law_turn_rate_max_radps: float
    """|omega| the law may ask for there, with the gain at most ``gain_per_s`` (thm6's terms
    at Theta = 1) [rad/s]."""
    turn_rate_max_radps: float
    """|omega| the robot can have: the smaller of that and the wheels' range [rad/s]."""
    feedforward_rate_radps2: float
    """max |d/dt (|rho_dot| / sigma + chi_dot)| along the motion [rad/s^2]."""
    projection_rate_per_s: float
    """max |d/dt <E, e^{i gamma}>| along the motion [1/s]."""


def region_rates(
    law: MobiusLaw,
    error_abs_max: float,
    gain_per_s: float,
    wheel_turn_rate_max_radps: float,
    speed_change_per_s: float = 0.0,
    pole_distance_max: float | None = None,
) -> RegionRates:
    """Bound the law's turn rate and the rates of its parts over |E| <= ``error_abs_max``.

    Along the unicycle with any turn rate |omega| <= W (W = :attr:`RegionRates.turn_rate_max_radps`),
    with k = |alpha| v_std / |1 - alpha^2|, q = 1 + |alpha| + e >= |rho - 1| and the transformed
    heading rate |Omega| = |omega - chi_dot| <= W + 2 k q:

    * |rho_dot| = k |rho - 1|^2 <= k q^2 and |chi_dot| = 2 k |Im(e^{i gamma} conj(rho - 1))| <= 2 k q
      (eqs. ``transformed_speed_in_actual_plane_parameters``, ``chi_dot_final``);
    * d|rho_dot|/dt = 2 k Re(conj(rho - 1) rho_dot) <= 2 k^2 q^3, and
      d chi_dot/dt = 2 k Omega Re(e^{i gamma} conj(rho - 1)) <= 2 k |Omega| q;
      both scale with v, so a speed changing at rate v_dot / v adds (v_dot / v) times their size;
    * d<E, e^{i gamma}>/dt = |rho_dot| - Omega Im(conj(rho) e^{i gamma}) <= k q^2 + |Omega| |rho|.

    The law's own |omega| is at most |rho_dot| / |sigma| + |chi_dot| + g |<rho, e^{i gamma}>| /
    |sigma| with g <= ``gain_per_s``, and <rho, e^{i gamma}> = <E, e^{i gamma}> (the i sigma
    e^{i gamma} part of E is orthogonal to e^{i gamma}), so its size is at most e: thm6's terms
    at Theta = 1 with e in place of its |rho| bound. Each line is a worst case (triangle
    inequality); no line is statistical.

    Args:
        law: the law (its geometry, speed, sigma).
        error_abs_max: e, the largest |E| of the region (delta_T for the whole barrier).
        gain_per_s: the largest barrier gain g in force there [1/s].
        wheel_turn_rate_max_radps: the wheels' turn-rate range at the law's speed (inf: none) [rad/s].
        speed_change_per_s: the largest |v_dot| / v of the forward speed [1/s]; 0 at constant speed.
        pole_distance_max: a smaller bound on q = |rho - 1| where the region is known to be
            smaller than |E| <= e in position (the local margin, ``loop.local_margin``); the
            bounds are monotone in q, so any q that holds over the region keeps them worst cases.
    """
    a = abs(law.geometry.alpha)
    s = abs(law.sigma)
    k = a * law.speed_std / abs(1.0 - a * a)
    rho_max = a + error_abs_max
    q = pole_distance_bound(a, error_abs_max, pole_distance_max)
    feedforward = k * q * q / s + 2.0 * k * q
    law_turn = feedforward + gain_per_s * error_abs_max / s
    turn = min(law_turn, wheel_turn_rate_max_radps)
    big_omega = turn + 2.0 * k * q
    feedforward_rate = 2.0 * k * k * q**3 / s + 2.0 * k * big_omega * q + speed_change_per_s * feedforward
    projection_rate = k * q * q + big_omega * rho_max
    return RegionRates(error_abs_max, rho_max, law_turn, turn, feedforward_rate, projection_rate)
