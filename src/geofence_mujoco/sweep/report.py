"""The sweep report: per-group containment with Wilson intervals, margins, convergence.

For each group of the sweep file (and for all runs together) a row gives:

* ``n_samples`` planned runs, ``n_infeasible`` of them could not start, ``n_failed`` ended
  in a simulation error or another error, ``n_runs`` ran to the end (the rest);
* ``n_contained`` of the ``n_runs`` kept the robot centre inside the fence, the rate and its
  95 % Wilson score interval; the same for the whole body (``body_*``);
* the distribution of each run's minimum fence margin over the ``n_runs``: min, 5th
  percentile, median [m] (negative: a breach);
* the median convergence time of the runs that converged, and ``n_never_converged``;
* the median and 95th percentile of the final orbit error (the residual);
* ``saturated_share``: the mean share of control steps with a wheel at its limit, and
  ``n_saturated_runs``: runs with any such step;
* ``start_redraws``: positions redrawn for having no feasible heading.

Written as ``report.json`` (machine-readable) and ``report.md`` (tables), with the plots
of :mod:`geofence_mujoco.sweep.plots`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from geofence_mujoco.errors import one_line
from geofence_mujoco.provenance import versions
from geofence_mujoco.runs.runlog import write_json
from geofence_mujoco.sweep.execute import FAILED_OUTCOMES, OUTCOMES
from geofence_mujoco.sweep.grid import cells
from geofence_mujoco.sweep.plan import REDRAWS_COLUMN, SweepPlan
from geofence_mujoco.sweep.stats import CONFIDENCE, quantile, wilson_interval

RAN_OUTCOMES = ("contained", "breach")
MARGIN_QUANTILE = 0.05
"""Lower quantile of the minimum fence margin that the report shows [-]."""
MAX_LISTED = 20
"""Breaching / failed runs listed by index in report.md, at most [-]."""
ALL_LABEL = "all runs"
COLUMN_TITLES = (
    "samples",
    "infeasible",
    "failed",
    "runs",
    "contained",
    "95 % CI",
    "body contained",
    "min margin [m]",
    "p5 margin [m]",
    "median margin [m]",
    "median conv. [s]",
    "never conv.",
    "saturated share",
    "redraws",
)


def group_stats(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The statistics of one group of rows (see the module docstring)."""
    ran = [r for r in rows if r["outcome"] in RAN_OUTCOMES]
    n = len(ran)
    contained = sum(bool(r["contained"]) for r in ran)
    body = sum(bool(r.get("body_contained")) for r in ran)
    low, high = wilson_interval(contained, n)
    body_low, body_high = wilson_interval(body, n)
    margins = [r["min_fence_margin_m"] for r in ran]
    converged = [
        r["convergence_time_s"] for r in ran if r.get("converged") and r.get("convergence_time_s") is not None
    ]
    saturation = [r.get("saturated_fraction") or 0.0 for r in ran]
    residuals = [r["final_orbit_error_m"] for r in ran if r.get("final_orbit_error_m") is not None]
    return {
        "n_samples": len(rows),
        "n_infeasible": sum(r["outcome"] == "infeasible" for r in rows),
        "n_failed": sum(r["outcome"] in FAILED_OUTCOMES for r in rows),
        "n_runs": n,
        "n_contained": contained,
        "containment_rate": contained / n if n else None,
        "containment_ci95": [low, high] if n else None,
        "n_body_contained": body,
        "body_containment_rate": body / n if n else None,
        "body_containment_ci95": [body_low, body_high] if n else None,
        "min_margin_m": min(margins) if margins else None,
        "min_margin_p05_m": quantile(margins, MARGIN_QUANTILE),
        "min_margin_median_m": quantile(margins, 0.5),
        "convergence_median_s": quantile(converged, 0.5),
        "n_never_converged": n - len(converged),
        "final_orbit_error_median_m": quantile(residuals, 0.5),
        "final_orbit_error_p95_m": quantile(residuals, 0.95),
        "saturated_share": sum(saturation) / n if n else None,
        "n_saturated_runs": sum(s > 0.0 for s in saturation),
        "start_redraws": sum(r.get(REDRAWS_COLUMN) or 0 for r in rows),
    }


