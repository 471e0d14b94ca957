"""What the robust layer assumes about each backend's plant, with where each number comes from.

Pure Python (no MuJoCo). The physics numbers were measured on ``models/khepera4`` with
``scripts/plant_identification.py``, which prints them; the README's diagnosis table shows
what each one does to the closed loop.
"""

from __future__ import annotations

import math
from typing import NamedTuple

KHEPERA_WHEEL_ACCEL_MPS2 = 2.74
"""Wheel acceleration limit [m/s^2]: Webots ``Khepera4.proto`` motor ``acceleration 130.45``
rad/s^2 x 0.021 m; the model's actuator torque limit is sized to it (models/khepera4/README.md)."""

KHEPERA_TURN_LAG_S = 0.02
"""Time for the model's turn rate to reach a 1 rad/s step while rolling at 0.5 m/s [s]:
measured 0.99 rad/s after 20 ms, then a damped overshoot (1.25 rad/s at 60 ms)."""

KHEPERA_MAX_HEADING_GAIN_PER_S = 1.5
"""Heading-loop gain the model follows calmly [1/s], measured on the experiment geometry
(120 s runs, README "Containment in the physical loop"): without noise the loop starts to
limit-cycle between 6 and 8 1/s; with 2 mm / 0.5 deg motion-capture noise the residual orbit
error exceeds 1 cm from 2 1/s at v = 0.7 m/s (4.5 cm) and from 3 1/s at 0.5 m/s (5.0 cm),
and stays under 1 cm at 1.5 1/s for both."""


class PlantFacts(NamedTuple):
    """The few plant properties the robust layer's margin and gain cap use."""

    lag_s: float
    """Time for the turn rate to follow a command step [s]."""
    turn_accel_max_radps2: float
    """Largest turn-rate change per second the drive can make [rad/s^2]; inf for an ideal drive."""
    max_heading_gain_per_s: float
    """Heading-loop gain the plant follows calmly [1/s]; inf for an ideal drive."""
    accel_max_mps2: float
    """Forward acceleration limit of the drive [m/s^2]; inf for an ideal drive."""


def plant_facts(backend: str, wheel_separation_m: float) -> PlantFacts:
    """The facts of the ``kinematic`` (ideal unicycle) or ``physics`` (MuJoCo Khepera) plant."""
    if backend == "kinematic":
        return PlantFacts(0.0, math.inf, math.inf, math.inf)
    return PlantFacts(
        KHEPERA_TURN_LAG_S,
        2.0 * KHEPERA_WHEEL_ACCEL_MPS2 / wheel_separation_m,
        KHEPERA_MAX_HEADING_GAIN_PER_S,
        KHEPERA_WHEEL_ACCEL_MPS2,
    )
