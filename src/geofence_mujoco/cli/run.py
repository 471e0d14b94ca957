"""``geofence-mujoco run SCENARIO.yaml``: simulate a scenario and write its run folder."""

from __future__ import annotations

import argparse

from geofence_mujoco.cli import options
from geofence_mujoco.cli.console import announce, print_verdict, print_warnings
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.errors import UsageError
from geofence_mujoco.runs.output import default_out
from geofence_mujoco.runs.resources import check_workers

SUMMARY = "simulate and write summary, log, plots"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``run`` subcommand."""
    parser = sub.add_parser(
        "run",
        help=SUMMARY,
        description="Simulate a scenario and write its run folder: summary.json, log.csv, plots "
        "and the MP4. Exit 1 when the robot leaves the fence, 3 when the simulation stops early.",
    )
    options.add_source(parser, "scenario", "scenario YAML file")
    options.add_set(parser, "robot.speed=0.3")
    options.add_out(parser, "runs/<name>/")
    options.add_video(parser)
    options.add_workers(parser, "video rendering")
    options.add_progress(parser)
    options.add_debug(parser)
    parser.set_defaults(handler=run)


def refuse_contradicting_video(args: argparse.Namespace) -> None:
    """``--video`` and ``--no-video`` together are a bad command line."""
    if args.video is not None and args.no_video:
        raise UsageError(f"geofence-mujoco {args.command}: --video and --no-video contradict each other")


def run(args: argparse.Namespace) -> int:
    """Simulate ``args.source``, write its run folder, print the verdict; the run's exit code."""
    from geofence_mujoco.runs.runner import run_scenario

    refuse_contradicting_video(args)
    scenario = load_scenario(args.source, args.overrides)
    check_workers(args.workers, "--workers")
    announce(scenario, video=not args.no_video)
    outcome = run_scenario(
        scenario,
        args.out if args.out is not None else default_out(scenario.name),
        video=not args.no_video,
        video_path=args.video,
        workers=args.workers,
        progress=args.progress,
    )
    print_warnings(scenario)
    print_verdict(outcome.summary, f"-> {outcome.out_dir}")
    return outcome.exit_code
