"""Many runs at once: the loop of ``run`` vectorised over runs with numpy, on the ideal
unicycle or on MuJoCo (``mujoco.batch``).

One step of :class:`~geofence_mujoco.loop.closed_loop.ClosedLoop` is applied to every run of a
chunk at once: the controller's part in numpy, the plant's as the exact arc of
:class:`~geofence_mujoco.loop.kinematic.UnicyclePlant` or as one ``mujoco.batch`` step of the
physics backend. Each run keeps its own numbers (speed, kappa, root, direction, geometry, seed,
start); runs that differ in loop structure (step count, period, latency, robust parts,
saturation strategy) or in physics model are simulated in separate chunks. The rows equal
those of the local executor (the same ``contained``; margins and errors within float
rounding, 1e-9 m, on both backends: sweeps/README.md "Executors"); only ``wall_time_s`` and
``realtime_factor`` are the chunk's time shared among its runs.

* :mod:`.params`: the loop shape and the per-run numbers (:class:`KernelParams`);
* :mod:`.maths`: the law, saturation and arc over arrays of runs;
* :mod:`.noise`: the sensor's noise stream per run;
* :mod:`.course`: the robust layer's course estimate per run;
* :mod:`.kernel`: the loop, step by step (:func:`run_chunk`), on a :class:`ChunkPlant`;
* :mod:`.physics`: the physics backend as the kernel's plant;
* :mod:`.summary`: a run's ``summary.json`` from the kernel's reductions;
* :mod:`.engine`: scenarios in, summaries out (:func:`prepare`, :func:`simulate_prepared`).

The barrier-free baseline law is refused, and the physics backend unless the caller takes it
(the sweep does, the map does not: :func:`refusal`).
"""

from geofence_mujoco.sweep.batch.engine import (
    ALIASED_TURN_RAD,
    CHUNK_RUNS,
    PHYSICS_CHUNK_RUNS,
    ChunkShape,
    LawSetup,
    PreparedRun,
    aliased,
    check_batchable,
    chunk_shape,
    group_by_shape,
    law_key,
    law_setup,
    prepare,
    refusal,
    simulate_prepared,
    stack_params,
)
from geofence_mujoco.sweep.batch.kernel import ChunkPlant, ChunkResult, UnicycleArcs, run_chunk
from geofence_mujoco.sweep.batch.params import KernelParams, LoopShape, StartTerms, kernel_params, loop_shape

__all__ = [
    "ALIASED_TURN_RAD",
    "CHUNK_RUNS",
    "PHYSICS_CHUNK_RUNS",
    "ChunkPlant",
    "ChunkResult",
    "ChunkShape",
    "KernelParams",
    "LawSetup",
    "LoopShape",
    "PreparedRun",
    "StartTerms",
    "UnicycleArcs",
    "aliased",
    "check_batchable",
    "chunk_shape",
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
