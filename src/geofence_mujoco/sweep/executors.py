"""Where sweep runs execute: this process, a local ``spawn`` process pool, or a Dask cluster.

The ``local`` and ``dask`` executors map :func:`geofence_mujoco.sweep.execute.run_task` over
the tasks; the ``batch`` executor maps
:func:`~geofence_mujoco.sweep.execute.run_chunk_tasks` over chunks of Möbius-law tasks (the
vectorised engine of :mod:`geofence_mujoco.sweep.batch`, on the kinematic or the physics
backend), in this process, a ``spawn`` pool or as Dask tasks. Each yields the result rows as
they finish (in any order); the rows do not depend on the executor because each task carries
its whole scenario. ``auto`` (the default) is ``batch`` when every run of the sweep can be
batched (the Möbius law, on either backend) and ``local`` otherwise. Dask is
imported only when asked for; its workers must be able to import ``geofence_mujoco``
(install the package on them, one thread per worker: the runs hold the GIL).
"""

from __future__ import annotations

import functools
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, Protocol

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.errors import ConfigError
from geofence_mujoco.runs.resources import check_workers
from geofence_mujoco.sweep.execute import RunTask, ignore_interrupts, run_chunk_tasks, run_task
from geofence_mujoco.sweep.interrupts import ignoring_interrupts

EXECUTORS = ("auto", "local", "batch", "dask")
SCHEDULER_EXECUTORS = ("batch", "dask")
"""Executors that take ``--scheduler`` (``batch`` then runs its chunks as Dask tasks)."""
DASK_HINT = "pip install geofence-mujoco[cluster]"
CHUNK_FLUSH_ROWS = 4096
"""Rows per saved part file with the batch engine: about one part per chunk [-]."""
CONNECT_TIMEOUT_S = 30.0
"""How long to wait for a Dask scheduler [s]."""


class Executor(Protocol):
    """Runs tasks and yields their result rows."""

    def results(self, tasks: Sequence[RunTask]) -> Any:
        """A context manager giving an iterator of result rows; leaving it stops the work."""

    def close(self) -> None:
        """Release workers and connections."""


