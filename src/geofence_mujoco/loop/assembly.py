"""The closed loop's parts built from a :class:`~geofence_mujoco.config.schema.Scenario`.

:class:`~geofence_mujoco.loop.closed_loop.ClosedLoop` takes its parts ready-made; this module
makes them the way ``run`` does: the robust layer resolved to numbers (:func:`robust_setup`),
the Möbius law (:func:`make_law`, which defines E and delta_T for every law), the controller
(:func:`make_controller`), the pose sensor (:func:`make_sensor`), the start check and the
pre-alignment (:func:`check_start`, :func:`make_prealign`), and the loop from them
(:func:`build_loop`). The plant is the caller's (``runs.runner.make_plant``): the physics
backend sits a layer above this one.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator
from typing import NamedTuple

from geofence_mujoco.config.fields import AUTO
from geofence_mujoco.config.schema import Scenario, cbf_law
from geofence_mujoco.core.baseline import BaselineLaw
from geofence_mujoco.core.cbf import CbfLaw, is_feasible_start
from geofence_mujoco.core.cbf import heading_window as cbf_heading_window
from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.core.geometry import Circle
from geofence_mujoco.core.wheels import Drive, turn_rate_range_radps
from geofence_mujoco.errors import ConfigError, InfeasibleStartError
from geofence_mujoco.loop.cbf_controller import CbfController, CbfSetup, cbf_h_margin
from geofence_mujoco.loop.closed_loop import ClosedLoop, Plant
from geofence_mujoco.loop.controller import Controller, LawController
from geofence_mujoco.loop.kinematic import UnicyclePlant
from geofence_mujoco.loop.local_margin import (
    DEFAULT_ALLOWANCE,
    Allowance,
    LocalMargin,
    LocalRegion,
    local_margin,
)
from geofence_mujoco.loop.local_margin import HORIZON_S as LOCAL_HORIZON_S
from geofence_mujoco.loop.prealign import PrealignLaw
from geofence_mujoco.loop.robust import (
    RAMP_ACCEL_SHARE,
    ROBUST_PARTS,
    MarginTerms,
    RobustLaw,
    auto_kappa,
    gain_in_force,
    hold_gain_limit,
    sampled_margin,
)
from geofence_mujoco.loop.sensing import PoseSensor, SensorModel
from geofence_mujoco.robots.plant_facts import PlantFacts, plant_facts

MIN_ROBUST_SHARE = 0.2
"""The robust barrier delta' must keep at least this share of delta_T [-]."""


class RobustSetup(NamedTuple):
    """What the robust layer of a scenario does, resolved to numbers (``summary.robust``)."""

    enabled: bool
    parts: dict[str, bool]
    """Each of :data:`ROBUST_PARTS`: on or off."""
    kappa: float
    kappa_auto: bool
    max_gain_per_s: float
    """The barrier gain cap in force [1/s] (inf when the cap is off)."""
    plant_gain_limit_per_s: float
    """The heading-loop gain the plant and the hold follow calmly [1/s]."""
    delta_T: float  # noqa: N815
    delta_robust: float
    """The barrier delta' = delta_T - margin.total the law and the feasible set use."""
    margin: MarginTerms | None
    local: LocalRegion | None = None
    """Where the local margin was taken, if ``controller.robust.local_margin`` gave this start one."""
    margin_global: MarginTerms | None = None
    """The global margin (``margin`` itself unless the local margin replaced it)."""

    def to_dict(self) -> dict:
        """Plain data for ``summary.json`` and ``check --json``."""
        return {
            "enabled": self.enabled,
            **self.parts,
            "kappa": self.kappa,
            "kappa_auto": self.kappa_auto,
            "max_gain_per_s": self.max_gain_per_s,
            "plant_gain_limit_per_s": self.plant_gain_limit_per_s,
            "delta_T": self.delta_T,
            "delta_robust": self.delta_robust,
            "margin": self.margin.to_dict() if self.margin is not None else None,
            "margin_region": None if self.margin is None else "local" if self.local is not None else "global",
            "local_region": self.local.to_dict() if self.local is not None else None,
            "margin_global_total": self.margin_global.total if self.margin_global is not None else None,
        }


