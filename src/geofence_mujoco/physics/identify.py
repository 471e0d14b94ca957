"""Identify a scenario's MuJoCo robot as a plant: what it does with a held (v, omega) command.

The robot is the scenario's: its preset's layout and servo with its explicit ``robot.*``
dimensions put in, on the scenario's physics timestep and control rate (the wall off, a start
from rest). Every command is scaled from the Khepera IV's: speeds by the robot's wheel-speed
limit / 0.814 m/s, turn rates also by 0.1054 m / its wheel separation, so each wheel sees the
same share of its limit. Measured:

* steady circles: realised speed and turn rate against the command (``speed_share``,
  ``turn_share``) and the sideslip (course minus heading of the pose site) for several
  (v, omega); ``slip_time_s`` = sideslip / omega;
* a turn-rate step (0 -> 1 rad/s while rolling at 0.5 m/s for the Khepera): the turn rate after
  10, 20, 60 and 150 ms, and ``lag_s``, the first time it reaches 95 % of the step;
* a launch from rest at 0.5 m/s with omega = 0.5 rad/s commanded: how long both wheels stay at
  the same speed (no torque left to turn);
* a straight launch from rest to 90 % of the wheel-speed limit: ``accel_mps2``, the mean
  acceleration of the pose site between 20 % and 80 % of the target speed;
* the heading-gain limit, from a closed-loop scan (:func:`gain_scan`).

:func:`drive_facts` turns these into the :class:`~geofence_mujoco.robots.plant_facts.DriveFacts`
the robust layer uses; ``geofence-mujoco identify`` writes them into a facts file. The
constants of :mod:`geofence_mujoco.robots.plant_facts` are this module's results for the
presets (``tests/test_identify.py``).
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np

from geofence_mujoco.config.loading import parse_scenario, set_dotted
from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.wheels import WheelCommand, wheel_speeds
from geofence_mujoco.errors import SimulationError
from geofence_mujoco.loop.assembly import build_loop, robust_setup, start_pose
from geofence_mujoco.loop.kinematic import UnicyclePlant
from geofence_mujoco.physics.backend import PhysicsPlant
from geofence_mujoco.provenance import versions
from geofence_mujoco.robots.plant_facts import (
    DIMENSION_FIELDS,
    KHEPERA_MAX_HEADING_GAIN_PER_S,
    DriveFacts,
    FactsFile,
    write_facts_file,
)
from geofence_mujoco.robots.presets import PRESETS

REFERENCE = PRESETS["khepera4"]
"""The robot whose commands every other robot's are scaled from (module docstring)."""
PERIOD_S = 0.01
"""Hold of the open-loop commands [s] (the Khepera's 100 Hz speed loop)."""
CIRCLES = ((0.5, 0.0), (0.5, 0.5), (0.3, 1.0), (0.7, 0.7), (0.5, 2.0), (0.7, 1.4))
"""Khepera (v [m/s], omega [rad/s]) of the steady circles; scaled per robot."""
CIRCLE_S = 6.0
"""Duration of a steady circle [s]; its second half is averaged."""
STEP_SPEED_MPS, STEP_TURN_RADPS = 0.5, 1.0
"""Khepera speed [m/s] and turn-rate step [rad/s] of the turn-rate step response."""
STEP_SETTLE_PERIODS = 200
"""Hold periods rolling straight before the step (2 s at 10 ms) [-]."""
STEP_WINDOW_STEPS = 150
"""Physics steps recorded after the step (0.3 s at the 2 ms timestep) [-]."""
STEP_PROBES_MS = (10, 20, 60, 150)
"""Times after the step whose turn rate the report records [ms]."""
LAG_SHARE = 0.95
"""Share of the turn-rate step that defines ``lag_s`` [-]."""
LAUNCH_SPEED_MPS, LAUNCH_TURN_RADPS = 0.5, 0.5
"""Khepera (v [m/s], omega [rad/s]) commanded from rest in the launch."""
LAUNCH_MAX_STEPS = 1000
"""Physics steps the launch and the acceleration run watch at most [-]."""
ACCEL_TARGET_SHARE = 0.9
"""Speed of the straight launch, as a share of the wheel-speed limit [-]."""
ACCEL_WINDOW = (0.2, 0.8)
"""Shares of the target speed between which the mean acceleration is taken [-]."""

