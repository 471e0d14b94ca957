"""What a command prints about a single run: the resource note before it, the verdict after."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from geofence_mujoco.errors import one_line
from geofence_mujoco.runs.check_report import run_warnings
from geofence_mujoco.runs.resources import ANNOUNCE_TIME_S, check_run_budget

if TYPE_CHECKING:
    from geofence_mujoco.config.schema import Scenario
    from geofence_mujoco.runs.results import RunSummary


def announce(scenario: Scenario, *, video: bool) -> None:
    """Refuse a run past the resource limits; announce a long one on stderr."""
    estimate = check_run_budget(scenario, video=video)
    if estimate.time_s > ANNOUNCE_TIME_S:
        print(f"note: {scenario.name} will need {estimate.describe()}", file=sys.stderr)


def print_warnings(*scenarios: Scenario) -> None:
    """``check``'s warnings about the scenarios that ran, each distinct one once (stderr, after
    the run: a run refused for its input prints one line only)."""
    warnings = dict.fromkeys(w for scenario in scenarios for w in run_warnings(scenario))
    for warning in warnings:
        print(one_line(f"warning: {warning}"), file=sys.stderr)


def print_verdict(s: RunSummary, tail: str) -> None:
    """The one-line result of a run (and its simulation error on stderr)."""
    verdict = "stayed inside the fence" if s.contained else "LEFT THE FENCE"
    if s.status != "ok":
        verdict = f"STOPPED by a simulation error (until then it {verdict.lower()})"
    print(
        f"{s.scenario}: {verdict}; min fence margin {s.min_fence_margin_m:.4f} m, "
        f"final orbit error {s.final_orbit_error_m:.4f} m, max |E|/delta_T "
        f"{_fmt(s.max_E_over_delta_T, '.3f')}, saturated {100 * s.saturated_fraction:.1f} % "
        f"{tail}"
    )
    if s.video is not None:
        print(f"video: {s.video['path']}")
    if s.status != "ok":
        print(one_line(f"simulation error: {s.error}"), file=sys.stderr)


def _fmt(value: float | None, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)
