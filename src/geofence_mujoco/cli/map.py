"""``geofence-mujoco map SCENARIO.yaml``: the containment map of a scenario's starts (see
:mod:`geofence_mujoco.sweep.containment_map`).

Which runs are judged: a map deliberately starts runs at every heading, also outside the
feasible window, where a breach is what the theory predicts. The exit code judges the runs
whose start pose ``run`` accepts as feasible (heading inside the window of the scenario's law,
:func:`geofence_mujoco.core.feasibility.heading_window`): exit 1 when one of them did not stay
inside the fence, else 0.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from geofence_mujoco.cli import options
from geofence_mujoco.cli.guard import on_interrupt
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.errors import ConfigError, InfeasibleStartError, Judged, judged_exit_code, plural
from geofence_mujoco.progress import progress_bar, wants_progress
from geofence_mujoco.provenance import machine, versions
from geofence_mujoco.runs.output import MAPS_ROOT, check_out_dir
from geofence_mujoco.sweep import batch
from geofence_mujoco.sweep.containment_map import (
    DEFAULT_HEADINGS,
    DEFAULT_RESOLUTION,
    DEFAULT_SEEDS,
    MapPlan,
    estimate_s,
    kinematic_twin,
    plan_map,
    run_map,
    window_maps,
    write_map,
)

SUMMARY = "feasible window and simulated containment over the fence"
JUDGED_RULE = (
    "The exit code judges the runs from feasible start poses only (heading inside the feasible "
    "window of the scenario's law, as 'run' requires): exit 1 when one of them left the fence or "
    "stopped being finite, else 0. Runs from infeasible headings are mapped, not judged: their "
    "breaches are expected."
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``map`` subcommand."""
    parser = sub.add_parser(
        "map",
        help=SUMMARY,
        description="Map the feasible heading window and the simulated containment over the fence.",
        epilog=JUDGED_RULE,
    )
    options.add_source(parser, "scenario", "scenario YAML file")
    options.add_set(parser, "duration=10")
    parser.add_argument("--resolution", type=int, default=DEFAULT_RESOLUTION,
                        help=f"grid points per axis (default {DEFAULT_RESOLUTION})")  # fmt: skip
    parser.add_argument("--headings", type=int, default=DEFAULT_HEADINGS,
                        help=f"start headings per position (default {DEFAULT_HEADINGS})")  # fmt: skip
    parser.add_argument("--seeds", type=int, default=DEFAULT_SEEDS,
                        help="noise seeds per heading: sensors.seed, +1, ... (default 1)")  # fmt: skip
    parser.add_argument("--kinematic", action="store_true",
                        help="map a physics scenario on its kinematic twin (the ideal unicycle), "
                        "not on the MuJoCo robot")  # fmt: skip
    options.add_out(parser, "runs/maps/<name>/", as_path=True)
    options.add_scheduler(parser, "run the chunks in this process")
    options.add_debug(parser)
    options.add_progress(parser)
    parser.set_defaults(handler=map_command)


def main(argv: Sequence[str]) -> int:
    """``geofence-mujoco map ARGV``: the console script's entry point with ``map`` first."""
    from geofence_mujoco.cli.app import main as cli_main

    return cli_main(["map", *argv])


def map_command(args: argparse.Namespace) -> int:
    """Plan, simulate and write the map of ``args.source``; the exit code of its judged runs."""
    with on_interrupt("nothing was written"):
        scenario, note = load_scenario(args.source, args.overrides), None
        if args.kinematic:
            scenario, note = kinematic_twin(scenario)
        remote = args.scheduler is not None
        plan = plan_map(scenario, args.resolution, args.headings, args.seeds, remote=remote)
        out_dir = check_out_dir(args.out if args.out is not None else MAPS_ROOT / scenario.name)
        if note:
            print(f"note: {note}", file=sys.stderr)
        client = _connect(args.scheduler) if args.scheduler is not None else None
        try:
            maps, windows, wall_s = _simulate(plan, client, wants_progress(args.progress))
        finally:
            if client is not None:
                client.close()
        write_map(plan, maps, windows, out_dir, _report(plan, maps, wall_s, note))
    judged = judge(plan, maps["contained_runs"])
    print(
        f"map {scenario.name}: {maps['n_contained']}/{plan.n_runs} runs contained "
        f"({100 * maps['n_contained'] / max(plan.n_runs, 1):.2f} %), {maps['n_failed']} failed, "
        f"{maps['n_rounding_sensitive']} rounding-sensitive (a turn of over {batch.ALIASED_TURN_RAD:g} "
        f"rad in one hold); {judged.n_breached}/{judged.n_runs} runs from feasible starts left the "
        f"fence; paper window up to {np.nanmax(windows[1]):.0f} deg, robust up to "
        f"{np.nanmax(windows[0]):.0f} deg; {wall_s:.1f} s -> {out_dir / 'map.png'}"
    )
    return judged_exit_code(judged)


