"""``geofence-mujoco check SCENARIO.yaml``: validate a scenario and print its a-priori figures."""

from __future__ import annotations

import argparse

from geofence_mujoco.cli import options
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.errors import InfeasibleStartError, Judged, judged_exit_code
from geofence_mujoco.runs.resources import check_run_budget
from geofence_mujoco.runs.runlog import dumps_json

SUMMARY = "validate and print a-priori figures"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``check`` subcommand."""
    parser = sub.add_parser(
        "check",
        help=SUMMARY,
        description="Validate a scenario and print its a-priori figures: geometry, feasible start, "
        "Theorem 6 bounds, wheel limits. Exit 1 when the start is infeasible; nothing is simulated.",
    )
    options.add_source(parser, "scenario", "scenario YAML file")
    options.add_set(parser, "robot.speed=0.3")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    options.add_debug(parser)
    parser.set_defaults(handler=check)


def check(args: argparse.Namespace) -> int:
    """Print the a-priori report of ``args.source``; exit 1 when its start cannot run."""
    from geofence_mujoco.runs.check_report import a_priori, format_report

    scenario = load_scenario(args.source, args.overrides)
    check_run_budget(scenario, video=False)
    try:
        report = a_priori(scenario)
    except InfeasibleStartError as err:
        if args.json:
            print(dumps_json({"scenario": scenario.name, "feasible": False, "infeasible_reason": str(err)}))
        raise
    print(dumps_json(report.to_dict()) if args.json else format_report(report))
    return judged_exit_code(Judged(1, n_breached=int(not report.runnable)))
