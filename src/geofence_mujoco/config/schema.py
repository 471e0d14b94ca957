"""Scenario YAML, version 1: the schema, one frozen :class:`Section` per YAML section.

Units are SI, angles are degrees in the file. Every number has a range with a finite
maximum (docs/safety.md).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from dataclasses import dataclass
from typing import Any

from geofence_mujoco.config.fields import (
    AUTO,
    MAX_COORDINATE_M,
    Section,
    _spec,
    choice,
    flag,
    integer,
    name_text,
    num,
    num_or_auto,
    path_text,
    section,
    xy,
)
from geofence_mujoco.core.cbf import CbfLaw
from geofence_mujoco.core.control import DEFAULT_BARRIER_FLOOR, MAX_BARRIER_FLOOR, Direction, Law
from geofence_mujoco.core.geometry import Circle, GeofenceGeometry, Root
from geofence_mujoco.core.wheels import Saturation, turn_rate_range_radps
from geofence_mujoco.errors import ConfigError, ModelError
from geofence_mujoco.robots.layout import require_buildable
from geofence_mujoco.robots.plant_facts import DriveFacts, FactsFile, read_facts_file
from geofence_mujoco.robots.presets import DEFAULT_PRESET, PRESETS, Preset, RobotDimensions

SCHEMA_VERSION = 1
MAX_VIDEO_SIDE_PX = 3840
MIN_VIDEO_SIDE_PX = 64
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
MAX_SETTLE_S = 2.0
"""Longest physics.settle [s]: at the default timestep the robot is nearly still after 0.2 s."""
MAX_LATENCY_STEPS = 100_000


@dataclass(frozen=True, kw_only=True)
class OrbitSpec(Section):
    """The desired circle C."""

    PATH: typing.ClassVar[str] = "geometry.orbit"

    center: tuple[float, float] = xy(doc="centre of the desired orbit C")
    radius: float = num(doc="radius r_d of C", ge=MIN_RADIUS_M, le=MAX_RADIUS_M, unit="m")
    direction: Direction = choice("ccw", Direction, doc="circulation on C")


@dataclass(frozen=True, kw_only=True)
class FenceSpec(Section):
    """The geofence C'."""

    PATH: typing.ClassVar[str] = "geometry.fence"

    center: tuple[float, float] = xy(doc="centre of the geofence C' (not the orbit's)")
    radius: float = num(doc="radius of C'; must enclose C", ge=MIN_RADIUS_M, le=MAX_RADIUS_M, unit="m")


@dataclass(frozen=True, kw_only=True)
class GeometrySpec(Section):
    """Orbit and fence in the world frame."""

    PATH: typing.ClassVar[str] = "geometry"

    orbit: OrbitSpec = section(doc="the desired circle C")
    fence: FenceSpec = section(doc="the geofence C'")


@dataclass(frozen=True, kw_only=True)
class StartSpec(Section):
    """Initial pose."""

    PATH: typing.ClassVar[str] = "robot.start"

    x: float = num(doc="start x", ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M, unit="m")
    y: float = num(doc="start y", ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M, unit="m")
    heading_deg: float = num(doc="start heading, from +x", ge=-360.0, le=360.0, unit="deg")


DIMENSION_KEYS = {
    "wheel_radius": "wheel_radius_m",
    "wheel_separation": "wheel_separation_m",
    "body_radius": "body_radius_m",
    "mass": "mass_kg",
    "wheel_speed_limit": "wheel_speed_limit_mps",
}
"""``robot.*`` keys that override a preset's number -> the :class:`RobotDimensions` field."""


MAX_FACTS_PATH_CHARS = 4096
"""Longest ``robot.plant_facts`` path [characters] (Linux PATH_MAX)."""
FACTS_PATH_ALLOWED = "a file path (.json) written by geofence-mujoco identify, or null (the preset's facts)"


def _check_facts_path(value: Any, path: str) -> str | None:
    """``robot.plant_facts``: null or a non-empty printable path; the file itself is read by
    :attr:`RobotSpec.facts_file`."""
    if value is None:
        return None
    if (
        not isinstance(value, str)
        or not value
        or len(value) > MAX_FACTS_PATH_CHARS
        or not all(c.isprintable() for c in value)
    ):
        raise ConfigError(path, value, f"must be {FACTS_PATH_ALLOWED}")
    return value


