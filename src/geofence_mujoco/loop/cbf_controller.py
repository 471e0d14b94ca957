"""The CBF-QP comparison law in the closed loop, with the robust parts that transfer to it.

:class:`~geofence_mujoco.core.cbf.CbfLaw` is the field's standard safety filter (turning-circle
barrier, vector-field nominal, closed-form one-input QP). :class:`CbfController` drives it
through the same :class:`~geofence_mujoco.loop.controller.Controller` calls, wheels and
saturation as the Möbius law, and with ``controller.robust.enabled`` it takes the parts of the
robust layer (:mod:`geofence_mujoco.loop.robust`) that mean the same thing for a filter:

* **latency compensation**: the measured pose is carried over the latency along the sent
  commands (:func:`~geofence_mujoco.loop.kinematic.carry_over_latency`), then half a hold;
* **course compensation**: on a slipping plant, the filter is fed heading + tau_slip omega
  (the robust layer's :class:`~geofence_mujoco.loop.robust.CourseEstimator`);
* **speed feedback**: the nominal's feed-forward and the barrier's drift 2 v <q, u> are
  evaluated at the encoder speed;
* **speed ramp**: the forward-speed command rises at the Möbius law's ramp acceleration;
* **sampled margin**: the barrier is tightened to h_c >= h_margin (:func:`cbf_h_margin`);
* **gain cap**: it does not transfer as a cap on a barrier gain that grows without bound (the
  CBF's gains are constants); it maps to capping gamma and k_theta at the same gain limit,
  the heading-loop gain the plant and the hold follow calmly (the loop on h near the fence
  is first order at rate gamma, the course loop at rate k_theta).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from geofence_mujoco.core.cbf import (
    CbfLaw,
    CbfOutput,
    hold_drop_bound_m2,
    sampled_floor_m2,
    turn_rate_bound_radps,
)
from geofence_mujoco.loop.robust import NOISE_SIGMAS, RobustLaw, noise_averaging


class CbfMargin(NamedTuple):
    """The sampled-data tightening h_margin of the CBF law and its parts [m^2].

    ``total = hold + noise``: ``hold`` is worst case (a Lipschitz bound, any controller),
    ``noise`` is statistical (:data:`~geofence_mujoco.loop.robust.NOISE_SIGMAS` sigmas).
    """

    hold: float
    """``hold_drop_bound_m2`` over the command age: the most h_c can fall before a command acts
    (worst case) [m^2]."""
    noise: float
    """NOISE_SIGMAS std of the loop's answer to pose noise in h_c (statistical) [m^2]."""
    total: float
    """h_margin [m^2]."""
    room: float
    """The largest h_margin the orbit leaves: (R_f - rho)^2 - (|r_o - rho| + |c_o - c_f|)^2 [m^2]."""
    command_age_s: float
    """H = hold + plant lag (+ uncompensated latency): how old a pose can be while its command
    is in force [s]."""
    turn_rate_bound_radps: float
    """|omega| the filtered law may ask for on the safe set (``turn_rate_bound_radps``) [rad/s]."""
    sampled_floor: float
    """``sampled_floor_m2`` over one hold: how far h_c settles below h_margin in a zero-order
    hold with the constraint met at every sample (worst case; a figure, not added) [m^2]."""

    def to_dict(self) -> dict:
        """Plain data for ``summary.json`` and ``check --json``."""
        return self._asdict()


def margin_room_m2(law: CbfLaw) -> float:
    """(R_f - rho)^2 - (|r_o - rho| + |c_o - c_f|)^2: the largest h_margin for which the orbit,
    heading along it, stays in the safe set (``CbfLaw.__post_init__``) [m^2]."""
    offset_m = abs(law.orbit.center - law.fence.center)
    reach_m = abs(law.orbit.radius_m - law.turn_radius_m) + offset_m
    return (law.fence.radius_m - law.turn_radius_m) ** 2 - reach_m**2


def cbf_h_margin(
    law: CbfLaw,
    *,
    position_noise_std_m: float,
    heading_noise_std_rad: float,
    hold_s: float,
    lag_s: float,
    latency_s: float,
    latency_compensated: bool,
) -> CbfMargin:
    """h_margin of h_c >= h_margin for a sampled, lagging, noisy loop (terms in :class:`CbfMargin`).

    Hold (worst case): from a pose in the safe set the turning centre moves at most
    w = v + rho omega_b, so h_c falls by at most 2 (R_f - rho) w H + (w H)^2 over the age H of
    the oldest pose a command in force was computed from (``hold_drop_bound_m2``); H is the
    hold, the identified plant lag and any uncompensated latency.

    Noise (statistical): |grad_p h_c| = 2 |q| <= 2 (R_f - rho) and |dh_c/dtheta| =
    2 rho |<q, u>| <= 2 rho (R_f - rho), so a pose error (dp, dtheta) moves the h_c the filter
    sees by at most 2 (R_f - rho) (|dp . q/|q|| + rho |dtheta|): std 2 (R_f - rho)
    sqrt(sigma_p^2 + rho^2 sigma_theta^2) (per-axis position noise projected on q). The filter
    answers it through the first-order loop on h at rate gamma, so it counts with the robust
    layer's averaging factor sqrt(gamma h / (2 - gamma h)) (``noise_averaging``), times
    :data:`~geofence_mujoco.loop.robust.NOISE_SIGMAS`.
    """
    reach_m = law.fence.radius_m - law.turn_radius_m
    age_s = hold_s + lag_s + (0.0 if latency_compensated else latency_s)
    hold = hold_drop_bound_m2(law, age_s)
    std = 2.0 * reach_m * math.hypot(position_noise_std_m, law.turn_radius_m * heading_noise_std_rad)
    noise = NOISE_SIGMAS * noise_averaging(law.barrier_gain_per_s, hold_s) * std
    floor = sampled_floor_m2(law, hold_s) if law.barrier_gain_per_s * hold_s <= 1.0 else math.inf
    return CbfMargin(
        hold=hold,
        noise=noise,
        total=hold + noise,
        room=margin_room_m2(law),
        command_age_s=age_s,
        turn_rate_bound_radps=turn_rate_bound_radps(law),
        sampled_floor=floor,
    )


