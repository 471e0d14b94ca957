"""The robust layer: the Möbius law made to keep its promise in a sampled, slipping, lagging loop.

Pure numpy. The paper proves |E| < delta_T for the continuous-time ideal unicycle. The
physical loop differs from it in measured ways (README, "Containment in the physical loop"):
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
  delta' = delta_T - Delta, where Delta bounds how far the true |E| can be carried above the
  |E| the controller acts on: pose noise and the unmodelled turn-rate change over one hold,
  mapped through the Lipschitz constant of E over the barrier region (:func:`sampled_margin`).
  The law answers noise through a gain of at most g_max, i.e. it averages about 1 / (g_max h)
  samples, so white noise counts with a factor sqrt(g_max h) (1 without a gain cap).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

from geofence_mujoco.core.control import LawOutput, MobiusLaw
from geofence_mujoco.core.feasibility import wrap_angle
from geofence_mujoco.core.wheels import Drive, WheelCommand
from geofence_mujoco.loop.controller import Command, Pose
from geofence_mujoco.loop.kinematic import arc, carry_over_latency

NOISE_SIGMAS = 3.0
"""Pose noise is bounded by this many standard deviations per axis in the margin [-]."""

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
    """The sampled-data barrier margin Delta and its parts, all in units of |E|."""

    lipschitz: float
    """max |dE/dr| over |E| <= delta_T, per metre of position [1/m]."""
    noise_position: float
    noise_heading: float
    hold_heading: float
    latency: float
    total: float


def lipschitz_position(law: MobiusLaw) -> float:
    """max over the barrier region of |dE/dr| per metre of world position.

    With d = 1 + alpha z, |d rho/dz| = |alpha(1 - alpha^2)| / |d|^2 and |d gamma / dr| =
    2 |alpha| / |d|; on the image side |d| = |1 - alpha^2| / |rho - 1|, and |rho - 1| <=
    1 + |alpha| + delta_T inside |E| <= delta_T. Standard units are divided by r_d.
    """
    a = abs(law.geometry.alpha)
    span = 1.0 + a + law.delta_T
    per_std = (a * span * span + 2.0 * a * a * span) / abs(1.0 - a * a)
    return per_std / law.geometry.orbit.radius_m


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
    turn_rate_max_radps: float,
    max_gain_per_s: float = math.inf,
) -> MarginTerms:
    """Delta of delta' = delta_T - Delta (see the module docstring).

    Args:
        law: the law whose barrier is tightened.
        position_noise_std_m: per-axis pose noise [m].
        heading_noise_std_rad: heading noise [rad].
        hold_s: zero-order hold period [s].
        lag_s: time for the plant to follow a turn-rate step [s].
        turn_accel_max_radps2: largest turn-rate change per second the loop can see [rad/s^2].
        latency_s: sensor latency [s].
        latency_compensated: the pose is predicted over the latency, so only the unmodelled
            turn-rate change over it counts.
        turn_rate_max_radps: largest turn rate the wheels allow at the robot's speed [rad/s].
        max_gain_per_s: the barrier gain cap [1/s]; inf when there is none.
    """
    lip = lipschitz_position(law)
    sigma = abs(law.sigma)
    averaging = min(1.0, math.sqrt(max_gain_per_s * hold_s))
    noise_position = lip * NOISE_SIGMAS * averaging * math.sqrt(2.0) * position_noise_std_m
    noise_heading = sigma * NOISE_SIGMAS * averaging * heading_noise_std_rad
    horizon = hold_s + lag_s + (latency_s if latency_compensated else 0.0)
    hold_heading = sigma * 0.5 * turn_accel_max_radps2 * horizon * horizon
    latency = 0.0
    if not latency_compensated and latency_s > 0.0:
        latency = lip * law.speed_mps * latency_s + sigma * turn_rate_max_radps * latency_s
    total = noise_position + noise_heading + hold_heading + latency
    return MarginTerms(lip, noise_position, noise_heading, hold_heading, latency, total)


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
        omega = float(out.omega_radps)
        return Command(self.drive.command(self._speed_command(), omega), omega, bool(out.clamped))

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

    def _omega(self, x_m: float, y_m: float, heading_rad: float) -> LawOutput:
        """The law's turn rate for a measured pose, with the course and latency compensation."""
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
