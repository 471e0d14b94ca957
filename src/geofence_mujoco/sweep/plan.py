"""From a sweep file to its list of runs: every scenario built and validated up front.

Run ``i`` is sample ``j = i % samples`` of grid cell ``c = i // samples``. Its random draws
come from generators seeded with ``numpy.random.SeedSequence(seed, spawn_key=(s, k))``,
the ``k``-th stream of the ``s``-th child of the sweep seed (``spawn`` would give the same
children), where ``s = j`` for a paired sweep and ``s = i`` otherwise; stream 0 draws the
start pose and stream ``k >= 1`` the ``k``-th random key in sorted order. So a run's
parameters depend only on the sweep file and its index, never on worker count or order.

The plan also finds the samples that cannot start (no feasible heading, or a Möbius start
outside |E(0)| < delta_T without ``robot.prealign``): they are kept, marked infeasible,
and become rows of their own. Its digest (SHA-256 of every run's scenario) identifies the
sweep definition for resuming.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from geofence_mujoco.config.loading import parse_scenario, set_dotted
from geofence_mujoco.config.schema import Scenario, StartSpec
from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.core.feasibility import HeadingWindow, heading_window
from geofence_mujoco.errors import ConfigError, InfeasibleStartError
from geofence_mujoco.loop.assembly import check_start, make_law
from geofence_mujoco.runs.resources import check_plan_budget, check_run_budget
from geofence_mujoco.sweep.grid import cells
from geofence_mujoco.sweep.keys import read_value
from geofence_mujoco.sweep.spec import SweepSpec
from geofence_mujoco.sweep.starts import draw_start

PLAN_FORMAT = 1
"""Bumped whenever the same sweep file would plan different runs (it enters the digest)."""
START_STREAM = 0
"""Stream index of the start-pose draws."""
START_KEYS = ("robot.start.x", "robot.start.y", "robot.start.heading_deg")
REDRAWS_COLUMN = "start_redraws"


@dataclass(frozen=True)
class PlannedRun:
    """One run of the sweep.

    Attributes:
        index: run index, 0-based [-].
        cell: grid cell index [-].
        sample: draw index within the cell [-].
        params: (column, value) pairs describing the run: grid labels, then the values of
            every varied scenario key as the scenario holds them.
        scenario: the validated scenario.
        infeasible: why the run cannot start, or None if it can.
    """

    index: int
    cell: int
    sample: int
    params: tuple[tuple[str, Any], ...]
    scenario: Scenario
    infeasible: str | None = None

    def __post_init__(self) -> None:
        if min(self.index, self.cell, self.sample) < 0:
            raise ValueError(f"run {self.index}: indices must be >= 0")


@dataclass(frozen=True)
class SweepPlan:
    """Every run of a sweep, and the digest that identifies them.

    Attributes:
        spec: the sweep file.
        runs: the runs, by index.
        digest: SHA-256 (hex) of the plan format and every run's scenario and feasibility.
    """

    spec: SweepSpec
    runs: tuple[PlannedRun, ...]
    digest: str

    def __post_init__(self) -> None:
        if any(run.index != i for i, run in enumerate(self.runs)):
            raise ValueError("plan runs must be in index order 0, 1, ...")

    @property
    def n_infeasible(self) -> int:
        """Runs that cannot start [-]."""
        return sum(run.infeasible is not None for run in self.runs)


def run_generator(seed: int, stream_owner: int, stream: int) -> np.random.Generator:
    """The generator of one stream of one run (see the module docstring)."""
    return np.random.Generator(
        np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(stream_owner, stream)))
    )


def plan_sweep(spec: SweepSpec, on_run: Callable[[int], None] | None = None) -> SweepPlan:
    """Build and validate every run of ``spec``.

    Args:
        spec: the sweep file.
        on_run: called with each run index once it is planned (progress).

    Raises:
        ConfigError: the plan would be past its budget (:func:`check_plan_budget`, checked
            from the run count before any scenario is built), or some run's scenario is
            invalid; the field names the grid level or run.
    """
    check_plan_budget(spec.n_runs, spec.samples)
    base = copy.deepcopy(spec.base)
    for key, value in spec.fixed:
        set_dotted(base, key, value)
    set_dotted(base, "video.enabled", False)
    _check_levels(spec, base)
    runs = []
    digest = hashlib.sha256(json.dumps({"plan_format": PLAN_FORMAT}).encode())
    for c, levels in enumerate(cells(spec.axes)):
        cell_raw = copy.deepcopy(base)
        labels: list[tuple[str, Any]] = []
        for axis, level in zip(spec.axes, levels, strict=True):
            for key, value in axis.levels[level]:
                set_dotted(cell_raw, key, value)
            labels.append((axis.name, axis.labels[level]))
        for j in range(spec.samples):
            index = c * spec.samples + j
            run = _plan_run(spec, cell_raw, labels, index, c, j)
            runs.append(run)
            digest.update(
                json.dumps([index, run.scenario.to_dict(), run.infeasible], sort_keys=True).encode()
            )
            if on_run is not None:
                on_run(index)
    return SweepPlan(spec, tuple(runs), digest.hexdigest())


def _plan_run(
    spec: SweepSpec,
    cell_raw: dict[str, Any],
    labels: list[tuple[str, Any]],
    index: int,
    cell: int,
    sample: int,
) -> PlannedRun:
    raw = copy.deepcopy(cell_raw)
    owner = sample if spec.paired else index
    drawn = {}
    for k, dist in enumerate(spec.random, start=1):
        drawn[dist.key] = dist.draw(run_generator(spec.seed, owner, k))
        set_dotted(raw, dist.key, drawn[dist.key])
    raw["name"] = f"{spec.name}-{index:06d}"
    sampler = spec.start
    if sampler.draws_position:
        _place_at_fence_centre(raw)
    try:
        scenario = parse_scenario(raw)
        law = make_law(scenario)
        check_run_budget(scenario, video=False)
    except ConfigError as err:
        raise _run_error(index, labels, drawn, err) from None
    infeasible = None
    redraws = None
    no_heading = False
    if sampler.draws_position or sampler.draws_heading:
        fence = scenario.geometry.fence
        start = scenario.robot.start
        try:
            draw = draw_start(
                sampler,
                run_generator(spec.seed, owner, START_STREAM),
                fence.center,
                fence.radius,
                (start.x, start.y, start.heading_deg),
                lambda x, y: _window_or_empty(law, x, y),
            )
        except ConfigError as err:
            raise _run_error(index, labels, drawn, err) from None
        new_start = StartSpec(x=draw.x_m, y=draw.y_m, heading_deg=draw.heading_deg)
        try:
            scenario = dataclasses.replace(
                scenario, robot=dataclasses.replace(scenario.robot, start=new_start)
            )
        except ConfigError as err:
            raise _run_error(index, labels, drawn, err) from None
        infeasible = draw.infeasible
        no_heading = infeasible is not None
        redraws = draw.redraws if sampler.redraw else None
    if infeasible is None:
        if scenario.controller.robust.local_margin and (sampler.draws_position or sampler.draws_heading):
            try:
                law = make_law(scenario)  # the local margin is the drawn start's own
            except ConfigError as err:
                raise _run_error(index, labels, drawn, err) from None
        try:
            check_start(scenario, law)
        except InfeasibleStartError as err:
            infeasible = str(err)
    params = [
        (name, label if not _keyed(spec, name) else read_value(scenario, name)) for name, label in labels
    ]
    params += [(key, read_value(scenario, key)) for key in (*spec.varied_keys, *START_KEYS)]
    if redraws is not None:
        params.append((REDRAWS_COLUMN, redraws))
    if no_heading:
        params.append(("robot.start.heading_deg", None))
    return PlannedRun(index, cell, sample, tuple(dict(params).items()), scenario, infeasible)


def _window_or_empty(law: MobiusLaw, x_m: float, y_m: float) -> HeadingWindow:
    """The paper's feasible window (|E| < delta_T), empty at the map's pole (where
    heading_window refuses). Starts are drawn from it for the paper's law and the robust
    layer alike; the robust layer then refuses those outside its tighter window."""
    try:
        return heading_window(law, x_m, y_m, law.delta_T)
    except InfeasibleStartError:
        return HeadingWindow((), 0.0, math.inf, 0.0)


def _check_levels(spec: SweepSpec, base: dict[str, Any]) -> None:
    """Build the base with each grid level and each listed random value on its own.

    This names the offending level in the message; combinations are checked per run.
    """
    _check_fixed(spec, base)
    probes: list[tuple[str, Any, list[tuple[str, Any]]]] = []
    for axis in spec.axes:
        for label, level in zip(axis.labels, axis.levels, strict=True):
            probes.append((f"grid.{axis.name}", label, list(level)))
    for dist in spec.random:
        values = dist.params if dist.kind == "choice" else dist.params[:1]
        probes += [(f"random.{dist.key}", v, [(dist.key, v)]) for v in values]
    for where, shown, overrides in probes:
        raw = copy.deepcopy(base)
        for key, value in overrides:
            set_dotted(raw, key, value)
        raw["name"] = spec.name
        if spec.start.draws_position:
            _place_at_fence_centre(raw)
        try:
            make_law(parse_scenario(raw))
        except ConfigError as err:
            raise ConfigError(where, shown, f"makes an invalid scenario: {err}") from None


def _check_fixed(spec: SweepSpec, base: dict[str, Any]) -> None:
    """Blame a ``set`` value whose own field is invalid on ``set.<key>``, before any grid level."""
    raw = copy.deepcopy(base)
    raw["name"] = spec.name
    if spec.start.draws_position:
        _place_at_fence_centre(raw)
    try:
        parse_scenario(raw)
    except ConfigError as err:
        for key, value in spec.fixed:
            if err.field == key or err.field.startswith(f"{key}."):
                raise ConfigError(f"set.{key}", value, f"makes an invalid scenario: {err}") from None


def _run_error(
    index: int, labels: list[tuple[str, Any]], drawn: dict[str, Any], err: ConfigError
) -> ConfigError:
    where = {**dict(labels), **drawn}
    return ConfigError(f"run {index}", where, f"makes an invalid scenario: {err}")


def _keyed(spec: SweepSpec, name: str) -> bool:
    return any(a.name == name and not a.named for a in spec.axes)


def _place_at_fence_centre(raw: dict[str, Any]) -> None:
    """Put the start at the fence centre, so the scenario parses before a start is drawn."""
    node: Any = raw
    for part in ("geometry", "fence", "center"):
        node = node.get(part) if isinstance(node, dict) else None
    ok = (
        isinstance(node, list)
        and len(node) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in node)
    )
    robot = raw.get("robot")
    if ok and isinstance(robot, dict) and isinstance(robot.setdefault("start", {}), dict):
        robot["start"].update(x=float(node[0]), y=float(node[1]))
        robot["start"].setdefault("heading_deg", 0.0)