def feasible_runs(plan: MapPlan) -> np.ndarray:
    """[start, heading x seed] True for the runs from a start pose the scenario's law accepts
    (the map's run order: start-major, then heading, then seed)."""
    iy, ix = np.nonzero(plan.inside)
    feasible = np.zeros((iy.size, plan.headings_rad.size), dtype=bool)
    for pos, (row, col) in enumerate(zip(iy, ix, strict=True)):
        try:
            window = heading_window(plan.shared.law, float(plan.x_m[col]), float(plan.y_m[row]))
        except InfeasibleStartError:
            continue
        feasible[pos] = [window.contains(float(h)) for h in plan.headings_rad]
    return np.repeat(feasible, plan.seeds.size, axis=1)


def judge(plan: MapPlan, contained_runs: np.ndarray) -> Judged:
    """The map's judged outcome: its runs from feasible start poses (see :data:`JUDGED_RULE`).

    Args:
        plan: the map's plan.
        contained_runs: [start, heading x seed] True where the run stayed inside the fence.
    """
    judged = feasible_runs(plan)
    return Judged(int(judged.sum()), n_breached=int((judged & ~contained_runs).sum()))


def _simulate(plan: MapPlan, client, show: bool) -> tuple[dict[str, Any], tuple, float]:
    """The maps, the window maps and the wall time [s], after announcing the work on stderr."""
    s = plan.scenario
    print(
        f"map {s.name}: {plural(int(plan.inside.sum()), 'start')} x "
        f"{plural(plan.headings_rad.size, 'heading')} x "
        f"{plural(plan.seeds.size, 'seed')} = {plan.n_runs} runs of {s.n_control_steps} steps; "
        f"about {estimate_s(plan):.0f} s in this process" + (" (on Dask: less)" if client else ""),
        file=sys.stderr,
    )
    start = time.perf_counter()
    windows = window_maps(plan)
    bar = progress_bar(plan.n_runs, "map", "run", enabled=show, leave=True, smoothing=0.05)
    maps = run_map(plan, client=client, on_chunk=bar.update if bar else None)
    if bar is not None:
        bar.close()
    return maps, windows, time.perf_counter() - start


def _report(plan: MapPlan, maps, wall_s: float, note: str | None) -> dict[str, Any]:
    s = plan.scenario
    return {
        "scenario": s.name,
        "backend": s.backend,
        "note": note,
        "resolution": int(plan.x_m.size),
        "headings": int(plan.headings_rad.size),
        "seeds": [int(v) for v in plan.seeds],
        "duration_s": s.duration,
        "rate_hz": s.controller.rate_hz,
        "starts": int(plan.inside.sum()),
        "runs": plan.n_runs,
        "runs_contained": maps["n_contained"],
        "runs_failed": maps["n_failed"],
        "runs_rounding_sensitive": maps["n_rounding_sensitive"],
        "contained_share_overall": maps["n_contained"] / max(plan.n_runs, 1),
        "robust": plan.shared.robust,
        "wall_time_s": wall_s,
        "per_run_ms": 1e3 * wall_s / max(plan.n_runs, 1),
        "machine": machine(),
        "versions": versions(),
    }


def _connect(address: str):
    from geofence_mujoco.sweep.executors import CONNECT_TIMEOUT_S, DASK_HINT

    try:
        import distributed
    except ImportError:
        raise ConfigError(
            "--scheduler", address, f"needs dask.distributed, which is not installed: {DASK_HINT}"
        ) from None
    try:
        return distributed.Client(address, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as err:
        raise ConfigError("--scheduler", address, f"cannot reach the Dask scheduler ({err})") from None
