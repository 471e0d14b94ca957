"""Regenerate the generated blocks of README.md and of the documentation pages (``docs/**/*.md``).

Each block sits between ``<!-- begin:NAME -->`` and ``<!-- end:NAME -->``. README.md holds every
block of :data:`README_BLOCKS`; a page may hold any block of :data:`BLOCKS` by name (a name that is
not one is an error), and each block is made once per invocation, whichever files hold it:

* ``check-example``, ``run-example``: what ``check`` and ``run --no-video`` print for
  ``scenarios/khepera_experiment.yaml`` (run now, in-process);
* ``plant``: ``reports/plant_identification.json`` (``scripts/plant_identification.py``);
* ``diagnosis``: ``reports/containment_diagnosis.json`` (``scripts/diagnose_containment.py``);
* ``containment``, ``paired``: the sweep reports and results under ``sweeps/results/containment*/``;
* ``yaml-reference``, ``summary-keys``, ``check-keys``, ``log-columns``, ``equations``: the
  scenario dataclasses, the result dataclasses, the log columns and the paper's label table;
* ``presets``: the robot presets (``robots.presets.PRESETS``) with their measured plant figures
  (``reports/plant_identification.json``, key ``presets``);
* ``lean-step``: ``benchmarks/results/lean_step.json`` (``benchmarks/bench_lean_step.py``);
* ``api-example``: ``examples/api_example.py`` and what it prints (run now);
* ``provenance``: the versions the run-now blocks are made with (this environment) and those
  each committed report records (:mod:`geofence_mujoco.provenance`).

* ``cli-reference``: every command and flag of the command line, with its help text (argparse);
* ``timings``: the times the committed benchmarks and reports measured, with their machine.

    python scripts/readme_blocks.py           # rewrite README.md and docs/**/*.md
    python scripts/readme_blocks.py --check   # exit 1 if any of them is stale (tests run this)
    python scripts/readme_blocks.py --diff    # exit 1 if stale, listing every number that moved
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import difflib
import functools
import io
import json
import math
import os
import re
import runpy
import sys
import tempfile
import typing
from pathlib import Path

from geofence_mujoco.cli.app import main as cli_main

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
DOCS = REPO / "docs"
EXAMPLE = "scenarios/khepera_experiment.yaml"
API_EXAMPLE = "examples/api_example.py"
DIAGNOSIS_VARIANTS = {
    "kinematic": "ideal unicycle, 100 Hz hold (the paper's model)",
    "kinematic+slip": "ideal unicycle + the model's measured sideslip and speed/turn shortfall",
    "physics": "MuJoCo Khepera IV as shipped",
    "physics/stiff_drive": "torque limit x100, servo gain x10 (actuator dynamics removed)",
    "physics/500Hz": "2 ms hold instead of 10 ms (ZOH period)",
    "physics/axle_pose": "pose read under the axle, not at the shell centre (site offset, tilt)",
    "physics+speed_feedback": "law evaluated at the encoder speed (speed mismatch)",
    "physics+course": "law fed the estimated course (sideslip)",
    "physics+robust": "the whole robust layer (default)",
}
MAIN, LONG = "sweeps/results/containment/report.json", "sweeps/results/containment_long/report.json"
ROBUST = "sweeps/results/containment_robust/report.json"
CONTAINMENT_REPORTS = (
    # (report, group, only these labels, label prefix)
    (MAIN, ["law", "controller.kappa"], {}, ""),
    (MAIN, ["law", "robot.speed"], {}, ""),
    (MAIN, ["law", "noise"], {}, ""),
    (LONG, ["law"], {}, ""),
    (ROBUST, ["law"], {}, ""),
    (ROBUST, ["law", "noise"], {}, ""),
)
"""The README's containment rows."""


def _cli(args: list[str], cwd: Path) -> str:
    out, err = io.StringIO(), io.StringIO()
    previous = Path.cwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            cli_main(args)
    finally:
        os.chdir(previous)
    return out.getvalue().rstrip("\n")


def check_example() -> str:
    text = _cli(["check", EXAMPLE], REPO)
    return f"```text\n$ geofence-mujoco check {EXAMPLE}\n{text}\n```"


def run_example() -> str:
    with tempfile.TemporaryDirectory() as tmp:
        text = _cli(["run", str(REPO / EXAMPLE), "--no-video", "--no-progress"], Path(tmp))
    return f"```text\n$ geofence-mujoco run {EXAMPLE} --no-video\n{text}\n```"


def plant() -> str:
    report = json.loads((REPO / "reports" / "plant_identification.json").read_text())
    lines = [
        "| command v [m/s], omega [rad/s] | realised speed | realised turn rate | sideslip [deg] "
        "| slip time [ms] |",
        "| --- | --- | --- | --- | --- |",
    ]
    for c in report["circles"]:
        turn = "-" if c["turn_share"] is None else f"{100 * (c['turn_share'] - 1):+.2f} %"
        slip = "-" if c["slip_time_s"] is None else f"{1000 * c['slip_time_s']:+.2f}"
        lines.append(
            f"| {c['speed_mps']:g}, {c['omega_radps']:g} | {100 * (c['speed_share'] - 1):+.2f} % | {turn} "
            f"| {c['sideslip_deg']:+.3f} | {slip} |"
        )
    step, launch = report["turn_step"], report["launch"]
    lines += [
        "",
        f"Turn-rate step 0 -> 1 rad/s at 0.5 m/s: {step['omega_at_10ms']:.2f} rad/s after 10 ms, "
        f"{step['omega_at_20ms']:.2f} after 20 ms, {step['omega_at_60ms']:.2f} after 60 ms (overshoot, peak "
        f"{step['peak_radps']:.2f}), {step['omega_at_150ms']:.2f} after 150 ms. Launch from rest with "
        f"(0.5 m/s, 0.5 rad/s) commanded: both wheels run at the same speed for the first "
        f"{launch['straight_for_s']:.2f} s (each servo at its torque limit, none left to turn).",
    ]
    return "\n".join(lines)


def diagnosis() -> str:
    report = json.loads((REPO / "reports" / "containment_diagnosis.json").read_text())
    rows = report["rows"]
    kappas = sorted({r["kappa"] for r in rows})
    speeds = sorted({r["speed_mps"] for r in rows})
    header = "| variant | " + " | ".join(f"kappa {k:g}" for k in kappas) + " | breaches |"
    lines = [
        f"Residual orbit error [cm] (max over the last 10 % of a {report['duration_s']:g} s run), worst over "
        f"v in {{{', '.join(f'{s:g}' for s in speeds)}}} m/s; `!` marks a kappa where a run left the fence. "
        f"{report['geometry']}.",
        "",
        header,
        "| --- | " + " | ".join("---" for _ in kappas) + " | --- |",
    ]
    for variant, what in DIAGNOSIS_VARIANTS.items():
        cells = []
        mine = [r for r in rows if r["variant"] == variant]
        if not mine:
            continue
        for k in kappas:
            runs = [r for r in mine if r["kappa"] == k]
            worst = max(r["residual_m"] for r in runs)
            mark = "!" if not all(r["contained"] for r in runs) else ""
            cells.append(f"{100 * worst:.1f}{mark}" if worst < 10 else f">1000{mark}")
        breaches = sum(not r["contained"] for r in mine)
        lines.append(f"| `{variant}`: {what} | " + " | ".join(cells) + f" | {breaches}/{len(mine)} |")
    return "\n".join(lines)


MARGIN = "sweeps/results/margin_evidence/report.json"
MARGIN_PRESETS = {
    "epuck": "sweeps/results/margin_evidence_epuck/report.json",
    "turtlebot3_burger": "sweeps/results/margin_evidence_turtlebot3_burger/report.json",
}
MARGIN_REPORTS = (
    (MARGIN, ["law"], {}, ""),
    (MARGIN, ["law", "controller.kappa"], {}, ""),
    (MARGIN, ["law", "robot.speed"], {}, ""),
    *((path, ["controller.kappa"], {}, f"{name}, ") for name, path in MARGIN_PRESETS.items()),
)
"""The margin evidence's rows (``sweeps/margin_evidence*.yaml``)."""
EDGE = "reports/margin_edge_starts.json"
ACCEPTANCE = "reports/margin_acceptance.json"


def containment() -> str:
    """The first robust layer's evidence (the margin before issue 19)."""
    return _containment_table(CONTAINMENT_REPORTS)


