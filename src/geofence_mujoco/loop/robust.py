"""The robust layer: the Möbius law made to keep its promise in a sampled, slipping, lagging loop.

Pure numpy. The paper proves |E| < delta_T for the continuous-time ideal unicycle. The
physical loop differs from it in measured ways (docs/containment.md):
the tyres slip sideways in proportion to the turn rate (course = heading + tau_slip x omega),
the turn rate answers a command with a lightly damped lag, the drive cannot turn while it
accelerates at its torque limit, the command is held for a control period, and the pose is
measured with noise and latency. The
layer has one part per cause, each on by default and each named in ``summary.json``:

* **Gain cap** (``max_gain``). Along the law, d|E|^2/dt = -2 g <E, e^{i gamma}>^2 with the
  barrier gain g = kappa / (delta^2 - |E|^2) (eqs. ``error_transformed_plane_dot``,
  ``control_law_transformed``). |E| is non-increasing for ANY g > 0, so capping g keeps the
  nominal guarantee while keeping the heading loop (whose gain is about g) slower than the
  plant. Without the cap the barrier gain grows without bound near |E| = delta_T, exactly where
  a lagging plant turns it into chatter and breaches.
* **Course compensation** (``course_compensation``). The controller steers the velocity, not
  the body: the course offset beta = tau_slip * omega is estimated online by recursive least
  squares from the chord of the measured path over :data:`COURSE_WINDOW_S`, and the law is fed
  heading + beta.
* **Speed feedback** (``speed_feedback``). The law's |rho_dot| and chi_dot assume the robot
  moves at v. From rest, or with a saturated or slipping wheel, it does not, and the surplus
  term pushes E along -e^{i gamma}, across the barrier from a start at rest at the window's
  edge (``test_launch_from_rest_at_the_window_edge_needs_speed_feedback_and_ramp``). The law
  is evaluated at the speed the wheel encoders report.
* **Speed ramp** (``speed_ramp``). From rest both wheel servos accelerate at their torque
  limit, so no torque is left for the difference that turns the robot: it drives straight
  at first whatever the law asks (``scripts/plant_identification.py``). The forward-speed command rises at
  :data:`RAMP_ACCEL_SHARE` of the drive's acceleration limit instead, keeping the rest for
  turning.
* **Latency and hold compensation** (``latency_compensation``). The measured pose is carried
  forward along the arc of the commands already sent, over the sensor latency plus half a
  hold period, so the law acts on the pose at the moment its command takes effect.
* **Sampled-data barrier margin** (``sampled_margin``). The law and the feasibility check use
  delta' = delta_T - Delta with Delta = hold + noise + latency: the worst-case rise of |E|
  within one hold window (:func:`window_rise_sq`, from the law's own rate bounds
  ``core.bounds.region_rates``), a 3-sigma allowance for the loop's answer to pose noise
  (:func:`noise_averaging`) and, without latency compensation, the worst-case travel during the
  latency. Which parts are bounds and which are statistical: docs/containment.md.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

from geofence_mujoco.core.bounds import RegionRates, pole_distance_bound, region_rates
from geofence_mujoco.core.control import LawOutput, MobiusLaw
from geofence_mujoco.core.feasibility import wrap_angle
from geofence_mujoco.core.wheels import Drive, WheelCommand
from geofence_mujoco.loop.controller import Command, Pose
from geofence_mujoco.loop.kinematic import arc, carry_over_latency

ROBUST_PARTS = (
    "gain_cap",
    "course_compensation",
    "speed_feedback",
    "speed_ramp",
    "latency_compensation",
    "sampled_margin",
)
"""The parts of the robust layer, as named in ``controller.robust`` and the summary (the CBF law
takes the same names: ``loop.cbf_controller``)."""

NOISE_SIGMAS = 3.0
"""The noise term covers this many standard deviations of the loop's answer to pose noise [-]:
a Gaussian exceeds it one-sided with probability 0.13 % at any one instant (statistical)."""

MAX_GAIN_HORIZON = 1.0
"""g H above which one sampled correction overshoots: the one-hold argument's condition [-]."""

