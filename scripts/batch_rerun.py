"""Rerun a committed physics sweep on the batch engine and compare it, run by run, with its rows.

Issue 20 asks for the evidence to be rerun on the batch engine with the same starts, and for
its figures not to change beyond what the per-run equality explains. This script runs
``geofence-mujoco sweep SWEEP --executor batch --workers 1`` (a subprocess that runs the
chunks in one process, the batches on every CPU) into a fresh folder, times it, and compares
the new ``results.parquet`` with the committed one of the same sweep (same seed, so the same
planned runs, starts and noise seeds), per value of ``--by`` (the law):

* over the runs both executed: how many have the same outcome, how many breached in each, and
  the largest difference of each compared column.

With ``--local-workers N`` it then runs the same sweep with ``--executor local --workers N``
in the same invocation, so that the two wall times are measured on the same machine, one after
the other (a shared machine's load still comes and goes between them).

The committed results must have been made by the code being compared. The report records this
run's versions, and the committed report's where it has them (older reports do not); the local
rerun is the check that the code is the same. Writes the comparison as JSON:

    python scripts/batch_rerun.py sweeps/margin_evidence.yaml sweeps/results/margin_evidence \\
        reports/batch_rerun_margin_evidence.json --local-workers 2
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from geofence_mujoco.provenance import machine, versions

REPO = Path(__file__).resolve().parents[1]
COLUMNS = ("min_fence_margin_m", "max_E_over_delta_T", "final_orbit_error_m")
"""The compared values: the fence margin, the barrier ratio and the residual [m, -, m]."""


def rerun(sweep: Path, out: Path, executor: str = "batch", workers: int = 1) -> float:
    """Run ``sweep`` with ``executor`` on ``workers`` into ``out``; the wall time [s]."""
    command = [sys.executable, "-m", "geofence_mujoco", "sweep", str(sweep), "--executor", executor,
               "--workers", str(workers), "--out", str(out), "--no-progress"]  # fmt: skip
    start = time.perf_counter()
    done = subprocess.run(command, check=False)
    seconds = time.perf_counter() - start
    if done.returncode not in (0, 1):  # 1: a run left the fence (the paper's law does)
        raise SystemExit(f"the sweep exited {done.returncode}")
    return seconds


def compare(committed: pd.DataFrame, batch: pd.DataFrame, by: str) -> dict[str, dict]:
    """Per value of ``by``: runs, same outcomes, breaches in each and the largest differences."""
    joined = committed.merge(batch, on="run", suffixes=("", "_batch"))
    rows: dict[str, dict] = {}
    for value, group in joined.groupby(by):
        ran = group[(group["outcome"] != "infeasible") & (group["outcome_batch"] != "infeasible")]
        rows[str(value)] = {
            "planned": len(group),
            "run_in_both": len(ran),
            "same_feasibility": int(
                ((group["outcome"] == "infeasible") == (group["outcome_batch"] == "infeasible")).sum()
            ),
            "same_outcome": int((ran["outcome"] == ran["outcome_batch"]).sum()),
            "breaches_committed": int((ran["outcome"] == "breach").sum()),
            "breaches_batch": int((ran["outcome_batch"] == "breach").sum()),
            "largest_difference": {
                column: float((ran[column] - ran[f"{column}_batch"]).abs().max()) if len(ran) else None
                for column in COLUMNS
            },
        }
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", type=Path, help="the sweep file")
    parser.add_argument("results", type=Path, help="its committed results folder")
    parser.add_argument("out", type=Path, help="report JSON to write")
    parser.add_argument("--by", default="law", help="column to compare per value of (default law)")
    parser.add_argument("--local-workers", type=int, default=0, help="also time the local executor")
    args = parser.parse_args(argv)
    committed_report = json.loads((args.results / "report.json").read_text(encoding="utf-8"))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "sweep"
        seconds = rerun(args.sweep, out)
        batch = pd.read_parquet(out / "results.parquet")
        local_seconds, local = None, None
        if args.local_workers:
            local_seconds = rerun(args.sweep, Path(tmp) / "local", "local", args.local_workers)
            local = pd.read_parquet(Path(tmp) / "local" / "results.parquet")
    committed = pd.read_parquet(args.results / "results.parquet")
    executed = int((batch["outcome"] != "infeasible").sum())
    report = {
        "sweep": str(args.sweep),
        "results": str(args.results),
        "command": f"geofence-mujoco sweep {args.sweep} --executor batch --workers 1",
        "wall_time_s": seconds,
        "runs_planned": len(batch),
        "runs_executed": executed,
        "duration_s": float(batch.loc[batch["outcome"] != "infeasible", "duration_s"].max()),
        "machine": machine(),
        "versions": versions(),
        "committed_versions": committed_report.get("versions"),
        "by": args.by,
        "rows": compare(committed, batch, args.by),
    }
    if local is not None:
        report["local"] = {
            "command": f"geofence-mujoco sweep {args.sweep} --executor local --workers {args.local_workers}",
            "wall_time_s": local_seconds,
            "rows": compare(committed, local, args.by),
        }
    args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    print(f"{executed} runs in {seconds:.0f} s on the batch engine -> {args.out}")
    if local is not None:
        print(f"the local executor on {args.local_workers} workers: {local_seconds:.0f} s")
    for value, row in report["rows"].items():
        print(f"  {args.by} {value}: {row['same_outcome']}/{row['run_in_both']} same outcome, breaches "
              f"{row['breaches_committed']} committed / {row['breaches_batch']} batch, "
              f"largest differences {row['largest_difference']}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
