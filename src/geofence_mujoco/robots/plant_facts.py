"""What the robust layer assumes about each backend's plant, with where each number comes from.

Pure Python (no MuJoCo). The physics numbers are per robot preset (``robot.preset``), measured
on the model generated from the preset's numbers (``geofence_mujoco.physics.robot``) by
``geofence-mujoco identify`` (:mod:`geofence_mujoco.physics.identify`;
``scripts/plant_identification.py`` writes every preset's into
``reports/plant_identification.json``, ``presets.<name>``); the README's diagnosis table shows
what each one does to the closed loop.

A robot whose dimensions differ from its preset's gets its own numbers in a *facts file*
(:func:`write_facts_file`, :func:`read_facts_file`): a small JSON object written by
``geofence-mujoco identify SCENARIO.yaml`` and named by a scenario's ``robot.plant_facts``.
"""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
from pathlib import Path
from typing import Any, NamedTuple

from geofence_mujoco.errors import ConfigError, OutputError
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
(120 s runs, docs/containment.md): without noise the loop starts to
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


def plant_facts(
    backend: str, wheel_separation_m: float, preset: str = DEFAULT_PRESET, drive: DriveFacts | None = None
) -> PlantFacts:
    """The facts of the ``kinematic`` (ideal unicycle) or ``physics`` (MuJoCo robot) plant.

    Args:
        backend: ``kinematic`` or ``physics``.
        wheel_separation_m: The robot's wheel separation [m]: the turn-rate change the wheels'
            acceleration limit allows is 2 x accel / separation.
        preset: The robot preset whose measured drive the physics plant has.
        drive: The physics plant's measured drive (a facts file's), used instead of the
            preset's; None for the preset's (:data:`PHYSICS_DRIVES`).

    Raises:
        ConfigError: ``preset`` is not a preset name (physics backend, no ``drive``).
    """
    if backend == "kinematic":
        return PlantFacts(0.0, math.inf, math.inf, math.inf, 0.0)
    if drive is None:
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


# --- the facts file ------------------------------------------------------------------------

FACTS_TOOL = "geofence-mujoco"
"""The ``tool`` of a facts file: how this tool recognises a file it wrote."""
FACTS_KIND = "plant_facts"
"""The ``kind`` of a facts file."""
FACTS_FORMAT = 1
"""The facts-file format this version writes and reads."""
MAX_FACTS_BYTES = 1 << 20
"""A facts file larger than this is not read [bytes]."""
DRIVE_RANGES: dict[str, tuple[float, float]] = {
    "wheel_accel_mps2": (1e-6, 1e4),
    "turn_lag_s": (0.0, 10.0),
    "max_heading_gain_per_s": (1e-6, 1e6),
    "slip_time_s": (-10.0, 10.0),
}
"""Each :class:`DriveFacts` field's accepted range in a facts file [its unit], bounds included:
wide enough for any robot, narrow enough to refuse a file whose numbers are not a drive's."""
DIMENSION_FIELDS = (
    "wheel_radius_m",
    "wheel_separation_m",
    "body_radius_m",
    "body_height_m",
    "mass_kg",
    "wheel_speed_limit_mps",
)
"""The robot dimensions a facts file records (those of ``RobotDimensions``)."""


class FactsFile(NamedTuple):
    """A facts file's content: the measured drive and the robot it was measured on."""

    drive: DriveFacts
    preset: str
    """The robot preset of the identified scenario (its model's layout and servo)."""
    dimensions: dict[str, float]
    """The dimensions in force when it was measured (:data:`DIMENSION_FIELDS`) [m, kg, m/s]."""
    versions: dict[str, str]
    """The package versions it was measured with (``geofence_mujoco.provenance.versions``)."""
    details: dict[str, Any]
    """What else the identification measured and how (plain data, not read by the tool)."""

    def to_dict(self) -> dict[str, Any]:
        """The file's JSON object."""
        return {
            "tool": FACTS_TOOL,
            "kind": FACTS_KIND,
            "format": FACTS_FORMAT,
            "preset": self.preset,
            "dimensions": dict(self.dimensions),
            "drive": self.drive._asdict(),
            "versions": dict(self.versions),
            "details": self.details,
        }


