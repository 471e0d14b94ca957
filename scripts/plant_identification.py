"""Identify every MuJoCo robot preset as a plant (a thin wrapper of ``geofence_mujoco.physics.identify``).

Runs :func:`geofence_mujoco.physics.identify.open_loop` (steady circles, turn-rate step,
launch, acceleration; commands scaled from the Khepera IV's, see that module) on the model of
each preset at the experiment's arena (``scenarios/khepera_experiment.yaml``). The report's top
level is the Khepera IV's (what the README quotes); ``presets`` holds every preset's, Khepera
included. ``geofence-mujoco identify SCENARIO.yaml`` measures one scenario's robot, its explicit
dimensions included, and adds the closed-loop gain scan:

    python scripts/plant_identification.py reports/plant_identification.json [--preset NAME ...]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.physics.identify import open_loop
from geofence_mujoco.provenance import versions
from geofence_mujoco.robots.presets import PRESET_NAMES

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "khepera_experiment.yaml"


def identify(preset: str) -> dict:
    """The open-loop report of ``preset`` on the experiment's arena, at the preset's own numbers."""
    overrides = [
        "video.enabled=false",
        f"robot.preset={preset}",
        "robot.wheel_speed_limit=null",
        "robot.speed=0.05",
    ]
    return open_loop(load_scenario(SCENARIO, overrides))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", type=Path, help="report JSON to write")
    parser.add_argument("--preset", action="append", choices=PRESET_NAMES, help="default: every preset")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    presets = args.preset or list(PRESET_NAMES)
    reports = {p: identify(p) for p in presets}
    report = {**reports.get("khepera4", {}), "presets": reports, "versions": versions()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    print(
        json.dumps(
            {p: {k: r[k] for k in ("turn_step", "acceleration")} for p, r in reports.items()}, indent=1
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
