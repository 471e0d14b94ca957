"""``geofence-mujoco``: check a scenario's a-priori figures, or run it.

Exit codes: 0 success; 1 the run or check completed but the fence was breached or the
start is infeasible; 2 invalid input (one message naming the field, nothing written);
3 the simulation diverged or MuJoCo warned (the run folder records it).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from geofence_mujoco.errors import ConfigError, InfeasibleStartError, RenderError, SimulationError
from geofence_mujoco.report import a_priori, format_report
from geofence_mujoco.runner import (
    EXIT_BREACH_OR_INFEASIBLE,
    EXIT_INVALID_INPUT,
    EXIT_OK,
    EXIT_SIMULATION_ERROR,
    run_scenario,
)
from geofence_mujoco.scenario import load_scenario


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="geofence-mujoco",
        description="Möbius geofence controller on a unicycle / MuJoCo Khepera IV.",
    )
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
    check = sub.add_parser("check", parents=[common], help="validate and print a-priori figures")
    check.add_argument("--json", action="store_true", help="print one JSON object")
    run = sub.add_parser("run", parents=[common], help="simulate and write summary, log, plots")
    run.add_argument("--out", type=Path, default=None, help="run folder (default runs/<name>/)")
    run.add_argument("--no-video", action="store_true", help="skip the MP4")
    run.add_argument("--video", type=Path, default=None, help="write the MP4 here instead")
    run.add_argument("--workers", type=int, default=None, help="render processes (default: all cores)")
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
    compare.add_argument("--out", type=Path, default=None, help="folder (default runs/<name>-compare/)")
    compare.add_argument("--no-video", action="store_true", help="skip the side-by-side MP4")
    compare.add_argument("--video", type=Path, default=None, help="write the MP4 here instead")
    compare.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    sub.add_parser(
        "sweep",
        add_help=False,
        help="Monte Carlo sweep over starts, noise, speeds, laws (see 'sweep --help')",
    )
    run.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["sweep"]:
        from geofence_mujoco.sweep.command import main as sweep_main

        return sweep_main(argv[1:])
    args = _parser().parse_args(argv)
    try:
        scenario = load_scenario(args.scenario, args.overrides)
        if args.command == "check":
            return _check(scenario, args.json)
        if args.command == "compare":
            return _compare(args, scenario)
        if args.video is not None and args.video.suffix != ".mp4":
            raise ConfigError("--video", str(args.video), "must be a file path ending in .mp4")
        if args.workers is not None and args.workers < 1:
            raise ConfigError("--workers", args.workers, "must be an integer >= 1")
        out_dir = args.out if args.out is not None else Path("runs") / scenario.name
        outcome = run_scenario(
            scenario,
            out_dir,
            video=not args.no_video,
            video_path=args.video,
            workers=args.workers,
            progress=False if args.no_progress else None,
        )
    except ConfigError as err:
        print(f"error: {args.scenario}: {err}", file=sys.stderr)
        return EXIT_INVALID_INPUT
    except InfeasibleStartError as err:
        print(f"infeasible start: {err}", file=sys.stderr)
        return EXIT_BREACH_OR_INFEASIBLE
    except SimulationError as err:
        print(f"simulation error: {err}", file=sys.stderr)
        return EXIT_SIMULATION_ERROR
    except RenderError as err:
        print(f"video error: {str(err).splitlines()[0]} (the run folder was not written)", file=sys.stderr)
        return EXIT_SIMULATION_ERROR
    s = outcome.summary
    verdict = "stayed inside the fence" if s["contained"] else "LEFT THE FENCE"
    print(
        f"{s['scenario']}: {verdict}; min fence margin {s['min_fence_margin_m']:.4f} m, "
        f"final orbit error {s['final_orbit_error_m']:.4f} m, max |E|/delta_T "
        f"{s['max_E_over_delta_T']:.3f}, saturated {100 * s['saturated_fraction']:.1f} % "
        f"-> {outcome.out_dir}"
    )
    if s["status"] != "ok":
        print(f"simulation error: {s.get('error')}", file=sys.stderr)
    return outcome.exit_code


def _compare(args, first) -> int:
    from geofence_mujoco.compare import DEFAULT_AGAINST, run_comparison

    if args.video is not None and args.video.suffix != ".mp4":
        raise ConfigError("--video", str(args.video), "must be a file path ending in .mp4")
    against = list(args.against or DEFAULT_AGAINST)
    second = load_scenario(args.scenario, [*args.overrides, *against])
    out_dir = args.out if args.out is not None else Path("runs") / f"{first.name}-compare"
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
    report = a_priori(scenario)
    print(json.dumps(report, indent=2) if as_json else format_report(report))
    return EXIT_OK if report["feasible"] or report["prealign"] else EXIT_BREACH_OR_INFEASIBLE


if __name__ == "__main__":
    sys.exit(main())
