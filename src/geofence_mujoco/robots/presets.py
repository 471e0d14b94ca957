"""The robots the tool can simulate: each preset's numbers, with their sources.

Pure data (no MuJoCo). ``robot.preset`` in a scenario picks one; the scenario's explicit
``robot.*`` dimensions override it. :mod:`geofence_mujoco.physics.robot` builds the MJCF
robot from these numbers, and ``models/<preset>/README.md`` gives each number's source in a
table, Menagerie-style.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Literal, get_args

from geofence_mujoco.errors import ModelError

Preset = Literal["khepera4", "epuck", "turtlebot3_burger"]
"""The names accepted by ``robot.preset``."""

PRESET_NAMES: tuple[str, ...] = get_args(Preset)


@dataclass(frozen=True, kw_only=True)
class RobotDimensions:
    """A two-wheeled differential-drive robot: the numbers the wheel mapping, the containment
    judgement and the MJCF model need.

    Attributes:
        wheel_radius_m: wheel radius [m].
        wheel_separation_m: distance between the wheels' contact lines [m] (eq. ``khepera``).
        body_radius_m: radius of the disc that must stay inside the fence [m].
        body_height_m: height of the body's top above the floor [m].
        mass_kg: total mass [kg].
        wheel_speed_limit_mps: per-wheel rim-speed limit [m/s].
    """

    wheel_radius_m: float
    wheel_separation_m: float
    body_radius_m: float
    body_height_m: float
    mass_kg: float
    wheel_speed_limit_mps: float

    def __post_init__(self) -> None:
        for name in ("wheel_radius_m", "wheel_separation_m", "body_radius_m", "body_height_m", "mass_kg"):
            value = getattr(self, name)
            real = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if not (real and math.isfinite(value) and value > 0.0):
                raise ModelError("must be a finite number > 0", quantity=name, value=value)
        if not self.wheel_speed_limit_mps > 0.0:
            limit = self.wheel_speed_limit_mps
            raise ModelError("must be > 0", quantity="wheel_speed_limit_mps", value=limit)
        if self.wheel_radius_m >= self.body_height_m:
            raise ModelError(
                f"must be below the body height {self.body_height_m:g} m (the wheels sit inside the body)",
                quantity="wheel_radius_m",
                value=self.wheel_radius_m,
            )


PRESETS: dict[str, RobotDimensions] = {
    # K-Team Khepera IV: kb_khepera4.h (KH4_WHEELS_DISTANCE 105.4 mm), ARGoS kheperaiv_measures.cpp
    # (wheel radius 0.021, base radius 0.0704, top 0.0577), K-Team ("about 540 g"); the paper's
    # wheel-speed limit 0.814 m/s. Full table: models/khepera4/README.md.
    "khepera4": RobotDimensions(
        wheel_radius_m=0.021,
        wheel_separation_m=0.1054,
        body_radius_m=0.0704,
        body_height_m=0.0577,
        mass_kg=0.54,
        wheel_speed_limit_mps=0.814,
    ),
    # e-puck.org "Mechanics" (wheel diameter about 41 mm, wheel distance about 53 mm, about 1000
    # steps/s = one wheel turn per second: 2 pi x 0.0205 = 0.1288 m/s); Webots user guide e-puck
    # table (7.4 cm diameter, 4.5 cm high, 150 g). Table: models/epuck/README.md.
    "epuck": RobotDimensions(
        wheel_radius_m=0.0205,
        wheel_separation_m=0.053,
        body_radius_m=0.037,
        body_height_m=0.045,
        mass_kg=0.15,
        wheel_speed_limit_mps=0.1288,
    ),
    # ROBOTIS TurtleBot3 Burger: e-Manual "Specifications" (138 x 178 x 192 mm, 1 kg, 0.22 m/s),
    # turtlebot3_description URDF (wheel radius 0.033 m, wheels at y = +-0.08 m), TurtleBot3
    # navigation robot_radius 0.105 m. Table: models/turtlebot3_burger/README.md.
    "turtlebot3_burger": RobotDimensions(
        wheel_radius_m=0.033,
        wheel_separation_m=0.160,
        body_radius_m=0.105,
        body_height_m=0.192,
        mass_kg=1.0,
        wheel_speed_limit_mps=0.22,
    ),
}
"""Every preset's numbers (sources in ``models/<preset>/README.md``)."""

DEFAULT_PRESET: Preset = "khepera4"