COURSE_WINDOW_S = 0.5
"""Chord length of the course estimate, in time [s]; longer averages noise, shorter follows omega."""

COURSE_FORGETTING_S = 5.0
"""Memory of the recursive least-squares slip estimate [s]."""

COURSE_MIN_EXCITATION = 1.0
"""Forgetting-weighted sum of omega^2 [rad^2/s^2] before the slip estimate is used."""

MAX_SLIP_TIME_S = 0.05
"""Largest |tau_slip| the estimate may take [s]: 5x what the Khepera model shows."""

RAMP_ACCEL_SHARE = 0.5
"""Share of the wheel acceleration limit the forward-speed ramp uses [-]."""

HOLD_STABILITY_SHARE = 0.2
"""A sampled heading loop is kept below this share of its stability limit, K h = 2 [-]."""


class MarginTerms(NamedTuple):
    """The sampled-data barrier margin Delta and its parts, all in units of |E| (standard units).

    ``total = hold + noise + latency``; ``noise_position`` and ``noise_heading`` split ``noise``
    by their shares of its variance, so the four parts add up to the total.
    """

    lipschitz: float
    """max |dE/dr| over the region the bounds are taken over (|E| <= delta_T, or smaller:
    ``sampled_margin``'s ``error_abs_max`` and ``pole_distance_max``), per metre of position [1/m]."""
    noise_position: float
    noise_heading: float
    noise: float
    """NOISE_SIGMAS standard deviations of the loop's answer to pose noise (statistical)."""
    hold: float
    """How far |E| can rise over one hold window, with the plant lag (worst case)."""
    latency: float
    """Uncompensated latency: the pose is that much old (worst case)."""
    total: float
    turn_rate_max_radps: float
    """The turn rate the robot can have: the law's bound with the gain in force, or the wheels'."""
    law_turn_rate_max_radps: float
    """The turn rate the law may ask for over |E| <= delta_T with that gain [rad/s]."""
    wheel_turn_rate_max_radps: float
    """The wheels' turn-rate range at the law's speed (inf without a limit) [rad/s]."""
    feedforward_rate_radps2: float
    """max |d/dt (|rho_dot| / sigma + chi_dot)|: what the held command misses per second."""
    gain_per_s: float
    """The largest barrier gain in force, g (the cap, or kappa / (floor delta^2) without one)."""
    command_age_s: float
    """H = plant lag (or a command step at the drive's turn-acceleration limit, if longer; plus
    uncompensated latency) + hold: the age of the oldest pose a command in force was computed
    from [s]."""
    gain_horizon: float
    """g H: the one-hold argument needs it at most :data:`MAX_GAIN_HORIZON`."""

    @property
    def condition_holds(self) -> bool:
        """g H <= :data:`MAX_GAIN_HORIZON`: the sampled law does not overshoot (module docstring)."""
        return self.gain_horizon <= MAX_GAIN_HORIZON

    @property
    def fits_wheels(self) -> bool:
        """The law's turn rate fits the wheels: no saturation, which the argument does not cover."""
        return self.law_turn_rate_max_radps <= self.wheel_turn_rate_max_radps

    def shares(self) -> dict[str, float]:
        """Each part's share of the total [-] (empty for a zero margin)."""
        parts = {
            "hold": self.hold,
            "noise_position": self.noise_position,
            "noise_heading": self.noise_heading,
            "latency": self.latency,
        }
        if not math.isfinite(self.total):
            return {k: float(math.isinf(v)) for k, v in parts.items()}
        return {k: v / self.total for k, v in parts.items()} if self.total > 0.0 else {}

    def to_dict(self) -> dict:
        """Plain data for ``summary.json`` and ``check --json``."""
        return {
            **self._asdict(),
            "condition_holds": self.condition_holds,
            "fits_wheels": self.fits_wheels,
            "shares": self.shares(),
        }


