"""The robust layer's course estimate (``robust.CourseEstimator``) for every run of a chunk.

Each run keeps the ring of its last measured poses (the chord's ends) and of the running sum
of the turn rates it held (the chord's mean turn rate, ``latency`` steps old), and updates
its recursive least-squares slip estimate with exponential forgetting on its own law steps:
a run that is still pre-aligning neither measures nor holds for the estimator, as in the
scalar loop, where the controller is called only once the law drives. The arithmetic is the
scalar estimator's, operation for operation (``feasibility.wrap_angle`` on arrays, the turn
rates summed in the same order), so the estimate is the scalar one bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from geofence_mujoco.core.feasibility import wrap_angle
from geofence_mujoco.loop.robust import (
    COURSE_FORGETTING_S,
    COURSE_MIN_EXCITATION,
    COURSE_WINDOW_S,
    MAX_SLIP_TIME_S,
)


class CourseArrays:
    """Per-run slip estimates tau_slip [s] in course = heading + tau_slip x omega.

    Args:
        period_s: control period [s].
        latency_steps: sensor latency [control steps]: the chord ends that many steps ago.
        prior_tau_slip_s: per run, the plant's identified slip time, where the estimate starts [s].
    """

    def __init__(self, period_s: float, latency_steps: int, prior_tau_slip_s: np.ndarray) -> None:
        n_runs = prior_tau_slip_s.shape[0]
        self._n = max(2, round(COURSE_WINDOW_S / period_s))
        self._latency = latency_steps
        self._forget = math.exp(-period_s / COURSE_FORGETTING_S)
        self._runs = np.arange(n_runs)
        self._poses = np.zeros((self._n + 1, 3, n_runs))
        self._sums_len = self._n + latency_steps + 1
        self._sums = np.zeros((self._sums_len, n_runs))
        self._total = np.zeros(n_runs)
        self._count = np.zeros(n_runs, dtype=np.int64)
        """Law steps so far: poses measured and turn rates held, per run."""
        self._den = np.where(prior_tau_slip_s != 0.0, COURSE_MIN_EXCITATION, 0.0)
        self._num = prior_tau_slip_s * self._den
        self.tau_slip_s = prior_tau_slip_s.astype(float)

    def update(self, on: np.ndarray, x_m: np.ndarray, y_m: np.ndarray, heading_rad: np.ndarray) -> None:
        """Add the measured poses of the runs ``on`` (taken before this step's command)."""
        runs, count, n = self._runs[on], self._count[on], self._n
        poses = self._poses
        poses[count % (n + 1), 0, runs] = x_m[on]
        poses[count % (n + 1), 1, runs] = y_m[on]
        poses[count % (n + 1), 2, runs] = heading_rad[on]
        ready = count >= n + self._latency
        if not ready.any():
            return
        runs, count = runs[ready], count[ready]
        x, y, h = x_m[runs], y_m[runs], heading_rad[runs]
        first = (count - n) % (n + 1)
        x0, y0, h0 = poses[first, 0, runs], poses[first, 1, runs], poses[first, 2, runs]
        chord = np.arctan2(y - y0, x - x0)
        mean_heading = h0 + 0.5 * wrap_angle(h - h0)
        offset = wrap_angle(chord - mean_heading)
        sums, m = self._sums, self._sums_len
        omega = (sums[(count - self._latency) % m, runs] - sums[(count - n - self._latency) % m, runs]) / n
        num = self._forget * self._num[runs] + offset * omega
        den = self._forget * self._den[runs] + omega * omega
        self._num[runs], self._den[runs] = num, den
        excited = den >= COURSE_MIN_EXCITATION
        tau = np.clip(num[excited] / den[excited], -MAX_SLIP_TIME_S, MAX_SLIP_TIME_S)
        self.tau_slip_s[runs[excited]] = tau

    def applied(self, on: np.ndarray, omega_radps: np.ndarray) -> None:
        """Record the turn rates the runs ``on`` hold for the coming step [rad/s]."""
        runs = self._runs[on]
        self._total[runs] = self._total[runs] + omega_radps[on]
        self._count[runs] += 1
        self._sums[self._count[runs] % self._sums_len, runs] = self._total[runs]