SCAN_GAINS_PER_S = (1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0)
"""``controller.robust.max_gain`` values of the gain scan, ascending [1/s]."""
SCAN_SPEEDS_MPS = (0.5, 0.7)
"""Khepera speeds of the gain scan [m/s] (the docstring of KHEPERA_MAX_HEADING_GAIN_PER_S); scaled."""
SCAN_DURATION_S = 120.0
"""Length of one gain-scan run [s]: the experiment's law converges from its start in about 30 s."""
SCAN_TAIL_SHARE = 0.1
"""The residual is the largest |orbit error| over this last share of a run [-] (``final_orbit_error_m``)."""
CHATTER_RESIDUAL_M = 0.01
"""A residual above this is chatter (or no convergence) [m]: 1 cm, the docstring's criterion."""
SCAN_POSITION_NOISE_M = 0.002
"""Per-axis pose noise of the gain scan [m]: motion-capture level, as in the shipped measurement."""
SCAN_HEADING_NOISE_DEG = 0.5
"""Heading noise of the gain scan [deg]."""
SCAN_SEED = 0
"""Noise seed of every gain-scan run (the scan is deterministic)."""
SCAN_KAPPA_HEADROOM = 4.0
"""The scan's kappa puts the barrier gain at the orbit this many times above the largest scanned
cap, so the cap, not kappa, is the loop's gain at every scanned value [-]."""

GAIN_RULE = (
    f"largest max_gain of {list(SCAN_GAINS_PER_S)} 1/s below the first at which a "
    f"{SCAN_DURATION_S:g} s run of the scenario's geometry and start (robust layer on, kappa with the "
    f"cap binding, {1000 * SCAN_POSITION_NOISE_M:g} mm / {SCAN_HEADING_NOISE_DEG:g} deg noise, seed "
    f"{SCAN_SEED}) at a scaled speed of {list(SCAN_SPEEDS_MPS)} m/s ends with a residual orbit error "
    f"(max over the last {100 * SCAN_TAIL_SHARE:g} %) above {100 * CHATTER_RESIDUAL_M:g} cm while the "
    "ideal unicycle's stays under it; where the ideal unicycle's is above it too (the law has not "
    "converged) before any gain fails, the scan is undecided and the Khepera's "
    f"{KHEPERA_MAX_HEADING_GAIN_PER_S:g} 1/s is kept"
)
"""The gain scan's rule, in words (printed by ``identify`` and recorded in the facts file)."""


def speed_scale(scenario: Scenario) -> float:
    """The robot's wheel-speed limit over the Khepera's [-]: what every command speed is scaled by."""
    return scenario.robot.dimensions.wheel_speed_limit_mps / REFERENCE.wheel_speed_limit_mps


def scale_speed(scenario: Scenario, speed_mps: float) -> float:
    """A Khepera speed scaled to the scenario's robot [m/s]."""
    return speed_mps * speed_scale(scenario)


def scale_turn(scenario: Scenario, omega_radps: float) -> float:
    """A Khepera turn rate scaled to the scenario's robot [rad/s]: the same wheel-limit share."""
    separation_m = scenario.robot.dimensions.wheel_separation_m
    return scale_speed(scenario, omega_radps) * (REFERENCE.wheel_separation_m / separation_m)


def variant(scenario: Scenario, changes: dict[str, Any]) -> Scenario:
    """``scenario`` with the dotted ``changes`` put in, validated again."""
    data = scenario.to_dict()
    for key, value in changes.items():
        set_dotted(data, key, value)
    return parse_scenario(data, default_name=scenario.name)


