"""What share of the evidence's paper-feasible starts each part of the margin costs.

The robust layer accepts a start when |E(0)| < delta' = delta_T - (hold + noise + latency).
This script replans ``sweeps/margin_evidence.yaml`` (the same seed, so the same paired starts
as ``sweeps/results/margin_evidence``), takes its robust runs (every paper-feasible start,
accepted or refused), and counts the starts each margin would accept, with each run's own
scenario and margin terms:

* the full margin (what the sweep accepted; checked against its results);
* the noise term alone (no hold term);
* the heading-noise part alone: the 3-sigma allowance for the heading noise by itself,
  |sigma| s_theta, which no evaluation of the bounds changes. A local (reachable-set)
  evaluation acts on the hold term's rate bounds and on the Lipschitz bound of the position
  noise, so this is the most any local margin could accept;
* the hold term alone;
* none.

It then tries the simplest local margin: the bounds taken over the sublevel set |E| <= e
that the start lies in, not over the whole barrier region |E| <= delta_T
(``assembly.region_margin``). A start is accepted there if some level e in (|E(0)|, delta_T]
leaves it room, |E(0)| < e - Delta(e). The script scans :data:`SUBLEVELS` levels per start
and reports how many starts that accepts and at which level each start's room is largest.

Then the local margin (``controller.robust.local_margin``, ``loop.local_margin``): the bounds
over the positions of each start's nominal path, for the starts the global margin refuses. It
counts what it accepts with its shipped allowances and with each of :data:`ALLOWANCES`, to show
how much the measured allowances (the tube, the band-time extension) decide.

It also finds the largest margin, as a share of delta_T, that would still accept the issue's
goal share of the starts:

    python scripts/margin_acceptance.py reports/margin_acceptance.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from geofence_mujoco.loop.assembly import (
    make_law,
    region_margin,
    robust_setup,
    start_local_margin,
    start_pose,
)
from geofence_mujoco.loop.local_margin import DEFAULT_ALLOWANCE, Allowance
from geofence_mujoco.provenance import versions
from geofence_mujoco.sweep.plan import plan_sweep
from geofence_mujoco.sweep.spec import load_sweep

REPO = Path(__file__).resolve().parents[1]
SWEEP = REPO / "sweeps" / "margin_evidence.yaml"
RESULTS = REPO / "sweeps" / "results" / "margin_evidence" / "results.parquet"
GOAL_SHARE = 0.95
"""Share of paper-feasible starts issue 19 asks the robust layer to accept [-]."""
MARGINS = {
    "full margin": lambda m: m.total,
    "noise term alone (no hold term)": lambda m: m.noise + m.latency,
    "heading-noise part alone": lambda m: math.sqrt(m.noise * m.noise_heading) + m.latency,
    "hold term alone (no noise term)": lambda m: m.hold + m.latency,
    "no margin": lambda m: 0.0,
}
"""Each counted margin from a run's ``MarginTerms``. ``noise_heading`` is the heading's share of
the noise term's variance times the term, so sqrt(noise x noise_heading) is the 3-sigma term
of the heading noise alone."""
ALLOWANCES = (
    Allowance(tube_m=0.05, band_time_factor=1.0, band_time_extra_s=0.0),
    Allowance(tube_m=0.02, band_time_factor=1.5, band_time_extra_s=0.25),
    Allowance(tube_m=0.10, band_time_factor=1.5, band_time_extra_s=0.25),
    Allowance(tube_m=0.05, band_time_factor=1.5, band_time_extra_s=0.5),
    Allowance(tube_m=0.05, band_time_factor=2.0, band_time_extra_s=0.5),
)
"""Other allowances of the local margin whose acceptance the report counts [m, -, s]."""
SUBLEVELS = 41
"""Levels e scanned per start, evenly from |E(0)| (left out) to delta_T [-]."""


def robust_starts() -> tuple[np.ndarray, dict[str, np.ndarray], list]:
    """|E(0)| / delta_T of each robust run of the plan, each margin / delta_T, and the runs."""
    plan = plan_sweep(load_sweep(SWEEP))
    runs = [r for r in plan.runs if r.scenario.controller.robust.enabled]
    ratio = np.empty(len(runs))
    margins = {name: np.empty(len(runs)) for name in MARGINS}
    for i, run in enumerate(runs):
        law, terms = make_law(run.scenario), robust_setup(run.scenario).margin
        ratio[i] = abs(complex(law.transformed_state(*start_pose(run.scenario)).error)) / law.delta_T
        for name, margin_of in MARGINS.items():
            margins[name][i] = margin_of(terms) / law.delta_T
    return ratio, margins, runs


def sublevel_room(runs: list, ratio: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per robust run: the largest e - Delta(e) over the scanned levels, and the level that
    gives it, both over delta_T."""
    room, level = np.empty(len(runs)), np.empty(len(runs))
    for i, run in enumerate(runs):
        delta_T = make_law(run.scenario).delta_T
        levels = np.linspace(ratio[i], 1.0, SUBLEVELS)[1:]
        rooms = [e - region_margin(run.scenario, error_abs_max=e * delta_T).total / delta_T for e in levels]
        best = int(np.argmax(rooms))
        room[i], level[i] = rooms[best], levels[best]
    return room, level