def scenario_plant_facts(scenario: Scenario) -> PlantFacts:
    """The plant facts of a scenario's backend and robot (:func:`plants.plant_facts`): on
    physics, the drive of the facts file ``robot.plant_facts`` names, else the preset's."""
    robot = scenario.robot
    return plant_facts(
        scenario.backend, robot.dimensions.wheel_separation_m, preset=robot.preset, drive=robot.drive_facts
    )


def ramp_accel_mps2(facts: PlantFacts, parts: dict[str, bool]) -> float:
    """The speed ramp's acceleration [m/s^2]: half the drive's limit, inf without the ramp."""
    return RAMP_ACCEL_SHARE * facts.accel_max_mps2 if parts["speed_ramp"] else math.inf


def robust_parts(scenario: Scenario) -> dict[str, bool]:
    """Each of :data:`ROBUST_PARTS`: whether it runs in ``scenario`` (the layer on, the Möbius
    law, the part on).

    Course compensation runs only on a plant that slips (a non-zero identified slip time,
    :attr:`~geofence_mujoco.robots.plant_facts.PlantFacts.slip_time_s`). The ideal unicycle has none;
    there the estimator only fitted transients, and with the kinematic gain cap (40 1/s at
    100 Hz) its estimate made a start at 0.96 delta' chatter to |E| = 1.012 delta_T (0.92 with
    the estimator off; docs/containment.md).
    """
    spec = scenario.controller.robust
    enabled = spec.enabled and scenario.controller.law == "mobius"
    parts = {name: enabled and getattr(spec, name) for name in ROBUST_PARTS}
    if parts["course_compensation"]:
        parts["course_compensation"] = scenario_plant_facts(scenario).slip_time_s != 0.0
    return parts


def robust_setup(scenario: Scenario) -> RobustSetup:
    """Resolve ``controller.robust`` and ``controller.kappa`` of a scenario to numbers.

    Raises:
        ConfigError: the margin leaves no barrier (noise too large for this fence).
    """
    ctrl = scenario.controller
    spec = ctrl.robust
    law, facts, plant_limit, max_gain, parts = _margin_inputs(scenario)
    margin = margin_global = local = None
    delta = law.delta_T
    if parts["sampled_margin"]:
        margin = margin_global = _margin(scenario, law, facts, max_gain, parts)
        delta = law.delta_T - margin.total
        _check_barrier_left(scenario, law, margin, delta)
        if spec.local_margin:
            found = _local_margin(scenario, law, facts, max_gain, parts, delta, DEFAULT_ALLOWANCE)
            if found is not None:
                margin, local = found
                delta = law.delta_T - margin.total
    cap = max_gain if parts["gain_cap"] else math.inf
    return RobustSetup(
        spec.enabled and ctrl.law == "mobius",
        parts,
        _kappa(scenario, max_gain, law.delta_T, delta),
        ctrl.kappa == AUTO,
        cap,
        plant_limit,
        law.delta_T,
        delta,
        margin,
        local,
        margin_global,
    )


def refuse_local_margin(scenario: Scenario, what: str) -> None:
    """Refuse ``controller.robust.local_margin`` where one law serves many starts (``what``)."""
    if scenario.controller.robust.local_margin:
        raise ConfigError(
            "controller.robust.local_margin",
            True,
            f"must be false for {what}: the local margin belongs to one start, and {what} takes "
            "many starts from one scenario",
        )


def _kappa(scenario: Scenario, max_gain: float, delta_T: float, delta: float) -> float:
    """kappa in force with the barrier at ``delta``: auto (half the cap at the orbit), or the
    scenario's scaled by (delta / delta_T)^2. Without auto, the barrier gain at the orbit,
    kappa / delta^2, is the same with or without the margin: the margin moves where the barrier
    blows up, not how stiff the loop is (or how much noise it passes) near the orbit."""
    kappa = scenario.controller.kappa
    return auto_kappa(max_gain, delta) if kappa == AUTO else float(kappa) * (delta / delta_T) ** 2


def start_local_margin(scenario: Scenario, allowance: Allowance | None = None) -> LocalMargin | None:
    """The local margin of the scenario's start (``loop.local_margin``), whether or not
    ``controller.robust.local_margin`` is on, with its default or another ``allowance``; None
    where it gives none (see :func:`_local_margin`) or the sampled margin is off."""
    law, facts, _, max_gain, parts = _margin_inputs(scenario)
    if not parts["sampled_margin"]:
        return None
    level = law.delta_T - _margin(scenario, law, facts, max_gain, parts).total
    return _local_margin(scenario, law, facts, max_gain, parts, level, allowance or DEFAULT_ALLOWANCE)


