"""``geofence-mujoco compare SCENARIO.yaml``: two variants from the same start, side by side."""

from __future__ import annotations

import argparse

from geofence_mujoco.cli import options
from geofence_mujoco.cli.console import announce, print_warnings
from geofence_mujoco.cli.run import refuse_contradicting_video
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.errors import judged_exit_code
from geofence_mujoco.runs.output import COMPARE_SUFFIX, check_out_dir, default_out

SUMMARY = "run two variants from the same start, side-by-side video"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``compare`` subcommand."""
    parser = sub.add_parser(
        "compare",
        help=SUMMARY,
        description="Run a scenario and a variant of it from the same start; write both run "
        "folders, compare.json, overlay.png (both paths) and a side-by-side MP4. Both variants are "
        "judged: exit 1 when either leaves the fence, 3 when either stops early.",
    )
    options.add_source(parser, "scenario", "scenario YAML file")
    options.add_set(parser, "robot.speed=0.3")
    parser.add_argument(
        "--against",
        action="append",
        default=None,
        metavar="KEY=VALUE|LAW",
        help="what the second variant changes (repeatable; default controller.law=baseline); a law "
        "name alone (cbf, baseline, mobius) means controller.law=LAW",
    )
    options.add_out(parser, "runs/<name>-compare/")
    options.add_video(parser)
    options.add_progress(parser)
    options.add_debug(parser)
    parser.set_defaults(handler=compare)


def compare(args: argparse.Namespace) -> int:
    """Run both variants of ``args.source``, print one line each; exit code of the worse one."""
    from geofence_mujoco.runs.compare import DEFAULT_AGAINST, expand_against, run_comparison

    refuse_contradicting_video(args)
    first = load_scenario(args.source, args.overrides)
    against = expand_against(args.against or list(DEFAULT_AGAINST))
    second = load_scenario(args.source, [*args.overrides, *against])
    for scenario in (first, second):
        announce(scenario, video=not args.no_video)
    out_dir = check_out_dir(args.out if args.out is not None else default_out(first.name, COMPARE_SUFFIX))
    comparison = run_comparison(
        first, second, out_dir, video=not args.no_video, video_path=args.video, progress=args.progress
    )
    report = comparison.report
    print_warnings(first, second)
    for label, figures in report["variants"].items():
        verdict = "stayed inside" if figures["contained"] else "LEFT THE FENCE"
        print(
            f"{label:>14}: {verdict}; min fence margin {figures['min_fence_margin_m']:+.4f} m, "
            f"final orbit error {figures['final_orbit_error_m']:.4f} m"
        )
    print(f"-> {out_dir}" + (f", video {report['video']['path']}" if "video" in report else ""))
    return judged_exit_code(comparison.judged())
