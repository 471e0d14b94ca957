"""``geofence-mujoco map SCENARIO.yaml``: where in the fence a start is safe, in theory and in simulation.

Over a grid of start positions covering the fence the command writes, into a marked run
folder (``--out``, default ``runs/maps/<name>/``, written atomically, see
:mod:`geofence_mujoco.output`):

* ``map.npz``: ``x``, ``y`` (the grid axes [m]); ``feasible_window_deg`` (closed-form width of
  the feasible heading window of the scenario's law, :func:`simulation.make_law`: the robust
  barrier delta' when the robust layer is on) and ``feasible_window_paper_deg`` (the paper's
  window |E| < delta_T); ``contained_share`` (share of the ``--headings`` x ``--seeds`` runs
  from that start that never leave the fence); ``convergence_time_s`` (median over the
  contained runs that converge); ``headings_deg``, ``seeds``; every map indexed ``[iy, ix]``,
  NaN outside the fence (and at the Möbius map's pole, where no run starts);
* ``map.png``: the four maps, with fence, orbit and the pole marked;
* ``map.json``: what was run, the totals and the wall time.

Each run starts at its heading as it is (no pre-alignment, so headings outside the window
run too) and uses the batch engine (:mod:`geofence_mujoco.batch`): the loop of ``run`` on the
ideal unicycle. The map is always kinematic: a physics scenario is mapped on its kinematic
twin (``backend: kinematic``, everything else kept; its robust layer then resolves for the
ideal plant), which the command says when it starts. ``--scheduler ADDRESS`` runs the
chunks as Dask tasks. Runs whose commanded turn exceeds ``batch.ALIASED_TURN_RAD`` in one
hold (the paper's law without a wheel limit, outside its barrier) alias: their paths depend on
the last bit of the arithmetic, so their outcomes count statistically only;
``map.json`` says how many there were. Exit codes: 0 written; 2 invalid input; 130 interrupted (nothing
written).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geofence_mujoco import batch
from geofence_mujoco.argparsing import OneLineParser, parse_or_exit_code
from geofence_mujoco.errors import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    ConfigError,
    InfeasibleStartError,
    report_failure,
)
from geofence_mujoco.feasibility import heading_window, near_pole_reason
from geofence_mujoco.output import MAPS_ROOT, atomic_directory, check_out_dir, unwritable
from geofence_mujoco.progress import progress_bar, wants_progress
from geofence_mujoco.resources import check_map_budget
from geofence_mujoco.runlog import dumps_json
from geofence_mujoco.scenario import MAX_SEED, Scenario, load_scenario
from geofence_mujoco.sweep.executors import CONNECT_TIMEOUT_S, DASK_HINT
from geofence_mujoco.sweep.interrupts import interruptible

DEFAULT_RESOLUTION = 41
DEFAULT_HEADINGS = 16
DEFAULT_SEEDS = 1
MAX_RESOLUTION = 2001
MIN_RESOLUTION = 3
"""Fewest grid points per axis: a 2 x 2 grid is the bounding square's corners, all outside."""
MAX_HEADINGS = 3600
MAX_SEEDS = 10_000
PILOT_STEPS = 50
"""Control steps of the pilot chunk [-]."""


def _parser() -> argparse.ArgumentParser:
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