def _local_margin(
    scenario: Scenario,
    law: MobiusLaw,
    facts: PlantFacts,
    max_gain: float,
    parts: dict[str, bool],
    level: float,
    allowance: Allowance,
) -> LocalMargin | None:
    """The start's local margin (``loop.local_margin``) where it acts (:func:`in_local_band`);
    else None."""
    start = start_pose(scenario)
    if not in_local_band(scenario, law, level):
        return None
    cap = max_gain if parts["gain_cap"] else math.inf

    def law_for(delta: float) -> MobiusLaw:
        kappa = _kappa(scenario, max_gain, law.delta_T, delta)
        return dataclasses.replace(_geometry_law(scenario, kappa), barrier_radius=delta, max_gain=cap)

    def margin_for(pole_distance: float) -> MarginTerms:
        return _margin(scenario, law, facts, max_gain, parts, pole_distance_max=pole_distance)

    return local_margin(
        law,
        start[:2],
        lambda delta: nominal_path(scenario, law_for(delta), parts),
        margin_for,
        level_error_abs=level,
        hold_s=scenario.control_period_s,
        allowance=allowance,
    )


def in_local_band(scenario: Scenario, law: MobiusLaw, level: float) -> bool:
    """Whether the scenario's start is one the local margin acts on: the global margin refuses
    it (|E(0)| >= ``level``, the global delta') and the paper's law accepts it (|E(0)| < delta_T)."""
    return level <= abs(complex(law.transformed_state(*start_pose(scenario)).error)) < law.delta_T


def nominal_path(
    scenario: Scenario, law: MobiusLaw, parts: dict[str, bool]
) -> Iterator[tuple[float, float, float, float]]:
    """The local margin's nominal rollout (``loop.local_margin.NominalPath``): the scenario's
    robust loop under ``law`` on the ideal unicycle, with its sensor's latency and no noise,
    for at most :data:`~geofence_mujoco.loop.local_margin.HORIZON_S`.

    Course compensation is left out: it feeds the law the course of a slipping plant, and the
    ideal unicycle's course is its heading. A physics scenario started at speed starts the
    unicycle at its speed (``physics.start_at_speed``).
    """
    x, y, heading = start_pose(scenario)
    plant = UnicyclePlant(x, y, heading, scenario.robot.dimensions.wheel_separation_m)
    if scenario.backend == "physics" and scenario.physics.start_at_speed:
        plant.apply(make_drive(scenario).command(scenario.robot.speed, 0.0))
    sensor = dataclasses.replace(scenario.sensors, position_noise_std=0.0, heading_noise_std_deg=0.0)
    quiet = dataclasses.replace(scenario, sensors=sensor)
    controller = RobustLaw(
        law, make_drive(scenario), **_robust_inputs(quiet, {**parts, "course_compensation": False})
    )
    n_steps = int(LOCAL_HORIZON_S / scenario.control_period_s) + 1
    loop = ClosedLoop(
        plant, make_sensor(quiet, n_steps), controller, n_steps=n_steps, dt_s=scenario.control_period_s
    )
    while not loop.done:
        row = loop.step()
        yield row.x, row.y, row.heading_rad, 0.5 * (row.v_left_mps + row.v_right_mps)


def _margin_inputs(scenario: Scenario) -> tuple[MobiusLaw, PlantFacts, float, float, dict[str, bool]]:
    """What the margin is computed from: the law of the geometry, the plant facts, the plant's
    gain limit, the gain cap and the robust parts in force."""
    law = _geometry_law(scenario, kappa=1.0)
    facts = scenario_plant_facts(scenario)
    plant_limit = min(
        facts.max_heading_gain_per_s,
        hold_gain_limit(scenario.control_period_s, scenario.sensors.latency_steps),
    )
    spec = scenario.controller.robust
    max_gain = plant_limit if spec.max_gain == AUTO else float(spec.max_gain)
    return law, facts, plant_limit, max_gain, robust_parts(scenario)


