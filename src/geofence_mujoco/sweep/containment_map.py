"""``geofence-mujoco map SCENARIO.yaml``: where in the fence a start is safe, in theory and in simulation.

Over a grid of start positions covering the fence the command writes, into a marked run
folder (``--out``, default ``runs/maps/<name>/``, written atomically, see
:mod:`geofence_mujoco.runs.output`):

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
run too) and uses the batch engine (:mod:`geofence_mujoco.sweep.batch`): the loop of ``run`` on the
scenario's plant, the ideal unicycle or, for a physics scenario, the MuJoCo robot stepped on a
``mujoco.batch.Batch`` per chunk (:class:`~geofence_mujoco.sweep.batch.physics.PhysicsArcs`,
chunks of ``batch.PHYSICS_CHUNK_RUNS``). ``--kinematic`` maps a physics scenario on its
kinematic twin instead (``backend: kinematic``, everything else kept; its robust layer then
resolves for the ideal plant), which the command says when it starts. ``--scheduler ADDRESS`` runs the
chunks as Dask tasks. Runs whose commanded turn exceeds ``batch.ALIASED_TURN_RAD`` in one
hold (the paper's law without a wheel limit, outside its barrier) alias: their paths depend on
the last bit of the arithmetic, so their outcomes count statistically only;
``map.json`` says how many there were. Exit codes: 0 written; 2 invalid input; 130 interrupted (nothing
written).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geofence_mujoco.config.schema import MAX_SEED, Scenario
from geofence_mujoco.core.feasibility import heading_window, near_pole_reason
from geofence_mujoco.errors import (
    ConfigError,
    InfeasibleStartError,
    plural,
)
from geofence_mujoco.loop.assembly import refuse_local_margin
from geofence_mujoco.runs.output import atomic_directory, unwritable
from geofence_mujoco.runs.resources import check_map_budget
from geofence_mujoco.runs.runlog import dumps_json
from geofence_mujoco.sweep import batch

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
MAP_LEGEND_HEIGHT = 0.035
"""Share of the figure's height below the panels kept for the legend [-]: the legend sits
under the panels, where it covers no grid cell."""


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
            (:func:`geofence_mujoco.runs.resources.check_map_budget`), each before any allocation.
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
    refuse_local_margin(scenario, "a map")
    batch.check_batchable(scenario, physics=True)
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
    start = batch.StartTerms(
        plan.x_m[ix[pos]], plan.y_m[iy[pos]], plan.headings_rad[(run // k) % m], np.zeros(run.size)
    )
    params = plan.shared.params.repeated(run.size).with_start(start)
    return batch.loop_shape(plan.scenario), params, plan.seeds[run % k], np.zeros(run.size, dtype=bool)


def chunk_runs(plan: MapPlan) -> int:
    """Runs per chunk: ``batch.CHUNK_RUNS`` on the ideal unicycle, ``batch.PHYSICS_CHUNK_RUNS``
    on physics (each run holds its own MuJoCo data in the chunk's ``Batch``)."""
    return batch.PHYSICS_CHUNK_RUNS if plan.scenario.backend == "physics" else batch.CHUNK_RUNS


def chunk_plant(plan: MapPlan, start: int, stop: int, params, nthread: int | None = None) -> Any:
    """The kernel's plant of runs ``start`` to ``stop``: None (the ideal unicycle), or on physics
    a :class:`~geofence_mujoco.sweep.batch.physics.PhysicsArcs` of the runs' scenarios (the
    start pose and seed of each run put into the map's scenario), on ``nthread`` C threads
    (None: the batch plant's default, one per worker)."""
    if plan.scenario.backend != "physics":
        return None
    from geofence_mujoco.sweep.batch.physics import PhysicsArcs

    base = plan.scenario
    starts = params.start
    runs = []
    for i, seed in enumerate(plan.seeds[np.arange(start, stop) % plan.seeds.size]):
        pose = dataclasses.replace(
            base.robot.start,
            x=float(starts.x_m[i]),
            y=float(starts.y_m[i]),
            heading_deg=math.degrees(float(starts.heading_rad[i])),
        )
        runs.append(
            dataclasses.replace(
                base,
                robot=dataclasses.replace(base.robot, start=pose),
                sensors=dataclasses.replace(base.sensors, seed=int(seed)),
            )
        )
    return PhysicsArcs(runs, nthread)


def map_chunk(
    plan: MapPlan, start: int, stop: int, nthread: int | None = None
) -> tuple[np.ndarray, np.ndarray, int, int]:
    """(contained, convergence time [s] or NaN, failed count, rounding-sensitive count) of runs
    ``start`` to ``stop`` (see :func:`batch.aliased`); the unit of work, also as a Dask task
    (``nthread``: see :func:`chunk_plant`)."""
    shape, p, seeds, prealign = chunk_inputs(plan, start, stop)
    res = batch.run_chunk(shape, p, seeds, prealign, plant=chunk_plant(plan, start, stop, p, nthread))
    n, dt = shape.n_steps, shape.dt_s
    last = res.last_outside_step
    conv = np.where(last < 0, 0.0, (last + 1) * dt)
    conv = np.where(last == n - 1, np.nan, conv)
    contained = (res.min_fence_margin_m > 0.0) & ~res.failed
    return contained, conv, int(res.failed.sum()), int(batch.aliased(res, shape).sum())


def in_process_threads(plan: MapPlan) -> int | None:
    """C threads of a chunk run in this process: every CPU on physics, None on the unicycle
    (which has no batch, and so does not import MuJoCo)."""
    if plan.scenario.backend != "physics":
        return None
    from geofence_mujoco.physics.batch_plant import ALL_CPUS

    return ALL_CPUS


def estimate_s(plan: MapPlan) -> float:
    """Seconds the map should take in this process, from a pilot chunk of the first starts
    (after a warm-up step, so that first-call costs do not count)."""
    if plan.n_runs == 0:
        return 0.0
    stop = min(chunk_runs(plan), plan.n_runs)
    shape, p, seeds, prealign = chunk_inputs(plan, 0, stop)
    threads = in_process_threads(plan)
    warm_up = dataclasses.replace(shape, n_steps=1)
    batch.run_chunk(warm_up, p, seeds, prealign, plant=chunk_plant(plan, 0, stop, p, threads))
    pilot = dataclasses.replace(shape, n_steps=min(PILOT_STEPS, shape.n_steps))
    start = time.perf_counter()
    batch.run_chunk(pilot, p, seeds, prealign, plant=chunk_plant(plan, 0, stop, p, threads))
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
    size = chunk_runs(plan)
    ranges = [(start, min(n, start + size)) for start in range(0, n, size)]
    futures = []
    if client is None:
        threads = in_process_threads(plan)
        done = ((r, map_chunk(plan, *r, threads)) for r in ranges)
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
        "contained_runs": contained,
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

    from geofence_mujoco.core.geometry import Circle
    from geofence_mujoco.runs.plots import FENCE_COLOR, ORBIT_COLOR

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
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9, frameon=False)
    s = plan.scenario
    fig.suptitle(
        f"{s.name}: {plural(plan.headings_rad.size, 'heading')} x "
        f"{plural(plan.seeds.size, 'seed')} per start, "
        f"{s.duration:g} s at {s.controller.rate_hz:g} Hz, root {s.controller.root}, "
        f"{s.geometry.orbit.direction}; pole at ({pole.real:.3g}, {pole.imag:.3g})",
        fontsize=10,
    )
    fig.tight_layout(rect=(0.0, MAP_LEGEND_HEIGHT, 1.0, 1.0))
    fig.savefig(path, dpi=100)
    plt.close(fig)
