"""``geofence-mujoco``: check a scenario's a-priori figures, run it, compare it, sweep it, view it.

Exit codes: the one table of every command, :data:`geofence_mujoco.errors.EXIT_CODES`.
Every message is one line; ``--debug`` adds the traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from geofence_mujoco import __version__
from geofence_mujoco.cli.parsing import OneLineParser
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.errors import (
    EXIT_BREACH_OR_INFEASIBLE,
    EXIT_OK,
    ConfigError,
    InfeasibleStartError,
    UsageError,
    one_line,
    report_failure,
    sigterm_interrupts,
)
from geofence_mujoco.runs.output import check_out_dir, default_out
from geofence_mujoco.runs.resources import ANNOUNCE_TIME_S, check_run_budget, check_workers
from geofence_mujoco.runs.runlog import dumps_json

if TYPE_CHECKING:
    from geofence_mujoco.runs.results import RunSummary

COMMANDS = ("check", "run", "compare", "sweep", "view", "map")


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="geofence-mujoco",
        description="Möbius geofence controller on a unicycle / MuJoCo Khepera IV.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("scenario", type=Path, help="scenario YAML file")
    common.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value, e.g. --set robot.speed=0.3 (repeatable)",
    )
    common.add_argument("--debug", action="store_true", help="print the traceback of an error")
    check = sub.add_parser("check", parents=[common], help="validate and print a-priori figures")
    check.add_argument("--json", action="store_true", help="print one JSON object")
    run = sub.add_parser("run", parents=[common], help="simulate and write summary, log, plots")
    compare = sub.add_parser(
        "compare", parents=[common], help="run two variants from the same start, side-by-side video"
    )
    compare.add_argument(
        "--against",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="what the second variant changes (repeatable; default controller.law=baseline)",
    )
    for command, default in ((run, "runs/<name>/"), (compare, "runs/<name>-compare/")):
        command.add_argument(
            "--out",
            default=None,
            help=f"folder to create, or a previous one of this tool to replace (default {default})",
        )
        command.add_argument("--no-video", action="store_true", help="skip the MP4")
        command.add_argument("--video", type=Path, default=None, help="write the MP4 here (any folder)")
        command.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    run.add_argument("--workers", type=int, default=None, help="render processes (default: all cores)")
    view = sub.add_parser("view", parents=[common], help="watch the closed loop live in MuJoCo's viewer")
    view.add_argument("--speed", type=float, default=1.0, help="simulated seconds per second (default 1)")
    view.add_argument(
        "--screenshot", type=Path, default=None, help="with --duration: run headless, save the last frame"
    )
    view.add_argument("--duration", type=float, default=None, help="stop after this many simulated seconds")
    view.add_argument("--out", default=None, help="also write the run folder of the last run here")
    sub.add_parser(
        "sweep",
        add_help=False,
        help="Monte Carlo sweep over starts, noise, speeds, laws (see 'sweep --help')",
    )
    sub.add_parser(
        "map",
        add_help=False,
        help="feasible window and simulated containment over the fence (see 'map --help')",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code (never raises).

    After MuJoCo's viewer has been open (``view``), the process ends here with the code
    (:func:`geofence_mujoco.viewer.session.exit_now`): a normal interpreter exit would segfault.
    """
    code = _main(argv)
    view = sys.modules.get("geofence_mujoco.viewer.session")
    if view is not None and view.VIEWER_OPENED:
        view.exit_now(code)
    return code


def _main(argv: list[str] | None) -> int:
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    debug = "--debug" in argv
    source = None
    try:
        with sigterm_interrupts():
            if argv[:1] == ["sweep"]:
                from geofence_mujoco.cli.sweep import main as sweep_main

                return sweep_main(argv[1:])
            if argv[:1] == ["map"]:
                from geofence_mujoco.cli.map import main as map_main

                return map_main(argv[1:])
            args = _parser().parse_args(argv)
            source = str(args.scenario)
            return _dispatch(args)
    except SystemExit as exit_:  # --help
        return exit_.code if isinstance(exit_.code, int) else EXIT_OK
    except BrokenPipeError:  # the reader of stdout went away (``| head``): nothing left to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except BaseException as err:
        return report_failure(err, source=source, debug=debug)


def _dispatch(args: argparse.Namespace) -> int:
    if getattr(args, "video", None) is not None and args.no_video:
        raise UsageError(f"geofence-mujoco {args.command}: --video and --no-video contradict each other")
    scenario = load_scenario(args.scenario, args.overrides)
    if args.command == "check":
        return _check(scenario, args.json)
    if args.command == "compare":
        return _compare(args, scenario)
    if args.command == "view":
        return _view(args, scenario)
    check_workers(args.workers, "--workers")
    _announce(scenario, video=not args.no_video)
    from geofence_mujoco.runs.runner import run_scenario

    outcome = run_scenario(
        scenario,
        args.out if args.out is not None else default_out(scenario.name),
        video=not args.no_video,
        video_path=args.video,
        workers=args.workers,
        progress=False if args.no_progress else None,
    )
    _print_verdict(outcome.summary, f"-> {outcome.out_dir}")
    return outcome.exit_code