def margin_evidence() -> str:
    """The derived margin's evidence: Khepera robust vs paper, e-puck and Burger robust."""
    return _containment_table(MARGIN_REPORTS)


def _containment_table(reports) -> str:
    lines = [
        "| sweep | row | paper-feasible starts | accepted | run | breaches | worst margin [m] | "
        "residual median / p95 [cm] | median conv. [s] | never conv. |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for path, by, only, prefix in reports:
        file = REPO / path
        if not file.exists():
            continue
        report = json.loads(file.read_text())
        group = next(g for g in report["groups"] if g["by"] == by)
        for row in group["rows"]:
            if any(row["group"].get(k) != v for k, v in only.items()):
                continue
            label = prefix + ", ".join(f"{k.split('.')[-1]} {v}" for k, v in row["group"].items())
            n = row["n_samples"]
            accepted = n - row["n_infeasible"]
            res = row.get("final_orbit_error_median_m"), row.get("final_orbit_error_p95_m")
            residual = "-" if res[0] is None else f"{100 * res[0]:.2f} / {100 * res[1]:.2f}"
            conv = row["convergence_median_s"]
            breaches = row["n_runs"] - row["n_contained"]
            lines.append(
                f"| {report['sweep']} | {label} | {n} "
                f"| {accepted} ({100 * accepted / n:.1f} %) | {row['n_runs']} | {breaches} "
                f"| {row['min_margin_m']:+.4f} | {residual} | {'-' if conv is None else f'{conv:.1f}'} "
                f"| {row['n_never_converged']} |"
            )
    return "\n".join(lines)


def paired() -> str:
    """The paper's law on the starts the first robust layer accepts and on those it refuses."""
    return _paired(MAIN, "containment", ("controller.kappa", "robot.speed", "sensors.position_noise_std"))


def margin_paired() -> str:
    """The same for the derived margin."""
    return _paired(MARGIN, "margin_evidence", ("controller.kappa", "robot.speed"))


def _paired(report: str, sweep: str, keys: tuple[str, ...]) -> str:
    import pyarrow.parquet as pq

    def key(r: dict) -> tuple:
        return (*(r[k] for k in keys), r["sample"])

    rows = pq.read_table(REPO / Path(report).with_name("results.parquet")).to_pylist()
    robust = {key(r): r for r in rows if r["law"] == "robust"}
    counts = {True: [0, 0], False: [0, 0]}
    for r in (r for r in rows if r["law"] == "paper"):
        refused = robust[key(r)]["outcome"] == "infeasible"
        counts[refused][0] += 1
        counts[refused][1] += r["outcome"] == "breach"
    (n_acc, b_acc), (n_ref, b_ref) = counts[False], counts[True]
    return (
        f"On the {n_acc + n_ref} paired starts of `{sweep}`, the paper's law breached "
        f"{b_acc} of the {n_acc} starts the robust layer accepts ({100 * b_acc / n_acc:.1f} %) and "
        f"{b_ref} of the {n_ref} it refuses ({100 * b_ref / n_ref:.1f} %)."
    )


MARGIN_LOCAL = "sweeps/results/margin_evidence_local/report.json"
MARGIN_LOCAL_SETTLED = "sweeps/results/margin_evidence_local_settled/report.json"
TUBE = "reports/local_margin_tube.json"


MARGIN_SETTLED_PRESETS = {
    name: f"sweeps/results/margin_evidence_{name}_settled/report.json" for name in MARGIN_PRESETS
}
ABOVE_ROWS = (
    # (row, results of, rows where)
    ("Khepera IV, global margin", MARGIN, {"law": "robust"}),
    ("Khepera IV, local margin", MARGIN_LOCAL, {}),
    ("Khepera IV, local margin, settled", MARGIN_LOCAL_SETTLED, {}),
    *(
        row
        for name in MARGIN_PRESETS
        for row in (
            (f"{name}, global margin", MARGIN_PRESETS[name], {}),
            (f"{name}, global margin, settled", MARGIN_SETTLED_PRESETS[name], {}),
        )
    ),
)
"""The robust rows of the margin evidence, from an unsettled rest and settled (``physics.settle``)."""


def _above_runs() -> list[tuple[str, str, list[dict]]]:
    """(row, report, the runs that ran) of each row of :data:`ABOVE_ROWS`."""
    import pyarrow.parquet as pq

    out = []
    for label, report, where in ABOVE_ROWS:
        table = pq.read_table(REPO / Path(report).with_name("results.parquet")).to_pylist()
        ran = [
            r
            for r in table
            if r["outcome"] in ("contained", "breach") and all(r[k] == v for k, v in where.items())
        ]
        out.append((label, report, ran))
    return out


def margin_above() -> str:
    """Per robust row of the margin evidence: how many runs took the true |E| above delta_T."""

    rows = []
    for label, report, ran in _above_runs():
        above = [r for r in ran if r["max_E_over_delta_T"] >= 1.0]
        lowest = f"{min(r['E0'] / r['delta_T'] for r in above):.3f}" if above else "-"
        rows.append(
            (
                label,
                str(len(ran)),
                str(sum(r["outcome"] == "breach" for r in ran)),
                f"{len(above)} ({len({r['sample'] for r in above})} starts)",
                f"{max(r['max_E_over_delta_T'] for r in ran):.4f}",
                lowest,
                f"`{Path(report).parent.name}`",
            )
        )
    header = (
        "robust row",
        "runs",
        "breaches",
        "runs above delta_T",
        "largest \\|E\\| / delta_T",
        "smallest \\|E(0)\\| / delta_T of those",
        "sweep",
    )
    return _table(header, rows)


def margin_local() -> str:
    """The global and the local margin side by side on the same starts, with the paper's law."""
    import pyarrow.parquet as pq

    def rows_of(report: str, law: str | None) -> dict:
        table = pq.read_table(REPO / Path(report).with_name("results.parquet")).to_pylist()
        return {
            (r["controller.kappa"], r["robot.speed"], r["sample"]): r
            for r in table
            if law is None or r["law"] == law
        }

    runs = {
        "global margin (default)": rows_of(MARGIN, "robust"),
        "local margin (`local_margin: true`)": rows_of(MARGIN_LOCAL, None),
        "the paper's law as printed": rows_of(MARGIN, "paper"),
    }
    runs[f"local margin, settled starts (`physics.settle: {_settled_sweep_settle():g}`)"] = rows_of(
        MARGIN_LOCAL_SETTLED, None
    )
    keys = set(runs["global margin (default)"])
    if any(set(r) != keys for r in runs.values()):
        raise ValueError("the margin sweeps do not hold the same starts")
    lines = [
        "| margin | paper-feasible starts | accepted | breaches | runs above delta_T "
        "| largest \\|E\\| / delta_T | worst fence margin [m] | residual p95 [cm] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label, table in runs.items():
        ran = [r for r in table.values() if r["outcome"] in ("contained", "breach")]
        above = [r for r in ran if r["max_E_over_delta_T"] >= 1.0]
        residual = sorted(r["final_orbit_error_m"] for r in ran)
        p95 = _p95(residual)
        lines.append(
            f"| {label} | {len(table)} | {len(ran)} ({100 * len(ran) / len(table):.1f} %) "
            f"| {sum(r['outcome'] == 'breach' for r in ran)} | {len(above)} "
            f"({len({r['sample'] for r in above})} starts) | {max(r['max_E_over_delta_T'] for r in ran):.4f} "
            f"| {min(r['min_fence_margin_m'] for r in ran):+.4f} | {100 * p95:.2f} |"
        )
    glob, local, paper = list(runs.values())[:3]
    only = [k for k in keys if glob[k]["outcome"] == "infeasible" and local[k]["outcome"] != "infeasible"]
    neither = [k for k in keys if local[k]["outcome"] == "infeasible"]
    breached = {
        name: sum(paper[k]["outcome"] == "breach" for k in ks)
        for name, ks in (("only", only), ("neither", neither))
    }
    both = [k for k in keys if glob[k]["outcome"] in ("contained", "breach")]
    same = sum(
        all(local[k][c] == glob[k][c] for c in ("outcome", "min_fence_margin_m", "final_orbit_error_m"))
        for k in both
    )
    drift = max(abs(local[k]["max_E_over_delta_T"] - glob[k]["max_E_over_delta_T"]) for k in both)
    tube = json.loads((REPO / TUBE).read_text())
    return (
        "\n".join(lines)
        + f"\n\nThe {len(both)} starts the global margin accepts ran the same in both sweeps (outcome, "
        f"smallest fence margin and residual equal) in {same}; their largest |E| / delta_T differs by at "
        f"most {drift:.1e}, the last bits the run log's derived columns moved by since `margin_evidence` "
        "was run ([the evidence on the batch engine](scale.md#the-evidence-on-the-batch-engine)). "
        f"On the same starts the paper's law breached {breached['only']} of the {len(only)} that "
        f"only the local margin accepts and {breached['neither']} of the {len(neither)} that both margins "
        f"refuse. On the {tube['n_runs']} runs only the local margin accepts "
        f"(`scripts/local_margin_tube.py`, `{TUBE}`; physics, the sweep's noise, from rest), the true "
        "path strayed at most "
        f"{tube['max_deviation_m']:.4f} m from the region's nominal path (tube {tube['tube_m']:g} m) and "
        f"its |rho - 1| stayed within the region's bound in {tube['region_covered']}; the true |E| "
        f"reached e_g in {tube['reached_level']}, at most {tube['band_time_excess_max_s']:.2f} s later than "
        f"the nominal path, and the region's path was at least {tube['region_time_over_true_band_min']:.2f} "
        "times as long as the true band." + _above_sentence(tube)
    )


def _p95(ordered: list[float]) -> float:
    """The 95th percentile of sorted values, as the sweeps' tables take it (no interpolation)."""
    return ordered[min(len(ordered) - 1, int(0.95 * len(ordered)))]


def _above_sentence(tube: dict) -> str:
    """When the local margin's runs above delta_T peaked, and what they do started at speed."""
    if not tube.get("above_delta_T"):
        return ""
    return (
        f" {tube['above_delta_T']} of those runs went above delta_T, all within the first "
        f"{1000 * tube['above_delta_T_latest_peak_s']:.0f} ms; started at speed "
        f"(`physics.start_at_speed: true`) the same runs stay at or below "
        f"{tube['above_delta_T_max_at_speed']:.4f} delta_T."
    )


HEADLINE = (
    # (row, results of, rows where, what the starts are)
    ("Möbius law + robust layer, Khepera IV", MARGIN, {"law": "robust"}, "paper-feasible"),
    (
        "Möbius law + robust layer with the local margin, Khepera IV",
        MARGIN_LOCAL,
        {},
        "paper-feasible",
    ),
    ("the paper's law as printed, same starts", MARGIN, {"law": "paper"}, "paper-feasible"),
    ("Möbius law + robust layer, e-puck", MARGIN_PRESETS["epuck"], {}, "paper-feasible"),
    (
        "Möbius law + robust layer, TurtleBot3 Burger",
        MARGIN_PRESETS["turtlebot3_burger"],
        {},
        "paper-feasible",
    ),
    *(
        (
            f"{label}, 3 geometries",
            f"sweeps/results/compare_cbf_{starts}/report.json",
            {"law": law},
            {"feasible": "paper-feasible"}.get(starts, starts),
        )
        for starts in ("feasible", "uniform")
        for law, label in (
            ("mobius_robust", "Möbius + robust layer"),
            ("mobius_paper", "Möbius, paper's law"),
            ("cbf_robust", "CBF-QP + robust parts"),
            ("cbf_bare", "CBF-QP alone"),
        )
    ),
)
"""The README's headline table: physics backend, 2 mm / 0.5 deg noise, every row from a sweep."""


def headline() -> str:
    """One line per law and robot: starts, accepted, breaches, residual (from the sweeps' rows)."""
    import pyarrow.parquet as pq

    rows = []
    for label, report, where, starts in HEADLINE:
        file = REPO / Path(report).with_name("results.parquet")
        if not file.exists():
            continue
        table = [r for r in pq.read_table(file).to_pylist() if all(r[k] == v for k, v in where.items())]
        ran = [r for r in table if r["outcome"] in ("contained", "breach")]
        residual = sorted(r["final_orbit_error_m"] for r in ran)
        p95 = f"{100 * _p95(residual):.2f}" if residual else "-"
        accepted = len(table) - sum(r["outcome"] == "infeasible" for r in table)
        rows.append(
            (
                label,
                f"{len(table)} {starts}",
                f"{accepted} ({100 * accepted / len(table):.1f} %)",
                str(sum(r["outcome"] == "breach" for r in table)),
                p95,
                f"`{Path(report).parent.name}`",
            )
        )
    header = ("law, robot", "starts", "accepted", "breaches", "residual p95 [cm]", "sweep")
    return _table(header, rows) + _headline_above_note()


def _headline_above_note() -> str:
    """Under the headline: the robust rows whose runs took |E| above delta_T (the margin's own
    claim, not only the fence), from an unsettled rest and settled (:data:`ABOVE_ROWS`)."""

    counts = [
        (label, sum(r["max_E_over_delta_T"] >= 1.0 for r in ran), len(ran)) for label, _, ran in _above_runs()
    ]
    unsettled = [c for c in counts if not c[0].endswith("settled")]
    settled = [c for c in counts if c[0].endswith("settled")]
    above = "; ".join(f"{label} {n} of {m}" for label, n, m in unsettled if n)
    if not above:
        return ""
    return (
        "\n\nNo run of the Möbius robust rows above left the fence, but from an unsettled rest "
        f"some took |E| above delta_T, which the margin claims to prevent: {above}. Settled on their "
        f"contacts first (`physics.settle: {_settled_sweep_settle():g}`), {sum(n for _, n, _ in settled)} of "
        f"{sum(m for _, _, m in settled)} runs did ([the evidence]({EVIDENCE_MARGIN_LINK}))."
    )


EVIDENCE_MARGIN_LINK = "docs/evidence.md#the-sampled-data-margin-the-robust-layer-against-the-papers-law"


def _settled_sweep_settle() -> float:
    """``physics.settle`` of the settled margin sweep, read from its file."""
    import yaml

    spec = yaml.safe_load((REPO / "sweeps" / f"{Path(MARGIN_LOCAL_SETTLED).parent.name}.yaml").read_text())
    return float(spec["set"]["physics.settle"])


CBF_LAWS = (
    ("mobius_robust", "Möbius + robust layer"),
    ("mobius_paper", "Möbius, paper's law"),
    ("cbf_robust", "CBF-QP + robust parts"),
    ("cbf_bare", "CBF-QP alone"),
)
"""The rows of the CBF comparison (``sweeps/compare_cbf_*.yaml`` grid level ``law``)."""


def cbf_comparison() -> str:
    """Per start set, law and geometry: the comparison figures the CBF issue asks for."""
    import numpy as np
    import pyarrow.parquet as pq

    def q(values, share):
        return float(np.quantile(values, share)) if len(values) else float("nan")

    header = (
        "starts", "geometry", "law", "accepted", "breaches", "worst margin [m]", "residual p50 / p95 [cm]",
        "median conv. [s]", "saturated", "mean \\|omega\\| [rad/s]", "worst \\|omega_dot\\| [rad/s^2]",
        "filter active", "conflict steps",
    )  # fmt: skip
    rows = []
    for starts in ("feasible", "uniform"):
        file = REPO / "sweeps" / "results" / f"compare_cbf_{starts}" / "results.parquet"
        if not file.exists():
            continue
        table = pq.read_table(file).to_pylist()
        for geometry in ("experiment", "general", "small_fence", None):
            for law, label in CBF_LAWS:
                sel = [r for r in table if r["law"] == law and geometry in (None, r["geometry"])]
                ran = [r for r in sel if r["outcome"] in ("contained", "breach")]
                if not sel:
                    continue
                residual = [100 * r["final_orbit_error_m"] for r in ran]
                conv = [r["convergence_time_s"] for r in ran if r["convergence_time_s"] is not None]
                cbf = law.startswith("cbf")
                active = [
                    r["cbf_active_fraction"] for r in ran if cbf and r.get("cbf_active_fraction") is not None
                ]
                conflicts = sum(r.get("cbf_conflict_steps") or 0 for r in ran) if cbf else None
                rows.append(
                    (
                        "paper-feasible" if starts == "feasible" else "uniform",
                        geometry or "all three",
                        label,
                        f"{len(ran)} / {len(sel)}",
                        str(sum(r["outcome"] == "breach" for r in ran)),
                        f"{min(r['min_fence_margin_m'] for r in ran):+.4f}" if ran else "-",
                        f"{q(residual, 0.5):.2f} / {q(residual, 0.95):.2f}" if ran else "-",
                        f"{q(conv, 0.5):.1f}" if conv else "-",
                        f"{100 * float(np.mean([r['saturated_fraction'] for r in ran])):.1f} %"
                        if ran
                        else "-",
                        f"{float(np.mean([r['mean_abs_omega_cmd_radps'] for r in ran])):.3f}" if ran else "-",
                        f"{max(r['max_abs_omega_rate_radps2'] for r in ran):.1f}" if ran else "-",
                        f"{100 * float(np.mean(active)):.1f} %" if active else "-",
                        "-" if conflicts is None else str(conflicts),
                    )
                )
    return _table(header, rows)


def cbf_tuning() -> str:
    """The CBF law's tuning sweep, one line per setting (``reports/cbf_tuning.json``)."""
    r = json.loads((REPO / "reports" / "cbf_tuning.json").read_text())
    rows = []
    for setting in r["settings"]:
        runs = setting["runs"]
        ran = [x for x in runs if x["feasible"]]
        chosen = all(setting[k] == v for k, v in r["chosen"].items())
        rows.append(
            (
                f"{setting['barrier_gain_per_s']:g}" + (" (chosen)" if chosen else ""),
                f"{setting['turn_radius_slack']:g} ({setting['turn_radius_m']:.3f} m)",
                f"{sum(x['contained'] for x in ran)} / {len(ran)}",
                f"{100 * sum(x['final_orbit_error_m'] for x in ran) / len(ran):.2f}",
                f"{100 * sum(x['cbf_active_fraction'] for x in ran) / len(ran):.1f} %",
                str(sum(x["cbf_conflict_steps"] for x in ran)),
                f"{min(x['min_fence_margin_m'] for x in ran):+.3f}",
                f"{min(x['cbf_min_h_m2'] for x in ran):.3f}",
            )
        )
    header = (
        "gamma [1/s]", "rho slack (rho)", "inside", "mean residual [cm]", "filter active", "conflict steps",
        "closest to the fence [m]", "min h_c [m^2]",
    )  # fmt: skip
    return f"Rule: {r['rule']}.\n\n" + _table(header, rows)


JUDGED = "reports/maps/khepera_experiment_physics/judged_runs.json"


def map_breach() -> str:
    """The physics map's judged runs rerun with the scalar loop (``scripts/map_judged_runs.py``)."""
    r = json.loads((REPO / JUDGED).read_text())
    lines = [
        f"The scalar loop of `run` on the map's {r['n_judged']} judged runs (`scripts/map_judged_runs.py`, "
        f"`{JUDGED}`): {r['n_breaches']} left the fence."
    ]
    for b in r["breaches"]:
        lines.append(
            f"Start ({b['x_m']:.3f}, {b['y_m']:.3f}) m, heading {b['heading_deg']:g} deg, "
            f"{100 * b['start_fence_margin_m']:.1f} cm inside the fence, |E(0)| = "
            f"{b['E0_over_delta_T']:.3f} delta_T (delta' = {b['delta_robust_over_delta_T']:.3f} delta_T): "
            f"|E| reached {b['max_E_over_delta_T']:.3f} delta_T and the robot left the fence by "
            f"{-1000 * b['min_fence_margin_m']:.1f} mm."
        )
    return "\n\n".join(lines)


JUDGED_SETTLED = "reports/maps/khepera_experiment_physics/judged_runs_settled.json"


def map_breach_settled() -> str:
    """The same judged runs started settled on their contacts (``physics.settle``)."""
    r = json.loads((REPO / JUDGED_SETTLED).read_text())
    base = json.loads((REPO / JUDGED).read_text())
    settle = [o for o in r["overrides"] if o.startswith("physics.settle=")]
    others = [o for o in r["overrides"] if not o.startswith("physics.settle=")]
    same_map = (r["resolution"], r["headings"], others, r["n_judged"]) == (
        base["resolution"],
        base["headings"],
        base["overrides"],
        base["n_judged"],
    )
    if len(settle) != 1 or not same_map:
        raise ValueError(f"{JUDGED_SETTLED} is not the map's judged runs with physics.settle alone changed")

    def at(row: dict, b: dict) -> bool:
        return (
            math.isclose(row["x_m"], b["x_m"])
            and math.isclose(row["y_m"], b["y_m"])
            and math.isclose(row["heading_deg"], b["heading_deg"])
        )

    text = (
        f"The same {r['n_judged']} judged runs with `{settle[0]}` (`{JUDGED_SETTLED}`): {r['n_breaches']} "
        f"left the fence, and the largest |E| / delta_T of any was "
        f"{max(row['max_E_over_delta_T'] for row in r['runs']):.4f}."
    )
    for b in base["breaches"]:
        (row,) = [row for row in r["runs"] if at(row, b)]
        text += (
            f" From the start above, the settled robot's smallest fence margin was "
            f"{row['min_fence_margin_m']:+.4f} m and its largest |E| {row['max_E_over_delta_T']:.4f} delta_T."
        )
    return text


def margin_acceptance() -> str:
    """What each part of the margin costs in acceptance (``scripts/margin_acceptance.py``)."""
    r = json.loads((REPO / ACCEPTANCE).read_text())
    n, a = r["n_starts"], r["accepted"]
    noise = r["margin_over_delta_T"]["noise term alone (no hold term)"][1]
    heading = r["margin_over_delta_T"]["heading-noise part alone"][1]

    def share(name: str) -> str:
        return f"{a[name]} ({100 * a[name] / n:.1f} %)"

    return (
        f"Of the {n} paper-feasible starts of `margin_evidence` (`scripts/margin_acceptance.py`, "
        f"`{ACCEPTANCE}`), the full margin accepts {share('full margin')}, the noise term alone "
        f"{share('noise term alone (no hold term)')}, its heading-noise part alone "
        f"{share('heading-noise part alone')} and the hold term alone "
        f"{share('hold term alone (no noise term)')}. Accepting {100 * r['goal_share']:g} % needs a "
        f"margin of at most {r['largest_margin_over_delta_T_for_goal']:.4f} delta_T; the 3-sigma noise "
        f"term is {noise:.4f} delta_T, its heading-noise part alone {heading:.4f} delta_T."
        + _sublevel_sentence(r, n)
        + _local_sentence(r, n)
    )


def _local_sentence(r: dict, n: int) -> str:
    """The local margin's line of the acceptance block: its shipped allowances and the variants."""
    local = r.get("local_margin")
    if local is None:
        return ""

    def allowance(a: dict) -> str:
        return (
            f"tube {a['tube_m']:g} m, region {a['band_time_factor']:g} x band + {a['band_time_extra_s']:g} s"
        )

    variants = "; ".join(f"{allowance(v)}: {v['accepted']}" for v in local["variants"])
    return (
        f" The local margin behind the global one accepts {local['accepted']} "
        f"({100 * local['accepted'] / n:.1f} %) with its shipped allowances "
        f"({allowance(local['allowance'])}); with other allowances: {variants}."
    )


def _sublevel_sentence(r: dict, n: int) -> str:
    """The sublevel-set margin's line of the acceptance block (absent from older reports)."""
    sub = r.get("sublevel_margin")
    if sub is None:
        return ""
    return (
        f" With the bounds taken over the sublevel set |E| <= e of each start instead of the whole "
        f"barrier region (the best of {sub['levels_scanned']} levels e per start), the margin accepts "
        f"{sub['accepted']} ({100 * sub['accepted'] / n:.1f} %): the room e - Delta(e) was largest at "
        f"e = delta_T for {sub['best_level_is_delta_T']} of the {n} starts, and no level gained more "
        f"than {sub['largest_gain_over_delta_T']:.1e} delta_T over the whole region."
    )


def margin_edge() -> str:
    """Starts at the very edge of the robust window, from rest, settled and at speed, and the
    launch probe (``scripts/margin_edge_starts.py``)."""
    r = json.loads((REPO / EDGE).read_text())
    rest, speed = r["from_rest"], r["at_speed"]
    w = rest["worst"]
    lines = [
        f"From {r['n_runs']} starts {r['edge_deg']:g} deg inside the robust window's ends (physics, "
        f"{r['duration_s']:g} s; `scripts/margin_edge_starts.py`, `{EDGE}`):\n",
        f"* **from rest** (as `run` starts): the true |E| went above delta_T in "
        f"{rest['n_above_delta_T']} and left the fence in {rest['n_breaches']}; the largest |E| / "
        f"delta_T was {rest['max_E_over_delta_T']:.4f} (at v = {w['speed_mps']:g} m/s; that run's "
        f"smallest fence margin was {w['min_fence_margin_m']:+.3f} m);",
    ]
    if "settled" in r:
        settled = r["settled"]
        lines.append(
            f"* **settled** (the same starts from rest after `physics.settle` on the contacts): above "
            f"delta_T in {settled['n_above_delta_T']}, left the fence in {settled['n_breaches']}, "
            f"largest |E| / delta_T {settled['max_E_over_delta_T']:.4f};"
        )
    lines.append(
        f"* **at speed** (the same starts with `physics.start_at_speed: true`, no launch): above "
        f"delta_T in {speed['n_above_delta_T']}, left the fence in {speed['n_breaches']}, largest "
        f"|E| / delta_T {speed['max_E_over_delta_T']:.4f}.\n"
    )
    for settle in sorted({p.get("settle_s", 0.0) for p in r["launch_probe"]}):
        probe = [p for p in r["launch_probe"] if p.get("settle_s", 0.0) == settle]
        turning = [p for p in probe if p["curvature_per_m"] > 0]
        straight = [p for p in probe if p["curvature_per_m"] == 0]
        lags: dict[float, list[float]] = {}
        leads: dict[float, list[float]] = {}
        for p in turning:
            lags.setdefault(p["curvature_per_m"], []).append(p["max_heading_deficit_rad"])
            leads.setdefault(p["curvature_per_m"], []).append(p.get("max_heading_lead_rad", 0.0))
        by_curvature = ", ".join(
            f"{c:g} 1/m: lag {max(lags[c]):.3f}, lead {max(leads[c]):.3f} rad" for c in sorted(lags)
        )
        start = "from an unsettled rest" if settle == 0.0 else f"settled for {settle:g} s"
        if lines[-1].startswith("The open-loop"):
            lines.append("")
        lines.append(
            f"The open-loop launch probe, {start}: launched along the speed ramp "
            f"({turning[0]['ramp_accel_mps2']:.2f} m/s^2) at constant curvature, the body's largest lag "
            f"behind the integral of the commanded turn rate and its largest lead ahead of it were, by "
            f"curvature and over both speeds, {by_curvature} (a straight "
            f"launch: {max(abs(p['max_heading_deficit_rad']) for p in straight):.1e} rad; over "
            f"{turning[0]['duration_s']:g} s)."
        )
    return "\n".join(lines)


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(cell.replace("|", "\\|") for cell in row) + " |" for row in rows]
    return "\n".join(lines)


DEFAULTS_BY_LOADER = {"name": "the file name"}
"""Keys the scenario loader fills in when a file leaves them out (``config.loading``)."""


def _default(f: dataclasses.Field) -> str:
    if f.name in DEFAULTS_BY_LOADER:
        return DEFAULTS_BY_LOADER[f.name]
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        return "(section)"
    else:
        return "required"
    if value is None:
        return "preset"
    if isinstance(value, str):
        return f"`{value}`" if value else '`""`'
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    return f"`{value:g}`"


def yaml_reference() -> str:
    from geofence_mujoco.config.fields import Section
    from geofence_mujoco.config.schema import Scenario

    rows: list[tuple[str, ...]] = []

    def walk(cls: type, prefix: str) -> None:
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            kind = hints[f.name]
            key = f"{prefix}{f.name}"
            if isinstance(kind, type) and issubclass(kind, Section):
                rows.append((f"**`{key}`**", "", "", f.metadata["doc"]))
                walk(kind, key + ".")
            else:
                rows.append((f"`{key}`", _default(f), f.metadata["allowed"], f.metadata["doc"]))

    walk(Scenario, "")
    return _table(("key", "default", "allowed", "what"), rows)


def summary_keys() -> str:
    from geofence_mujoco.runs.results import RunSummary

    return _table(("key", "what"), [(f"`{k}`", doc) for k, doc in RunSummary.key_docs()])


def check_keys() -> str:
    from geofence_mujoco.runs.results import CheckResult

    return _table(("key", "what"), [(f"`{k}`", doc) for k, doc in CheckResult.key_docs()])


def log_columns() -> str:
    from geofence_mujoco.runs.runlog import COLUMN_DOCS, CSV_COLUMNS

    return _table(("column", "what"), [(f"`{c}`", COLUMN_DOCS[c]) for c in CSV_COLUMNS])


def equations() -> str:
    from geofence_mujoco.core.paper import PAPER_LABELS

    return _table(
        ("label (cited as)", "printed", "what"),
        [(f"`{label}`", printed, what) for label, (printed, what) in PAPER_LABELS.items()],
    )


def presets() -> str:
    from geofence_mujoco.robots.presets import PRESETS

    measured = json.loads((REPO / "reports" / "plant_identification.json").read_text()).get("presets", {})
    rows = []
    for name, d in PRESETS.items():
        circles = measured.get(name, {}).get("circles", [])
        speed = [100 * (c["speed_share"] - 1) for c in circles]
        turn = [100 * (c["turn_share"] - 1) for c in circles if c["turn_share"] is not None]
        accel = measured.get(name, {}).get("acceleration", {}).get("accel_mps2")
        rows.append((
            f"`{name}`", f"{d.wheel_radius_m:g}", f"{d.wheel_separation_m:g}",
            f"{d.body_radius_m:g}, {d.body_height_m:g}", f"{d.mass_kg:g}", f"{d.wheel_speed_limit_mps:g}",
            _span(speed), _span(turn), "-" if accel is None else f"{accel:.2f}",
        ))  # fmt: skip
    return _table(
        ("preset", "wheel radius [m]", "separation [m]", "body radius, height [m]", "mass [kg]",
         "wheel limit [m/s]", "speed error", "turn-rate error", "acceleration [m/s^2]"),
        rows,
    )  # fmt: skip


def _span(values: list[float]) -> str:
    if not values:
        return "-"
    lo, hi = min(values), max(values)
    return f"{lo:+.2f} %" if abs(hi - lo) < 0.005 else f"{lo:+.2f} to {hi:+.2f} %"


def lean_step() -> str:
    r = json.loads((REPO / "benchmarks" / "results" / "lean_step.json").read_text())
    rate, geoms = r["steps_per_s"], r["ngeom"]
    rows = [
        (f"robot only, `models/{r['preset']}/scene.xml`", str(geoms["scene"]), f"{rate['scene']:,}", "1.000"),
        ("arena (rings drawn at render time)", str(geoms["arena"]), f"{rate['arena']:,}",
         f"{r['arena_over_scene']:.3f}"),
        ("arena with the rings as model geoms (before)", str(geoms["arena_with_ring_geoms"]),
         f"{rate['arena_with_ring_geoms']:,}", f"{r['ring_geoms_over_scene']:.3f}"),
    ]  # fmt: skip
    table = _table((f"model ({r['scenario']})", "geoms", "bare mj_step [steps/s]", "vs robot only"), rows)
    return table + (
        f"\n\n`{r['command'].strip()}` ({r['machine']}, MuJoCo {r['mujoco']}; best of {r['repeats']} x "
        f"{r['steps']} steps, CPU time): target >= {r['target_ratio']:g} x, "
        f"{'met' if r['meets_target'] else 'NOT met'}."
    )


def _example(path: str) -> str:
    """The example file and what it prints, run now from the repository root."""
    code = (REPO / path).read_text(encoding="utf-8").rstrip("\n")
    out = io.StringIO()
    previous = Path.cwd()
    os.chdir(REPO)
    try:
        with contextlib.redirect_stdout(out):
            runpy.run_path(str(REPO / path), run_name="__main__")
    finally:
        os.chdir(previous)
    return f"```python\n{code}\n```\n\nprints\n\n```text\n{out.getvalue().rstrip()}\n```"


def api_example() -> str:
    return _example(API_EXAMPLE)


def gym_example() -> str:
    return _example("examples/gym_shield.py")


def shield_evidence() -> str:
    module = runpy.run_path(str(REPO / "scripts" / "shield_evidence.py"), run_name="readme")
    report = json.loads((REPO / "reports" / "shield_evidence.json").read_text())
    return module["table"](report) + (
        f"\n\n{report['backend']} backend, `{report['scenario']}`, {report['duration_s']:g} s episodes; "
        f"one process took {report['wall_s']:.0f} s for all of them."
    )


MAPS = {
    "paper_example1": "Example 1, the paper's law on the ideal unicycle",
    "khepera_experiment": "the Khepera experiment's kinematic twin, robust layer on",
    "khepera_experiment_physics": "the Khepera experiment on the MuJoCo robot, robust layer on",
    "khepera_experiment_physics_40": "the same at the size of issue 20's 20-minute target (30 s runs)",
    "khepera_experiment_physics_40_mujoco41": "the `_40` map again with MuJoCo 4.1.0 (a side measurement)",
}


MAP_PAIR = ("khepera_experiment_physics_40", "khepera_experiment_physics_40_mujoco41")
"""The same map made with the lock's MuJoCo and with 4.1.0."""


def map_versions() -> str:
    """Whether the map made with MuJoCo 4.1.0 equals the lock's, array by array."""
    import numpy as np

    a, b = (np.load(REPO / "reports" / "maps" / name / "map.npz") for name in MAP_PAIR)
    same = [k for k in a.files if np.array_equal(a[k], b[k], equal_nan=True)]
    differ = [k for k in a.files if k not in same]
    va, vb = (json.loads((REPO / "reports" / "maps" / n / "map.json").read_text()) for n in MAP_PAIR)
    made = [
        f"MuJoCo {v['versions']['mujoco']}" if "versions" in v else "versions not recorded" for v in (va, vb)
    ]
    tail = (
        f"; these differ: {', '.join(differ)}."
        if differ
        else (" (every start's contained share and median convergence time among them).")
    )
    times = "; ".join(
        f"`{name}` took {v['wall_time_s']:.0f} s ({v['wall_time_s'] / 60:.1f} min, "
        f"{'under' if v['wall_time_s'] < MAP_TARGET_S else 'over'} issue 20's {MAP_TARGET_S / 60:g} minutes)"
        for name, v in zip(MAP_PAIR, (va, vb), strict=True)
    )
    return (
        f"`{MAP_PAIR[1]}` ({made[1]}) against `{MAP_PAIR[0]}` ({made[0]}): "
        f"{len(same)} of {len(a.files)} arrays of `map.npz` are equal{tail} {times}."
    )


MAP_TARGET_S = 20 * 60
"""Issue 20's wall-time target for the 40 x 40 x 8 physics map on 2 cores [s]."""


BATCH_RERUN = "reports/batch_rerun_margin_evidence.json"
"""``scripts/batch_rerun.py``: the margin evidence rerun on the batch engine."""
CONTAINMENT_LOCAL_S = 22 * 60
"""Issue 20's wall time of the containment evidence (6,000 planned physics runs of 60 s) with
the local executor on 2 workers, as the issue quotes it [s]."""


def batch_rerun() -> str:
    """The evidence sweep rerun on the batch engine against its committed local rows."""
    r = json.loads((REPO / BATCH_RERUN).read_text())
    n, seconds = r["runs_executed"], r["wall_time_s"]
    main = json.loads((REPO / MAIN).read_text())
    local_runs = sum(k for outcome, k in main["outcomes"].items() if outcome != "infeasible")
    local = r.get("local")
    timing = (
        f"`{r['command']}` ({r['machine']}, MuJoCo {r['versions']['mujoco']}; `scripts/batch_rerun.py`, "
        f"`{BATCH_RERUN}`): {n:,} of {r['runs_planned']:,} planned runs of {r['duration_s']:g} s in "
        f"{seconds:.0f} s, {seconds / n:.2f} s per run."
    )
    if local is not None:
        timing += (
            f" In the same invocation `{local['command']}` took {local['wall_time_s']:.0f} s, "
            f"{local['wall_time_s'] / n:.2f} s per run: the batch engine ran the sweep "
            f"{local['wall_time_s'] / seconds:.2f} times as fast."
        )
    timing += (
        f" (Issue 20's 22 minutes were the containment evidence, `{MAIN}`'s {local_runs:,} executed runs, "
        f"{CONTAINMENT_LOCAL_S / local_runs:.2f} s per run, timed on another machine with MuJoCo 4.1.0: "
        "not comparable with the times here.)"
    )
    lines = [
        timing,
        "",
        "Both reruns against the committed rows, over the runs both executed (breaches: committed / rerun):",
        "",
        "| law, executor | planned | same feasibility | run in both | same outcome | breaches | largest "
        r"difference: fence margin [m], max \|E\| / delta_T, residual [m] |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for law, row in r["rows"].items():
        lines.append(_rerun_row(f"{law}, batch", row))
    if local is not None:
        for law, row in local["rows"].items():
            lines.append(_rerun_row(f"{law}, local", row))
    return "\n".join(lines)


def _rerun_row(label: str, row: dict) -> str:
    """One law of one rerun against the committed rows."""
    d = row["largest_difference"]
    return (
        f"| {label} | {row['planned']:,} | {row['same_feasibility']:,} | {row['run_in_both']:,} | "
        f"{row['same_outcome']:,} | {row['breaches_committed']} / {row['breaches_batch']} | "
        f"{d['min_fence_margin_m']:.1e}, {d['max_E_over_delta_T']:.1e}, {d['final_orbit_error_m']:.1e} |"
    )


def maps() -> str:
    rows = []
    for name, what in MAPS.items():
        m = json.loads((REPO / "reports" / "maps" / name / "map.json").read_text())
        rows.append((
            f"[`{name}`](reports/maps/{name}/map.png)", what, f"{m['resolution']} x {m['resolution']}",
            f"{m['starts']:,} x {m['headings']} x {len(m['seeds'])} = {m['runs']:,}",
            f"{100 * m['contained_share_overall']:.2f} %", f"{m['runs_rounding_sensitive']:,}",
            f"{m['wall_time_s']:.0f} s",
        ))  # fmt: skip
    return _table(
        ("map", "what", "grid", "starts x headings x seeds = runs", "contained", "rounding-sensitive runs",
         "wall time"),
        rows,
    )  # fmt: skip


def benchmarks() -> str:
    def load(path: str) -> dict:
        return json.loads((REPO / path).read_text())

    phys, sweep = load("benchmarks/results/physics.json"), load("reports/bench_sweep.json")
    batch, env = load("reports/bench_batch.json"), load("reports/shield_env_benchmark.json")
    lean = load("benchmarks/results/lean_step.json")
    rows = [
        ("`bench_physics.py`: a 60 s `khepera_noisy` run (plant build, controller, noise, logging, summary, "
         "log.csv) / bare `mj_step` loop, same model and time",
         f"{phys['full_over_bare']:.2f} ({phys['full_s']:.3f} s / {phys['bare_s']:.3f} s)",
         f"<= {phys['target']:g}"),
        ("`bench_lean_step.py`: arena / robot-only scene, bare `mj_step` rate",
         f"{lean['arena_over_scene']:.3f}", f">= {lean['target_ratio']:g}"),
        (f"`bench_sweep.py`: physics sweep run (1 worker) / bare `mj_step` of the same run, "
         f"{sweep['runs_executed']} runs of {sweep['duration_s']:g} s",
         f"{sweep['sweep_over_bare']:.2f} ({sweep['sweep_1_worker_s_per_run']:.3f} s / "
         f"{sweep['bare_mj_step_s_per_run']:.3f} s); `run_scenario` alone {sweep['alone_over_bare']:.2f}",
         "<= 1.2"),
        (f"`bench_batch.py`: local / batch executor per run, `{batch['sweep']}` "
         f"{' '.join(batch['overrides'])} ({batch['runs_executed']:,} runs)",
         f"{batch['ratio']:.0f}x ({1000 * batch['local_s_per_run']:.1f} ms / "
         f"{1000 * batch['batch_s_per_run']:.2f} ms)",
         f">= {batch['ratio_target']:g}x"),
        ("`bench_env.py`: `env.step` / the plant's bare control period",
         f"{env['ratio']:.2f} ({env['env_step_us_per_step']:.1f} us / {env['bare_us_per_step']:.1f} us); "
         f"with the shield {env['shielded_ratio']:.2f}", f"<= {env['target_ratio']:g}"),
    ]  # fmt: skip
    for name in BATCH_PHYSICS_RESULTS:
        if (REPO / name).exists():
            rows += _batch_physics_rows(load(name), name)
    for name in VECTOR_ENV_RESULTS:
        if (REPO / name).exists():
            rows.append(_vector_env_row(load(name), name))
    video = REPO / "benchmarks" / "results" / "video.json"
    if video.exists():
        v = load("benchmarks/results/video.json")
        rows.insert(1, (
            f"`bench_video.py`: {v['size']} render of `{v['scenario']}` ({v['frames']} frames) / bare "
            "`update_scene` + `render` + the same encoder loop",
            f"1 worker {v['single_over_bare']:.2f}, "
            f"{v['default_workers']} workers {v['parallel_over_bare']:.2f}",
            f"<= {v['target_single']:g}; <= {v['target_parallel']:g}",
        ))  # fmt: skip
    return _table(("benchmark", "measured (one run, ratio of times)", "target"), rows)


BATCH_PHYSICS_RESULTS = (
    "benchmarks/results/batch_physics.json",
    "benchmarks/results/batch_physics_mujoco41.json",
)
"""``bench_batch_physics.py`` results: the lock's MuJoCo, and the side measurement with 4.1.0."""
VECTOR_ENV_RESULTS = (
    "benchmarks/results/vector_env.json",
    "benchmarks/results/vector_env_64.json",
    "benchmarks/results/vector_env_mujoco41.json",
)
"""``bench_vector_env.py`` results, as above (``_64``: ``--envs 64 --steps 200``)."""


def _batch_physics_rows(b: dict, name: str) -> list[tuple[str, str, str]]:
    """The batched physics engine's overhead and throughput rows of one benchmark result."""
    what = (
        f"{b['runs_executed']} runs of {b['control_steps_per_run']} control steps, MuJoCo "
        f"{b['versions']['mujoco']} (`{name}`)"
    )
    w = b["workers"]
    return [
        (f"`bench_batch_physics.py`: batch executor (1 worker, every CPU) / bare `mujoco.batch` stepping "
         f"on as many threads, {what}",
         f"{b['overhead_ratio']:.3f} ({1000 * b['batch_1worker_s_per_run']:.1f} ms / "
         f"{1000 * b['bare_batch_s_per_run']:.1f} ms)", f"<= {b['overhead_target']:g}"),
        (f"`bench_batch_physics.py`: local executor ({w} workers) / batch executor, {what}",
         f"{b['throughput_ratio']:.3f} (1 worker on every CPU {b['throughput_in_process']:.3f}, {w} workers "
         f"{b['throughput_pool']:.2f}); ceiling {b['throughput_ceiling']:.2f}",
         f">= {b['throughput_target']:g}"),
    ]  # fmt: skip


def _vector_env_row(v: dict, name: str) -> tuple[str, str, str]:
    """The vector environment's per-environment step against one ``env.step``."""
    return (
        f"`bench_vector_env.py`: vector env step per env / one `env.step`, {v['envs']} envs, MuJoCo "
        f"{v['versions']['mujoco']} (`{name}`)",
        f"1 thread {v['ratio_1_thread']:.3f}, all CPUs {v['ratio_all_cpus']:.3f} (single "
        f"{v['single_step_us']:.0f} us); bare batch on 1 thread {v['ratio_floor_1_thread']:.3f}",
        f"<= {v['target_ratio']:g}",
    )  # fmt: skip


def scenario_example() -> str:
    return f"```yaml\n# {EXAMPLE}\n{(REPO / EXAMPLE).read_text(encoding='utf-8').rstrip()}\n```"


def scenarios() -> str:
    from geofence_mujoco.config.loading import load_scenario

    rows = []
    for path in sorted((REPO / "scenarios").glob("*.yaml")):
        s = load_scenario(path)
        comment = []
        for line in path.read_text(encoding="utf-8").splitlines():
            if not line.startswith("#"):
                break
            comment.append(line.lstrip("# ").strip())
        what = " ".join(comment).split(". ")[0].rstrip(".")
        robust = "on" if s.controller.robust.enabled and s.controller.law == "mobius" else "off"
        rows.append((f"`{path.name}`", s.backend, s.robot.preset, s.controller.law, robust,
                     s.video.layout, what))  # fmt: skip
    return _table(("file", "backend", "preset", "law", "robust layer", "video layout", "what it shows"), rows)


def baseline() -> str:
    import geofence_mujoco as gm

    path = REPO / "scenarios" / "compare_baseline.yaml"
    mobius = gm.run(gm.load_scenario(path)).summary
    plain = gm.run(gm.load_scenario(path, ["controller.law=baseline"])).summary

    def verdict(s: gm.RunSummary) -> str:
        return f"{100 * s.min_fence_margin_m:+.1f} cm ({'inside' if s.contained else 'it leaves the fence'})"

    return (
        f"In `scenarios/compare_baseline.yaml` (physics) the baseline's smallest fence margin is "
        f"{verdict(plain)}, the Möbius law's {verdict(mobius)}."
    )


SHOWCASE = {
    "khepera_experiment.mp4": "the paper's experiment",
    "khepera_saturation_stress.mp4": "wheels at their limit (SAT) most of the run",
    "khepera_general_cw.mp4": "general position, clockwise, alpha_l, picture-in-picture",
    "compare_baseline.mp4": "Möbius (left) stays inside, the baseline (right) crosses the fence",
}
"""The showcase videos in ``videos/`` and what each shows."""


def videos() -> str:
    import av

    rows = []
    for name, what in SHOWCASE.items():
        path = REPO / "videos" / name
        with av.open(str(path)) as container:
            seconds = float(container.duration or 0) / 1e6
        rows.append(
            (f"[`{name}`](videos/{name})", f"{path.stat().st_size / 1e6:.1f} MB", f"{seconds:.0f} s", what)
        )
    return _table(("video", "size", "length", "what"), rows)


def exit_codes() -> str:
    from geofence_mujoco.errors import EXIT_CODES

    return _table(("code", "meaning"), [(f"`{code}`", text) for code, text in EXIT_CODES.items()])


REPORTS = (
    "benchmarks/results/physics.json",
    "benchmarks/results/lean_step.json",
    "benchmarks/results/video.json",
    "reports/bench_sweep.json",
    "reports/bench_batch.json",
    "reports/shield_env_benchmark.json",
    *BATCH_PHYSICS_RESULTS,
    *VECTOR_ENV_RESULTS,
    "reports/shield_evidence.json",
    "reports/plant_identification.json",
    "reports/containment_diagnosis.json",
    "reports/maps/paper_example1/map.json",
    "reports/maps/khepera_experiment/map.json",
    "reports/maps/khepera_experiment_physics/map.json",
    "reports/maps/khepera_experiment_physics_40/map.json",
    "reports/maps/khepera_experiment_physics_40_mujoco41/map.json",
    JUDGED,
    JUDGED_SETTLED,
    MAIN,
    LONG,
    ROBUST,
    MARGIN,
    *MARGIN_PRESETS.values(),
    MARGIN_LOCAL,
    MARGIN_LOCAL_SETTLED,
    *MARGIN_SETTLED_PRESETS.values(),
    EDGE,
    ACCEPTANCE,
    TUBE,
    BATCH_RERUN,
    "reports/cbf_tuning.json",
    "sweeps/results/compare_cbf_feasible/report.json",
    "sweeps/results/compare_cbf_uniform/report.json",
)
"""The committed reports whose numbers the README quotes."""


def provenance() -> str:
    from geofence_mujoco.provenance import describe, versions

    rows = [("the run-now blocks (`check`, `run`, API and Gymnasium examples)", describe(versions()))]
    for path in REPORTS:
        report = json.loads((REPO / path).read_text())
        if "versions" in report:
            made = describe(report["versions"])
        elif "mujoco" in report:
            made = f"mujoco {report['mujoco']} (other versions not recorded)"
        else:
            made = "not recorded (written before its tool recorded versions)"
        rows.append((f"`{path}`", made))
    return _table(("numbers", "made with"), rows)


def _flags(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    takes = action.nargs != 0
    metavar = action.metavar or action.dest.upper()
    return ", ".join(f"`{o} {metavar}`" if takes else f"`{o}`" for o in action.option_strings)


def _help(action: argparse.Action) -> str:
    text = " ".join((action.help or "").split())
    if action.choices and not isinstance(action, argparse._SubParsersAction):
        text += " (one of " + ", ".join(f"`{c}`" for c in action.choices) + ")"
    return text.replace("%%", "%").replace("<", "&lt;").replace(">", "&gt;")


def cli_reference() -> str:
    """Every command of ``geofence-mujoco`` with its description and every flag with its help text."""
    from geofence_mujoco.cli.app import parser

    top = parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    summary = {a.dest: a.help for a in sub._choices_actions}
    out = [
        _table(("command", "what it does"), [(f"[`{n}`](#{n})", summary[n]) for n in sub.choices]),
        "",
        "`geofence-mujoco --version` prints the version; `geofence-mujoco --help` lists the commands; "
        "`python -m geofence_mujoco` is the same program.",
    ]
    for name, command in sub.choices.items():
        usage = " ".join(command.format_usage().split())
        usage = usage.removeprefix("usage: ")
        rows = [(_flags(a), _help(a)) for a in command._actions if not isinstance(a, argparse._HelpAction)]
        out += ["", f"### `{name}`", "", _help(argparse.Action([], "", help=command.description)), ""]
        if command.epilog:
            out += [_help(argparse.Action([], "", help=command.epilog)), ""]
        out += ["```text", usage, "```", "", _table(("argument", "what"), rows)]
    return "\n".join(out)


def timings() -> str:
    """The times the committed benchmarks and reports measured, each with the machine it ran on."""

    def load(path: str) -> dict:
        return json.loads((REPO / path).read_text())

    phys, video, sweep = load("benchmarks/results/physics.json"), load("benchmarks/results/video.json"), \
        load("reports/bench_sweep.json")  # fmt: skip
    shield = load("reports/shield_evidence.json")
    rows = [
        (f"a {phys['duration_s']:g} s `{phys['scenario']}` run on the physics backend, no video",
         f"{phys['full_s']:.2f} s", phys["machine"], "`benchmarks/results/physics.json`"),
        (f"video of `{video['scenario']}`: {video['frames']} frames, {video['size']}, rendered + encoded",
         f"{video['workers_default_s']:.1f} s with {video['default_workers']} workers, "
         f"{video['workers_1_s']:.1f} s with 1", f"{video['cores']} cores",
         "`benchmarks/results/video.json`"),
        (f"one {sweep['duration_s']:g} s physics run inside a sweep",
         f"{sweep['sweep_1_worker_s_per_run']:.2f} s (1 worker), {sweep['sweep_2_workers_s_per_run']:.2f} s "
         "per run with 2 workers", sweep["machine"], "`reports/bench_sweep.json`"),
    ]  # fmt: skip
    for name in MAPS:
        m = load(f"reports/maps/{name}/map.json")
        rows.append((
            f"`map` of `{name}`: {m['runs']:,} {m.get('backend', 'kinematic')} runs of {m['duration_s']:g} s",
            f"{m['wall_time_s']:.0f} s ({m['per_run_ms']:.2f} ms per run)", m.get("machine", "not recorded"),
            f"`reports/maps/{name}/map.json`",
        ))  # fmt: skip
    rows.append((
        f"the shield evidence: every policy's {shield['duration_s']:g} s `{shield['scenario']}` episodes",
        f"{shield['wall_s']:.0f} s in one process", "not recorded", "`reports/shield_evidence.json`",
    ))  # fmt: skip
    return _table(("what", "took", "machine", "measured in"), rows)


BLOCKS = {
    "provenance": provenance,
    "check-example": check_example,
    "run-example": run_example,
    "plant": plant,
    "diagnosis": diagnosis,
    "containment": containment,
    "paired": paired,
    "margin-evidence": margin_evidence,
    "margin-paired": margin_paired,
    "margin-edge": margin_edge,
    "margin-acceptance": margin_acceptance,
    "margin-local": margin_local,
    "margin-above": margin_above,
    "map-breach-settled": map_breach_settled,
    "map-versions": map_versions,
    "batch-rerun": batch_rerun,
    "headline": headline,
    "map-breach": map_breach,
    "cbf-comparison": cbf_comparison,
    "cbf-tuning": cbf_tuning,
    "yaml-reference": yaml_reference,
    "summary-keys": summary_keys,
    "check-keys": check_keys,
    "log-columns": log_columns,
    "equations": equations,
    "presets": presets,
    "lean-step": lean_step,
    "api-example": api_example,
    "scenario-example": scenario_example,
    "scenarios": scenarios,
    "baseline": baseline,
    "exit-codes": exit_codes,
    "videos": videos,
    "gym-example": gym_example,
    "shield-evidence": shield_evidence,
    "maps": maps,
    "benchmarks": benchmarks,
    "cli-reference": cli_reference,
    "timings": timings,
}
"""Every block by name, with the function that makes its body."""

README_BLOCKS = ("api-example", "gym-example", "headline", "provenance")
"""The blocks README.md must hold (the documentation pages may hold any of :data:`BLOCKS`)."""

MARKER = re.compile(r"<!-- begin:(?P<name>[a-z0-9-]+) -->")


@functools.cache
def _body(name: str) -> str | None:
    """The block's body, made once per invocation; None when a file it reads is missing."""
    try:
        return BLOCKS[name]()
    except FileNotFoundError as err:
        print(f"block {name}: {err.filename} is missing; left as it was", file=sys.stderr)
        return None


def render(text: str, path: Path = README) -> str:
    """``text`` (the content of ``path``) with every generated block made anew.

    README.md must hold every block of :data:`README_BLOCKS`; any other file, the blocks it names.
    """
    label = path.relative_to(REPO) if path.is_relative_to(REPO) else path
    names = README_BLOCKS if path == README else tuple(dict.fromkeys(MARKER.findall(text)))
    for name in names:
        if name not in BLOCKS:
            raise SystemExit(f"{label} has a block {name!r}, which is not one of readme_blocks.BLOCKS")
        pattern = re.compile(rf"(<!-- begin:{name} -->\n)(?:.*?\n)?(<!-- end:{name} -->)", re.S)
        if not pattern.search(text):
            raise SystemExit(f"{label} has no block {name!r}")
        body = _body(name)
        if body is None:
            continue
        text = pattern.sub(lambda m, body=body: m.group(1) + body + "\n" + m.group(2), text)
    return text


def files() -> list[Path]:
    """README.md and every documentation page, the files whose blocks are generated."""
    return [README, *sorted(DOCS.rglob("*.md"))] if DOCS.is_dir() else [README]


NUMBER = re.compile(r"[-+]?\d[\d,]*(?:\.\d+)?(?:e[-+]?\d+)?")


def blocks(text: str) -> dict[str, str]:
    """The body of every generated block of ``text``, by name."""
    found = re.finditer(r"<!-- begin:(?P<name>[a-z-]+) -->\n(?P<body>.*?)<!-- end:(?P=name) -->", text, re.S)
    return {m["name"]: m["body"] for m in found}


def drift(old: str, new: str) -> list[str]:
    """One line per number that moved between two renderings of the README, with its size.

    Blocks whose words changed too, and the versions block, are shown as a line diff instead.
    """
    lines = []
    before, after = blocks(old), blocks(new)
    for name, body in before.items():
        if after.get(name, body) == body:
            continue
        words_old, words_new = NUMBER.split(body), NUMBER.split(after[name])
        if words_old != words_new or name == "provenance":
            diff = difflib.unified_diff(body.splitlines(), after[name].splitlines(), lineterm="", n=0)
            lines += [f"{name}: {d}" for d in diff if d[:1] in "+-" and d[:3] not in ("+++", "---")]
            continue
        for a, b in zip(NUMBER.findall(body), NUMBER.findall(after[name]), strict=True):
            if a != b:
                x, y = float(a.replace(",", "")), float(b.replace(",", ""))
                rel = f" ({100 * (y - x) / abs(x):+.2g} %)" if x else ""
                lines.append(f"{name}: {a} -> {b}, change {y - x:+.6g}{rel}")
    return lines


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    stale, moved = [], []
    for path in files():
        old = path.read_text(encoding="utf-8")
        new = render(old, path)
        if new == old:
            continue
        stale.append(path)
        if "--diff" in argv:
            label = "" if path == README else f"{path.relative_to(REPO)}: "
            moved += [label + line for line in drift(old, new)]
        elif "--check" not in argv:
            path.write_text(new, encoding="utf-8")
    if "--diff" in argv:
        print("\n".join(moved) if moved else "README.md: no generated number moved")
        return 1 if moved else 0
    if "--check" in argv and stale:
        for path in stale:
            print(f"{path.relative_to(REPO)} is stale: run python scripts/readme_blocks.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