def default_workers() -> int:
    """The cores this process may use [-]."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _check_workers(workers: int) -> int:
    """``workers`` if it is an integer from 1 to the cap of :func:`resources.check_workers`."""
    checked = check_workers(workers)
    if checked is None:
        raise ConfigError("--workers", workers, "must be an integer >= 1")
    return checked


def in_process(workers: int, items: Sequence[Any]) -> bool:
    """Whether :func:`_mapped` runs ``items`` in this process (one worker or one item)."""
    return workers == 1 or len(items) <= 1


@contextmanager
def _mapped(function: Callable[[Any], Any], items: Sequence[Any], workers: int) -> Iterator[Iterator[Any]]:
    """``function`` of each item: in this process (one worker or item), else in a ``spawn``
    pool, in completion order; leaving the block cancels what has not started, and leaving
    it on an exception (Ctrl-C) also ends the tasks in progress at once."""
    if in_process(workers, items):
        yield (function(item) for item in items)
        return
    with ignoring_interrupts():
        pool = ProcessPoolExecutor(
            max_workers=min(workers, len(items)),
            mp_context=multiprocessing.get_context("spawn"),
            initializer=ignore_interrupts,
        )
        futures = [pool.submit(function, item) for item in items]
    try:
        yield (future.result() for future in as_completed(futures))
    except BaseException:
        _stop_at_once(pool)
        raise
    pool.shutdown(wait=True, cancel_futures=True)


def _stop_at_once(pool: ProcessPoolExecutor) -> None:
    """Cancel the queue and kill the workers (their tasks in progress are lost; they ignore
    SIGTERM, see :func:`~geofence_mujoco.sweep.execute.ignore_interrupts`)."""
    kill = getattr(pool, "kill_workers", None)  # Python >= 3.14
    if kill is not None:
        kill()
        return
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        process.kill()
    pool.shutdown(wait=True, cancel_futures=True)


class LocalExecutor:
    """Runs in this process (one worker) or in a pool of ``spawn`` processes.

    Args:
        workers: processes, >= 1; 1 runs every task in this process.
    """

    def __init__(self, workers: int) -> None:
        self.workers = _check_workers(workers)

    @contextmanager
    def results(self, tasks: Sequence[RunTask]) -> Iterator[Iterator[dict[str, Any]]]:
        """Yield an iterator of result rows, in completion order."""
        with _mapped(run_task, tasks, self.workers) as rows:
            yield rows

    def close(self) -> None:
        """Nothing to release: each :meth:`results` owns its pool."""


class DaskExecutor:
    """Runs on a Dask distributed cluster.

    Args:
        scheduler: address of a running scheduler (``tcp://host:8786``), or None to start
            a local cluster of ``workers`` single-threaded processes.
        workers: processes of the local cluster, >= 1.

    Raises:
        ConfigError: dask.distributed is not installed, or the scheduler cannot be reached.
    """

    def __init__(self, scheduler: str | None, workers: int, *, chunks: bool = False) -> None:
        self._chunks = chunks
        self.flush_rows = CHUNK_FLUSH_ROWS if chunks else None
        try:
            import distributed
        except ImportError:
            raise ConfigError(
                "--executor", "dask", f"needs dask.distributed, which is not installed: {DASK_HINT}"
            ) from None
        self._distributed = distributed
        self._cluster = None
        try:
            if scheduler is None:
                self._cluster = distributed.LocalCluster(
                    n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
                )
                self.client = distributed.Client(self._cluster)
            else:
                self.client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as err:
            self.close()
            raise ConfigError("--scheduler", scheduler, f"cannot reach the Dask scheduler ({err})") from None

    @contextmanager
    def results(self, tasks: Sequence[RunTask]) -> Iterator[Iterator[dict[str, Any]]]:
        """Yield an iterator of result rows, in completion order."""
        if self._chunks:
            chunks = chunk_tasks(tasks, self._n_workers())
            futures = self.client.map(run_chunk_tasks, chunks, pure=False)
            completed = self._distributed.as_completed(futures, with_results=True)
            rows = (row for _, chunk in completed for row in chunk)
        else:
            futures = self.client.map(run_task, list(tasks), pure=False)
            rows = (result for _, result in self._distributed.as_completed(futures, with_results=True))
        try:
            yield rows
        finally:
            self.client.cancel(futures)

    def _n_workers(self) -> int:
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    def close(self) -> None:
        """Disconnect, and stop the local cluster if this executor started it."""
        client = getattr(self, "client", None)
        if client is not None:
            client.close()
        if self._cluster is not None:
            self._cluster.close()


class BatchExecutor:
    """Runs Möbius-law tasks (kinematic or physics) in chunks through the batch engine
    (:mod:`geofence_mujoco.sweep.batch`).

    Args:
        workers: processes, >= 1; 1 runs every chunk in this process, its physics on every
            CPU (``mujoco.batch`` threads), more run chunks in a ``spawn`` pool, one thread per
            worker (the tasks are cut into at least one chunk per worker).
    """

    def __init__(self, workers: int) -> None:
        self.workers = _check_workers(workers)
        self.flush_rows = CHUNK_FLUSH_ROWS

    @contextmanager
    def results(self, tasks: Sequence[RunTask]) -> Iterator[Iterator[dict[str, Any]]]:
        """Yield an iterator of result rows, a chunk at a time."""
        chunks = chunk_tasks(tasks, self.workers)
        run = run_chunk_tasks
        if in_process(self.workers, chunks):
            from geofence_mujoco.physics.batch_plant import ALL_CPUS

            run = functools.partial(run_chunk_tasks, nthread=ALL_CPUS)
        with _mapped(run, chunks, self.workers) as chunks:
            yield (row for rows in chunks for row in rows)

    def close(self) -> None:
        """Nothing to release: each :meth:`results` owns its pool."""


def chunk_tasks(tasks: Sequence[RunTask], workers: int = 1) -> list[list[RunTask]]:
    """Tasks cut into chunks that share a chunk shape (loop, physics model), of at most
    ``batch.CHUNK_RUNS`` runs (``batch.PHYSICS_CHUNK_RUNS`` on physics) and small enough that
    ``workers`` processes all get one."""
    from geofence_mujoco.sweep import batch

    size = max(1, min(batch.CHUNK_RUNS, -(-len(tasks) // max(1, workers))))
    return batch.group_by_shape(tasks, lambda task: batch.chunk_shape(task.scenario), size)


def resolve_executor(kind: str, scenarios: Sequence[Scenario]) -> str:
    """``auto`` becomes ``batch`` when every scenario can be batched, else ``local``.

    Raises:
        ConfigError: ``batch`` was asked for and some scenario cannot be batched (the
            message names ``--executor`` and the field, e.g. the backend).
    """
    if kind not in ("auto", "batch"):
        return kind
    from geofence_mujoco.sweep import batch

    for scenario in scenarios:
        err = batch.refusal(scenario, physics=True)
        if err is not None:
            if kind == "batch":
                raise err
            return "local"
    return "batch"


def make_executor(kind: str, workers: int, scheduler: str | None) -> Executor:
    """The executor named on the command line (connects to Dask right away); ``auto`` must
    be resolved first (:func:`resolve_executor`)."""
    if kind not in EXECUTORS or kind == "auto":
        raise ConfigError("--executor", kind, f"must be one of {list(EXECUTORS)}")
    if scheduler is not None and kind not in SCHEDULER_EXECUTORS:
        raise ConfigError("--scheduler", scheduler, "only applies with --executor dask or batch")
    if kind == "local":
        return LocalExecutor(workers)
    _check_workers(workers)
    if kind == "batch" and scheduler is None:
        return BatchExecutor(workers)
    return DaskExecutor(scheduler, workers, chunks=kind == "batch")
