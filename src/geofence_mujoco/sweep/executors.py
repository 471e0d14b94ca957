"""Where sweep runs execute: this process, a local ``spawn`` process pool, or a Dask cluster.

Every executor maps :func:`geofence_mujoco.sweep.execute.run_task` over the tasks and
yields the result rows as they finish (in any order); the rows do not depend on the
executor because each task carries its whole scenario. Dask is imported only when asked
for; its workers must be able to import ``geofence_mujoco`` (install the package on them,
one thread per worker: the runs hold the GIL).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, Protocol

from geofence_mujoco.errors import ConfigError
from geofence_mujoco.sweep.execute import RunTask, ignore_interrupts, run_task

EXECUTORS = ("local", "dask")
DASK_HINT = "pip install geofence-mujoco[cluster]"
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


class LocalExecutor:
    """Runs in this process (one worker) or in a pool of ``spawn`` processes.

    Args:
        workers: processes, >= 1; 1 runs every task in this process.
    """

    def __init__(self, workers: int) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ConfigError("--workers", workers, "must be an integer >= 1")
        self.workers = workers

    @contextmanager
    def results(self, tasks: Sequence[RunTask]) -> Iterator[Iterator[dict[str, Any]]]:
        """Yield an iterator of result rows, in completion order."""
        if self.workers == 1 or len(tasks) <= 1:
            yield (run_task(task) for task in tasks)
            return
        pool = ProcessPoolExecutor(
            max_workers=min(self.workers, len(tasks)),
            mp_context=multiprocessing.get_context("spawn"),
            initializer=ignore_interrupts,
        )
        futures = [pool.submit(run_task, task) for task in tasks]
        try:
            yield (future.result() for future in as_completed(futures))
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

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

    def __init__(self, scheduler: str | None, workers: int) -> None:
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
        futures = self.client.map(run_task, list(tasks), pure=False)
        try:
            yield (result for _, result in self._distributed.as_completed(futures, with_results=True))
        finally:
            self.client.cancel(futures)

    def close(self) -> None:
        """Disconnect, and stop the local cluster if this executor started it."""
        client = getattr(self, "client", None)
        if client is not None:
            client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(kind: str, workers: int, scheduler: str | None) -> Executor:
    """The executor named on the command line (connects to Dask right away)."""
    if kind not in EXECUTORS:
        raise ConfigError("--executor", kind, f"must be one of {list(EXECUTORS)}")
    if kind == "local":
        if scheduler is not None:
            raise ConfigError("--scheduler", scheduler, "only applies with --executor dask")
        return LocalExecutor(workers)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError("--workers", workers, "must be an integer >= 1")
    return DaskExecutor(scheduler, workers)