def lipschitz_position(
    law: MobiusLaw, error_abs_max: float | None = None, pole_distance_max: float | None = None
) -> float:
    """max of |dE/dr| per metre of world position over |E| <= ``error_abs_max`` (delta_T).

    With d = 1 + alpha z, |d rho/dz| = |alpha(1 - alpha^2)| / |d|^2 and |d gamma / dr| =
    2 |alpha| / |d|; on the image side |d| = |1 - alpha^2| / |rho - 1|, and |rho - 1| <=
    1 + |alpha| + e inside |E| <= e, or ``pole_distance_max`` where the region is smaller
    (``core.bounds.pole_distance_bound``). Standard units are divided by r_d.
    """
    a = abs(law.geometry.alpha)
    error = law.delta_T if error_abs_max is None else error_abs_max
    span = pole_distance_bound(a, error, pole_distance_max)
    per_std = (a * span * span + 2.0 * a * a * span) / abs(1.0 - a * a)
    return per_std / law.geometry.orbit.radius_m


def noise_averaging(gain_per_s: float, hold_s: float) -> float:
    """Std of the loop's answer to white pose noise, per unit of the noise's own std [-].

    Near the barrier the law moves |E| like the sampled first-order loop e_{k+1} = (1 - g h)
    e_k + g h n_k (eq. ``error_transformed_plane_dot``, gain g along e^{i gamma}); for white
    n_k its stationary std is sqrt(g h / (2 - g h)) times the noise's, up to 1 at g h = 1.
    Past g h = 1 the loop follows each sample in full: 1.
    """
    gh = gain_per_s * hold_s
    return math.sqrt(gh / (2.0 - gh)) if gh < 1.0 else 1.0


def sampled_margin(
    law: MobiusLaw,
    *,
    position_noise_std_m: float,
    heading_noise_std_rad: float,
    hold_s: float,
    lag_s: float,
    turn_accel_max_radps2: float,
    latency_s: float,
    latency_compensated: bool,
    wheel_turn_rate_max_radps: float,
    gain_per_s: float,
    speed_change_per_s: float = 0.0,
    error_abs_max: float | None = None,
    pole_distance_max: float | None = None,
) -> MarginTerms:
    """Delta of delta' = delta_T - Delta (see the module docstring and docs/containment.md).

    Args:
        law: the law whose barrier is tightened (its geometry, speed and direction).
        position_noise_std_m: per-axis pose noise [m].
        heading_noise_std_rad: heading noise [rad].
        hold_s: zero-order hold period h [s].
        lag_s: time for the plant to follow a turn-rate step [s].
        turn_accel_max_radps2: the drive's turn-acceleration limit (inf: ideal drive) [rad/s^2].
        latency_s: sensor latency [s].
        latency_compensated: the pose is predicted over the latency (the prediction horizon
            joins the hold); otherwise the pose is that old (the latency term).
        wheel_turn_rate_max_radps: the wheels' turn-rate range at the law's speed (inf: none) [rad/s].
        gain_per_s: the largest barrier gain in force [1/s] (:func:`gain_in_force`).
        speed_change_per_s: the largest |v_dot| / v (the speed ramp) [1/s].
        error_abs_max: the level e the bounds are taken over, |E| <= e, and that |E| must stay
            below (default delta_T, the whole barrier region; a smaller e is the margin of the
            sublevel set |E| <= e, for ``scripts/margin_acceptance.py``).
        pole_distance_max: the largest |rho - 1| of the region the robot can reach while the
            margin matters (the local margin, ``loop.local_margin``); default: the whole region.
    """
    delta = law.delta_T if error_abs_max is None else error_abs_max
    sigma = abs(law.sigma)
    rates = region_rates(
        law, delta, gain_per_s, wheel_turn_rate_max_radps, speed_change_per_s, pole_distance_max
    )
    lip = lipschitz_position(law, delta, pole_distance_max)
    command_rate = rates.feedforward_rate_radps2 + gain_per_s * rates.projection_rate_per_s / sigma
    step = min(2.0 * rates.turn_rate_max_radps, command_rate * hold_s)
    # The lag was identified on a turn-rate step of its own size; a larger step takes as long
    # as the drive's turn-acceleration limit needs for it.
    lag = max(lag_s, step / turn_accel_max_radps2 if math.isfinite(turn_accel_max_radps2) else 0.0)
    if not latency_compensated:
        lag += latency_s
    end = lag + hold_s
    rise2 = window_rise_sq(law, rates, gain_per_s, lag, hold_s)
    hold = _rise_in_error(delta, rise2)
    averaging = noise_averaging(gain_per_s, hold_s)
    std_position = lip * position_noise_std_m
    std_heading = sigma * heading_noise_std_rad
    std = math.hypot(std_position, std_heading)
    noise = NOISE_SIGMAS * averaging * std
    variance = std * std
    noise_position = noise * std_position**2 / variance if variance > 0.0 else 0.0
    latency = 0.0
    if not latency_compensated and latency_s > 0.0:
        latency = (lip * law.speed_mps + sigma * rates.turn_rate_max_radps) * latency_s
    total = hold + noise + latency
    return MarginTerms(
        lipschitz=lip,
        noise_position=noise_position,
        noise_heading=noise - noise_position,
        noise=noise,
        hold=hold,
        latency=latency,
        total=total,
        turn_rate_max_radps=rates.turn_rate_max_radps,
        law_turn_rate_max_radps=rates.law_turn_rate_max_radps,
        wheel_turn_rate_max_radps=wheel_turn_rate_max_radps,
        feedforward_rate_radps2=rates.feedforward_rate_radps2,
        gain_per_s=gain_per_s,
        command_age_s=end,
        gain_horizon=gain_per_s * end,
    )