@dataclass(frozen=True, kw_only=True)
class RobotSpec(Section):
    """The robot and its drive: a preset (:mod:`geofence_mujoco.robots.presets`) whose numbers any of
    the dimension keys override; :attr:`dimensions` holds the result."""

    PATH: typing.ClassVar[str] = "robot"

    start: StartSpec = section(doc="initial pose (inside the fence)")
    speed: float = num(doc="forward speed v, below the wheel limit", gt=0.0, le=MAX_SPEED_MPS, unit="m/s")
    preset: Preset = choice(DEFAULT_PRESET, Preset, doc="robot model whose numbers the keys below default to")
    wheel_speed_limit: float | None = num(
        None,
        doc="per-wheel speed limit; .inf on the kinematic backend only",
        gt=0.0,
        le=MAX_SPEED_MPS,
        unit="m/s",
        allow_inf=True,
    )
    saturation: Saturation = choice("clip", Saturation, doc="how wheel commands over the limit are cut")
    wheel_separation: float | None = num(
        None, doc="d_w of eq. khepera", ge=MIN_LENGTH_M, le=MAX_LENGTH_M, unit="m"
    )
    wheel_radius: float | None = num(
        None, doc="wheel radius; below the preset's body height", ge=MIN_LENGTH_M, le=MAX_LENGTH_M, unit="m"
    )
    body_radius: float | None = num(
        None, doc="body disc, for body_contained", ge=MIN_LENGTH_M, le=MAX_LENGTH_M, unit="m"
    )
    mass: float | None = num(None, doc="total mass (physics backend)", gt=0.0, le=MAX_MASS_KG, unit="kg")
    prealign: bool = flag(False, doc="turn in place to a feasible heading first")
    plant_facts: str | None = _spec(
        None,
        _check_facts_path,
        allowed=FACTS_PATH_ALLOWED,
        doc="facts file of geofence-mujoco identify (physics backend): the robust layer's drive "
        "numbers for these dimensions; relative to the scenario file's folder; null: the preset's",
    )

    def _validate(self) -> None:
        _ = self.drive_facts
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
    def facts_file(self) -> FactsFile | None:
        """The facts file named by ``plant_facts``, read once (on construction, where it is
        checked), or None when the key is null."""
        if self.plant_facts is None:
            return None
        return read_facts_file(self.plant_facts, field="plant_facts")

    @property
    def drive_facts(self) -> DriveFacts | None:
        """The measured drive of :attr:`facts_file`, or None (the preset's drive is used)."""
        return None if self.facts_file is None else self.facts_file.drive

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

    enabled: bool = flag(True, doc="false: the paper's law exactly as printed")
    gain_cap: bool = flag(True, doc="cap the barrier gain at max_gain")
    course_compensation: bool = flag(True, doc="steer the velocity: online sideslip estimate")
    speed_feedback: bool = flag(True, doc="evaluate the law at the encoder speed, not the nominal v")
    speed_ramp: bool = flag(True, doc="raise the forward speed at half the drive's acceleration limit")
    latency_compensation: bool = flag(True, doc="predict the pose over latency + half a hold")
    sampled_margin: bool = flag(True, doc="tightened barrier delta' = delta_T - margin (feasible set too)")
    local_margin: bool = flag(
        False,
        doc="where the global margin refuses a start, take its bounds over the start's nominal "
        "path instead (accepts more starts; the path's tube is measured, not a bound)",
    )
    max_gain: float | str = num_or_auto(
        AUTO, doc="the gain cap; auto: what the plant and the hold follow", gt=0.0, le=MAX_GAIN, unit="1/s"
    )


CBF_DEFAULT_BARRIER_GAIN_PER_S = 1.0
"""Default gamma of the CBF law [1/s]: the tuning rule of ``scripts/cbf_tuning.py`` (README
"The CBF-QP comparison law"), chosen on the Khepera experiment and held fixed elsewhere."""
CBF_DEFAULT_HEADING_GAIN_PER_S = 1.0
"""Default k_theta of the CBF law's nominal [1/s]: under the Khepera plant's heading-gain
limit of 1.5 1/s (``robots.plant_facts``), like the Möbius law's auto kappa (half its cap)."""
MAX_CBF_GAIN_PER_S = 1e3
"""Largest barrier and heading gain of the CBF law [1/s]."""