def region_margin(
    scenario: Scenario, *, error_abs_max: float | None = None, pole_distance_max: float | None = None
) -> MarginTerms:
    """The sampled-data margin of ``scenario`` with its bounds taken over a smaller region than
    the whole barrier region: the sublevel set |E| <= ``error_abs_max`` and/or the positions with
    |rho - 1| <= ``pole_distance_max`` (``robust.sampled_margin``'s arguments of those names)."""
    law, facts, _, max_gain, parts = _margin_inputs(scenario)
    return _margin(scenario, law, facts, max_gain, parts, error_abs_max, pole_distance_max)


def _margin(
    scenario: Scenario,
    law: MobiusLaw,
    facts: PlantFacts,
    max_gain: float,
    parts: dict[str, bool],
    error_abs_max: float | None = None,
    pole_distance_max: float | None = None,
) -> MarginTerms:
    """The sampled-data margin of a scenario (:func:`~geofence_mujoco.loop.robust.sampled_margin`)."""
    robot, sensors = scenario.robot, scenario.sensors
    hold_s = scenario.control_period_s
    kappa = scenario.controller.kappa
    orbit_gain = 0.5 * max_gain if kappa == AUTO else float(kappa) / (law.delta_T * law.delta_T)
    cap = max_gain if parts["gain_cap"] else math.inf
    ramp = ramp_accel_mps2(facts, parts)
    speed_accel = min(ramp, facts.accel_max_mps2)
    return sampled_margin(
        law,
        position_noise_std_m=sensors.position_noise_std,
        heading_noise_std_rad=math.radians(sensors.heading_noise_std_deg),
        hold_s=hold_s,
        lag_s=facts.lag_s,
        turn_accel_max_radps2=facts.turn_accel_max_radps2,
        latency_s=sensors.latency_steps * hold_s,
        latency_compensated=parts["latency_compensation"],
        wheel_turn_rate_max_radps=turn_rate_range_radps(
            robot.speed, robot.dimensions.wheel_speed_limit_mps, robot.dimensions.wheel_separation_m
        ),
        gain_per_s=gain_in_force(cap, orbit_gain, scenario.controller.barrier_floor),
        speed_change_per_s=speed_accel / robot.speed if math.isfinite(speed_accel) else 0.0,
        error_abs_max=error_abs_max,
        pole_distance_max=pole_distance_max,
    )


MARGIN_KEYS = {
    "hold": ("controller.rate_hz", "controller.robust.max_gain"),
    "noise_position": ("sensors.position_noise_std",),
    "noise_heading": ("sensors.heading_noise_std_deg",),
    "latency": ("controller.robust.latency_compensation", "sensors.latency_steps"),
}
"""Each margin part -> the scenario keys that change it, the first one named in a refusal."""


def margin_cause(margin: MarginTerms) -> str:
    """The part of the margin with the largest share (a key of :data:`MARGIN_KEYS`)."""
    parts = {name: getattr(margin, name) for name in MARGIN_KEYS}
    return max(parts, key=lambda name: parts[name])


def _check_barrier_left(scenario: Scenario, law: MobiusLaw, margin: MarginTerms, delta: float) -> None:
    """Refuse a margin that leaves less than :data:`MIN_ROBUST_SHARE` of delta_T, naming the
    part that dominates it and the key that changes that part."""
    if delta > MIN_ROBUST_SHARE * law.delta_T:
        return
    cause = margin_cause(margin)
    keys = MARGIN_KEYS[cause]
    value = _key_value(scenario, keys[0])
    shares = ", ".join(f"{name} {100.0 * share:.0f} %" for name, share in margin.shares().items())
    change = " or ".join(keys)
    raise ConfigError(
        keys[0],
        value,
        f"leaves a barrier delta' = delta_T - {margin.total:.3g} = {delta:.3g}, below {MIN_ROBUST_SHARE:g} "
        f"delta_T = {MIN_ROBUST_SHARE * law.delta_T:.3g}: the {cause.replace('_', ' ')} term dominates "
        f"the sampled-data margin ({shares}); change {change}, or set "
        "controller.robust.sampled_margin: false",
    )


def _key_value(scenario: Scenario, dotted: str):
    """The value of a dotted scenario key (``controller.rate_hz``)."""
    value = scenario
    for name in dotted.split("."):
        value = getattr(value, name)
    return value