def _rise_in_error(delta: float, rise2: float) -> float:
    """delta - sqrt(delta^2 - rise2): how far below delta |E| must be for |E|^2 to rise by
    rise2 and stay below delta (inf where no level is low enough)."""
    return delta - math.sqrt(delta * delta - rise2) if rise2 < delta * delta else math.inf


def window_rise_sq(
    law: MobiusLaw, rates: RegionRates, gain_per_s: float, age_s: float, hold_s: float
) -> float:
    """Worst-case rise of |E|^2 over one hold window whose command is ``age_s`` to ``age_s + h`` old.

    Exact along the unicycle with the command omega_j held: with s(t) = |rho_dot| + sigma
    chi_dot - sigma omega_j, E_dot = s e^{i gamma} and, since omega_j is the law at its pose,
    s(t) = sigma (ff(t) - ff_j) - g_j P_j, where ff = |rho_dot| / sigma + chi_dot and P =
    <E, e^{i gamma}> (eqs. ``error_transformed_plane_dot``, ``control_law_transformed``). So

        d|E|^2/dt = 2 sigma P (ff - ff_j) - 2 g_j P_j P.

    The first term is at most 2 e |sigma| Fdot u at command age u; the second is positive only
    where P changed sign since the command was computed, then |P_j| |P| <= (Pdot u)^2 / 4.
    Over ages [L, L + h]: e |sigma| Fdot ((L + h)^2 - L^2) + g Pdot^2 ((L + h)^3 - L^3) / 6.
    The barrier gain g(t) of the continuous law never enters: the held command does not
    follow it, which is why the knee of a capped gain costs nothing here.
    """
    end = age_s + hold_s
    e = rates.error_abs_max
    return (
        e * abs(law.sigma) * rates.feedforward_rate_radps2 * (end**2 - age_s**2)
        + gain_per_s * rates.projection_rate_per_s**2 * (end**3 - age_s**3) / 6.0
    )