def _count(flag: str, value: int, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ConfigError(flag, value, f"must be an integer in [{low}, {high}]")
    return value


@dataclass(frozen=True)
class MapPlan:
    """The grid and the runs of a map.

    Attributes:
        scenario: the (kinematic) scenario mapped.
        x_m, y_m: grid axes [m].
        inside: [iy, ix] True where a start is inside the fence and off the pole.
        headings_rad: the start headings.
        seeds: the sensor seeds.
        shared: law, robust setup and kernel numbers of the scenario.
    """

    scenario: Scenario
    x_m: np.ndarray
    y_m: np.ndarray
    inside: np.ndarray
    headings_rad: np.ndarray
    seeds: np.ndarray
    shared: batch.LawSetup

    @property
    def n_runs(self) -> int:
        """Runs of the whole map [-]."""
        return int(self.inside.sum()) * self.headings_rad.size * self.seeds.size


def kinematic_twin(scenario: Scenario) -> tuple[Scenario, str | None]:
    """The scenario on the kinematic backend, and the note to print when it was physics."""
    if scenario.backend == "kinematic":
        return scenario, None
    twin = dataclasses.replace(scenario, backend="kinematic")
    note = (
        f"{scenario.name} has backend = {scenario.backend!r}; the map runs its kinematic twin "
        "(backend: kinematic, everything else kept; the robust layer resolves for the ideal plant)"
    )
    return twin, note


def plan_map(
    scenario: Scenario, resolution: int, headings: int, seeds: int, *, remote: bool = False
) -> MapPlan:
    """The grid over the fence's bounding square and the runs from each start inside it.

    Args:
        remote: the chunks run on a Dask cluster (only this process's memory is budgeted).

    Raises:
        ConfigError: a flag out of range, seeds past ``MAX_SEED``, or the map past its budget
            (:func:`geofence_mujoco.resources.check_map_budget`), each before any allocation.
    """
    _count("--resolution", resolution, MIN_RESOLUTION, MAX_RESOLUTION)
    _count("--headings", headings, 1, MAX_HEADINGS)
    _count("--seeds", seeds, 1, MAX_SEEDS)
    first_seed = scenario.sensors.seed
    if first_seed + seeds - 1 > MAX_SEED:
        raise ConfigError(
            "--seeds",
            seeds,
            f"with sensors.seed = {first_seed} asks for seeds up to {first_seed + seeds - 1}, past the "
            f"largest seed {MAX_SEED}; lower sensors.seed (to at most {MAX_SEED - seeds + 1}) or --seeds",
        )
    check_map_budget(resolution, headings, seeds, scenario.n_control_steps, remote=remote)
    if scenario.controller.law != "mobius":
        raise ConfigError(
            "controller.law", scenario.controller.law, "must be 'mobius': a map runs the Möbius law only"
        )
    batch.check_batchable(scenario)
    shared = batch.law_setup(scenario)
    fence = scenario.geometry.fence
    (cx, cy), radius = fence.center, fence.radius
    x_m = np.linspace(cx - radius, cx + radius, resolution)
    y_m = np.linspace(cy - radius, cy + radius, resolution)
    gx, gy = np.meshgrid(x_m, y_m)
    inside = np.hypot(gx - cx, gy - cy) < radius
    for iy, ix in zip(*np.nonzero(inside), strict=True):
        if near_pole_reason(shared.law, float(gx[iy, ix]), float(gy[iy, ix])) is not None:
            inside[iy, ix] = False
    if not inside.any():
        raise ConfigError("--resolution", resolution, "places no start inside the fence; use a finer grid")
    headings_rad = -math.pi + 2.0 * math.pi * np.arange(headings) / headings
    seed_values = np.array([first_seed + k for k in range(seeds)], dtype=np.int64)
    return MapPlan(scenario, x_m, y_m, inside, headings_rad, seed_values, shared)


def window_maps(plan: MapPlan) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form feasible window widths [deg], (scenario's law, paper's), NaN outside the fence."""
    law = plan.shared.law
    robust = np.full(plan.inside.shape, np.nan)
    paper = np.full(plan.inside.shape, np.nan)
    for iy, ix in zip(*np.nonzero(plan.inside), strict=True):
        x, y = float(plan.x_m[ix]), float(plan.y_m[iy])
        try:
            robust[iy, ix] = math.degrees(heading_window(law, x, y).width_rad)
            paper[iy, ix] = math.degrees(heading_window(law, x, y, law.delta_T).width_rad)
        except InfeasibleStartError:
            robust[iy, ix] = paper[iy, ix] = 0.0
    return robust, paper


def chunk_inputs(plan: MapPlan, start: int, stop: int):
    """Arguments of :func:`batch.run_chunk` for runs ``start`` to ``stop`` (position-major,
    then heading, then seed)."""
    iy, ix = np.nonzero(plan.inside)
    m, k = plan.headings_rad.size, plan.seeds.size
    run = np.arange(start, stop)
    pos = run // (m * k)
    p = {name: np.full(run.size, plan.shared.params[name]) for name in batch.PARAMS}
    p["x0"], p["y0"] = plan.x_m[ix[pos]], plan.y_m[iy[pos]]
    p["h0"] = plan.headings_rad[(run // k) % m]
    return batch.loop_shape(plan.scenario), p, plan.seeds[run % k], np.zeros(run.size, dtype=bool)


def map_chunk(plan: MapPlan, start: int, stop: int) -> tuple[np.ndarray, np.ndarray, int, int]:
    """(contained, convergence time [s] or NaN, failed count, rounding-sensitive count) of runs
    ``start`` to ``stop`` (see :func:`batch.aliased`); the unit of work, also as a Dask task."""
    shape, p, seeds, prealign = chunk_inputs(plan, start, stop)
    res = batch.run_chunk(shape, p, seeds, prealign)
    n, dt = shape.n_steps, shape.dt_s
    last = res.last_outside_step
    conv = np.where(last < 0, 0.0, (last + 1) * dt)
    conv = np.where(last == n - 1, np.nan, conv)
    contained = (res.min_fence_margin_m > 0.0) & ~res.failed
    return contained, conv, int(res.failed.sum()), int(batch.aliased(res, shape).sum())


def estimate_s(plan: MapPlan) -> float:
    """Seconds the map should take here, from a pilot chunk of the first starts (after a
    warm-up step, so that first-call costs do not count)."""
    if plan.n_runs == 0:
        return 0.0
    shape, p, seeds, prealign = chunk_inputs(plan, 0, min(batch.CHUNK_RUNS, plan.n_runs))
    batch.run_chunk(dataclasses.replace(shape, n_steps=1), p, seeds, prealign)
    pilot = dataclasses.replace(shape, n_steps=min(PILOT_STEPS, shape.n_steps))
    start = time.perf_counter()
    batch.run_chunk(pilot, p, seeds, prealign)
    per_run_step = (time.perf_counter() - start) / (len(seeds) * pilot.n_steps)
    return per_run_step * plan.n_runs * shape.n_steps


def run_map(plan: MapPlan, *, client=None, on_chunk=None) -> dict[str, Any]:
    """Simulate every run of ``plan``; the maps and totals.

    Args:
        client: a ``distributed.Client`` to run the chunks on, or None for this process.
        on_chunk: called with the number of runs of each finished chunk (progress).
    """
    shape_n = plan.scenario.n_control_steps
    n_pos = int(plan.inside.sum())
    per_position = plan.headings_rad.size * plan.seeds.size
    n = plan.n_runs
    contained = np.zeros(n, dtype=bool)
    conv = np.full(n, np.nan)
    failed = sensitive = 0
    ranges = [(start, min(n, start + batch.CHUNK_RUNS)) for start in range(0, n, batch.CHUNK_RUNS)]
    futures = []
    if client is None:
        done = ((r, map_chunk(plan, *r)) for r in ranges)
    else:
        import distributed

        shared = client.scatter(plan, broadcast=True)
        futures = (
            client.map(map_chunk, [shared] * len(ranges), *zip(*ranges, strict=True), pure=False)
            if ranges
            else []
        )
        where = {f.key: r for f, r in zip(futures, ranges, strict=True)}
        done = ((where[f.key], got) for f, got in distributed.as_completed(futures, with_results=True))
    try:
        for (start, stop), (got_contained, got_conv, got_failed, got_aliased) in done:
            contained[start:stop] = got_contained
            conv[start:stop] = got_conv
            failed += got_failed
            sensitive += got_aliased
            if on_chunk is not None:
                on_chunk(stop - start)
    finally:
        if futures:
            client.cancel(futures)
    contained = contained.reshape(n_pos, per_position)
    conv = np.where(contained, conv.reshape(n_pos, per_position), np.nan)
    share = np.full(plan.inside.shape, np.nan)
    median = np.full(plan.inside.shape, np.nan)
    share[plan.inside] = contained.mean(axis=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a start without a converged run: NaN
        median[plan.inside] = np.nanmedian(conv, axis=1)
    return {
        "contained_share": share,
        "convergence_time_s": median,
        "n_contained": int(contained.sum()),
        "n_failed": failed,
        "n_rounding_sensitive": sensitive,
        "n_steps": shape_n,
    }


def write_map(plan: MapPlan, maps: dict[str, Any], windows, out_dir: Path, extra: dict[str, Any]) -> None:
    """``map.npz``, ``map.png`` and ``map.json`` into a staged, marked folder renamed into place."""
    robust, paper = windows
    with atomic_directory(out_dir) as staging:
        try:
            np.savez_compressed(
                staging / "map.npz",
                x=plan.x_m,
                y=plan.y_m,
                feasible_window_deg=robust,
                feasible_window_paper_deg=paper,
                contained_share=maps["contained_share"],
                convergence_time_s=maps["convergence_time_s"],
                headings_deg=np.degrees(plan.headings_rad),
                seeds=plan.seeds,
            )
            _plot(plan, maps, robust, paper, staging / "map.png")
            (staging / "map.json").write_text(dumps_json(extra) + "\n", encoding="utf-8")
        except OSError as err:  # a full disk, a quota: the staging folder is removed
            raise unwritable("--out", out_dir, err) from None


def _plot(plan: MapPlan, maps: dict[str, Any], robust, paper, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from geofence_mujoco.geometry import Circle
    from geofence_mujoco.plots import FENCE_COLOR, ORBIT_COLOR

    geo, law = plan.scenario.geometry, plan.shared.law
    fence, orbit = Circle(geo.fence.center, geo.fence.radius), Circle(geo.orbit.center, geo.orbit.radius)
    pole = complex(law.geometry.frame.from_standard(-1.0 / law.geometry.alpha))
    extent = (plan.x_m[0], plan.x_m[-1], plan.y_m[0], plan.y_m[-1])
    widest = float(np.nanmax(paper)) if np.isfinite(paper).any() else 360.0
    panels = (
        (paper, "paper window |E| < delta_T [deg]", "viridis", (0.0, widest)),
        (robust, "window of the scenario's law [deg]", "viridis", (0.0, widest)),
        (maps["contained_share"], "contained share [-]", "RdYlGn", (0.0, 1.0)),
        (maps["convergence_time_s"], "median convergence time [s]", "magma_r", (None, None)),
    )
    fig, axes = plt.subplots(2, 2, figsize=(11, 10))
    for ax, (data, title, cmap, (lo, hi)) in zip(axes.flat, panels, strict=True):
        image = ax.imshow(
            data, origin="lower", extent=extent, cmap=cmap, vmin=lo, vmax=hi, interpolation="nearest"
        )
        fig.colorbar(image, ax=ax, shrink=0.8)
        pts = fence.points()
        ax.plot(pts.real, pts.imag, color=FENCE_COLOR, lw=1.5, label="fence")
        pts = orbit.points()
        ax.plot(pts.real, pts.imag, color=ORBIT_COLOR, lw=1.5, label="orbit")
        shown = complex(min(max(pole.real, extent[0]), extent[1]), min(max(pole.imag, extent[2]), extent[3]))
        where = "" if shown == pole else f" (at {pole.real:.3g}, {pole.imag:.3g}: off the grid)"
        ax.plot(shown.real, shown.imag, "X", color="k", ms=10, clip_on=False, label=f"pole of the map{where}")
        ax.set_title(title, fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    axes.flat[0].legend(loc="lower right", fontsize=8)
    s = plan.scenario
    fig.suptitle(
        f"{s.name}: {_plural(plan.headings_rad.size, 'heading')} x "
        f"{_plural(plan.seeds.size, 'seed')} per start, "
        f"{s.duration:g} s at {s.controller.rate_hz:g} Hz, root {s.controller.root}, "
        f"{s.geometry.orbit.direction}; pole at ({pole.real:.3g}, {pole.imag:.3g})",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str]) -> int:
    """Entry point of ``geofence-mujoco map``; returns the exit code."""
    args = parse_or_exit_code(_parser(), argv)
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
                f"{_plural(args.headings, 'heading')} x "
                f"{_plural(args.seeds, 'seed')} = {plan.n_runs} runs of {scenario.n_control_steps} steps; "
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


def _plural(count: int, noun: str) -> str:
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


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
