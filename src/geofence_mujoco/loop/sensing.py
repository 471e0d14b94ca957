"""The motion-capture-like pose sensor: seeded Gaussian noise and an optional latency.

Pure numpy. All noise is drawn up front from one ``numpy.random.Generator`` so that the
same seed gives the same measurements whatever the backend does between steps.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from geofence_mujoco.errors import ModelError


@dataclass(frozen=True)
class SensorModel:
    """Noise and delay of the pose measurement.

    Attributes:
        position_noise_std_m: standard deviation of the noise on x and on y [m].
        heading_noise_std_rad: standard deviation of the heading noise [rad].
        latency_steps: the controller sees the pose of this many control steps ago.
        seed: seed of the noise generator.
    """

    position_noise_std_m: float = 0.0
    heading_noise_std_rad: float = 0.0
    latency_steps: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("position_noise_std_m", "heading_noise_std_rad"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ModelError("must be a finite number >= 0", quantity=name, value=value)
        if self.latency_steps < 0:
            raise ModelError("must be an integer >= 0", quantity="latency_steps", value=self.latency_steps)


class PoseSensor:
    """Turns true poses into measured poses, one control step at a time."""

    def __init__(self, model: SensorModel, n_steps: int) -> None:
        rng = np.random.default_rng(model.seed)
        noise = rng.standard_normal((n_steps, 3))
        noise[:, :2] *= model.position_noise_std_m
        noise[:, 2] *= model.heading_noise_std_rad
        self._noise = noise.tolist()
        self._delay: deque[tuple[float, float, float]] = deque(maxlen=model.latency_steps + 1)

    def measure(self, step: int, x_m: float, y_m: float, heading_rad: float) -> tuple[float, float, float]:
        """The measured (x, y, heading) at control step ``step`` given the true pose now."""
        self._delay.append((x_m, y_m, heading_rad))
        x, y, heading = self._delay[0]
        dx, dy, dh = self._noise[step]
        return x + dx, y + dy, heading + dh
