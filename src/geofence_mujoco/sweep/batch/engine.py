"""Scenarios in, summaries out: what the sweep and the map ask of the batch kernel.

A scenario is prepared once (:func:`prepare`: its law, robust setup and kernel numbers,
shared between runs that differ only in start, seed and name), then runs are simulated
together (:func:`simulate_prepared`), grouped by :class:`ChunkShape` (the loop's structure
and, on the physics backend, the MuJoCo model) so that callers may pass runs of any shapes.
Physics runs step on ``mujoco.batch`` (:class:`~.physics.PhysicsArcs`), kinematic runs on the
kernel's unicycle. A run whose pose turns non-finite, whose pre-alignment times out or whose
physics the plant stopped (a MuJoCo warning, tipped, a wheel lifted), and a run whose
commanded turn exceeds :data:`ALIASED_TURN_RAD` in one hold (its path then depends on
rounding), has no summary: the caller reruns it with the scalar loop.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.errors import ConfigError
from geofence_mujoco.loop.assembly import RobustSetup, check_start, make_law, robust_setup, start_pose
from geofence_mujoco.sweep.batch.kernel import ChunkResult, run_chunk
from geofence_mujoco.sweep.batch.params import (
    KernelParams,
    LoopShape,
    StartTerms,
    kernel_params,
    loop_shape,
    stack,
)
from geofence_mujoco.sweep.batch.summary import run_summary

if TYPE_CHECKING:
    from geofence_mujoco.physics.arena import ArenaSpec

CHUNK_RUNS = 2048
"""Runs per chunk: large enough that numpy's per-call cost is spread thin, small enough to
stay in cache and to lose little when a sweep is interrupted [-]."""
PHYSICS_CHUNK_RUNS = 256
"""Runs per chunk on the physics backend [-]: physics costs ~30 us per run and control step,
so 256 runs make the controller's numpy calls (~0.5 ms a step) a few per cent; a chunk of 20 s
runs at 100 Hz takes about 15 s, which is what an interrupted sweep loses at most."""
ALIASED_TURN_RAD = 0.5
"""A run whose heading turns by more than this in one hold is rounding-sensitive [rad]:
the sampled loop aliases (the paper's law with no wheel limit, outside its barrier, asks for
thousands of rad/s), so a last-bit difference changes its path; the sweep redoes such runs
with the scalar loop, and ``map`` counts them."""


def refusal(scenario: Scenario, *, physics: bool = False) -> ConfigError | None:
    """Why the batch engine cannot run ``scenario`` (naming the field), or None if it can;
    ``physics``: the caller (the sweep) takes physics runs too."""
    if scenario.backend != "kinematic" and not (physics and scenario.backend == "physics"):
        return ConfigError(
            "--executor",
            "batch",
            f"runs only kinematic sweeps, and this one has backend = {scenario.backend!r}; use "
            "--executor local or dask (sweeps also take physics with --executor batch)",
        )
    if scenario.controller.law != "mobius":
        return ConfigError(
            "--executor",
            "batch",
            f"vectorises the Möbius law only, and this sweep has controller.law = "
            f"{scenario.controller.law!r}; use --executor local or dask (or auto)",
        )
    return None


def check_batchable(scenario: Scenario, *, physics: bool = False) -> None:
    """Raise the :func:`refusal` of ``scenario``, if any."""
    err = refusal(scenario, physics=physics)
    if err is not None:
        raise err


@dataclass(frozen=True)
class ChunkShape:
    """What the runs of one chunk share: the loop's structure and, on physics, the model."""

    loop: LoopShape
    arena: ArenaSpec | None
    """The arena the physics model is compiled from (``backend.model_spec``); None: the ideal
    unicycle."""
    start_at_speed: bool = False
    """``physics.start_at_speed`` (physics only)."""

    @property
    def max_runs(self) -> int:
        """Runs per chunk of this shape [-]."""
        return CHUNK_RUNS if self.arena is None else PHYSICS_CHUNK_RUNS


def chunk_shape(scenario: Scenario) -> ChunkShape:
    """The :class:`ChunkShape` of a (batchable) scenario."""
    if scenario.backend != "physics":
        return ChunkShape(loop_shape(scenario), None)
    from geofence_mujoco.physics.backend import model_spec  # MuJoCo only for physics runs

    return ChunkShape(loop_shape(scenario), model_spec(scenario), scenario.physics.start_at_speed)


@dataclass(frozen=True)
class LawSetup:
    """What runs that differ only in start pose (not with the local margin: ``law_key``), seed and
    name share: law, robust setup, numbers."""

    law: MobiusLaw
    setup: RobustSetup
    params: KernelParams
    """One run's numbers, at the base scenario's start."""
    robust: dict[str, Any]
    """``summary.robust`` without the slip estimate."""