def local_accepted(runs: list, accepted_globally: np.ndarray, allowance: Allowance) -> int:
    """How many starts the global margin with the local margin behind it accepts."""
    extra = sum(
        start_local_margin(run.scenario, allowance) is not None
        for run, ok in zip(runs, accepted_globally, strict=True)
        if not ok
    )
    return int(np.sum(accepted_globally)) + extra


def largest_margin_for(ratio: np.ndarray, share: float) -> float:
    """The largest margin / delta_T that still accepts at least ``share`` of the starts."""
    return float(1.0 - np.quantile(ratio, share, method="higher"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="report JSON to write")
    args = parser.parse_args(argv)
    ratio, margins, runs = robust_starts()
    indices = [r.index for r in runs]
    if not np.all(ratio < 1.0):
        raise SystemExit("a robust run's start is not paper-feasible: the sweep's plan changed")
    counts = {name: int(np.sum(ratio < 1.0 - m)) for name, m in margins.items()}
    frame = pd.read_parquet(RESULTS).set_index("run")
    ran = int((frame.loc[indices, "outcome"] != "infeasible").sum())
    if counts["full margin"] != ran:
        raise SystemExit(
            f"the full margin accepts {counts['full margin']} starts; the sweep's results ran {ran}"
        )
    room, level = sublevel_room(runs, ratio)
    full_room = 1.0 - margins["full margin"]
    sublevel = {
        "accepted": int(np.sum(ratio < room)),
        "best_level_is_delta_T": int(np.sum(level == 1.0)),
        "largest_gain_over_delta_T": float(np.max(room - full_room)),
        "levels_scanned": SUBLEVELS - 1,
    }
    accepted_globally = ratio < 1.0 - margins["full margin"]
    local = {
        "accepted": local_accepted(runs, accepted_globally, DEFAULT_ALLOWANCE),
        "allowance": DEFAULT_ALLOWANCE.to_dict(),
        "variants": [
            {**a.to_dict(), "accepted": local_accepted(runs, accepted_globally, a)} for a in ALLOWANCES
        ],
    }
    report = {
        "sweep": str(SWEEP.relative_to(REPO)),
        "results": str(RESULTS.relative_to(REPO)),
        "n_starts": len(indices),
        "accepted": counts,
        "goal_share": GOAL_SHARE,
        "largest_margin_over_delta_T_for_goal": largest_margin_for(ratio, GOAL_SHARE),
        "margin_over_delta_T": {name: [float(m.min()), float(m.max())] for name, m in margins.items()},
        "sublevel_margin": sublevel,
        "local_margin": local,
        "versions": versions(),
    }
    args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    for name, n in counts.items():
        print(f"{name:34s} {n}/{len(indices)} ({100 * n / len(indices):.1f} %)")
    gain = sublevel["largest_gain_over_delta_T"]
    print(
        f"{'sublevel margin, best level':34s} {sublevel['accepted']}/{len(indices)}; best level delta_T "
        f"for {sublevel['best_level_is_delta_T']}, largest gain {gain:.2e} delta_T"
    )
    print(f"{'local margin (shipped allowance)':34s} {local['accepted']}/{len(indices)}")
    for v in local["variants"]:
        label = f"  tube {v['tube_m']:g} m, band x{v['band_time_factor']:g} + {v['band_time_extra_s']:g} s"
        print(f"{label:34s} {v['accepted']}/{len(indices)}")
    largest = report["largest_margin_over_delta_T_for_goal"]
    print(f"largest margin accepting {100 * GOAL_SHARE:g} %: {largest:.4f} delta_T")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