def make_law(scenario: Scenario, setup: RobustSetup | None = None) -> MobiusLaw:
    """The Möbius law of a scenario: its geometry with the fence shrunk by ``fence_margin``,
    and, with the robust layer, the tightened barrier delta' and the gain cap."""
    setup = setup or robust_setup(scenario)
    return dataclasses.replace(
        _geometry_law(scenario, setup.kappa),
        barrier_radius=setup.delta_robust if setup.parts["sampled_margin"] else None,
        max_gain=setup.max_gain_per_s,
    )


def _geometry_law(scenario: Scenario, kappa: float) -> MobiusLaw:
    """The paper's law for the scenario's geometry, speed and direction."""
    geo = scenario.geometry
    geometry = scenario.law_geometry
    return MobiusLaw(
        geometry=geometry,
        speed_mps=scenario.robot.speed,
        kappa=kappa,
        direction=geo.orbit.direction,
        barrier_floor=scenario.controller.barrier_floor,
    )


def make_drive(scenario: Scenario) -> Drive:
    """The robot's wheels as the controller saturates for them (``robot.saturation``)."""
    robot = scenario.robot
    dims = robot.dimensions
    return Drive(dims.wheel_separation_m, dims.wheel_speed_limit_mps, robot.saturation)


def make_controller(scenario: Scenario, law: MobiusLaw, setup: RobustSetup | None = None) -> Controller:
    """The controller that drives the robot: the Möbius ``law`` itself, the Möbius law behind
    :class:`~geofence_mujoco.loop.robust.RobustLaw` (the robust layer on), the baseline, or
    the CBF-QP law (:func:`make_cbf_controller`).

    The Möbius law is built for every scenario (``law``): it defines delta_T and |E|, which
    are logged and judged for the baseline too.
    """
    drive = make_drive(scenario)
    if scenario.controller.law == "cbf":
        return make_cbf_controller(scenario, drive)
    if scenario.controller.law != "mobius":
        geo = scenario.geometry
        baseline = BaselineLaw(
            orbit=Circle(geo.orbit.center, geo.orbit.radius),
            speed_mps=scenario.robot.speed,
            gain_per_m=scenario.controller.baseline_gain,
            direction=geo.orbit.direction,
        )
        return LawController(baseline, drive)
    setup = setup or robust_setup(scenario)
    if not setup.enabled:
        return LawController(law, drive)
    return RobustLaw(law, drive, **_robust_inputs(scenario, setup.parts))


def _robust_inputs(scenario: Scenario, parts: dict[str, bool]) -> dict:
    """The robust layer's input-side settings (:class:`~geofence_mujoco.loop.robust.RobustLaw`),
    the same for every law that runs behind it."""
    facts = scenario_plant_facts(scenario)
    return {
        "period_s": scenario.control_period_s,
        "latency_steps": scenario.sensors.latency_steps,
        "course_compensation": parts["course_compensation"],
        "latency_compensation": parts["latency_compensation"],
        "speed_feedback": parts["speed_feedback"],
        "ramp_accel_mps2": ramp_accel_mps2(facts, parts),
        "prior_tau_slip_s": facts.slip_time_s,
    }