def build_report(plan: SweepPlan, rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The whole report as plain data (the content of ``report.json``)."""
    spec = plan.spec
    cell_levels = list(cells(spec.axes))
    position = {a.name: i for i, a in enumerate(spec.axes)}
    groups = []
    for group in spec.groups:
        buckets: dict[tuple[int, ...], list[dict[str, Any]]] = {}
        for row in rows:
            levels = cell_levels[row["cell"]]
            buckets.setdefault(tuple(levels[position[a]] for a in group), []).append(row)
        table = []
        for key in sorted(buckets):
            labels = {a: spec.axes[position[a]].labels[i] for a, i in zip(group, key, strict=True)}
            table.append({"group": labels, **group_stats(buckets[key])})
        groups.append({"by": list(group), "rows": table})
    counts = {o: sum(r["outcome"] == o for r in rows) for o in OUTCOMES}
    return {
        "sweep": spec.name,
        "sweep_file": str(spec.source),
        "base_scenario": str(spec.base_path),
        "digest": plan.digest,
        "confidence": CONFIDENCE,
        "n_planned": len(plan.runs),
        "n_saved": len(rows),
        "complete": len(rows) == len(plan.runs),
        "outcomes": counts,
        "overall": group_stats(rows),
        "groups": groups,
        "breaches": _listed(rows, ("breach",)),
        "failures": _listed(rows, FAILED_OUTCOMES),
        # The process that wrote the report: a resumed sweep's earlier runs may have had others.
        "versions": versions(),
    }


def write_report(report: dict[str, Any], out_dir: Path, figures: Sequence[Path] = ()) -> tuple[Path, Path]:
    """Write ``report.json`` and ``report.md``; returns their paths."""
    json_path, md_path = out_dir / "report.json", out_dir / "report.md"
    write_json(json_path, {**report, "figures": [p.name for p in figures]})
    md_path.write_text(format_markdown(report, figures), encoding="utf-8")
    return json_path, md_path


def format_markdown(report: dict[str, Any], figures: Sequence[Path] = ()) -> str:
    """``report.md``: a header, one table per group, listed breaches and failures, figures."""
    counts = ", ".join(f"{n} {o}" for o, n in report["outcomes"].items() if n)
    lines = [
        f"# Sweep `{report['sweep']}`",
        "",
        f"- sweep file: `{report['sweep_file']}`; base scenario: `{report['base_scenario']}`",
        f"- runs: {report['n_saved']} of {report['n_planned']} saved"
        + ("" if report["complete"] else " (incomplete: rerun the same command to resume)")
        + f"; outcomes: {counts or 'none'}",
        f"- digest: `{report['digest'][:16]}`",
        f"- containment: robot centre inside the fence at every step; interval: "
        f"{100 * report['confidence']:.0f} % Wilson score; margins over the runs that ran [m]",
        "",
    ]
    tables = [{"by": [], "rows": [{"group": {"": ALL_LABEL}, **report["overall"]}]}, *report["groups"]]
    for table in tables:
        by = table["by"] or [""]
        title = "By " + " x ".join(_cell(a) for a in table["by"]) if table["by"] else "All runs"
        lines += [f"## {title}", ""]
        header = [*by, *COLUMN_TITLES]
        lines += ["| " + " | ".join(_cell(h) for h in header) + " |", "|" + "---|" * len(header)]
        for row in table["rows"]:
            cells_ = [row["group"][a] for a in by] + _cells(row)
            lines.append("| " + " | ".join(_cell(c) for c in cells_) + " |")
        lines.append("")
    for title, listed in (("Breaches", report["breaches"]), ("Failed runs", report["failures"])):
        if listed["runs"]:
            lines += [f"## {title} ({listed['count']}, first {len(listed['runs'])} listed)", ""]
            lines += [f"- run {r['run']}: {one_line(r['detail'])}" for r in listed["runs"]]
            lines.append("")
    for figure in figures:
        lines += [f"![{figure.stem}]({figure.name})", ""]
    return "\n".join(lines)


def _cells(row: dict[str, Any]) -> list[str]:
    ci = row["containment_ci95"]
    return [
        str(row["n_samples"]),
        str(row["n_infeasible"]),
        str(row["n_failed"]),
        str(row["n_runs"]),
        _rate(row["n_contained"], row["n_runs"]),
        f"[{100 * ci[0]:.2f}, {100 * ci[1]:.2f}] %" if ci else "-",
        _rate(row["n_body_contained"], row["n_runs"]),
        _num(row["min_margin_m"]),
        _num(row["min_margin_p05_m"]),
        _num(row["min_margin_median_m"]),
        _num(row["convergence_median_s"], 2),
        str(row["n_never_converged"]),
        "-" if row["saturated_share"] is None else f"{100 * row['saturated_share']:.1f} %",
        str(row["start_redraws"]),
    ]


def _cell(value: object) -> str:
    """``value`` as one Markdown table cell: on one line, its ``|`` and backslashes escaped."""
    return one_line(str(value)).replace("\\", "\\\\").replace("|", "\\|")


def _rate(k: int, n: int) -> str:
    return f"{k}/{n} ({100 * k / n:.2f} %)" if n else "-"


def _num(value: float | None, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _listed(rows: Sequence[dict[str, Any]], outcomes: Sequence[str]) -> dict[str, Any]:
    chosen = [r for r in rows if r["outcome"] in outcomes]
    chosen.sort(
        key=lambda r: (r.get("min_fence_margin_m") is None, r.get("min_fence_margin_m") or 0.0, r["run"])
    )
    listed = []
    for r in chosen[:MAX_LISTED]:
        heading = r["robot.start.heading_deg"]
        start = f"start ({r['robot.start.x']:.4f}, {r['robot.start.y']:.4f}) m, " + (
            "no heading" if heading is None else f"{heading:.2f} deg"
        )
        if r["outcome"] == "breach":
            detail = f"{start}; min fence margin {r['min_fence_margin_m']:.4f} m"
        else:
            detail = f"{start}; {r['outcome']}: {r.get('message')}"
        listed.append({"run": r["run"], "detail": detail})
    return {"count": len(chosen), "runs": listed}