def law_key(scenario: Scenario) -> tuple:
    """The parts of a scenario its law, robust setup and kernel numbers depend on."""
    robot, sensors = scenario.robot, scenario.sensors
    return (
        scenario.backend,
        scenario.duration,
        scenario.geometry,
        scenario.controller,
        robot.dimensions,
        robot.speed,
        robot.saturation,
        sensors.position_noise_std,
        sensors.heading_noise_std_deg,
        sensors.latency_steps,
        # The local margin is the start's own, and its nominal path starts rolling or from rest.
        (robot.start, scenario.physics.start_at_speed) if scenario.controller.robust.local_margin else None,
    )


def law_setup(scenario: Scenario) -> LawSetup:
    """The :class:`LawSetup` of a scenario (raises ConfigError like ``run``)."""
    setup = robust_setup(scenario)
    law = make_law(scenario, setup)
    return LawSetup(law, setup, kernel_params(scenario, law, setup), setup.to_dict())


@dataclass(frozen=True)
class PreparedRun:
    """One scenario made ready for the kernel."""

    scenario: Scenario
    shared: LawSetup
    prealign: bool
    start: tuple[float, float, float]
    target_rad: float


def prepare(scenario: Scenario, cache: dict[tuple, LawSetup] | None = None) -> PreparedRun:
    """Law, start and pre-alignment of one scenario; ``cache`` shares laws between runs.

    Raises:
        InfeasibleStartError: as ``run`` does (see :func:`assembly.check_start`).
    """
    key = law_key(scenario)
    shared = cache.get(key) if cache is not None else None
    if shared is None:
        shared = law_setup(scenario)
        if cache is not None:
            cache[key] = shared
    prealign = check_start(scenario, shared.law)
    x0, y0, h0 = start_pose(scenario)
    target = heading_window(shared.law, x0, y0).best_heading_rad if prealign else 0.0
    return PreparedRun(scenario, shared, prealign, (x0, y0, h0), target)


def stack_params(runs: Sequence[PreparedRun]) -> KernelParams:
    """The per-run numbers of ``runs`` as arrays, each at its own start."""
    x0, y0, h0 = np.array([r.start for r in runs], dtype=float).T.copy()
    target = np.array([r.target_rad for r in runs], dtype=float)
    return stack([r.shared.params for r in runs]).with_start(StartTerms(x0, y0, h0, target))


def simulate_prepared(runs: Sequence[PreparedRun], nthread: int | None = None) -> list[dict[str, Any] | None]:
    """Summaries (``summary.json`` mappings) of ``runs``, in order, of any loop shapes.

    Runs are simulated together with those of the same :class:`ChunkShape` (the caller bounds
    how many: :func:`group_by_shape`); a physics chunk steps on ``nthread`` C threads (None: the
    batch plant's default, one thread per worker process).

    Returns:
        One summary per run, or None where the scalar loop must redo it (failed or
        :func:`aliased`).
    """
    summaries: list[dict[str, Any] | None] = [None] * len(runs)
    groups: dict[ChunkShape, list[int]] = {}
    for i, run in enumerate(runs):
        groups.setdefault(chunk_shape(run.scenario), []).append(i)
    for shape, slots in groups.items():
        got = _simulate_shape(shape, [runs[i] for i in slots], nthread)
        for slot, summary in zip(slots, got, strict=True):
            summaries[slot] = summary
    return summaries


def _simulate_shape(
    chunk: ChunkShape, runs: Sequence[PreparedRun], nthread: int | None
) -> list[dict[str, Any] | None]:
    """:func:`simulate_prepared` for runs that all have chunk shape ``chunk``."""
    shape = chunk.loop
    seeds = np.array([r.scenario.sensors.seed for r in runs], dtype=np.int64)
    prealign = np.array([r.prealign for r in runs], dtype=bool)
    plant = None
    if chunk.arena is not None:
        from geofence_mujoco.sweep.batch.physics import PhysicsArcs

        plant = PhysicsArcs([r.scenario for r in runs], nthread)
    res = run_chunk(shape, stack_params(runs), seeds, prealign, [r.shared.law for r in runs], plant)
    share = res.wall_time_s / len(runs)
    redo = res.failed | aliased(res, shape)
    return [
        None if redo[i] else run_summary(r.scenario, r.shared.law, r.shared.robust, shape, res, i, share)
        for i, r in enumerate(runs)
    ]


def aliased(res: ChunkResult, shape: LoopShape) -> np.ndarray:
    """Per run: whether the turn the wheels made exceeded :data:`ALIASED_TURN_RAD` in one hold."""
    return res.max_abs_turn_radps * shape.dt_s > ALIASED_TURN_RAD


def group_by_shape(items: Sequence[Any], shape_of: Callable[[Any], ChunkShape], size: int) -> list[list[Any]]:
    """Split ``items`` into chunks that share one :class:`ChunkShape`, in order, of at most
    ``size`` runs and at most the shape's :attr:`~ChunkShape.max_runs`."""
    groups: dict[ChunkShape, list[Any]] = {}
    for item in items:
        groups.setdefault(shape_of(item), []).append(item)
    chunks = []
    for shape, group in groups.items():
        step = max(1, min(size, shape.max_runs))
        chunks += [group[i : i + step] for i in range(0, len(group), step)]
    return chunks