def cbf_setup(scenario: Scenario) -> CbfSetup:
    """What ``controller.robust`` does for the CBF law (``controller.law: cbf``), resolved to
    numbers: the parts that transfer (:mod:`~geofence_mujoco.loop.cbf_controller`), gamma and
    k_theta under the gain limit, and h_margin.

    Raises:
        ConfigError: the margin leaves the orbit outside the tightened safe set, naming the key
            that changes its larger part.
    """
    ctrl, sensors = scenario.controller, scenario.sensors
    spec = ctrl.robust
    enabled = spec.enabled and ctrl.law == "cbf"
    parts = {name: enabled and getattr(spec, name) for name in ROBUST_PARTS}
    facts = scenario_plant_facts(scenario)
    if parts["course_compensation"]:
        parts["course_compensation"] = facts.slip_time_s != 0.0
    plant_limit = min(
        facts.max_heading_gain_per_s, hold_gain_limit(scenario.control_period_s, sensors.latency_steps)
    )
    cap = (plant_limit if spec.max_gain == AUTO else float(spec.max_gain)) if parts["gain_cap"] else math.inf
    law = cbf_law(
        scenario,
        barrier_gain_per_s=min(ctrl.cbf.barrier_gain, cap),
        heading_gain_per_s=min(ctrl.cbf.heading_gain, cap),
    )
    margin = None
    if parts["sampled_margin"]:
        margin = cbf_h_margin(
            law,
            position_noise_std_m=sensors.position_noise_std,
            heading_noise_std_rad=math.radians(sensors.heading_noise_std_deg),
            hold_s=scenario.control_period_s,
            lag_s=facts.lag_s,
            latency_s=sensors.latency_steps * scenario.control_period_s,
            latency_compensated=parts["latency_compensation"],
        )
        if margin.total >= margin.room:
            key, value = (
                ("controller.rate_hz", ctrl.rate_hz)
                if margin.hold >= margin.noise
                else ("sensors.position_noise_std", sensors.position_noise_std)
            )
            raise ConfigError(
                key,
                value,
                f"gives the CBF law an h margin of {margin.total:.3g} m^2 (hold {margin.hold:.3g}, noise "
                f"{margin.noise:.3g}), at least the {margin.room:.3g} m^2 the orbit leaves inside the "
                "barrier; change it, lower controller.cbf.turn_radius, or set "
                "controller.robust.sampled_margin: false",
            )
    return CbfSetup(
        enabled,
        parts,
        cap,
        law.barrier_gain_per_s,
        law.heading_gain_per_s,
        law.turn_radius_m,
        law.omega_max_radps,
        law.guaranteed,
        margin.total if margin is not None else 0.0,
        margin,
    )


def make_cbf_law(scenario: Scenario, setup: CbfSetup | None = None) -> CbfLaw:
    """The CBF-QP law of a scenario with the gains and h margin of its :func:`cbf_setup`."""
    setup = setup or cbf_setup(scenario)
    return cbf_law(
        scenario,
        barrier_gain_per_s=setup.barrier_gain_per_s,
        heading_gain_per_s=setup.heading_gain_per_s,
        h_margin_m2=setup.h_margin_m2,
    )


def make_cbf_controller(scenario: Scenario, drive: Drive, setup: CbfSetup | None = None) -> CbfController:
    """The CBF law behind the robust parts that transfer to it (:func:`cbf_setup`)."""
    setup = setup or cbf_setup(scenario)
    return CbfController(make_cbf_law(scenario, setup), drive, **_robust_inputs(scenario, setup.parts))


def make_sensor_model(scenario: Scenario) -> SensorModel:
    """The pose sensor of a scenario."""
    s = scenario.sensors
    return SensorModel(
        position_noise_std_m=s.position_noise_std,
        heading_noise_std_rad=math.radians(s.heading_noise_std_deg),
        latency_steps=s.latency_steps,
        seed=s.seed,
    )


def start_pose(scenario: Scenario) -> tuple[float, float, float]:
    """(x [m], y [m], heading [rad]) of the scenario's start."""
    start = scenario.robot.start
    return start.x, start.y, math.radians(start.heading_deg)


def check_start(scenario: Scenario, law: MobiusLaw) -> bool:
    """Whether the loop must pre-align; raises InfeasibleStartError if it cannot start.

    Returns:
        True if the start heading is infeasible and ``robot.prealign`` is on; always False
        for the baseline law, which has no feasible set, and for the CBF law
        (:func:`check_cbf_start`).
    """
    if scenario.controller.law == "cbf":
        check_cbf_start(scenario)
        return False
    if scenario.controller.law != "mobius":
        return False
    x, y, heading = start_pose(scenario)
    window = heading_window(law, x, y)
    if window.contains(heading):
        return False
    if not window.intervals_rad:
        raise InfeasibleStartError(
            f"robot.start ({x:g}, {y:g}) has no feasible heading: the smallest |E| there is "
            f"{window.min_error_abs:.4g} >= {_delta_name(law)} = {law.barrier_delta:.4g}; move the "
            "start towards the orbit"
        )
    if scenario.robot.prealign:
        return True
    intervals = ", ".join(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in window.intervals_deg())
    raise InfeasibleStartError(
        f"robot.start.heading_deg = {scenario.robot.start.heading_deg:g} is infeasible "
        f"(|E(0)| >= {_delta_name(law)} = {law.barrier_delta:.4g}); feasible headings at this position: "
        f"{intervals} deg (best {math.degrees(window.best_heading_rad):.2f}); pick one or set "
        "robot.prealign: true"
    )