def gain_in_force(max_gain_per_s: float, orbit_gain_per_s: float, barrier_floor: float) -> float:
    """The largest barrier gain the law can use [1/s]: its cap, or without a cap (inf) the
    gain at the barrier floor, (kappa / delta^2) / floor (``control`` module)."""
    return min(max_gain_per_s, orbit_gain_per_s / barrier_floor)


def hold_gain_limit(hold_s: float, latency_steps: int) -> float:
    """Largest heading-loop gain a zero-order hold with latency follows calmly [1/s]."""
    return HOLD_STABILITY_SHARE * 2.0 / (hold_s * (1 + latency_steps))


def auto_kappa(max_gain_per_s: float, barrier_delta: float) -> float:
    """kappa whose barrier gain kappa / delta'^2 at the orbit is half the cap."""
    return 0.5 * max_gain_per_s * barrier_delta * barrier_delta


class CourseEstimator:
    """Online estimate of tau_slip in course = heading + tau_slip * omega.

    Each step compares the chord of the measured path over :data:`COURSE_WINDOW_S` with the
    mean heading at its ends (exact for a circular arc) and regresses that offset on the mean
    commanded turn rate over the chord, with exponential forgetting. With a sensor latency of
    L steps the chord ends L steps ago, and so do the turn rates it is regressed on.

    ``prior_tau_slip_s`` (the plant's identified slip time) is where the estimate starts, held
    with the weight of :data:`COURSE_MIN_EXCITATION`: without it the first seconds run on
    tau_slip = 0, and from a start at the edge of the robust window that unlearned sideslip
    carried the true |E| to 1.006 delta_T under physics (0.999 with the prior).
    """

    def __init__(self, period_s: float, latency_steps: int = 0, prior_tau_slip_s: float = 0.0) -> None:
        self._n = max(2, round(COURSE_WINDOW_S / period_s))
        self._latency = latency_steps
        self._forget = math.exp(-period_s / COURSE_FORGETTING_S)
        self._poses: deque[tuple[float, float, float]] = deque(maxlen=self._n + 1)
        self._omega_sums: deque[float] = deque([0.0], maxlen=self._n + latency_steps + 1)
        self._den = COURSE_MIN_EXCITATION if prior_tau_slip_s else 0.0
        self._num = prior_tau_slip_s * self._den
        self.tau_slip_s = prior_tau_slip_s

    def update(self, x_m: float, y_m: float, heading_rad: float) -> None:
        """Add a measured pose (taken before this step's command)."""
        self._poses.append((x_m, y_m, heading_rad))
        if len(self._poses) <= self._n or len(self._omega_sums) <= self._n + self._latency:
            return
        x0, y0, h0 = self._poses[0]
        chord = math.atan2(y_m - y0, x_m - x0)
        mean_heading = h0 + 0.5 * wrap_angle(heading_rad - h0)
        offset = wrap_angle(chord - mean_heading)
        omega = (self._omega_sums[self._n] - self._omega_sums[0]) / self._n
        self._num = self._forget * self._num + offset * omega
        self._den = self._forget * self._den + omega * omega
        if self._den >= COURSE_MIN_EXCITATION:
            tau = self._num / self._den
            self.tau_slip_s = max(-MAX_SLIP_TIME_S, min(MAX_SLIP_TIME_S, tau))

    def applied(self, omega_radps: float) -> None:
        """Record the turn rate commanded for the coming hold."""
        self._omega_sums.append(self._omega_sums[-1] + omega_radps)


