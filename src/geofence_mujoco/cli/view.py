"""``geofence-mujoco view SCENARIO.yaml``: watch the closed loop live in MuJoCo's viewer."""

from __future__ import annotations

import argparse
from pathlib import Path

from geofence_mujoco.cli import options
from geofence_mujoco.cli.console import announce, print_verdict
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.errors import ConfigError, UsageError
from geofence_mujoco.runs.output import check_out_dir

SUMMARY = "watch the closed loop live in MuJoCo's viewer"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``view`` subcommand."""
    parser = sub.add_parser(
        "view",
        help=SUMMARY,
        description="Watch the closed loop live in MuJoCo's viewer (space pauses, R restarts, +/- "
        "change the speed, B switches to the baseline, P pushes the robot); with --duration and "
        "--screenshot it runs headless. Exit code of the last run viewed.",
    )
    options.add_source(parser, "scenario", "scenario YAML file")
    options.add_set(parser, "robot.speed=0.3")
    parser.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second (default 1)")
    parser.add_argument(
        "--screenshot", type=Path, default=None, help="with --duration: run headless, save the last frame"
    )
    parser.add_argument("--duration", type=float, default=None, help="stop after this many simulated seconds")
    options.add_out(parser, "none: the viewed run is not written")
    options.add_debug(parser)
    parser.set_defaults(handler=view)


def view(args: argparse.Namespace) -> int:
    """Open the viewer on ``args.source``; print the verdict of the last run; its exit code."""
    from geofence_mujoco.viewer.session import ViewSession, ViewState, check_screenshot_path, run_viewer

    scenario = load_scenario(args.source, args.overrides)
    ViewState(speed=args.speed)  # validates --speed before anything opens
    if args.screenshot is not None and args.duration is None:
        raise UsageError("geofence-mujoco view: --screenshot needs --duration (simulated seconds)")
    if args.duration is not None and not 0.0 < args.duration <= scenario.duration:
        raise ConfigError("--duration", args.duration, f"must be in (0, duration = {scenario.duration:g}] s")
    screenshot = check_screenshot_path(args.screenshot) if args.screenshot is not None else None
    out_dir = check_out_dir(args.out) if args.out is not None else None
    announce(scenario, video=False)
    session = ViewSession(args.source, args.overrides)
    sim = run_viewer(session, speed=args.speed, duration_s=args.duration, screenshot=screenshot)
    if out_dir is not None:
        _write(sim, out_dir)
    where = [f"{sim.summary.duration_s:g} s viewed"]
    if screenshot is not None:
        where.append(f"screenshot {screenshot}")
    if out_dir is not None:
        where.append(f"-> {out_dir}")
    print_verdict(sim.summary, "(" + ", ".join(where) + ")")
    return sim.exit_code


def _write(sim, out_dir: Path) -> None:
    from geofence_mujoco.runs.output import atomic_directory
    from geofence_mujoco.runs.runner import write_run_folder

    with atomic_directory(out_dir) as staging:
        write_run_folder(sim, staging)
