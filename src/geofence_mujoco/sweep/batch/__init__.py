"""Many kinematic runs at once: the loop of ``run`` vectorised over runs with numpy.

Pure numpy. One step of :class:`~geofence_mujoco.loop.closed_loop.ClosedLoop` on
:class:`~geofence_mujoco.loop.kinematic.UnicyclePlant` is applied to every run of a chunk at
once. Each run keeps its own numbers (speed, kappa, root, direction, geometry, seed, start);
runs that differ in loop structure (step count, period, latency, robust parts, saturation
strategy) are simulated in separate chunks. The rows equal those of the local executor (the
same ``contained``; margins and errors within float rounding, 1e-9 m); only ``wall_time_s``
and ``realtime_factor`` are the chunk's time shared among its runs.

* :mod:`.params`: the loop shape and the per-run numbers (:class:`KernelParams`);
* :mod:`.maths`: the law, saturation and arc over arrays of runs;
* :mod:`.noise`: the sensor's noise stream per run;
* :mod:`.kernel`: the loop, step by step (:func:`run_chunk`);
* :mod:`.summary`: a run's ``summary.json`` from the kernel's reductions;
* :mod:`.engine`: scenarios in, summaries out (:func:`prepare`, :func:`simulate_prepared`).

The barrier-free baseline law and the physics backend are refused (:func:`refusal`).
"""

from geofence_mujoco.sweep.batch.engine import (
    ALIASED_TURN_RAD,
    CHUNK_RUNS,
    LawSetup,
    PreparedRun,
    aliased,
    check_batchable,
    group_by_shape,
    law_key,
    law_setup,
    prepare,
    refusal,
    simulate_prepared,
    stack_params,
)
from geofence_mujoco.sweep.batch.kernel import ChunkResult, run_chunk
from geofence_mujoco.sweep.batch.params import KernelParams, LoopShape, StartTerms, kernel_params, loop_shape

__all__ = [
    "ALIASED_TURN_RAD",
    "CHUNK_RUNS",
    "ChunkResult",
    "KernelParams",
    "LawSetup",
    "LoopShape",
    "PreparedRun",
    "StartTerms",
    "aliased",
    "check_batchable",
    "group_by_shape",
    "kernel_params",
    "law_key",
    "law_setup",
    "loop_shape",
    "prepare",
    "refusal",
    "run_chunk",
    "simulate_prepared",
    "stack_params",
]