@dataclass
class RobustLaw:
    """The Möbius law behind the robust layer, as a :class:`~geofence_mujoco.loop.controller.Controller`;
    stateful, one per run.

    Each :meth:`command` takes the encoders' forward speed (the ramp starts from it and, with
    ``speed_feedback``, the law is evaluated at it), feeds the course estimate, predicts the
    measured pose over the latency, evaluates the law and saturates the command; :meth:`sent`
    records the body twist actually held, which the prediction and the estimate follow.

    Attributes:
        law: the Möbius law with the tightened barrier and the gain cap already set
            (``barrier_radius``, ``max_gain``).
        drive: the wheels the command is saturated for.
        period_s: control period [s].
        latency_steps: sensor latency [control steps].
        course_compensation: feed the law the estimated course instead of the heading.
        latency_compensation: predict the pose over latency plus half a hold.
        speed_feedback: evaluate the law at the encoder speed.
        ramp_accel_mps2: forward acceleration of the speed ramp [m/s^2]; inf for none.
        prior_tau_slip_s: the plant's identified slip time, where the course estimate starts [s].
    """

    law: MobiusLaw
    drive: Drive
    period_s: float
    latency_steps: int
    course_compensation: bool
    latency_compensation: bool
    speed_feedback: bool
    ramp_accel_mps2: float = math.inf
    prior_tau_slip_s: float = 0.0

    def __post_init__(self) -> None:
        self.course = CourseEstimator(self.period_s, self.latency_steps, self.prior_tau_slip_s)
        self._history: deque[tuple[float, float]] = deque(maxlen=self.latency_steps + 1)
        self._speed_mps = self.law.speed_mps
        self._omega_radps = 0.0
        self._measured_speed_mps = self.law.speed_mps

    @property
    def course_tau_slip_s(self) -> float | None:
        """The course estimate's slip time [s]; None without course compensation."""
        return self.course.tau_slip_s if self.course_compensation else None

    def command(self, measured_pose: Pose, encoder_speeds: tuple[float, float] | None) -> Command:
        """The saturated command for a measured pose; the caller reports what it sent with :meth:`sent`."""
        if encoder_speeds is not None:
            self._measured_speed_mps = 0.5 * (encoder_speeds[0] + encoder_speeds[1])
        out = self._omega(*measured_pose)
        self._observe(out)
        omega = float(out.omega_radps)
        return Command(self.drive.command(self._speed_command(), omega), omega, bool(out.clamped))

    def _observe(self, out: LawOutput) -> None:
        """What a subclass keeps of each law step (nothing here)."""

    def sent(self, wheels: WheelCommand) -> None:
        """The wheel command actually held for the coming control period (after saturation)."""
        speed_mps, omega_radps = self.drive.twist(wheels)
        self._speed_mps, self._omega_radps = speed_mps, omega_radps
        self._history.append((speed_mps, omega_radps))
        self.course.applied(omega_radps)

    def _speed_command(self) -> float:
        """The forward speed to command this step: v, reached along the ramp [m/s]."""
        ramp = self._measured_speed_mps + self.ramp_accel_mps2 * self.period_s
        return min(self.law.speed_mps, ramp)

    def _omega(self, x_m: float, y_m: float, heading_rad: float):
        """The law's output for a measured pose, with the course and latency compensation (a
        :class:`LawOutput` for the Möbius law, or whatever the subclass's law returns)."""
        if self.course_compensation:
            self.course.update(x_m, y_m, heading_rad)
        if self.latency_compensation:
            x_m, y_m, heading_rad = self._predict(x_m, y_m, heading_rad)
        if self.course_compensation:
            heading_rad += self.course.tau_slip_s * self._omega_radps
        speed = self._measured_speed_mps if self.speed_feedback else None
        return self.law.omega(x_m, y_m, heading_rad, speed)

    def _predict(self, x_m: float, y_m: float, heading_rad: float) -> tuple[float, float, float]:
        """Carry the pose along the sent commands over the latency, then half a hold."""
        sent = list(self._history)[-self.latency_steps :] if self.latency_steps else []
        x_m, y_m, heading_rad = carry_over_latency(x_m, y_m, heading_rad, sent, self.period_s)
        return arc(x_m, y_m, heading_rad, self._speed_mps, self._omega_radps, 0.5 * self.period_s)