@dataclass(frozen=True, kw_only=True)
class CbfSpec(Section):
    """The CBF-QP comparison law (``controller.law: cbf``; module ``core.cbf``)."""

    PATH: typing.ClassVar[str] = "controller.cbf"

    barrier_gain: float = num(
        CBF_DEFAULT_BARRIER_GAIN_PER_S,
        doc="gamma of h_dot >= -gamma (h - h_margin), the linear class-K gain",
        gt=0.0,
        le=MAX_CBF_GAIN_PER_S,
        unit="1/s",
    )
    heading_gain: float = num(
        CBF_DEFAULT_HEADING_GAIN_PER_S,
        doc="k_theta of the vector-field nominal: the course error decays as e^(-k_theta t)",
        gt=0.0,
        le=MAX_CBF_GAIN_PER_S,
        unit="1/s",
    )
    path_gain: float | str = num_or_auto(
        AUTO, doc="k of the vector field; auto: 1 / orbit radius", gt=0.0, le=MAX_GAIN, unit="1/m"
    )
    turn_radius: float | str = num_or_auto(
        AUTO,
        doc="rho, radius of the escape turning circle; auto: 1.25 v / (the wheels' turn-rate range)",
        gt=0.0,
        le=MAX_RADIUS_M,
        unit="m",
    )


@dataclass(frozen=True, kw_only=True)
class ControllerSpec(Section):
    """The Möbius barrier law and its loop."""

    PATH: typing.ClassVar[str] = "controller"

    kappa: float | str = num_or_auto(
        doc="barrier gain (transformed plane); auto: from the plant's gain limit", gt=0.0, le=MAX_GAIN
    )
    root: Root = choice(
        "small", Root, doc="small: alpha_s (trajectory-constraining); large: alpha_l (obstacle-avoidance)"
    )
    rate_hz: float = num(
        100.0, doc="measure-and-command rate, zero-order hold; divides 1/physics.timestep", ge=1.0,
        le=10000.0, unit="Hz",
    )  # fmt: skip
    law: Law = choice(
        "mobius", Law, doc="the Möbius law, the barrier-free baseline, or the CBF-QP comparison law (cbf)"
    )
    baseline_gain: float = num(1.0, doc="k of the baseline law", gt=0.0, le=MAX_GAIN, unit="1/m")
    fence_margin: float = num(
        0.0, doc="the controller uses a fence this much smaller", ge=0.0, le=MAX_RADIUS_M, unit="m"
    )
    barrier_floor: float = num(
        DEFAULT_BARRIER_FLOOR,
        doc="floor of (delta^2 - |E|^2)/delta^2 outside the barrier",
        gt=0.0,
        le=MAX_BARRIER_FLOOR,
    )
    convergence_tol: float = num(0.03, doc="for summary.converged", gt=0.0, le=MAX_RADIUS_M, unit="m")
    robust: RobustSpec = section(RobustSpec, doc="the robust layer; all on by default")
    cbf: CbfSpec = section(CbfSpec, doc="the CBF-QP law (law: cbf)")


@dataclass(frozen=True, kw_only=True)
class SensorsSpec(Section):
    """Pose measurement noise (motion-capture-like)."""

    PATH: typing.ClassVar[str] = "sensors"

    position_noise_std: float = num(0.0, doc="per axis, on the measured pose", ge=0.0, le=1.0, unit="m")
    heading_noise_std_deg: float = num(0.0, doc="on the measured heading", ge=0.0, le=90.0, unit="deg")
    seed: int = integer(0, doc="noise seed", le=MAX_SEED)
    latency_steps: int = integer(
        0, doc="the controller sees the pose of N control steps ago", le=MAX_LATENCY_STEPS, unit="steps"
    )


Camera = typing.Literal["top", "track"]
Layout = typing.Literal["single", "side_by_side", "pip"]
Quality = typing.Literal["fast", "high"]


@dataclass(frozen=True, kw_only=True)
class VideoSpec(Section):
    """MP4 output."""

    PATH: typing.ClassVar[str] = "video"

    enabled: bool = flag(True, doc="write the MP4 (also --no-video)")
    fps: float = num(30.0, doc="frame rate", ge=1.0, le=240.0, unit="frames/s")
    width: int = integer(1280, doc="even", ge=MIN_VIDEO_SIDE_PX, le=MAX_VIDEO_SIDE_PX, unit="px")
    height: int = integer(720, doc="even", ge=MIN_VIDEO_SIDE_PX, le=MAX_VIDEO_SIDE_PX, unit="px")
    camera: Camera = choice("top", Camera, doc="top: fixed overhead; track: follows the robot")
    layout: Layout = choice("single", Layout, doc="one view, two side by side, or picture-in-picture")
    quality: Quality = choice("fast", Quality, doc="fast: no shadows or reflections; high: both")
    transformed_inset: bool = flag(True, doc="inset of the transformed plane")
    path: str = path_text("", doc="MP4 path inside the run folder; empty: video.mp4")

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

    timestep: float = num(0.002, doc="MuJoCo timestep", ge=1e-6, le=0.01, unit="s")
    wall: bool = flag(False, doc="a real wall on the fence (the robot can hit it)")
    start_at_speed: bool = flag(
        False, doc="start rolling at robot.speed (the paper's unicycle); false: from rest, as a real robot"
    )
    settle: float = num(
        0.0,
        doc="let the robot rest on its contacts, wheels still, this long before t = 0; 0: it starts "
        "exactly touching the floor, where its first yaw answer to a turn depends on the start "
        "heading (docs/evidence.md, the launch)",
        ge=0.0,
        le=MAX_SETTLE_S,
        unit="s",
    )


