"""``geofence-mujoco sweep SWEEP.yaml``: plan, validate and run a Monte Carlo sweep.

Every run the sweep executes is judged (infeasible samples are drawn but not run): exit 1
when one breached the fence, 3 when one failed, 130 interrupted (finished runs are saved: the
same command resumes); 2 invalid input, including an output folder that is not a sweep folder
or holds unreadable results (one line naming the field, no run started).

The sweep machinery (driver, executors) is imported when the command runs, not when the
parser is built, so that every other command starts without it (and without matplotlib).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from geofence_mujoco.cli import options
from geofence_mujoco.cli.guard import on_interrupt
from geofence_mujoco.errors import EXIT_OK, ConfigError, InterruptedCommandError, plural
from geofence_mujoco.progress import progress_bar, wants_progress
from geofence_mujoco.runs.output import SWEEPS_ROOT
from geofence_mujoco.runs.resources import PLAN_ANNOUNCE_S, check_plan_budget, check_workers, describe_need
from geofence_mujoco.sweep.plan import SweepPlan, plan_sweep
from geofence_mujoco.sweep.spec import load_sweep
from geofence_mujoco.sweep.stats import CONFIDENCE
from geofence_mujoco.sweep.store import ResultStore

if TYPE_CHECKING:
    from geofence_mujoco.sweep.driver import SweepOutcome
    from geofence_mujoco.sweep.executors import Executor

SUMMARY = "Monte Carlo sweep over starts, noise, speeds, laws"


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``sweep`` subcommand."""
    parser = sub.add_parser(
        "sweep",
        help=SUMMARY,
        description="Run a Monte Carlo sweep of scenarios (see sweeps/README.md for the file format).",
        epilog="Every run the sweep executes is judged: exit 1 when one left the fence, 3 when one "
        "failed; infeasible samples are counted, not run. Interrupted, the finished runs are saved "
        "and the same command resumes.",
    )
    options.add_source(parser, "sweep", "sweep YAML file")
    options.add_set(parser, "samples=5 or --set set.duration=10")
    options.add_workers(parser, "one run each")
    options.add_out(parser, "runs/sweeps/<name>/", as_path=True)
    parser.add_argument(
        "--executor",
        type=executor_kind,
        default="auto",
        help="where runs execute: batch (Möbius-law runs vectorised in chunks, kinematic or physics), "
        "local (one process per run), dask, or auto (default: batch when every run has the Möbius "
        "law, else local)",
    )
    options.add_scheduler(parser, "start a local cluster")
    parser.add_argument("--restart", action="store_true", help="discard earlier results in the output folder")
    parser.add_argument("--check", action="store_true", help="validate and plan only; print the plan")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="write the report of the runs saved so far in the output folder; run nothing",
    )
    options.add_debug(parser)
    options.add_progress(parser)
    parser.set_defaults(handler=sweep)


def executor_kind(value: str) -> str:
    """``--executor``'s value, one of :data:`geofence_mujoco.sweep.executors.EXECUTORS`."""
    from geofence_mujoco.sweep.executors import EXECUTORS

    if value not in EXECUTORS:
        allowed = ", ".join(repr(kind) for kind in EXECUTORS)
        raise argparse.ArgumentTypeError(f"invalid choice: {value!r} (choose from {allowed})")
    return value


def main(argv: Sequence[str]) -> int:
    """``geofence-mujoco sweep ARGV``: the console script's entry point with ``sweep`` first."""
    from geofence_mujoco.cli.app import main as cli_main

    return cli_main(["sweep", *argv])


def sweep(args: argparse.Namespace) -> int:
    """Plan the sweep of ``args.source``; print the plan (``--check``) or run it and report."""
    from geofence_mujoco.sweep.executors import default_workers, make_executor, resolve_executor

    show = wants_progress(args.progress)
    with on_interrupt("no run started"):
        workers = default_workers() if args.workers is None else check_workers(args.workers)
        _check_options(args)
        spec = load_sweep(args.source, args.overrides)
        _announce_plan(spec.n_runs, spec.samples)
        plan = plan_sweep(spec, on_run=_plan_bar(spec.n_runs, show))
        out_dir = args.out if args.out is not None else SWEEPS_ROOT / spec.name
        saved = ResultStore(out_dir).check(plan.digest, args.restart)
        kind = resolve_executor(args.executor, [run.scenario for run in plan.runs if run.infeasible is None])
        if args.check:
            print(
                f"{spec.name}: {len(plan.runs)} runs ({plural(spec.n_cells, 'cell')} x "
                f"{plural(spec.samples, 'sample')}), "
                f"{plan.n_infeasible} infeasible samples, {saved} already saved in {out_dir}; "
                f"digest {plan.digest[:16]}"
            )
            return EXIT_OK
        executor = make_executor(kind, workers, args.scheduler)
    try:
        outcome = _execute(args, plan, out_dir, executor, show)
    finally:
        executor.close()
    print(_verdict(outcome.report, outcome.n_executed, outcome.n_resumed, out_dir))
    return outcome.exit_code


def _execute(args, plan: SweepPlan, out_dir: Path, executor: Executor, show: bool) -> SweepOutcome:
    from geofence_mujoco.sweep.driver import SweepInterruptedError, report_saved, run_sweep

    try:
        with on_interrupt("while writing the report; the runs are saved: rerun to resume"):
            if args.report_only:
                return report_saved(plan, out_dir)
            return run_sweep(plan, out_dir, executor, restart=args.restart, progress=show)
    except SweepInterruptedError as err:
        raise InterruptedCommandError(f"{err}; rerun the same command to resume") from None


def _announce_plan(n_runs: int, samples: int) -> None:
    """Refuse a plan past the budget (:func:`check_plan_budget`); say what a long one will take."""
    time_s, memory = check_plan_budget(n_runs, samples)
    if time_s > PLAN_ANNOUNCE_S:
        print(f"planning {n_runs} runs: {describe_need(time_s, memory)}", file=sys.stderr)


def _check_options(args: argparse.Namespace) -> None:
    from geofence_mujoco.sweep.executors import DASK_HINT, SCHEDULER_EXECUTORS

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
