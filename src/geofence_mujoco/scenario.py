"""Scenario YAML, version 1: loading, ``--set`` overrides and validation.

Every section is a frozen dataclass whose fields carry their own check; the loader walks
the YAML mapping, rejects unknown keys with a "did you mean" suggestion and reports the
first bad value as one :class:`~geofence_mujoco.errors.ConfigError` naming the dotted field,
the value and what is allowed. YAML is read by :mod:`geofence_mujoco.yamlio` (YAML 1.2 core
schema, duplicate keys refused, size, depth and alias expansion bounded). Every number has
a range with a finite maximum (README "Safety of your files and input limits"). Units are
SI, angles are degrees in the file.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import numbers
import os
import re
import stat
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from geofence_mujoco import yamlio
from geofence_mujoco.control import DEFAULT_BARRIER_FLOOR, MAX_BARRIER_FLOOR, Direction, Law
from geofence_mujoco.errors import ConfigError, ModelError
from geofence_mujoco.geometry import Circle, GeofenceGeometry, Root
from geofence_mujoco.physics.layout import require_buildable
from geofence_mujoco.robots import DEFAULT_PRESET, PRESETS, Preset, RobotDimensions
from geofence_mujoco.wheels import Saturation

SCHEMA_VERSION = 1
AUTO = "auto"
"""The value of a key whose number the tool derives (``controller.kappa``, ``max_gain``)."""
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")
"""A scenario name (it becomes a folder name): matched whole, at most 100 characters."""
MAX_VIDEO_SIDE_PX = 3840
MIN_VIDEO_SIDE_PX = 64
MAX_COORDINATE_M = 1e6
"""Largest |x| or |y| of a centre or start [m]; geometry.py also checks the gap resolves."""
MIN_RADIUS_M, MAX_RADIUS_M = 1e-3, 1e4
"""Range of the orbit and fence radii [m]."""
MAX_SPEED_MPS = 100.0
"""Largest forward speed and finite wheel-speed limit [m/s]."""
MIN_LENGTH_M, MAX_LENGTH_M = 1e-3, 10.0
"""Range of the robot's wheel separation and wheel radius [m] (body radius: 0 to the maximum)."""
MAX_MASS_KG = 1000.0
"""Largest robot mass [kg]."""
MAX_GAIN = 1e6
"""Largest kappa [-] and baseline gain [1/m]."""
MAX_SEED = 2**63 - 1
MAX_LATENCY_STEPS = 100_000


# --- field checkers ---------------------------------------------------------------------


def _is_real(value: Any) -> bool:
    """A real number: Python's or numpy's ints and floats (``np.float32(0.5)``), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _is_integer(value: Any) -> bool:
    """An integer: Python's or numpy's (``np.int64(3)``), not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)


def _number(value: Any, path: str, what: str, allow_inf: bool = False) -> float:
    if not _is_real(value):
        raise ConfigError(path, value, f"must be {what}")
    try:
        x = float(value)
    except OverflowError:
        raise ConfigError(path, value, f"must be {what}") from None
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise ConfigError(path, value, f"must be {what}")
    return x


def _num(
    default: Any = dataclasses.MISSING,
    *,
    doc: str,
    gt: float | None = None,
    ge: float | None = None,
    le: float | None = None,
    unit: str = "",
    allow_inf: bool = False,
) -> Any:
    parts = []
    if gt is not None:
        parts.append(f"> {gt:g}")
    if ge is not None:
        parts.append(f">= {ge:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    what = (
        ("a number" if allow_inf else "a finite number")
        + (" " + " and ".join(parts) if parts else "")
        + (" or .inf" if allow_inf else "")
        + (f" [{unit}]" if unit else "")
        + (" or null (the preset's value)" if default is None else "")
    )

    def check(value: Any, path: str) -> float | None:
        if value is None and default is None:
            return None
        x = _number(value, path, what, allow_inf)
        if (
            (gt is not None and not x > gt)
            or (ge is not None and not x >= ge)
            or (le is not None and not x <= le and not (allow_inf and math.isinf(x)))
        ):
            raise ConfigError(path, value, f"must be {what}")
        return x

    return _spec(default, check, doc=doc, allowed=what, unit=unit)