class CbfSetup(NamedTuple):
    """What the robust layer does for the CBF law, resolved to numbers (``summary.robust``)."""

    enabled: bool
    parts: dict[str, bool]
    """Each of :data:`~geofence_mujoco.loop.robust.ROBUST_PARTS`: on or off (module docstring)."""
    max_gain_per_s: float
    """The gain limit gamma and k_theta are capped at [1/s] (inf when the cap is off)."""
    barrier_gain_per_s: float
    """gamma in force (``controller.cbf.barrier_gain``, capped) [1/s]."""
    heading_gain_per_s: float
    """k_theta in force (``controller.cbf.heading_gain``, capped) [1/s]."""
    turn_radius_m: float
    """rho in force [m]."""
    omega_max_radps: float
    """The wheels' turn-rate range at robot.speed (inf: unlimited) [rad/s]."""
    guaranteed: bool
    """omega_max >= v / rho: the constraint is feasible on the whole safe set."""
    h_margin_m2: float
    """The sampled-data tightening in force [m^2] (0 without ``sampled_margin``)."""
    margin: CbfMargin | None

    def to_dict(self) -> dict:
        """Plain data for ``summary.json`` and ``check --json``."""
        return {
            "law": "cbf",
            "enabled": self.enabled,
            **self.parts,
            "max_gain_per_s": self.max_gain_per_s,
            "barrier_gain_per_s": self.barrier_gain_per_s,
            "heading_gain_per_s": self.heading_gain_per_s,
            "turn_radius_m": self.turn_radius_m,
            "omega_max_radps": self.omega_max_radps,
            "guaranteed": self.guaranteed,
            "h_margin_m2": self.h_margin_m2,
            "margin": self.margin.to_dict() if self.margin is not None else None,
        }


class FilterStep(NamedTuple):
    """What the filter saw and did at one law step (at the pose it acted on)."""

    h_m2: float
    active: bool
    conflict: bool
    constraint_a: float
    constraint_b: float
    omega_radps: float


class FilterStats(NamedTuple):
    """The filter's record over a run's law steps (the summary's ``cbf_*`` keys)."""

    steps: int
    active_steps: int
    conflict_steps: int
    min_h_m2: float | None
    """Smallest h_c the filter saw (at the pose it acted on) [m^2]; None without law steps."""

    @property
    def active_fraction(self) -> float | None:
        """Share of law steps where the constraint moved the command [-]."""
        return self.active_steps / self.steps if self.steps else None


@dataclass
class CbfController(RobustLaw):
    """The CBF-QP law as a :class:`~geofence_mujoco.loop.controller.Controller`; stateful, one per run.

    The robust layer's input side (:class:`~geofence_mujoco.loop.robust.RobustLaw`: encoder
    speed, ramp, course estimate, latency prediction, what was sent) around the filter instead
    of the Möbius law; ``clamped`` of a command is a conflict. Every law step's
    :class:`FilterStep` is kept in :attr:`record`.

    Attributes:
        law: the CBF law with the gains and h_margin in force (the other attributes are
            :class:`~geofence_mujoco.loop.robust.RobustLaw`'s).
    """

    law: CbfLaw
    record: list[FilterStep] = field(default_factory=list, init=False)

    def _observe(self, out: CbfOutput) -> None:
        """Keep the law step's filter figures."""
        self.record.append(
            FilterStep(
                float(out.h), bool(out.active), bool(out.conflict),
                float(out.constraint_a), float(out.constraint_b), float(out.omega_radps),
            )
        )  # fmt: skip

    def stats(self) -> FilterStats:
        """The filter's record so far, summed up."""
        if not self.record:
            return FilterStats(0, 0, 0, None)
        table = np.array([(s.h_m2, s.active, s.conflict) for s in self.record], dtype=float)
        return FilterStats(
            len(self.record), int(table[:, 1].sum()), int(table[:, 2].sum()), float(table[:, 0].min())
        )