Backend = typing.Literal["physics", "kinematic"]
"""The plants: the MuJoCo robot, or the paper's ideal unicycle (eq. ``dyn``)."""


@dataclass(frozen=True, kw_only=True)
class Scenario(Section):
    """A whole scenario file (version 1)."""

    name: str = name_text(doc="run folder name (the loader defaults it to the file name)")
    geometry: GeometrySpec = section(doc="orbit and fence")
    robot: RobotSpec = section(doc="the robot and its drive")
    controller: ControllerSpec = section(doc="the law and its loop")
    backend: Backend = choice(
        "physics", Backend, doc="physics: MuJoCo robot; kinematic: ideal unicycle (eq. dyn)"
    )
    duration: float = num(doc="simulated time", gt=0.0, le=3600.0, unit="s")
    version: int = integer(SCHEMA_VERSION, doc="schema version", ge=SCHEMA_VERSION, le=SCHEMA_VERSION)
    sensors: SensorsSpec = section(SensorsSpec, doc="pose measurement")
    video: VideoSpec = section(VideoSpec, doc="MP4 output")
    physics: PhysicsSpec = section(PhysicsSpec, doc="MuJoCo settings (physics backend only)")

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
        if self.controller.law == "cbf":
            _ = cbf_law(self)
        self._require_body_inside()

    def _require_buildable_robot(self) -> None:
        """The generated MuJoCo robot must carry its wheels and stand on them (robots.layout)."""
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
        return plain_data(dataclasses.asdict(self))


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


CBF_FIELDS = {
    "turn_radius_m": "controller.cbf.turn_radius",
    "path_gain_per_m": "controller.cbf.path_gain",
    "heading_gain_per_s": "controller.cbf.heading_gain",
    "barrier_gain_per_s": "controller.cbf.barrier_gain",
    "h_margin_m2": "controller.robust.sampled_margin",
    "orbit": "controller.cbf.turn_radius",
    "speed_mps": "robot.speed",
    "omega_max_radps": "robot.wheel_speed_limit",
}
"""The scenario field of each quantity :class:`~geofence_mujoco.core.cbf.CbfLaw` names in a
:class:`ModelError` (an orbit outside the barrier's safe set is cured by a smaller rho)."""


def cbf_law(scenario: Scenario, **changes: Any) -> CbfLaw:
    """The CBF-QP law of ``scenario`` (``controller.cbf``): the fence shrunk by
    ``controller.fence_margin``, the orbit, speed and direction, omega_max the wheels'
    turn-rate range at ``robot.speed`` (inf for unlimited wheels); ``changes`` replace
    :class:`~geofence_mujoco.core.cbf.CbfLaw` fields (the robust layer's gains and h margin).

    Raises:
        ConfigError: the law cannot be built, naming the key that changes it.
    """
    geo, robot, spec = scenario.geometry, scenario.robot, scenario.controller.cbf
    dims = robot.dimensions
    fields: dict[str, Any] = {
        "fence": Circle(geo.fence.center, geo.fence.radius - scenario.controller.fence_margin),
        "orbit": Circle(geo.orbit.center, geo.orbit.radius),
        "speed_mps": robot.speed,
        "direction": geo.orbit.direction,
        "path_gain_per_m": None if spec.path_gain == AUTO else float(spec.path_gain),
        "heading_gain_per_s": spec.heading_gain,
        "barrier_gain_per_s": spec.barrier_gain,
        "turn_radius_m": None if spec.turn_radius == AUTO else float(spec.turn_radius),
        "omega_max_radps": turn_rate_range_radps(
            robot.speed, dims.wheel_speed_limit_mps, dims.wheel_separation_m
        ),
        **changes,
    }
    try:
        return CbfLaw(**fields)
    except ModelError as err:
        key = CBF_FIELDS.get(err.quantity or "", "controller.cbf")
        value = spec.turn_radius if key == "controller.cbf.turn_radius" else err.value
        if scenario.controller.fence_margin > 0.0 and err.quantity in ("orbit", "turn_radius_m"):
            reason = f"{err.reason} (the fence used is shrunk by controller.fence_margin)"
        else:
            reason = err.reason
        raise ConfigError(key, value, reason) from None


def plain_data(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: plain_data(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain_data(v) for v in value]
    return value
