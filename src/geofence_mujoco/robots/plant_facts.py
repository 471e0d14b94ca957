"""What the robust layer assumes about each backend's plant, with where each number comes from.

Pure Python (no MuJoCo). The physics numbers are per robot preset (``robot.preset``), measured
on the model generated from the preset's numbers (``geofence_mujoco.physics.robot``) with
``scripts/plant_identification.py``, which writes ``reports/plant_identification.json``
(``presets.<name>``); the README's diagnosis table shows what each one does to the closed loop.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from geofence_mujoco.errors import ConfigError
from geofence_mujoco.robots.presets import DEFAULT_PRESET, PRESET_NAMES

KHEPERA_WHEEL_ACCEL_MPS2 = 2.74
"""Wheel acceleration limit [m/s^2]: Webots ``Khepera4.proto`` motor ``acceleration 130.45``
rad/s^2 x 0.021 m; the model's actuator torque limit is sized to it (models/khepera4/README.md).
Measured on the generated model: 2.743 m/s^2 (pose site, 20 % to 80 % of a launch)."""

KHEPERA_TURN_LAG_S = 0.02
"""Time for the model's turn rate to reach a 1 rad/s step while rolling at 0.5 m/s [s]:
measured 0.97 rad/s after 20 ms (95 % first reached at 20 ms), then a damped overshoot
(1.25 rad/s at 60 ms)."""

KHEPERA_MAX_HEADING_GAIN_PER_S = 1.5
"""Heading-loop gain the model follows calmly [1/s], measured on the experiment geometry
(120 s runs, README "Containment in the physical loop"): without noise the loop starts to
limit-cycle between 6 and 8 1/s; with 2 mm / 0.5 deg motion-capture noise the residual orbit
error exceeds 1 cm from 2 1/s at v = 0.7 m/s (4.5 cm) and from 3 1/s at 0.5 m/s (5.0 cm),
and stays under 1 cm at 1.5 1/s for both."""

EPUCK_WHEEL_ACCEL_MPS2 = 2.76
"""e-puck wheel acceleration limit [m/s^2]: measured 2.759 m/s^2 on the generated model (its
torque limit scales the Khepera's with mass x wheel radius, so the design value is the
Khepera's 2.79 for half the mass per wheel)."""

EPUCK_TURN_LAG_S = 0.01
"""e-puck turn-rate lag [s]: 95 % of a 0.31 rad/s step at 0.079 m/s (the Khepera's step scaled
to the e-puck's wheel limit and separation) first reached after 6 ms, rounded up to the 10 ms
control period. The step then overshoots to 3.5 x (peak 1.11 rad/s at 40 ms, about 0.03 m/s
of wheel differential, the Khepera's tyre-contact yaw mode in absolute size) and settles in
about 0.8 s."""

EPUCK_MAX_HEADING_GAIN_PER_S = KHEPERA_MAX_HEADING_GAIN_PER_S
"""e-puck heading-loop gain [1/s]: not measured in closed loop. The Khepera's 1.5 1/s is kept:
its limit comes from motion-capture noise rather than the drive, and the e-puck's drive lags
less. A 120 s closed-loop gain scan at the scaled speed (0.079 m/s) could not decide it: the
law itself needs longer to converge there (the kinematic backend leaves 23 cm after 120 s too)."""

TURTLEBOT3_WHEEL_ACCEL_MPS2 = 2.75
"""TurtleBot3 Burger wheel acceleration limit [m/s^2]: measured 2.753 m/s^2 on the generated
model (torque limit scaled as for the e-puck)."""

TURTLEBOT3_TURN_LAG_S = 0.01
"""TurtleBot3 Burger turn-rate lag [s]: 95 % of a 0.18 rad/s step at 0.135 m/s first reached
after 10 ms; damped overshoot to 1.29 x at 60 ms, as the Khepera's."""

TURTLEBOT3_MAX_HEADING_GAIN_PER_S = KHEPERA_MAX_HEADING_GAIN_PER_S
"""TurtleBot3 Burger heading-loop gain [1/s]: not measured in closed loop; the Khepera's, for
the reasons given for the e-puck (its drive lags half as long as the Khepera's)."""


KHEPERA_SLIP_TIME_S = -0.0095
"""Khepera IV model's sideslip time [s]: -9.49 to -9.51 ms at every (v, omega) of
``scripts/plant_identification.py`` (``reports/plant_identification.json``)."""
EPUCK_SLIP_TIME_S = -0.0094
"""e-puck model's sideslip time [s]: -9.39 ms at every (v, omega) identified."""
TURTLEBOT3_SLIP_TIME_S = -0.0096
"""TurtleBot3 Burger model's sideslip time [s]: -9.63 ms at every (v, omega) identified."""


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
    slip_time_s: float
    """Identified tau_slip in course = heading + tau_slip x omega [s]; 0 for an ideal drive."""


class DriveFacts(NamedTuple):
    """A physics preset's measured drive: what :func:`plant_facts` builds its facts from."""

    wheel_accel_mps2: float
    """Wheel (and forward) acceleration limit [m/s^2]."""
    turn_lag_s: float
    """Turn-rate lag [s]."""
    max_heading_gain_per_s: float
    """Heading-loop gain the plant follows calmly [1/s]."""
    slip_time_s: float
    """Sideslip time tau_slip [s] (course - heading = tau_slip x omega)."""


PHYSICS_DRIVES: dict[str, DriveFacts] = {
    "khepera4": DriveFacts(
        KHEPERA_WHEEL_ACCEL_MPS2, KHEPERA_TURN_LAG_S, KHEPERA_MAX_HEADING_GAIN_PER_S, KHEPERA_SLIP_TIME_S
    ),
    "epuck": DriveFacts(
        EPUCK_WHEEL_ACCEL_MPS2, EPUCK_TURN_LAG_S, EPUCK_MAX_HEADING_GAIN_PER_S, EPUCK_SLIP_TIME_S
    ),
    "turtlebot3_burger": DriveFacts(
        TURTLEBOT3_WHEEL_ACCEL_MPS2,
        TURTLEBOT3_TURN_LAG_S,
        TURTLEBOT3_MAX_HEADING_GAIN_PER_S,
        TURTLEBOT3_SLIP_TIME_S,
    ),
}
"""Each robot preset's drive on the physics backend, keyed by preset name."""


def plant_facts(backend: str, wheel_separation_m: float, preset: str = DEFAULT_PRESET) -> PlantFacts:
    """The facts of the ``kinematic`` (ideal unicycle) or ``physics`` (MuJoCo robot) plant.

    Args:
        backend: ``kinematic`` or ``physics``.
        wheel_separation_m: The robot's wheel separation [m]: the turn-rate change the wheels'
            acceleration limit allows is 2 x accel / separation.
        preset: The robot preset whose measured drive the physics plant has.

    Raises:
        ConfigError: ``preset`` is not a preset name (physics backend only).
    """
    if backend == "kinematic":
        return PlantFacts(0.0, math.inf, math.inf, math.inf, 0.0)
    if preset not in PHYSICS_DRIVES:
        raise ConfigError("robot.preset", preset, f"must be one of {', '.join(PRESET_NAMES)}")
    drive = PHYSICS_DRIVES[preset]
    return PlantFacts(
        drive.turn_lag_s,
        2.0 * drive.wheel_accel_mps2 / wheel_separation_m,
        drive.max_heading_gain_per_s,
        drive.wheel_accel_mps2,
        drive.slip_time_s,
    )