def _num_or_auto(
    default: Any = dataclasses.MISSING, *, doc: str, gt: float, le: float, unit: str = ""
) -> Any:
    inner = _num(doc=doc, gt=gt, le=le, unit=unit).metadata
    number = inner["check"]

    def check(value: Any, path: str) -> float | str:
        if value == AUTO:
            return AUTO
        try:
            return number(value, path)
        except ConfigError as err:
            raise ConfigError(path, value, f"{err.allowed} or 'auto'") from None

    return _spec(default, check, doc=doc, allowed=f"{inner['allowed']} or auto", unit=unit)


def _int(default: Any = dataclasses.MISSING, *, doc: str, ge: int = 0, le: int, unit: str = "") -> Any:
    what = f"an integer >= {ge} and <= {le}"

    def check(value: Any, path: str) -> int:
        if not _is_integer(value) or not ge <= value <= le:
            raise ConfigError(path, value, f"must be {what}")
        return int(value)

    return _spec(default, check, doc=doc, allowed=what, unit=unit)


def _flag(default: Any = dataclasses.MISSING, *, doc: str) -> Any:
    def check(value: Any, path: str) -> bool:
        if not isinstance(value, bool):
            raise ConfigError(path, value, "must be true or false")
        return value

    return _spec(default, check, doc=doc, allowed="true or false")


def _choice(default: Any, kind: Any, *, doc: str) -> Any:
    """A field whose allowed values are the members of the ``Literal`` type ``kind``."""
    options = typing.get_args(kind)

    def check(value: Any, path: str) -> str:
        if value not in options:
            hint = did_you_mean(value, options) if isinstance(value, str) else ""
            raise ConfigError(path, value, f"must be one of {list(options)}{hint}")
        return value

    return _spec(default, check, doc=doc, allowed=" | ".join(options))


def _xy(default: Any = dataclasses.MISSING, *, doc: str) -> Any:
    what = f"a list of two finite numbers [x, y], each in [-{MAX_COORDINATE_M:g}, {MAX_COORDINATE_M:g}] [m]"

    def check(value: Any, path: str) -> tuple[float, float]:
        if not isinstance(value, list | tuple | np.ndarray) or len(value) != 2:
            raise ConfigError(path, value, f"must be {what}")
        xy = tuple(_number(v, path, what) for v in value)
        if any(abs(v) > MAX_COORDINATE_M for v in xy):
            raise ConfigError(path, value, f"must be {what}")
        return xy

    return _spec(default, check, doc=doc, allowed=what, unit="m")


def _name(default: Any = dataclasses.MISSING, *, doc: str) -> Any:
    what = (
        "a name of letters, digits, '_', '.', '-' (no spaces), starting with a letter or digit, "
        "at most 100 characters"
    )

    def check(value: Any, path: str) -> str:
        if not isinstance(value, str) or not NAME_PATTERN.fullmatch(value):
            raise ConfigError(path, value, f"must be {what}")
        return value

    return _spec(default, check, doc=doc, allowed=what)


def _path(default: Any = dataclasses.MISSING, *, doc: str) -> Any:
    what = (
        "a relative file path inside the run folder ending in .mp4, like 'videos/run.mp4' "
        "(no '..', no absolute path; empty for video.mp4; use --video to write elsewhere)"
    )

    def check(value: Any, path: str) -> str:
        if value == "":
            return value
        parts = value.split("/") if isinstance(value, str) else []
        if (
            not parts
            or not value.endswith(".mp4")
            or value.startswith("/")
            or any(p in ("", ".", "..") for p in parts)
            or not all(c.isprintable() and c != "\\" for c in value)
            or len(value) > 255
        ):
            raise ConfigError(path, value, f"must be {what}")
        return value

    return _spec(default, check, doc=doc, allowed=what)


