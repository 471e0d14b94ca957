"""Where each law keeps the robot inside: the CBF comparison's paired starts as a difference map.

Reads ``sweeps/results/compare_cbf_<starts>/results.parquet`` (``sweeps/compare_cbf_*.yaml``)
and writes ``docs/assets/cbf_difference_<starts>.png``: one panel per geometry, the fence and
the orbit, and every start coloured by what the Möbius law with its robust layer and the
CBF-QP filter with its robust parts did from it (the same start, noise and plant for both):

    python scripts/cbf_difference_map.py [feasible|uniform ...]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib
import numpy as np
import yaml

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pyarrow.parquet as pq

from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.config.schema import Scenario

REPO = Path(__file__).resolve().parents[1]
LAWS = ("mobius_robust", "cbf_robust")
"""The two rows compared (grid level ``law`` of the sweep)."""
GEOMETRIES = ("experiment", "general", "small_fence")
CLASSES = {
    ("contained", "contained"): ("both inside", "#2ca02c"),
    ("contained", "infeasible"): ("Möbius inside, CBF refused the start", "#1f77b4"),
    ("infeasible", "contained"): ("CBF inside, Möbius refused the start", "#ff7f0e"),
    ("infeasible", "infeasible"): ("both refused the start", "#c7c7c7"),
}
BREACH = ("a law left the fence", "#d62728")


def geometries(starts: str) -> dict[str, Scenario]:
    """Each grid level of ``geometry`` of the sweep file, as the scenario it makes."""
    sweep_file = REPO / "sweeps" / f"compare_cbf_{starts}.yaml"
    spec = yaml.safe_load(sweep_file.read_text())
    base = (sweep_file.parent / spec["base"]).resolve()
    out = {}
    for name, level in spec["grid"]["geometry"].items():
        centre = level.get("geometry.fence.center", load_scenario(base).geometry.fence.center)
        at_centre = [f"robot.start.x={centre[0]}", f"robot.start.y={centre[1]}"]
        out[name] = load_scenario(base, [*(f"{k}={json.dumps(v)}" for k, v in level.items()), *at_centre])
    return out


def _circles(ax, scenario: Scenario) -> None:
    geo = scenario.geometry
    t = np.linspace(0.0, 2.0 * np.pi, 241)
    for circle, color in ((geo.fence, "red"), (geo.orbit, "green")):
        cx, cy = circle.center
        ax.plot(cx + circle.radius * np.cos(t), cy + circle.radius * np.sin(t), color=color, lw=1.2)


def draw(starts: str) -> Path:
    rows = pq.read_table(
        REPO / "sweeps" / "results" / f"compare_cbf_{starts}" / "results.parquet"
    ).to_pylist()
    by_start: dict[tuple, dict[str, dict]] = {}
    for r in rows:
        if r["law"] in LAWS:
            by_start.setdefault((r["geometry"], r["sample"]), {})[r["law"]] = r
    scenarios = geometries(starts)
    fig, axes = plt.subplots(1, len(GEOMETRIES), figsize=(15, 5.2), dpi=110)
    for ax, geometry in zip(axes, GEOMETRIES, strict=True):
        pairs = [v for (g, _), v in by_start.items() if g == geometry and len(v) == len(LAWS)]
        counts: dict[str, int] = {}
        for pair in pairs:
            outcomes = tuple(pair[law]["outcome"] for law in LAWS)
            label, color = BREACH if "breach" in outcomes else CLASSES.get(outcomes, ("other", "black"))
            counts[label] = counts.get(label, 0) + 1
            ref = pair[LAWS[0]]
            ax.plot(ref["robot.start.x"], ref["robot.start.y"], "o", ms=3.2, color=color)
        _circles(ax, scenarios[geometry])
        ax.set_aspect("equal")
        ax.set_title(f"{geometry}: {len(pairs)} paired starts", fontsize=10)
        handles = [
            plt.Line2D([], [], marker="o", ls="", color=c, label=f"{lbl} ({counts.get(lbl, 0)})")
            for lbl, c in [*CLASSES.values(), BREACH]
        ]
        ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=1)
    fig.suptitle(f"Möbius + robust layer vs CBF-QP + robust parts, {starts} headings (physics, noise)")
    fig.tight_layout()
    out = REPO / "docs" / "assets" / f"cbf_difference_{starts}.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("starts", nargs="*", default=["feasible", "uniform"], help="start sets to draw")
    for starts in parser.parse_args(argv).starts:
        print(f"wrote {draw(starts).relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