def check_cbf_start(scenario: Scenario, law: CbfLaw | None = None) -> None:
    """Refuse a start outside the CBF law's safe set h_c >= h_margin (or in conflict there).

    The in-place pre-alignment aims at the Möbius law's best heading
    (:class:`~geofence_mujoco.loop.prealign.PrealignLaw`), not the barrier's, so the CBF law does
    not pre-align: an infeasible start is refused, naming the feasible headings.

    Raises:
        InfeasibleStartError: the start cannot be driven from.
    """
    law = law or make_cbf_law(scenario)
    x, y, heading = start_pose(scenario)
    if is_feasible_start(law, x, y, heading):
        return
    window = cbf_heading_window(law, x, y)
    h, _ = law.barrier(x, y, heading)
    if not window.intervals_rad:
        raise InfeasibleStartError(
            f"robot.start ({x:g}, {y:g}) has no feasible heading for the CBF law: the largest barrier "
            f"h_c there is {window.max_h_m2:.4g} < h_margin = {law.h_margin_m2:.4g} m^2; move the start "
            "away from the fence"
        )
    intervals = ", ".join(
        f"[{math.degrees(lo):.2f}, {math.degrees(hi):.2f}]" for lo, hi in window.intervals_rad
    )
    if h < law.h_margin_m2:
        why = f" (h_c(0) = {float(h):.4g} < h_margin = {law.h_margin_m2:.4g} m^2)"
    else:
        why = " (the barrier constraint cannot be met within the wheels' turn-rate range)"
    prealign = " (robot.prealign does not apply to the CBF law)" if scenario.robot.prealign else ""
    raise InfeasibleStartError(
        f"robot.start.heading_deg = {scenario.robot.start.heading_deg:g} is infeasible for the CBF law{why}; "
        f"feasible headings at this position: {intervals} deg (best "
        f"{math.degrees(window.best_heading_rad):.2f}); pick one{prealign}"
    )


def _delta_name(law: MobiusLaw) -> str:
    return "delta_T" if law.barrier_radius is None else "the robust barrier delta'"


def make_sensor(scenario: Scenario, n_steps: int | None = None) -> PoseSensor:
    """The pose sensor of a scenario, with noise for ``n_steps`` steps (default its duration)."""
    return PoseSensor(make_sensor_model(scenario), scenario.n_control_steps if n_steps is None else n_steps)


def make_prealign(scenario: Scenario, law: MobiusLaw) -> PrealignLaw:
    """The in-place turn of a scenario, aimed first at the start's best heading."""
    dims = scenario.robot.dimensions
    return PrealignLaw(
        law,
        dims.wheel_separation_m,
        dims.wheel_speed_limit_mps,
        scenario.control_period_s,
        heading_window(law, *start_pose(scenario)[:2]).best_heading_rad,
    )


def build_loop(
    scenario: Scenario,
    plant: Plant,
    *,
    law: MobiusLaw | None = None,
    setup: RobustSetup | None = None,
    prealign: bool | None = None,
    on_step: Callable[[int, float], None] | None = None,
) -> ClosedLoop:
    """The closed loop of ``scenario`` on ``plant``, with every other part made as ``run`` makes it.

    Args:
        scenario: validated scenario.
        plant: the backend, already at the start pose.
        law: the Möbius law (default :func:`make_law`); a test may pass a modified one.
        setup: the scenario's :func:`robust_setup`, if the caller has it already.
        prealign: turn in place first (default :func:`check_start`).
        on_step: see :class:`~geofence_mujoco.loop.closed_loop.ClosedLoop`.

    Raises:
        InfeasibleStartError: ``prealign`` not given and the start cannot be driven from.
    """
    setup = setup or robust_setup(scenario)
    law = law or make_law(scenario, setup)
    if prealign is None:
        prealign = check_start(scenario, law)
    return ClosedLoop(
        plant,
        make_sensor(scenario),
        make_controller(scenario, law, setup),
        n_steps=scenario.n_control_steps,
        dt_s=scenario.control_period_s,
        prealign=make_prealign(scenario, law) if prealign else None,
        on_step=on_step,
    )
