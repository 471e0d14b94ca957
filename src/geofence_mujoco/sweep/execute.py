"""One sweep run in a worker: simulate without writing files, return its result columns.

The result is the run's outcome and every scalar of its ``summary.json``: nested
mappings (``thm6``) are flattened to ``thm6.<key>``, the ``warnings`` list becomes
``n_warnings``, and the summary's error text goes to ``message``. Outcomes:

* ``contained``: the robot centre never left the fence;
* ``breach``: it left the fence at some step;
* ``infeasible``: the start cannot be run (no row of summary values);
* ``simulation_error``: MuJoCo diverged (values cover the part that ran, if any);
* ``error``: any other exception in the run (its type and text in ``message``).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.errors import EXIT_INTERRUPTED, InfeasibleStartError, SimulationError
from geofence_mujoco.runs.runner import run_scenario

OUTCOMES = ("contained", "breach", "infeasible", "simulation_error", "error")
FAILED_OUTCOMES = ("simulation_error", "error")
TIMING_COLUMNS = ("wall_time_s", "realtime_factor")
"""Result columns measured on the clock: they differ between otherwise identical runs."""
PARENT_POLL_S = 0.5
"""How often a worker checks that its parent is alive [s]."""
SCALAR_TYPES = (bool, int, float, str, type(None))
"""Summary values that become result columns as they are."""
NESTED_KEYS = ("thm6",)
"""Summary entries that are mappings, or None where they were not computed."""


@dataclass(frozen=True)
class RunTask:
    """What a worker needs for one run: its index and scenario."""

    index: int
    scenario: Scenario

    def __post_init__(self) -> None:
        if self.index < 0:
            raise ValueError(f"run index must be >= 0, got {self.index}")


def run_task(task: RunTask) -> dict[str, Any]:
    """Run one task; never raises for a failed run, only reports it.

    Returns:
        ``{"run": index, "outcome": ..., "message": ..., <summary scalars>}``.
    """
    try:
        summary = run_scenario(task.scenario, None, progress=False, write_plots=False).summary.to_dict()
    except InfeasibleStartError as err:
        return {"run": task.index, "outcome": "infeasible", "message": str(err)}
    except SimulationError as err:
        return {"run": task.index, "outcome": "simulation_error", "message": str(err)}
    except Exception as err:
        return {"run": task.index, "outcome": "error", "message": f"{type(err).__name__}: {err}"}
    return {"run": task.index, **result_columns(summary)}


def run_chunk_tasks(tasks: Sequence[RunTask], nthread: int | None = None) -> list[dict[str, Any]]:
    """Run Möbius-law tasks at once (:mod:`geofence_mujoco.sweep.batch`; kinematic, or physics on
    ``mujoco.batch`` with ``nthread`` C threads, None for the default of a worker process), those
    of one chunk shape together.

    Returns the rows :func:`run_task` would return, in task order. A task the batch engine
    cannot finish (its pose turned non-finite, its pre-alignment timed out, its physics
    warned, tipped or lifted a wheel) is run by
    :func:`run_task`, which reports its partial log.
    """
    from geofence_mujoco.sweep import batch

    rows: list[dict[str, Any] | None] = [None] * len(tasks)
    prepared, slots, cache = [], [], {}
    for i, task in enumerate(tasks):
        try:
            batch.check_batchable(task.scenario, physics=True)
            prepared.append(batch.prepare(task.scenario, cache))
            slots.append(i)
        except InfeasibleStartError as err:
            rows[i] = {"run": task.index, "outcome": "infeasible", "message": str(err)}
        except Exception as err:
            rows[i] = {"run": task.index, "outcome": "error", "message": f"{type(err).__name__}: {err}"}
    for slot, summary in zip(slots, batch.simulate_prepared(prepared, nthread), strict=True):
        task = tasks[slot]
        rows[slot] = run_task(task) if summary is None else {"run": task.index, **result_columns(summary)}
    return rows


def result_columns(summary: dict[str, Any]) -> dict[str, Any]:
    """Outcome, message and the flattened scalars of a run summary."""
    if summary.get("status", "ok") != "ok":
        outcome = "simulation_error"
    else:
        outcome = "contained" if summary["contained"] else "breach"
    row: dict[str, Any] = {"outcome": outcome, "message": summary.get("error")}
    for key, value in summary.items():
        if key == "error" or (key in NESTED_KEYS and value is None):
            continue
        if isinstance(value, SCALAR_TYPES):
            row[key] = value
        elif isinstance(value, dict):
            row.update({f"{key}.{k}": v for k, v in value.items() if isinstance(v, SCALAR_TYPES)})
        elif key == "warnings":
            row["n_warnings"] = len(value)
    return row


def ignore_interrupts() -> None:
    """Pool initializer: leave Ctrl-C and SIGTERM to the parent, which stops the pool itself
    (a signal sent to the whole process group would otherwise kill the workers first and
    break the pool), and exit when the parent dies (see :func:`exit_with_parent`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    exit_with_parent()


def exit_with_parent(poll_s: float = PARENT_POLL_S) -> threading.Thread:
    """Start a daemon thread that ends this process as soon as its parent is gone.

    A ``spawn`` worker whose parent is killed (SIGKILL gives the pool no chance to stop it)
    is re-parented; it would otherwise run its queue for minutes and keep the caller's
    stdout open. The thread polls ``os.getppid()``, which changes when the parent dies.
    """
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent:
                os._exit(EXIT_INTERRUPTED)

    thread = threading.Thread(target=watch, name="exit-with-parent", daemon=True)
    thread.start()
    return thread
