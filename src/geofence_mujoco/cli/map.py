"""``geofence-mujoco map SCENARIO.yaml``: the containment map of a scenario's starts (see
:mod:`geofence_mujoco.sweep.containment_map`)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from geofence_mujoco.cli.parsing import OneLineParser, parse_or_exit_code
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.errors import EXIT_INTERRUPTED, EXIT_OK, ConfigError, report_failure
from geofence_mujoco.progress import progress_bar, wants_progress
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
    plural,
    run_map,
    window_maps,
    write_map,
)
from geofence_mujoco.sweep.executors import CONNECT_TIMEOUT_S, DASK_HINT
from geofence_mujoco.sweep.interrupts import interruptible


def parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="geofence-mujoco map",
        description="Map the feasible heading window and the simulated containment over the fence.",
    )
    parser.add_argument("scenario", type=Path, help="scenario YAML file")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario value, e.g. --set duration=10 (repeatable)")  # fmt: skip
    parser.add_argument("--resolution", type=int, default=DEFAULT_RESOLUTION,
                        help=f"grid points per axis (default {DEFAULT_RESOLUTION})")  # fmt: skip
    parser.add_argument("--headings", type=int, default=DEFAULT_HEADINGS,
                        help=f"start headings per position (default {DEFAULT_HEADINGS})")  # fmt: skip
    parser.add_argument("--seeds", type=int, default=DEFAULT_SEEDS,
                        help="noise seeds per heading: sensors.seed, +1, ... (default 1)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=None, help="output folder (default runs/maps/<name>/)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run the chunks on this Dask scheduler (tcp://HOST:8786)")  # fmt: skip
    parser.add_argument("--debug", action="store_true", help="print the traceback of an error")
    bar = parser.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_const", const=True)
    bar.add_argument("--no-progress", dest="progress", action="store_const", const=False)
    return parser


def main(argv: list[str]) -> int:
    """Entry point of ``geofence-mujoco map``; returns the exit code."""
    args = parse_or_exit_code(parser(), argv)
    if isinstance(args, int):
        return args
    show = wants_progress(args.progress)
    client = None
    with interruptible():
        try:
            scenario, note = kinematic_twin(load_scenario(args.scenario, args.overrides))
            plan = plan_map(
                scenario, args.resolution, args.headings, args.seeds, remote=args.scheduler is not None
            )
            out_dir = check_out_dir(args.out if args.out is not None else MAPS_ROOT / scenario.name)
            if note:
                print(f"note: {note}", file=sys.stderr)
            if args.scheduler is not None:
                client = _connect(args.scheduler)
            estimate = estimate_s(plan)
            print(
                f"map {scenario.name}: {int(plan.inside.sum())} starts x "
                f"{plural(args.headings, 'heading')} x "
                f"{plural(args.seeds, 'seed')} = {plan.n_runs} runs of {scenario.n_control_steps} steps; "
                f"about {estimate:.0f} s in this process" + (" (on Dask: less)" if client else ""),
                file=sys.stderr,
            )
            start = time.perf_counter()
            windows = window_maps(plan)
            bar = _bar(plan.n_runs, show)
            maps = run_map(plan, client=client, on_chunk=bar.update if bar else None)
            if bar is not None:
                bar.close()
            wall = time.perf_counter() - start
            extra = _report(plan, maps, windows, wall, note)
            write_map(plan, maps, windows, out_dir, extra)
        except KeyboardInterrupt:
            print("interrupted; nothing was written", file=sys.stderr)
            return EXIT_INTERRUPTED
        except Exception as err:
            return report_failure(err, source=str(args.scenario), debug=args.debug)
        finally:
            if client is not None:
                client.close()
    share = extra["contained_share_overall"]
    print(
        f"map {scenario.name}: {maps['n_contained']}/{plan.n_runs} runs contained "
        f"({100 * share:.2f} %), {maps['n_failed']} failed, {maps['n_rounding_sensitive']} rounding-"
        f"sensitive (a turn of over {batch.ALIASED_TURN_RAD:g} rad in one hold); paper window up to "
        f"{np.nanmax(windows[1]):.0f} deg, robust up to {np.nanmax(windows[0]):.0f} deg; "
        f"{wall:.1f} s -> {out_dir / 'map.png'}"
    )
    return EXIT_OK


def _report(plan: MapPlan, maps, windows, wall_s: float, note: str | None) -> dict[str, Any]:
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
    }


def _connect(address: str):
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


def _bar(total: int, enabled: bool):
    return progress_bar(total, "map", "run", enabled=enabled, leave=True, smoothing=0.05)
