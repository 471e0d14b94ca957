"""Run a planned sweep: skip what is saved, execute the rest, save rows, write the report."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from geofence_mujoco.errors import ConfigError, InterruptedCommandError, Judged, judged_exit_code, one_line
from geofence_mujoco.progress import progress_bar, wants_progress
from geofence_mujoco.runs.output import folder_lock, lock_path, unwritable
from geofence_mujoco.sweep.execute import FAILED_OUTCOMES, RunTask
from geofence_mujoco.sweep.executors import Executor
from geofence_mujoco.sweep.plan import PlannedRun, SweepPlan
from geofence_mujoco.sweep.plots import plot_sweep
from geofence_mujoco.sweep.report import build_report, write_report
from geofence_mujoco.sweep.store import PARTS_DIR, ResultStore


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep invocation did.

    Attributes:
        rows: every saved row of the sweep (earlier invocations included), by run index.
        n_resumed: rows that were already saved when this invocation started [-].
        n_executed: runs simulated by this invocation [-].
        report: the report data (``report.json``).
        out_dir: the output folder.
        exit_code: 3 if a run failed, else 1 if a run breached the fence, else 0.
    """

    rows: list[dict[str, Any]]
    n_resumed: int
    n_executed: int
    report: dict[str, Any]
    out_dir: Path
    exit_code: int


class SweepInterruptedError(InterruptedCommandError):
    """The sweep stopped early (Ctrl-C, SIGTERM, or a hook raised); finished rows are saved."""

    def __init__(self, saved: int, total: int, out_dir: Path) -> None:
        super().__init__(f"{saved} of {total} runs saved in {out_dir}")
        self.saved = saved
        self.total = total
        self.out_dir = out_dir


def run_sweep(
    plan: SweepPlan,
    out_dir: Path,
    executor: Executor,
    *,
    restart: bool = False,
    progress: bool | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> SweepOutcome:
    """Execute the runs of ``plan`` not yet saved in ``out_dir`` and write the report.

    Args:
        plan: the validated plan.
        out_dir: the output folder (created here).
        executor: where runs execute.
        restart: discard rows saved by an earlier invocation.
        progress: show a progress bar with ETA (default: when stderr is a terminal).
        on_row: called with each row this invocation executes, once it is queued for
            saving (a test hook; raising in it stops the sweep like Ctrl-C does).

    Raises:
        ConfigError: ``out_dir`` holds another sweep's results (before anything is written),
            or another process is writing it (:func:`geofence_mujoco.runs.output.folder_lock`).
        SweepInterruptedError: the sweep stopped early; rerun to resume.
    """
    with _locked(out_dir):
        return _run_sweep(plan, out_dir, executor, restart, progress, on_row)


def _run_sweep(plan, out_dir, executor, restart, progress, on_row) -> SweepOutcome:
    store = ResultStore(out_dir, flush_rows=getattr(executor, "flush_rows", None))
    store.check(plan.digest, restart)
    spec = plan.spec
    kept = store.open(
        {
            "name": spec.name,
            "sweep_file": str(spec.source),
            "base_scenario": str(spec.base_path),
            "n_runs": len(plan.runs),
            "digest": plan.digest,
        },
        restart,
    )
    if kept:
        shown = ", ".join(kept[:3]) + (", ..." if len(kept) > 3 else "")
        note = (
            f"note: kept {len(kept)} file(s) in {out_dir / PARTS_DIR} that this sweep did not save ({shown})"
        )
        print(one_line(note), file=sys.stderr)
    done = store.done()
    by_index = {run.index: run for run in plan.runs}
    for run in plan.runs:
        if run.infeasible is not None and run.index not in done:
            store.append({**_describe(run), "outcome": "infeasible", "message": run.infeasible})
    tasks = [RunTask(r.index, r.scenario) for r in plan.runs if r.infeasible is None and r.index not in done]
    show = wants_progress(progress)
    executed = 0
    bar = _bar(len(tasks), spec.name, show)
    try:
        with executor.results(tasks) as results:
            for result in results:
                row = {**_describe(by_index[result["run"]]), **result}
                store.append(row)
                executed += 1
                if bar is not None:
                    bar.update(1)
                if on_row is not None:
                    on_row(row)
    except BaseException as err:
        store.flush()
        if isinstance(err, KeyboardInterrupt | SweepInterruptedError):
            raise SweepInterruptedError(
                len(done) + _count_new(store, done), len(plan.runs), out_dir
            ) from None
        raise
    finally:
        if bar is not None:
            bar.close()
    store.flush()
    rows = store.load()
    if len(rows) == len(plan.runs):
        store.consolidate(rows)
    return _write_report(plan, rows, store, len(done), executed)


def report_saved(plan: SweepPlan, out_dir: Path) -> SweepOutcome:
    """Write the report of the rows saved so far in ``out_dir``, running nothing.

    For a look at a long sweep while it runs, or at one stopped early: the report says
    ``complete: false`` and its groups hold only the saved rows.

    Raises:
        ConfigError: ``out_dir`` holds no results of this sweep, or a sweep is writing it.
    """
    with _locked(out_dir):
        store = ResultStore(out_dir)
        if store.check(plan.digest, False) == 0:
            raise ConfigError("--report-only", str(out_dir), "holds no saved runs of this sweep")
        rows = store.load()
        return _write_report(plan, rows, store, len(rows), 0)


@contextmanager
def _locked(out_dir: Path) -> Iterator[None]:
    """Hold the lock of ``out_dir`` (its parent folder is created for the lock file)."""
    try:
        Path(out_dir).parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise unwritable("--out", out_dir, err) from None
    with folder_lock(lock_path(out_dir), "--out", out_dir):
        yield


def _write_report(
    plan: SweepPlan, rows: list[dict[str, Any]], store: ResultStore, resumed: int, executed: int
):
    out_dir = store.out_dir
    report = build_report(plan, rows)
    try:
        figures = plot_sweep(plan, rows, out_dir) if rows else []
        written = write_report(report, out_dir, figures)
    except OSError as err:
        raise unwritable("--out", out_dir, err) from None
    store.record([*written, *figures])
    return SweepOutcome(rows, resumed, executed, report, out_dir, exit_code(rows))


def exit_code(rows: list[dict[str, Any]]) -> int:
    """3 if any run failed, else 1 if any breached the fence, else 0 (infeasible samples are
    not judged: the sweep drew them and did not run them)."""
    return judged_exit_code(judge(rows))


def judge(rows: list[dict[str, Any]]) -> Judged:
    """The sweep's judged outcome: every saved row that ran."""
    outcomes = [row["outcome"] for row in rows]
    failed = sum(outcome in FAILED_OUTCOMES for outcome in outcomes)
    ran = sum(outcome != "infeasible" for outcome in outcomes)
    return Judged(ran, n_breached=outcomes.count("breach"), n_failed=failed)


def _describe(run: PlannedRun) -> dict[str, Any]:
    return {"run": run.index, "cell": run.cell, "sample": run.sample, **dict(run.params)}


def _count_new(store: ResultStore, done: set[int]) -> int:
    return len(store.done() - done)


def _bar(total: int, label: str, enabled: bool):
    return progress_bar(total, label, "run", enabled=enabled, leave=True, smoothing=0.05)