def _print_verdict(s: RunSummary, tail: str) -> None:
    """The one-line result of a run (and its simulation error on stderr)."""
    verdict = "stayed inside the fence" if s.contained else "LEFT THE FENCE"
    if s.status != "ok":
        verdict = f"STOPPED by a simulation error (until then it {verdict.lower()})"
    print(
        f"{s.scenario}: {verdict}; min fence margin {s.min_fence_margin_m:.4f} m, "
        f"final orbit error {s.final_orbit_error_m:.4f} m, max |E|/delta_T "
        f"{_fmt(s.max_E_over_delta_T, '.3f')}, saturated {100 * s.saturated_fraction:.1f} % "
        f"{tail}"
    )
    if s.video is not None:
        print(f"video: {s.video['path']}")
    if s.status != "ok":
        print(one_line(f"simulation error: {s.error}"), file=sys.stderr)


def _view(args, scenario) -> int:
    from geofence_mujoco.viewer.session import ViewSession, ViewState, check_screenshot_path, run_viewer

    ViewState(speed=args.speed)  # validates --speed before anything opens
    if args.screenshot is not None and args.duration is None:
        raise UsageError("geofence-mujoco view: --screenshot needs --duration (simulated seconds)")
    if args.duration is not None and not 0.0 < args.duration <= scenario.duration:
        raise ConfigError("--duration", args.duration, f"must be in (0, duration = {scenario.duration:g}] s")
    screenshot = check_screenshot_path(args.screenshot) if args.screenshot is not None else None
    out_dir = check_out_dir(args.out) if args.out is not None else None
    _announce(scenario, video=False)
    session = ViewSession(args.scenario, args.overrides)
    sim = run_viewer(session, speed=args.speed, duration_s=args.duration, screenshot=screenshot)
    if out_dir is not None:
        from geofence_mujoco.runs.output import atomic_directory
        from geofence_mujoco.runs.runner import write_run_folder

        with atomic_directory(out_dir) as staging:
            write_run_folder(sim, staging)
    s = sim.summary
    where = [f"{s.duration_s:g} s viewed"]
    if screenshot is not None:
        where.append(f"screenshot {screenshot}")
    if out_dir is not None:
        where.append(f"-> {out_dir}")
    _print_verdict(s, "(" + ", ".join(where) + ")")
    return sim.exit_code


def _fmt(value: float | None, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def _announce(scenario, *, video: bool) -> None:
    """Refuse a run past the resource limits; announce a long one on stderr."""
    estimate = check_run_budget(scenario, video=video)
    if estimate.time_s > ANNOUNCE_TIME_S:
        print(f"note: {scenario.name} will need {estimate.describe()}", file=sys.stderr)


def _compare(args, first) -> int:
    from geofence_mujoco.runs.compare import DEFAULT_AGAINST, run_comparison

    against = list(args.against or DEFAULT_AGAINST)
    second = load_scenario(args.scenario, [*args.overrides, *against])
    for scenario in (first, second):
        _announce(scenario, video=not args.no_video)
    out_dir = check_out_dir(args.out if args.out is not None else default_out(first.name, "-compare"))
    report = run_comparison(
        first,
        second,
        out_dir,
        video=not args.no_video,
        video_path=args.video,
        progress=False if args.no_progress else None,
    )
    for label, figures in report["variants"].items():
        verdict = "stayed inside" if figures["contained"] else "LEFT THE FENCE"
        print(
            f"{label:>14}: {verdict}; min fence margin {figures['min_fence_margin_m']:+.4f} m, "
            f"final orbit error {figures['final_orbit_error_m']:.4f} m"
        )
    print(f"-> {out_dir}" + (f", video {report['video']['path']}" if "video" in report else ""))
    contained = [figures["contained"] for figures in report["variants"].values()]
    return EXIT_OK if contained[0] else EXIT_BREACH_OR_INFEASIBLE


def _check(scenario, as_json: bool) -> int:
    from geofence_mujoco.runs.check_report import a_priori, format_report

    check_run_budget(scenario, video=False)
    try:
        report = a_priori(scenario)
    except InfeasibleStartError as err:
        if as_json:
            print(dumps_json({"scenario": scenario.name, "feasible": False, "infeasible_reason": str(err)}))
        raise
    print(dumps_json(report.to_dict()) if as_json else format_report(report))
    return EXIT_OK if report.runnable else EXIT_BREACH_OR_INFEASIBLE


if __name__ == "__main__":
    sys.exit(main())
