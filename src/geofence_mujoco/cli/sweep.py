"""``geofence-mujoco sweep SWEEP.yaml``: plan, validate and run a Monte Carlo sweep.

Exit codes (the table of :mod:`geofence_mujoco.errors`): 0 every run that could start stayed
inside the fence; 1 the sweep completed but some run breached the fence; 2 invalid input,
including an output folder that is not a sweep folder or holds unreadable results (one line
naming the field, no run started); 3 a run diverged or failed; 130 interrupted (finished
runs are saved: the same command resumes).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

from geofence_mujoco.cli.parsing import OneLineParser, parse_or_exit_code
from geofence_mujoco.errors import (
    EXIT_INTERRUPTED,
    EXIT_SIMULATION_ERROR,
    ConfigError,
    one_line,
    report_failure,
)
from geofence_mujoco.progress import progress_bar, wants_progress
from geofence_mujoco.runs.output import SWEEPS_ROOT
from geofence_mujoco.runs.resources import PLAN_ANNOUNCE_S, check_plan_budget, check_workers, describe_need
from geofence_mujoco.sweep.driver import SweepInterruptedError, report_saved, run_sweep
from geofence_mujoco.sweep.executors import (
    DASK_HINT,
    EXECUTORS,
    SCHEDULER_EXECUTORS,
    default_workers,
    make_executor,
    resolve_executor,
)
from geofence_mujoco.sweep.interrupts import interruptible
from geofence_mujoco.sweep.plan import plan_sweep
from geofence_mujoco.sweep.spec import load_sweep
from geofence_mujoco.sweep.stats import CONFIDENCE
from geofence_mujoco.sweep.store import ResultStore


def _parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="geofence-mujoco sweep",
        description="Run a Monte Carlo sweep of scenarios (see sweeps/README.md for the file format).",
    )
    parser.add_argument("sweep", type=Path, help="sweep YAML file")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a sweep-file value, e.g. --set samples=5 or --set set.duration=10 (repeatable)",
    )
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default runs/sweeps/<name>/)")
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="auto",
        help="where runs execute: batch (kinematic runs vectorised in chunks), local (one process per "
        "run), dask, or auto (default: batch when every run is kinematic, else local)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (default: start a local cluster)",
    )
    parser.add_argument("--restart", action="store_true", help="discard earlier results in the output folder")
    parser.add_argument("--check", action="store_true", help="validate and plan only; print the plan")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="write the report of the runs saved so far in the output folder; run nothing",
    )
    parser.add_argument("--debug", action="store_true", help="print the traceback of an error")
    bar = parser.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress", dest="progress", action="store_const", const=True, help="always show progress"
    )
    bar.add_argument(
        "--no-progress", dest="progress", action="store_const", const=False, help="never show progress"
    )
    return parser


def main(argv: list[str]) -> int:
    """Entry point of ``geofence-mujoco sweep``; returns the exit code."""
    args = parse_or_exit_code(_parser(), argv)
    if isinstance(args, int):
        return args
    show = wants_progress(args.progress)
    with interruptible():
        try:
            workers = default_workers() if args.workers is None else check_workers(args.workers)
            _check_options(args)
            spec = load_sweep(args.sweep, args.overrides)
            _announce_plan(spec.n_runs, spec.samples)
            plan = plan_sweep(spec, on_run=_plan_bar(spec.n_runs, show))
            out_dir = args.out if args.out is not None else SWEEPS_ROOT / spec.name
            saved = ResultStore(out_dir).check(plan.digest, args.restart)
            if args.check:
                print(
                    f"{spec.name}: {len(plan.runs)} runs ({spec.n_cells} cells x {spec.samples} samples), "
                    f"{plan.n_infeasible} infeasible samples, {saved} already saved in {out_dir}; "
                    f"digest {plan.digest[:16]}"
                )
                return 0
            kind = resolve_executor(
                args.executor, [run.scenario for run in plan.runs if run.infeasible is None]
            )
            executor = make_executor(kind, workers, args.scheduler)
        except KeyboardInterrupt:
            print("interrupted before any run started", file=sys.stderr)
            return EXIT_INTERRUPTED
        except Exception as err:
            return report_failure(err, source=str(args.sweep), debug=args.debug)
        try:
            if args.report_only:
                outcome = report_saved(plan, out_dir)
            else:
                outcome = run_sweep(plan, out_dir, executor, restart=args.restart, progress=show)
        except SweepInterruptedError as err:
            print(one_line(f"interrupted: {err}; rerun the same command to resume"), file=sys.stderr)
            return EXIT_INTERRUPTED
        except KeyboardInterrupt:
            print(
                "interrupted while writing the report; the runs are saved: rerun to resume", file=sys.stderr
            )
            return EXIT_INTERRUPTED
        except ConfigError as err:
            return report_failure(err, source=str(args.sweep), debug=args.debug)
        except Exception as err:
            if args.debug:
                report_failure(err, debug=True)
            message = f"error: the sweep stopped: {type(err).__name__}: {err}; rerun to resume"
            print(one_line(message), file=sys.stderr)
            return EXIT_SIMULATION_ERROR
        finally:
            executor.close()
    print(_verdict(outcome.report, outcome.n_executed, outcome.n_resumed, out_dir))
    return outcome.exit_code


def _announce_plan(n_runs: int, samples: int) -> None:
    """Refuse a plan past the budget (:func:`check_plan_budget`); say what a long one will take."""
    time_s, memory = check_plan_budget(n_runs, samples)
    if time_s > PLAN_ANNOUNCE_S:
        print(f"planning {n_runs} runs: {describe_need(time_s, memory)}", file=sys.stderr)


def _check_options(args: argparse.Namespace) -> None:
    if args.scheduler is not None and args.executor not in SCHEDULER_EXECUTORS:
        raise ConfigError("--scheduler", args.scheduler, "only applies with --executor dask or batch")
    dask = args.executor == "dask" or (args.executor == "batch" and args.scheduler is not None)
    if dask and importlib.util.find_spec("distributed") is None:
        raise ConfigError(
            "--executor", args.executor, f"needs dask.distributed, which is not installed: {DASK_HINT}"
        )


def _verdict(report: dict, executed: int, resumed: int, out_dir: Path) -> str:
    overall = report["overall"]
    counts = ", ".join(f"{n} {o}" for o, n in report["outcomes"].items() if n)
    rate = ""
    if overall["n_runs"]:
        low, high = overall["containment_ci95"]
        rate = (
            f"; contained {overall['n_contained']}/{overall['n_runs']} = "
            f"{100 * overall['containment_rate']:.2f} % ({100 * CONFIDENCE:.0f} % CI "
            f"[{100 * low:.2f}, {100 * high:.2f}] %)"
        )
    return (
        f"{report['sweep']}: {report['n_saved']} runs ({executed} run now, {resumed} resumed): "
        f"{counts}{rate} -> {out_dir / 'report.md'}"
    )


def _plan_bar(total: int, enabled: bool):
    bar = progress_bar(total, "plan", "run", enabled=enabled and total >= 500)
    if bar is None:
        return None

    def update(index: int) -> None:
        bar.update(1)
        if index == total - 1:
            bar.close()

    return update