def read_facts_file(path: str | os.PathLike[str], field: str = "robot.plant_facts") -> FactsFile:
    """The facts file at ``path`` (written by :func:`write_facts_file`).

    Raises:
        ConfigError: naming ``field``, when the file is missing, not a regular file, too large,
            not this tool's facts file or holds a number out of :data:`DRIVE_RANGES`.
    """
    shown = os.fspath(path)
    data = _load_json(Path(shown), field, shown)
    if not isinstance(data, dict) or data.get("tool") != FACTS_TOOL or data.get("kind") != FACTS_KIND:
        raise ConfigError(field, shown, "is not a plant facts file (write one with geofence-mujoco identify)")
    if data.get("format") != FACTS_FORMAT:
        raise ConfigError(
            field, shown, f"has facts format {data.get('format')!r}; this version reads {FACTS_FORMAT}"
        )
    drive_data, dims = data.get("drive"), data.get("dimensions")
    if not isinstance(drive_data, dict) or not isinstance(dims, dict):
        raise ConfigError(field, shown, "lacks its 'drive' or 'dimensions' mapping")
    drive = DriveFacts(
        **{name: _ranged(drive_data, name, DRIVE_RANGES[name], field, shown) for name in DriveFacts._fields}
    )
    dimensions = {name: _ranged(dims, name, (0.0, math.inf), field, shown) for name in DIMENSION_FIELDS}
    preset = data.get("preset")
    if preset not in PRESET_NAMES:
        raise ConfigError(field, shown, f"names preset {preset!r}, not one of {', '.join(PRESET_NAMES)}")
    versions, details = data.get("versions"), data.get("details")
    return FactsFile(
        drive,
        preset,
        dimensions,
        versions if isinstance(versions, dict) else {},
        details if isinstance(details, dict) else {},
    )


def _load_json(path: Path, field: str, shown: str) -> Any:
    """The JSON value of a regular file of at most :data:`MAX_FACTS_BYTES` bytes."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise ConfigError(field, shown, "file not found (write it with geofence-mujoco identify)") from None
    except OSError as err:
        raise ConfigError(field, shown, f"cannot be read ({err.strerror or err})") from None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise ConfigError(field, shown, "is not a regular file (a folder, FIFO or device)")
        try:
            raw = fh.read(MAX_FACTS_BYTES + 1)
        except OSError as err:
            raise ConfigError(field, shown, f"cannot be read ({err.strerror or err})") from None
    if len(raw) > MAX_FACTS_BYTES:
        raise ConfigError(field, shown, f"is larger than {MAX_FACTS_BYTES} bytes; not read")
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise ConfigError(
            field, shown, "is not valid JSON (a plant facts file of geofence-mujoco identify)"
        ) from None


def _ranged(data: dict, name: str, bounds: tuple[float, float], field: str, shown: str) -> float:
    """``data[name]`` as a finite float in ``bounds`` (inclusive), else a ConfigError."""
    value = data.get(name)
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or not bounds[0] <= value <= bounds[1]:
        raise ConfigError(
            field, shown, f"has {name} = {value!r}; must be a number in [{bounds[0]:g}, {bounds[1]:g}]"
        )
    return float(value)


def written_by_this_tool(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a regular file holding a facts file of this tool (any format)."""
    try:
        data = _load_json(Path(path), "facts", os.fspath(path))
    except ConfigError:
        return False
    return isinstance(data, dict) and data.get("tool") == FACTS_TOOL and data.get("kind") == FACTS_KIND


def check_facts_destination(path: str | os.PathLike[str], flag: str = "--out") -> Path:
    """``path`` if a facts file may be written there: new, or a facts file this tool wrote.

    Raises:
        OutputError: an existing folder, link or file this tool did not write (never replaced),
            a name not ending in ``.json``, or a folder that does not exist or cannot be written.
    """
    shown = os.fspath(path)
    target = Path(shown)
    if target.suffix != ".json" or "\0" in shown:
        raise OutputError(flag, shown, "must be a file path ending in .json")
    if target.is_symlink() or (target.exists() and not target.is_file()):
        raise OutputError(flag, shown, "exists and is not a regular file; give a file name")
    if target.exists() and not written_by_this_tool(target):
        raise OutputError(
            flag, shown, "is an existing file this tool did not write; it is never replaced: give a new name"
        )
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(flag, shown, f"lies in {folder}, which is not an existing folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(flag, shown, f"cannot be written: no write permission in {folder}")
    return target


def write_facts_file(path: str | os.PathLike[str], facts: FactsFile, flag: str = "--out") -> Path:
    """Write ``facts`` to ``path`` atomically (a temporary file beside it, then a rename), after
    :func:`check_facts_destination`.

    Raises:
        OutputError: ``path`` may not or cannot be written (it is left as it was).
    """
    target = check_facts_destination(path, flag)
    text = json.dumps(facts.to_dict(), indent=1) + "\n"
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, target)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(flag, os.fspath(path), f"cannot be written ({err.strerror or err})") from None
    return target
