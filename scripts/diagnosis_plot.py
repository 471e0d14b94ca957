"""Plot the containment diagnosis: residual orbit error against kappa, one line per variant.

Reads ``reports/containment_diagnosis.json`` (``scripts/diagnose_containment.py``) and writes
``docs/assets/diagnosis.png``, the picture beside the diagnosis table on the docs page
"Containment in the physical loop":

    python scripts/diagnosis_plot.py
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

REPO = Path(__file__).resolve().parents[1]
REPORT = REPO / "reports" / "containment_diagnosis.json"
OUT = REPO / "docs" / "assets" / "diagnosis.png"
FLOOR_CM = 0.01
"""Residuals below this are drawn at it (the ideal unicycle converges to rounding) [cm]."""
CEILING_CM = 1000.0
"""Residuals above this (runs that diverged) are drawn at it [cm]."""


def main() -> int:
    report = json.loads(REPORT.read_text())
    worst: dict[str, dict[float, float]] = defaultdict(dict)
    breached: dict[str, set[float]] = defaultdict(set)
    for row in report["rows"]:
        variant, kappa = row["variant"], row["kappa"]
        residual_cm = min(max(100.0 * row["residual_m"], FLOOR_CM), CEILING_CM)
        worst[variant][kappa] = max(worst[variant].get(kappa, 0.0), residual_cm)
        if not row["contained"]:
            breached[variant].add(kappa)
    fig, ax = plt.subplots(figsize=(8.0, 4.8), dpi=120)
    for variant, by_kappa in worst.items():
        kappas = sorted(by_kappa)
        style = {"linewidth": 2.6} if variant == "physics+robust" else {"linewidth": 1.2, "alpha": 0.85}
        (line,) = ax.plot(kappas, [by_kappa[k] for k in kappas], marker="o", label=variant, **style)
        out = sorted(breached[variant])
        if out:
            ax.plot(out, [by_kappa[k] for k in out], "x", color=line.get_color(), markersize=11, mew=2.5)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("kappa")
    ax.set_ylabel("residual orbit error, worst over v [cm]")
    ax.set_title(f"Containment diagnosis ({report['duration_s']:g} s runs; x: a run left the fence)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", ncol=2, framealpha=0.9)
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT)
    print(f"wrote {OUT.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
