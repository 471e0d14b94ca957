"""``geofence-mujoco identify SCENARIO.yaml``: measure the scenario's MuJoCo robot and write its facts file.

The facts file (:func:`geofence_mujoco.robots.plant_facts.write_facts_file`) holds the drive
numbers the robust layer uses, measured on the robot's own dimensions; a scenario names it in
``robot.plant_facts``. The file is written atomically, and an existing file is replaced only
if it is a facts file this tool wrote.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from geofence_mujoco.cli import options
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.progress import progress_bar, wants_progress
from geofence_mujoco.robots.plant_facts import PHYSICS_DRIVES, check_facts_destination, plant_facts

SUMMARY = "measure the robot's drive and write its plant facts file"
FACTS_SUFFIX = ".plant_facts.json"
"""The default facts file is the scenario file's path with this in place of ``.yaml``."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``identify`` subcommand."""
    parser = sub.add_parser(
        "identify",
        help=SUMMARY,
        description="Identify the scenario's MuJoCo robot (its preset with its explicit dimensions): "
        "steady circles, a turn-rate step, launches and a closed-loop gain scan (--no-gain-scan "
        "skips it). Write the plant facts the robust layer uses for it to a facts file; name "
        "that file in the scenario's robot.plant_facts.",
    )
    options.add_source(parser, "scenario", "scenario YAML file (its robot is identified)")
    options.add_set(parser, "robot.mass=0.7")
    parser.add_argument(
        "--facts",
        type=Path,
        default=None,
        metavar="FILE",
        help=f"facts file (.json) to write: new, or one this tool wrote before (default: the "
        f"scenario file's path with {FACTS_SUFFIX})",
    )
    parser.add_argument(
        "--no-gain-scan",
        action="store_true",
        help="skip the closed-loop gain scan and keep the Khepera's heading-gain limit (a second)",
    )
    options.add_progress(parser)
    options.add_debug(parser)
    parser.set_defaults(handler=identify)


def default_facts_path(source: Path) -> Path:
    """``scenarios/x.yaml`` -> ``scenarios/x.plant_facts.json``."""
    return source.with_name(source.stem + FACTS_SUFFIX)


def identify(args: argparse.Namespace) -> int:
    """Identify ``args.source``'s robot, write its facts file, print what was measured."""
    from geofence_mujoco.physics.identify import identify as measure
    from geofence_mujoco.physics.identify import scan_run_count
    from geofence_mujoco.robots.plant_facts import write_facts_file

    scenario = load_scenario(args.source, args.overrides)
    target = args.facts if args.facts is not None else default_facts_path(args.source)
    out = check_facts_destination(target, "--facts")
    scan = not args.no_gain_scan
    bar = progress_bar(scan_run_count(), "gain scan", "run", enabled=scan and wants_progress(args.progress))

    def on_run(label: str) -> None:
        if bar is not None:
            bar.set_postfix_str(label, refresh=False)
            bar.update(1)

    try:
        result = measure(scenario, scan=scan, on_run=on_run)
    finally:
        if bar is not None:
            bar.close()
    write_facts_file(out, result.facts, "--facts")
    for line in describe(result, scenario.robot.dimensions.wheel_separation_m):
        print(line)
    print(f"-> {out}")
    relative = os.path.relpath(os.path.abspath(out), os.path.abspath(args.source.parent))
    relative = os.path.abspath(out) if relative.startswith("..") else relative
    print(f"use                robot.plant_facts: {relative}  (relative to the scenario file's folder)")
    return 0


def describe(result, wheel_separation_m: float) -> list[str]:
    """The lines ``identify`` prints: what it measured and what the robust layer will use."""
    facts = result.facts
    report = result.report
    dims = facts.dimensions
    circles = [c for c in report["circles"] if c["turn_share"] is not None]
    step = report["turn_step"]
    accel = report["acceleration"]
    speed_shares = [c["speed_share"] for c in report["circles"]]
    lines = [
        f"robot              {facts.preset}: wheel radius {dims['wheel_radius_m']:g} m, separation "
        f"{dims['wheel_separation_m']:g} m, body radius {dims['body_radius_m']:g} m, "
        f"mass {dims['mass_kg']:g} kg, wheel limit {dims['wheel_speed_limit_mps']:g} m/s",
        f"steady circles     {len(speed_shares)}: speed share {_span(speed_shares, 100, '.2f')} %, "
        f"turn share {_span([c['turn_share'] for c in circles], 100, '.2f')} %, slip time "
        f"{_span([c['slip_time_s'] for c in circles], 1000, '.2f')} ms",
        f"turn step          0 -> {step['to_radps']:.3g} rad/s at {step['speed_mps']:.3g} m/s: "
        + ", ".join(f"{step[f'omega_at_{ms}ms']:.3g} after {ms} ms" for ms in (10, 20, 60, 150))
        + f", peak {step['peak_radps']:.3g}; 95 % first at {1000 * step['lag_s']:.0f} ms",
        f"launch             both wheels at one speed for "
        f"{_fmt(report['launch']['straight_for_s'], '.3g')} s of a turning start from rest",
        f"acceleration       {accel['accel_mps2']:.4g} m/s^2 (20 % to 80 % of {accel['target_mps']:.3g} m/s)",
    ]
    if result.scan is None:
        lines.append("gain scan          skipped (--no-gain-scan)")
    else:
        runs = "; ".join(
            f"{r.max_gain_per_s:g} 1/s at {r.speed_mps:.3g} m/s: {r.verdict} "
            f"({_cm(r.physics_residual_m)} physics, {_cm(r.kinematic_residual_m)} ideal)"
            for r in result.scan.runs
        )
        lines.append(f"gain scan          {runs}")
    gain_source = facts.details.get("gain_source", "")
    drive = facts.drive
    lines.append(
        f"drive facts        wheel_accel {drive.wheel_accel_mps2:.4g} m/s^2, "
        f"turn_lag {drive.turn_lag_s:g} s, max_heading_gain {drive.max_heading_gain_per_s:g} 1/s "
        f"({gain_source}), slip_time {1000 * drive.slip_time_s:.2f} ms"
    )
    shipped = PHYSICS_DRIVES[facts.preset]
    lines.append(
        f"preset's facts     {facts.preset}: wheel_accel {shipped.wheel_accel_mps2:g} m/s^2, turn_lag "
        f"{shipped.turn_lag_s:g} s, max_heading_gain {shipped.max_heading_gain_per_s:g} 1/s, slip_time "
        f"{1000 * shipped.slip_time_s:.2f} ms"
    )
    used = plant_facts("physics", wheel_separation_m, preset=facts.preset, drive=drive)
    lines.append(
        f"robust layer uses  lag {used.lag_s:g} s, turn accel max {used.turn_accel_max_radps2:.4g} rad/s^2, "
        f"max heading gain {used.max_heading_gain_per_s:g} 1/s, accel max {used.accel_max_mps2:.4g} m/s^2, "
        f"slip time {1000 * used.slip_time_s:.2f} ms"
    )
    return lines


def _span(values: list[float], scale: float, spec: str) -> str:
    low, high = scale * min(values), scale * max(values)
    return format(low, spec) if math.isclose(low, high) else f"{low:{spec}} to {high:{spec}}"


def _cm(value: float | None) -> str:
    if value is None:
        return "not run"
    return "left the fence" if math.isinf(value) else f"{100 * value:.2f} cm"


def _fmt(value: float | None, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)