def _spec(
    default: Any, check: typing.Callable[[Any, str], Any], *, doc: str, allowed: str, unit: str = ""
) -> Any:
    """A field with its check, its one-line description, allowed values and unit (the README's
    YAML reference is generated from these)."""
    return field(default=default, metadata={"check": check, "doc": doc, "allowed": allowed, "unit": unit})


def _section(default_factory: Any = None, *, doc: str) -> Any:
    meta = {"doc": doc}
    if default_factory is None:
        return field(metadata=meta)
    return field(default_factory=default_factory, metadata=meta)


SUGGESTION_CUTOFF = 0.6
"""Similarity (difflib ratio) above which a known name is suggested for a misspelt one [-]."""


def did_you_mean(word: str, options: typing.Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest option, or an empty string."""
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=SUGGESTION_CUTOFF)
    return f" (did you mean {close[0]!r}?)" if close else ""


def reject_unknown_keys(data: dict[str, Any], allowed: typing.Iterable[str], path: str = "") -> None:
    """Raise ConfigError at ``path.key`` for the first key of ``data`` not in ``allowed``."""
    allowed = list(allowed)
    for key in data:
        if key not in allowed:
            raise ConfigError(
                f"{path}.{key}" if path else str(key),
                data[key],
                f"unknown key; allowed: {allowed}{did_you_mean(str(key), allowed)}",
            )


# --- sections ---------------------------------------------------------------------------


class Section:
    """A scenario section that checks every field on construction.

    Each scalar field carries its check (``_num``, ``_choice``, ...), each nested section must
    be an instance of its class, so ``dataclasses.replace`` can no more build an invalid
    scenario than the YAML loader can. Every section class sits at one place in a scenario,
    :attr:`PATH`, so its errors name the dotted field (``robot.speed``) however it was built;
    :meth:`_validate` holds a section's checks across fields.
    """

    PATH: typing.ClassVar[str] = ""
    """Where the section sits in a scenario (``robot.start``); empty for the scenario itself."""

    def __post_init__(self) -> None:
        try:
            self._check_fields()
            self._validate()
        except ConfigError as err:
            raise err.prefixed(self.PATH) from None

    def _check_fields(self) -> None:
        hints = _type_hints(type(self))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            check = f.metadata.get("check")
            if check is not None:
                object.__setattr__(self, f.name, check(value, f.name))
                continue
            kind = hints[f.name]
            if dataclasses.is_dataclass(kind) and not isinstance(value, kind):
                raise ConfigError(f.name, value, f"must be a {kind.__name__} section")

    def _validate(self) -> None:
        """Checks that involve several fields (none by default)."""


@dataclass(frozen=True, kw_only=True)
class OrbitSpec(Section):
    """The desired circle C."""

    PATH: typing.ClassVar[str] = "geometry.orbit"

    center: tuple[float, float] = _xy(doc="centre of the desired orbit C")
    radius: float = _num(doc="radius r_d of C", ge=MIN_RADIUS_M, le=MAX_RADIUS_M, unit="m")
    direction: Direction = _choice("ccw", Direction, doc="circulation on C")


@dataclass(frozen=True, kw_only=True)
class FenceSpec(Section):
    """The geofence C'."""

    PATH: typing.ClassVar[str] = "geometry.fence"

    center: tuple[float, float] = _xy(doc="centre of the geofence C' (not the orbit's)")
    radius: float = _num(doc="radius of C'; must enclose C", ge=MIN_RADIUS_M, le=MAX_RADIUS_M, unit="m")


@dataclass(frozen=True, kw_only=True)
class GeometrySpec(Section):
    """Orbit and fence in the world frame."""

    PATH: typing.ClassVar[str] = "geometry"

    orbit: OrbitSpec = _section(doc="the desired circle C")
    fence: FenceSpec = _section(doc="the geofence C'")


@dataclass(frozen=True, kw_only=True)
class StartSpec(Section):
    """Initial pose."""

    PATH: typing.ClassVar[str] = "robot.start"

    x: float = _num(doc="start x", ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M, unit="m")
    y: float = _num(doc="start y", ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M, unit="m")
    heading_deg: float = _num(doc="start heading, from +x", ge=-360.0, le=360.0, unit="deg")


DIMENSION_KEYS = {
    "wheel_radius": "wheel_radius_m",
    "wheel_separation": "wheel_separation_m",
    "body_radius": "body_radius_m",
    "mass": "mass_kg",
    "wheel_speed_limit": "wheel_speed_limit_mps",
}
"""``robot.*`` keys that override a preset's number -> the :class:`RobotDimensions` field."""


@dataclass(frozen=True, kw_only=True)
class RobotSpec(Section):
    """The robot and its drive: a preset (:mod:`geofence_mujoco.robots`) whose numbers any of
    the dimension keys override; :attr:`dimensions` holds the result."""

    PATH: typing.ClassVar[str] = "robot"

    start: StartSpec = _section(doc="initial pose (inside the fence)")
    speed: float = _num(doc="forward speed v, below the wheel limit", gt=0.0, le=MAX_SPEED_MPS, unit="m/s")
    preset: Preset = _choice(
        DEFAULT_PRESET, Preset, doc="robot model whose numbers the keys below default to"
    )
    wheel_speed_limit: float | None = _num(
        None,
        doc="per-wheel speed limit; .inf on the kinematic backend only",
        gt=0.0,
        le=MAX_SPEED_MPS,
        unit="m/s",
        allow_inf=True,
    )
    saturation: Saturation = _choice("clip", Saturation, doc="how wheel commands over the limit are cut")
    wheel_separation: float | None = _num(
        None, doc="d_w of eq. khepera", ge=MIN_LENGTH_M, le=MAX_LENGTH_M, unit="m"
    )
    wheel_radius: float | None = _num(
        None, doc="wheel radius; below the preset's body height", ge=MIN_LENGTH_M, le=MAX_LENGTH_M, unit="m"
    )
    body_radius: float | None = _num(
        None, doc="body disc, for body_contained", ge=MIN_LENGTH_M, le=MAX_LENGTH_M, unit="m"
    )
    mass: float | None = _num(None, doc="total mass (physics backend)", gt=0.0, le=MAX_MASS_KG, unit="kg")
    prealign: bool = _flag(False, doc="turn in place to a feasible heading first")

    def _validate(self) -> None:
        limit = self.dimensions.wheel_speed_limit_mps
        if self.speed >= limit:
            raise ConfigError(
                "speed",
                self.speed,
                f"must be below robot.wheel_speed_limit = {limit:g} m/s "
                "(otherwise both wheels saturate at every step)",
            )

    def resolved(self) -> dict[str, Any]:
        """The preset and the dimensions in force, as plain data (``summary.robot``)."""
        return {"preset": self.preset, **dataclasses.asdict(self.dimensions)}

    @functools.cached_property
    def dimensions(self) -> RobotDimensions:
        """The preset's numbers with this section's explicit values put in."""
        given = {dimension: getattr(self, key) for key, dimension in DIMENSION_KEYS.items()}
        try:
            return dataclasses.replace(
                PRESETS[self.preset], **{k: v for k, v in given.items() if v is not None}
            )
        except ModelError as err:
            key = next((k for k, d in DIMENSION_KEYS.items() if d == err.quantity), "preset")
            raise ConfigError(key, err.value, f"{err.reason} (robot.preset = {self.preset})") from None


@dataclass(frozen=True, kw_only=True)
class RobustSpec(Section):
    """The robust layer (module ``robust``); ``enabled: false`` runs the paper's law as printed."""

    PATH: typing.ClassVar[str] = "controller.robust"

    enabled: bool = _flag(True, doc="false: the paper's law exactly as printed")
    gain_cap: bool = _flag(True, doc="cap the barrier gain at max_gain")
    course_compensation: bool = _flag(True, doc="steer the velocity: online sideslip estimate")
    speed_feedback: bool = _flag(True, doc="evaluate the law at the encoder speed, not the nominal v")
    speed_ramp: bool = _flag(True, doc="raise the forward speed at half the drive's acceleration limit")
    latency_compensation: bool = _flag(True, doc="predict the pose over latency + half a hold")
    sampled_margin: bool = _flag(True, doc="tightened barrier delta' = delta_T - margin (feasible set too)")
    max_gain: float | str = _num_or_auto(
        AUTO, doc="the gain cap; auto: what the plant and the hold follow", gt=0.0, le=MAX_GAIN, unit="1/s"
    )


@dataclass(frozen=True, kw_only=True)
class ControllerSpec(Section):
    """The Möbius barrier law and its loop."""

    PATH: typing.ClassVar[str] = "controller"

    kappa: float | str = _num_or_auto(
        doc="barrier gain (transformed plane); auto: from the plant's gain limit", gt=0.0, le=MAX_GAIN
    )
    root: Root = _choice(
        "small", Root, doc="small: alpha_s (trajectory-constraining); large: alpha_l (obstacle-avoidance)"
    )
    rate_hz: float = _num(
        100.0, doc="measure-and-command rate, zero-order hold; divides 1/physics.timestep", ge=1.0,
        le=10000.0, unit="Hz",
    )  # fmt: skip
    law: Law = _choice("mobius", Law, doc="the Möbius law, or the barrier-free baseline")
    baseline_gain: float = _num(1.0, doc="k of the baseline law", gt=0.0, le=MAX_GAIN, unit="1/m")
    fence_margin: float = _num(
        0.0, doc="the controller uses a fence this much smaller", ge=0.0, le=MAX_RADIUS_M, unit="m"
    )
    barrier_floor: float = _num(
        DEFAULT_BARRIER_FLOOR,
        doc="floor of (delta^2 - |E|^2)/delta^2 outside the barrier",
        gt=0.0,
        le=MAX_BARRIER_FLOOR,
    )
    convergence_tol: float = _num(0.03, doc="for summary.converged", gt=0.0, le=MAX_RADIUS_M, unit="m")
    robust: RobustSpec = _section(RobustSpec, doc="the robust layer; all on by default")


@dataclass(frozen=True, kw_only=True)
class SensorsSpec(Section):
    """Pose measurement noise (motion-capture-like)."""

    PATH: typing.ClassVar[str] = "sensors"

    position_noise_std: float = _num(0.0, doc="per axis, on the measured pose", ge=0.0, le=1.0, unit="m")
    heading_noise_std_deg: float = _num(0.0, doc="on the measured heading", ge=0.0, le=90.0, unit="deg")
    seed: int = _int(0, doc="noise seed", le=MAX_SEED)
    latency_steps: int = _int(
        0, doc="the controller sees the pose of N control steps ago", le=MAX_LATENCY_STEPS, unit="steps"
    )


Camera = typing.Literal["top", "track"]
Layout = typing.Literal["single", "side_by_side", "pip"]
Quality = typing.Literal["fast", "high"]


@dataclass(frozen=True, kw_only=True)
class VideoSpec(Section):
    """MP4 output."""

    PATH: typing.ClassVar[str] = "video"

    enabled: bool = _flag(True, doc="write the MP4 (also --no-video)")
    fps: float = _num(30.0, doc="frame rate", ge=1.0, le=240.0, unit="frames/s")
    width: int = _int(1280, doc="even", ge=MIN_VIDEO_SIDE_PX, le=MAX_VIDEO_SIDE_PX, unit="px")
    height: int = _int(720, doc="even", ge=MIN_VIDEO_SIDE_PX, le=MAX_VIDEO_SIDE_PX, unit="px")
    camera: Camera = _choice("top", Camera, doc="top: fixed overhead; track: follows the robot")
    layout: Layout = _choice("single", Layout, doc="one view, two side by side, or picture-in-picture")
    quality: Quality = _choice("fast", Quality, doc="fast: no shadows or reflections; high: both")
    transformed_inset: bool = _flag(True, doc="inset of the transformed plane")
    path: str = _path("", doc="MP4 path inside the run folder; empty: video.mp4")

    def _validate(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if value % 2:
                raise ConfigError(
                    name,
                    value,
                    f"must be an even integer in [{MIN_VIDEO_SIDE_PX}, {MAX_VIDEO_SIDE_PX}] [px]",
                )


@dataclass(frozen=True, kw_only=True)
class PhysicsSpec(Section):
    """MuJoCo settings (physics backend only)."""

    PATH: typing.ClassVar[str] = "physics"

    timestep: float = _num(0.002, doc="MuJoCo timestep", ge=1e-6, le=0.01, unit="s")
    wall: bool = _flag(False, doc="a real wall on the fence (the robot can hit it)")
    start_at_speed: bool = _flag(
        False, doc="start rolling at robot.speed (the paper's unicycle); false: from rest, as a real robot"
    )


Backend = typing.Literal["physics", "kinematic"]
"""The plants: the MuJoCo robot, or the paper's ideal unicycle (eq. ``dyn``)."""


@dataclass(frozen=True, kw_only=True)
class Scenario(Section):
    """A whole scenario file (version 1)."""

    name: str = _name(doc="run folder name (the loader defaults it to the file name)")
    geometry: GeometrySpec = _section(doc="orbit and fence")
    robot: RobotSpec = _section(doc="the robot and its drive")
    controller: ControllerSpec = _section(doc="the law and its loop")
    backend: Backend = _choice(
        "physics", Backend, doc="physics: MuJoCo robot; kinematic: ideal unicycle (eq. dyn)"
    )
    duration: float = _num(doc="simulated time", gt=0.0, le=3600.0, unit="s")
    version: int = _int(SCHEMA_VERSION, doc="schema version", ge=SCHEMA_VERSION, le=SCHEMA_VERSION)
    sensors: SensorsSpec = _section(SensorsSpec, doc="pose measurement")
    video: VideoSpec = _section(VideoSpec, doc="MP4 output")
    physics: PhysicsSpec = _section(PhysicsSpec, doc="MuJoCo settings (physics backend only)")

    def _validate(self) -> None:
        if self.backend == "physics" and math.isinf(self.robot.dimensions.wheel_speed_limit_mps):
            raise ConfigError(
                "robot.wheel_speed_limit",
                self.robot.wheel_speed_limit,
                "must be finite on the physics backend (it is the actuators' control range)",
            )
        if self.backend == "physics":
            ratio = 1.0 / (self.controller.rate_hz * self.physics.timestep)
            if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
                raise ConfigError(
                    "controller.rate_hz",
                    self.controller.rate_hz,
                    f"must divide the physics rate 1/physics.timestep = {1.0 / self.physics.timestep:g} Hz",
                )
        if self.backend == "physics":
            self._require_buildable_robot()
        start = complex(self.robot.start.x, self.robot.start.y)
        fence = self.geometry.fence
        if abs(start - complex(*fence.center)) >= fence.radius:
            raise ConfigError(
                "robot.start",
                {"x": self.robot.start.x, "y": self.robot.start.y},
                f"must lie strictly inside the fence (centre {list(fence.center)}, "
                f"radius {fence.radius:g} m)",
            )
        if self.controller.fence_margin >= fence.radius:
            raise ConfigError(
                "controller.fence_margin",
                self.controller.fence_margin,
                f"must be smaller than geometry.fence.radius = {fence.radius:g} m",
            )
        _ = self.law_geometry
        self._require_body_inside()

    def _require_buildable_robot(self) -> None:
        """The generated MuJoCo robot must carry its wheels and stand on them (physics.layout)."""
        try:
            require_buildable(self.robot.dimensions)
        except ModelError as err:
            key = next(k for k, d in DIMENSION_KEYS.items() if d == err.quantity)
            raise ConfigError(
                f"robot.{key}", err.value, f"{err.reason} (robot.preset = {self.robot.preset})"
            ) from None

    def _require_body_inside(self) -> None:
        """The body disc must fit in the fence. (A start whose disc crosses the fence line is
        allowed: the run reports it as ``body_contained: false`` from the first step.)"""
        fence = self.geometry.fence
        body_m = self.robot.dimensions.body_radius_m
        if body_m >= fence.radius:
            raise ConfigError(
                "robot.body_radius",
                body_m,
                f"must be smaller than the fence's radius (centre {list(fence.center)}, "
                f"radius {fence.radius:g} m)",
            )

    @functools.cached_property
    def law_geometry(self) -> GeofenceGeometry:
        """The geometry the law uses (:func:`law_geometry`), built once: on construction,
        which is where it is checked."""
        return law_geometry(self)

    @property
    def control_period_s(self) -> float:
        """1 / controller.rate_hz [s]."""
        return 1.0 / self.controller.rate_hz

    @property
    def n_control_steps(self) -> int:
        """Number of control steps in ``duration``."""
        return max(1, round(self.duration * self.controller.rate_hz))

    def to_dict(self) -> dict[str, Any]:
        """The validated scenario as plain data (tuples become lists), e.g. for JSON."""
        return _plain(dataclasses.asdict(self))


MODEL_FIELDS = {
    "fence": "geometry.fence",
    "fence.center": "geometry.fence.center",
    "fence.radius": "geometry.fence.radius",
    "circles": "geometry",
    "root": "controller.root",
    "speed_mps": "robot.speed",
    "kappa": "controller.kappa",
    "direction": "geometry.orbit.direction",
    "barrier_floor": "controller.barrier_floor",
    "gain_per_m": "controller.baseline_gain",
    "strategy": "robot.saturation",
}
"""The scenario field of each quantity the maths layer names in a :class:`ModelError`."""


def config_error(err: ModelError) -> ConfigError:
    """The maths layer's ``err`` as a ConfigError naming the scenario field it came from."""
    field_path = MODEL_FIELDS.get(err.quantity or "", "scenario")
    return ConfigError(field_path, err.value, err.reason)


def law_geometry(scenario: Scenario) -> GeofenceGeometry:
    """The geometry the law uses: orbit, fence shrunk by ``controller.fence_margin``, root.

    Raises:
        ConfigError: the circles are not a pair the controller handles (named by field).
    """
    geo = scenario.geometry
    margin = scenario.controller.fence_margin
    orbit = Circle(geo.orbit.center, geo.orbit.radius)
    fence = Circle(geo.fence.center, geo.fence.radius - margin)
    try:
        geometry = GeofenceGeometry(orbit, fence, scenario.controller.root)
        geometry.require_fence_encloses_orbit()
    except ModelError as err:
        if margin == 0.0:
            raise config_error(err) from None
        raise ConfigError(
            "controller.fence_margin",
            margin,
            f"shrinks the fence to radius {fence.radius_m:g} m, which no longer fits around the "
            f"orbit ({err.reason})",
        ) from None
    return geometry


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


# --- loading ----------------------------------------------------------------------------


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _build(cls: type, data: Any, path: str) -> Any:
    """The section ``cls`` at ``path`` from its raw mapping; an empty section (YAML's null, a
    key with nothing under it) means every key at its default."""
    if data is None and path:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path or "scenario", data, "must be a mapping of keys to values")
    hints = _type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    reject_unknown_keys(data, sorted(fields), path)
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        where = f"{path}.{name}" if path else name
        kind = hints[name]
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(where, None, "is required but missing")
            if dataclasses.is_dataclass(kind):
                kwargs[name] = _build(kind, {}, where)
            continue
        kwargs[name] = _build(kind, data[name], where) if dataclasses.is_dataclass(kind) else data[name]
    return cls(**kwargs)


def parse_override(item: str, example: str = "robot.speed=0.3") -> tuple[str, Any]:
    """Split ``dotted.key=value`` and read the value as YAML (a plain string if it is not YAML).

    Raises:
        ConfigError: no ``=`` or no key, or a value that breaks the YAML limits of
            :mod:`geofence_mujoco.yamlio` (duplicate keys, out-of-range literals, size).
    """
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise ConfigError("--set", item, f"must look like key=value, e.g. {example}")
    try:
        value = yamlio.load(raw) if raw.strip() else ""
    except (yaml.constructor.ConstructorError, yamlio.YAMLLimitError) as err:
        raise ConfigError("--set", item, f"has an invalid value: {_yaml_problem(err)}") from None
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


def apply_overrides(
    data: dict[str, Any], overrides: typing.Iterable[str], argument: str | None = None
) -> dict[str, Any]:
    """Apply ``dotted.key=value`` strings (values parsed as YAML) to a raw scenario mapping.

    Args:
        argument: the name a malformed item is reported under, as ``argument[index]`` (the
            Python API's ``overrides``); None reports the item as ``--set`` does.
    """
    for index, item in enumerate(overrides):
        try:
            key, value = parse_override(item)
        except ConfigError as err:
            if argument is None:
                raise
            raise ConfigError(f"{argument}[{index}]", err.value, err.allowed) from None
        set_dotted(data, key, value)
    return data


def set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    """Set ``a.b.c`` in a raw scenario mapping, creating sections as needed."""
    parts = key.split(".")
    node = data
    for i, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(".".join(parts[: i + 1]), child, "is not a section; cannot set a key in it")
        node = child
    node[parts[-1]] = value


def _yaml_problem(err: yaml.YAMLError) -> str:
    mark = getattr(err, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    return f"{getattr(err, 'problem', None) or 'syntax error'}{where}"


def _read_regular_file(path: Path, limit: int) -> bytes:
    """Up to ``limit`` bytes of ``path``; ConfigError unless it is a regular file.

    The file is opened without blocking and checked on the open descriptor, so a FIFO with
    no writer (or a device, a folder) is refused at once instead of hanging the read.
    """
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        regular = stat.S_ISREG(os.fstat(fd).st_mode)
    except OSError:
        os.close(fd)
        raise
    if not regular:
        os.close(fd)
        raise ConfigError(
            "scenario", str(path), "is not a regular file (a folder, FIFO or device); give a YAML file"
        )
    with os.fdopen(fd, "rb") as fh:
        return fh.read(limit)


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping with :func:`yamlio.load`; ConfigError on a missing or bad file."""
    p = Path(path)
    try:
        raw = _read_regular_file(p, yamlio.MAX_INPUT_BYTES + 1)
        text = raw.decode("utf-8")
    except FileNotFoundError:
        raise ConfigError("scenario", str(p), "file not found") from None
    except ConfigError:
        raise
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise ConfigError("scenario", str(p), f"cannot be read ({err.__class__.__name__})") from None
    if len(raw) > yamlio.MAX_INPUT_BYTES:
        raise ConfigError("scenario", str(p), f"is larger than {yamlio.MAX_INPUT_BYTES} bytes; not read")
    try:
        data = yamlio.load(text)
    except yaml.YAMLError as err:
        raise ConfigError("scenario", str(p), f"is not valid YAML: {_yaml_problem(err)}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError("scenario", str(p), "must be a YAML mapping (key: value lines)")
    return data


def parse_scenario(data: dict[str, Any], default_name: str = "scenario") -> Scenario:
    """Validate a raw mapping into a :class:`Scenario`."""
    data = dict(data)
    data.setdefault("name", default_name)
    return _build(Scenario, data, "")


def load_scenario(path: str | Path, overrides: typing.Iterable[str] = ()) -> Scenario:
    """Read, override and validate a scenario file."""
    data = apply_overrides(read_yaml(path), overrides)
    return parse_scenario(data, default_name=Path(path).stem)