def open_loop_scenario(scenario: Scenario) -> Scenario:
    """The scenario the open-loop measurements drive: no video, no wall, a start from rest."""
    return variant(
        scenario,
        {
            "video.enabled": False,
            "physics.wall": False,
            "physics.start_at_speed": False,
            "robot.speed": scale_speed(scenario, LAUNCH_SPEED_MPS),
        },
    )


def _hold(plant: PhysicsPlant, scenario: Scenario, speed_mps: float, omega_radps: float) -> None:
    left, right = wheel_speeds(speed_mps, omega_radps, scenario.robot.dimensions.wheel_separation_m)
    plant.apply(WheelCommand(left, right, False))


def steady_circle(scenario: Scenario, speed_mps: float, omega_radps: float) -> dict[str, Any]:
    """Hold (``speed_mps``, ``omega_radps``) for :data:`CIRCLE_S`; the second half's averages."""
    plant = PhysicsPlant(scenario)
    _hold(plant, scenario, speed_mps, omega_radps)
    poses = []
    for _ in range(round(CIRCLE_S / PERIOD_S)):
        plant.advance(PERIOD_S)
        poses.append(plant.pose())
    p = np.array(poses[len(poses) // 2 :])
    vx, vy = np.gradient(p[:, 0], PERIOD_S), np.gradient(p[:, 1], PERIOD_S)
    turn = np.gradient(np.unwrap(p[:, 2]), PERIOD_S)
    slip = np.angle(np.exp(1j * (np.arctan2(vy, vx) - p[:, 2])))[2:-2]
    realised_speed, realised_turn = float(np.hypot(vx, vy).mean()), float(turn.mean())
    return {
        "speed_mps": speed_mps,
        "omega_radps": omega_radps,
        "speed_share": realised_speed / speed_mps,
        "turn_share": realised_turn / omega_radps if omega_radps else None,
        "sideslip_deg": math.degrees(float(slip.mean())),
        "slip_time_s": float(slip.mean()) / omega_radps if omega_radps else None,
    }


def turn_step(scenario: Scenario) -> dict[str, Any]:
    """The turn rate's answer to a step from 0 while rolling (module docstring)."""
    speed, omega = scale_speed(scenario, STEP_SPEED_MPS), scale_turn(scenario, STEP_TURN_RADPS)
    plant = PhysicsPlant(scenario)
    _hold(plant, scenario, speed, 0.0)
    for _ in range(STEP_SETTLE_PERIODS):
        plant.advance(PERIOD_S)
    _hold(plant, scenario, speed, omega)
    m, d = plant.model, plant.data
    headings = []
    for _ in range(STEP_WINDOW_STEPS):
        mujoco.mj_step(m, d)
        mujoco.mj_kinematics(m, d)
        headings.append(plant.pose()[2])
    rate = np.diff(np.unwrap(headings)) / m.opt.timestep
    at = {f"omega_at_{ms}ms": float(rate[round(ms / 1000 / m.opt.timestep) - 2]) for ms in STEP_PROBES_MS}
    reached = np.flatnonzero(rate >= LAG_SHARE * omega)
    lag_s = float((reached[0] + 2) * m.opt.timestep) if len(reached) else None
    return {
        "from_radps": 0.0,
        "to_radps": omega,
        "speed_mps": speed,
        **at,
        "peak_radps": float(rate.max()),
        "lag_s": lag_s,
    }


def launch(scenario: Scenario) -> dict[str, Any]:
    """How long a turning launch from rest drives straight [s] (module docstring)."""
    speed, omega = scale_speed(scenario, LAUNCH_SPEED_MPS), scale_turn(scenario, LAUNCH_TURN_RADPS)
    plant = PhysicsPlant(scenario)
    _hold(plant, scenario, speed, omega)
    m, d = plant.model, plant.data
    separation_m = scenario.robot.dimensions.wheel_separation_m
    for k in range(1, LAUNCH_MAX_STEPS):
        mujoco.mj_step(m, d)
        left, right = plant.wheel_speeds()
        if right - left > 0.5 * omega * separation_m:
            return {"speed_mps": speed, "omega_radps": omega, "straight_for_s": k * m.opt.timestep}
    return {"speed_mps": speed, "omega_radps": omega, "straight_for_s": None}


def acceleration(scenario: Scenario) -> dict[str, Any]:
    """The mean acceleration of a straight launch from rest [m/s^2] (module docstring)."""
    target = ACCEL_TARGET_SHARE * scenario.robot.dimensions.wheel_speed_limit_mps
    plant = PhysicsPlant(scenario)
    _hold(plant, scenario, target, 0.0)
    m, d = plant.model, plant.data
    site, velocity = plant.model.site(plant.names.pose_site).id, np.zeros(6)
    times, speeds = [], []
    for k in range(1, LAUNCH_MAX_STEPS):
        mujoco.mj_step(m, d)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, velocity, 1)
        times.append(k * m.opt.timestep)
        speeds.append(float(velocity[3]))
        if speeds[-1] >= ACCEL_WINDOW[1] * target:
            break
    t, v = np.array(times), np.array(speeds)
    start = int(np.flatnonzero(v >= ACCEL_WINDOW[0] * target)[0])
    return {"target_mps": target, "accel_mps2": float((v[-1] - v[start]) / (t[-1] - t[start]))}


def open_loop(scenario: Scenario) -> dict[str, Any]:
    """Circles, turn step, launch and acceleration of the scenario's robot (the report's keys of
    ``reports/plant_identification.json``, ``presets.<name>``)."""
    drive = open_loop_scenario(scenario)
    return {
        "preset": scenario.robot.preset,
        "circles": [steady_circle(drive, scale_speed(drive, v), scale_turn(drive, w)) for v, w in CIRCLES],
        "turn_step": turn_step(drive),
        "launch": launch(drive),
        "acceleration": acceleration(drive),
    }


# --- the heading-gain limit --------------------------------------------------------------------


class ScanRun(NamedTuple):
    """One gain and speed of the gain scan."""

    max_gain_per_s: float
    speed_mps: float
    kinematic_residual_m: float
    """The ideal unicycle's residual orbit error [m] (inf: it left the fence or failed)."""
    physics_residual_m: float | None
    """The MuJoCo robot's [m]; None where the ideal unicycle's already says undecided."""
    physics_turn_std_radps: float | None
    """Standard deviation of the commanded turn rate over the tail [rad/s] (the chatter's size)."""
    verdict: str
    """``calm``, ``chatter`` (the plant's doing) or ``undecided`` (the law has not converged)."""


class GainScan(NamedTuple):
    """The result of :func:`gain_scan`."""

    max_heading_gain_per_s: float
    decided: bool
    """False: no gain failed before an undecided one; the Khepera's value is kept."""
    runs: tuple[ScanRun, ...]

    def to_dict(self) -> dict[str, Any]:
        """Plain data (facts file, report)."""
        return {
            "max_heading_gain_per_s": self.max_heading_gain_per_s,
            "decided": self.decided,
            "rule": GAIN_RULE,
            "runs": [run._asdict() for run in self.runs],
        }


def scan_scenario(
    scenario: Scenario, *, backend: str, speed_mps: float, max_gain: float, facts: Path
) -> Scenario:
    """One run of the gain scan (:data:`GAIN_RULE`) on ``backend``, its drive from ``facts``."""
    base = variant(
        scenario,
        {
            "backend": backend,
            "duration": SCAN_DURATION_S,
            "video.enabled": False,
            "physics.wall": False,
            "robot.speed": speed_mps,
            "robot.prealign": True,
            "robot.plant_facts": str(facts),
            "controller.law": "mobius",
            "controller.kappa": "auto",
            "controller.robust": {"max_gain": max_gain},
            "sensors": {
                "position_noise_std": SCAN_POSITION_NOISE_M,
                "heading_noise_std_deg": SCAN_HEADING_NOISE_DEG,
                "seed": SCAN_SEED,
                "latency_steps": 0,
            },
        },
    )
    delta_T = robust_setup(base).delta_T
    kappa = SCAN_KAPPA_HEADROOM * max(SCAN_GAINS_PER_S) * delta_T * delta_T
    return variant(base, {"controller.kappa": kappa})


def residual_m(scenario: Scenario) -> tuple[float, float]:
    """(residual orbit error [m], tail turn-rate std [rad/s]) of a closed-loop run of ``scenario``;
    (inf, inf) when it stops early or leaves the fence."""
    x, y, heading = start_pose(scenario)
    if scenario.backend == "kinematic":
        plant = UnicyclePlant(x, y, heading, scenario.robot.dimensions.wheel_separation_m)
    else:
        plant = PhysicsPlant(scenario)
    try:
        cols = build_loop(scenario, plant).run().columns
    except SimulationError:
        return math.inf, math.inf
    z = cols["x"] + 1j * cols["y"]
    geo = scenario.geometry
    fence = np.abs(z - complex(*geo.fence.center)) < geo.fence.radius
    tail = slice(int((1.0 - SCAN_TAIL_SHARE) * len(z)), None)
    if not fence.all():
        return math.inf, math.inf
    error = np.abs(np.abs(z - complex(*geo.orbit.center)) - geo.orbit.radius)
    return float(error[tail].max()), float(np.std(cols["omega_cmd"][tail]))


def gain_scan(scenario: Scenario, drive: DriveFacts, on_run: Callable[[str], None] | None = None) -> GainScan:
    """The heading-gain limit of the scenario's robot by :data:`GAIN_RULE`.

    Gains are scanned upwards and the scan stops at the first gain that is not calm at every
    speed, so a robot whose limit is low costs few runs (the Khepera: 3 gains x 2 speeds x
    (physics + ideal unicycle), about 12 s on one core).

    Args:
        scenario: the robot, geometry and start to scan.
        drive: the robot's measured drive; its gain is replaced by each scanned value, so that
            the robust layer's margin sees the plant limit it would have.
        on_run: called with a description after every closed-loop run (progress).
    """
    speeds = [scale_speed(scenario, v) for v in SCAN_SPEEDS_MPS]
    runs: list[ScanRun] = []
    with tempfile.TemporaryDirectory(prefix="geofence-mujoco-identify-") as folder:
        facts = Path(folder) / "scan_facts.json"
        for gain in SCAN_GAINS_PER_S:
            write_facts_file(facts, _facts(scenario, drive._replace(max_heading_gain_per_s=gain), {}))
            verdicts = []
            for speed in speeds:
                run = _scan_run(scenario, gain, speed, facts, on_run)
                runs.append(run)
                verdicts.append(run.verdict)
            if "chatter" in verdicts:
                below = [g for g in SCAN_GAINS_PER_S if g < gain]
                limit = below[-1] if below else SCAN_GAINS_PER_S[0]
                return GainScan(limit, True, tuple(runs))
            if "undecided" in verdicts:
                return GainScan(KHEPERA_MAX_HEADING_GAIN_PER_S, False, tuple(runs))
    return GainScan(SCAN_GAINS_PER_S[-1], True, tuple(runs))


def _scan_run(
    scenario: Scenario, gain: float, speed: float, facts: Path, on_run: Callable[[str], None] | None
) -> ScanRun:
    """One gain and speed: the ideal unicycle first, the MuJoCo robot where that converges."""
    label = f"max_gain {gain:g} 1/s, v {speed:.3g} m/s"
    common = {"speed_mps": speed, "max_gain": gain, "facts": facts}
    ideal, _ = residual_m(scan_scenario(scenario, backend="kinematic", **common))
    if on_run is not None:
        on_run(f"{label}, ideal unicycle")
    if ideal > CHATTER_RESIDUAL_M:
        return ScanRun(gain, speed, ideal, None, None, "undecided")
    physical, turn_std = residual_m(scan_scenario(scenario, backend="physics", **common))
    if on_run is not None:
        on_run(f"{label}, MuJoCo robot")
    verdict = "chatter" if physical > CHATTER_RESIDUAL_M else "calm"
    return ScanRun(gain, speed, ideal, physical, turn_std, verdict)


def scan_run_count() -> int:
    """The most closed-loop runs :func:`gain_scan` makes (for a progress bar) [-]."""
    return 2 * len(SCAN_GAINS_PER_S) * len(SCAN_SPEEDS_MPS)


# --- facts -----------------------------------------------------------------------------------


def drive_facts(report: dict[str, Any], control_period_s: float, max_heading_gain_per_s: float) -> DriveFacts:
    """The robust layer's drive numbers from an :func:`open_loop` report.

    ``turn_lag_s`` is the step's ``lag_s`` rounded up to whole control periods (the loop sees
    the turn rate once a period; the e-puck's 6 ms become 10 ms); ``slip_time_s`` the mean over
    the turning circles; ``wheel_accel_mps2`` the launch's mean acceleration.
    """
    lag_s = report["turn_step"]["lag_s"]
    if lag_s is None:
        raise SimulationError(
            f"the turn rate never reached {100 * LAG_SHARE:g} % of its step in "
            f"{STEP_WINDOW_STEPS} physics steps: no turn lag can be identified"
        )
    periods = max(1, math.ceil(lag_s / control_period_s - 1e-9))
    slips = [c["slip_time_s"] for c in report["circles"] if c["slip_time_s"] is not None]
    return DriveFacts(
        wheel_accel_mps2=report["acceleration"]["accel_mps2"],
        turn_lag_s=periods * control_period_s,
        max_heading_gain_per_s=max_heading_gain_per_s,
        slip_time_s=float(np.mean(slips)),
    )


def _facts(scenario: Scenario, drive: DriveFacts, details: dict[str, Any]) -> FactsFile:
    dims = scenario.robot.dimensions
    dimensions = {name: float(getattr(dims, name)) for name in DIMENSION_FIELDS}
    return FactsFile(drive, scenario.robot.preset, dimensions, versions(), details)


class Identification(NamedTuple):
    """Everything :func:`identify` measured, and the facts file it makes."""

    report: dict[str, Any]
    """The :func:`open_loop` report."""
    scan: GainScan | None
    """The gain scan, or None when it was skipped."""
    facts: FactsFile


def identify(
    scenario: Scenario, *, scan: bool = True, on_run: Callable[[str], None] | None = None
) -> Identification:
    """Identify the scenario's robot (module docstring) and make its facts file.

    Args:
        scenario: a validated scenario; its backend is not used (the robot is always MuJoCo's).
        scan: run the gain scan; False keeps the Khepera's gain limit (and says so).
        on_run: called after each closed-loop run of the gain scan (progress).

    Raises:
        SimulationError: the model failed, or its turn rate never answered the step.
    """
    physical = variant(scenario, {"backend": "physics"})
    report = open_loop(physical)
    drive = drive_facts(report, physical.control_period_s, KHEPERA_MAX_HEADING_GAIN_PER_S)
    result = gain_scan(physical, drive, on_run) if scan else None
    if result is not None:
        drive = drive._replace(max_heading_gain_per_s=result.max_heading_gain_per_s)
    details = {
        "identified": report,
        "gain_scan": result.to_dict() if result is not None else None,
        "gain_source": _gain_source(result),
        "control_period_s": physical.control_period_s,
        "physics_timestep_s": physical.physics.timestep,
    }
    return Identification(report, result, _facts(physical, drive, details))


def _gain_source(result: GainScan | None) -> str:
    if result is None:
        return f"not scanned (--no-gain-scan): the Khepera's {KHEPERA_MAX_HEADING_GAIN_PER_S:g} 1/s"
    if not result.decided:
        return f"scan undecided: the Khepera's {KHEPERA_MAX_HEADING_GAIN_PER_S:g} 1/s"
    return "gain scan"
