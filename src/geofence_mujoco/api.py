"""The public Python API: load a scenario, check it, run it (what the CLI does, as functions).

Example::

    import geofence_mujoco as gm

    scenario = gm.load_scenario("scenarios/khepera_experiment.yaml", ["duration=10"])
    print(gm.check(scenario).delta_T)
    result = gm.run(scenario)
    print(result.summary.contained, result.log["orbit_error_m"][-1])

Every argument of the wrong type or an empty path is refused with a
:class:`~geofence_mujoco.errors.ConfigError` that names the argument, before anything is
read, simulated or written.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from typing import Any

from geofence_mujoco.config import loading
from geofence_mujoco.config.loading import ScenarioSource, path_argument, scenario_from
from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.errors import ConfigError, OutputError
from geofence_mujoco.runs.results import CheckResult, RunResult


def load_scenario(
    path: str | os.PathLike | Mapping[str, Any], overrides: Iterable[str] | None = ()
) -> Scenario:
    """Read, override (``"robot.speed=0.3"`` strings, as ``--set``) and validate a scenario.

    Args:
        path: the scenario YAML file, or a mapping with the file's content (the mapping is not
            changed; its ``name`` defaults to ``"scenario"``).
        overrides: ``"dotted.key=value"`` strings, applied in order; None for none. A single
            string is refused (it would be read one character at a time).

    Raises:
        ConfigError: an argument of the wrong type, a missing file, bad YAML or an invalid
            value (the message names the argument or the field).
    """
    return loading.load_scenario(path, overrides, argument="path", overrides_argument="overrides")


def check(scenario: ScenarioSource) -> CheckResult:
    """The a-priori figures of ``scenario`` (``geofence-mujoco check``).

    Raises:
        ConfigError: an invalid scenario, or ``scenario`` of the wrong type.
        InfeasibleStartError: the start is at the Möbius map's pole.
    """
    from geofence_mujoco.runs.check_report import a_priori

    return a_priori(scenario_from(scenario))


def run(
    scenario: ScenarioSource,
    out: str | os.PathLike | None = None,
    video: bool = False,
    *,
    progress: bool = False,
) -> RunResult:
    """Simulate ``scenario``; with ``out``, also write its run folder there (atomically).

    Args:
        scenario: a :class:`Scenario`, the path of a scenario file or a scenario mapping.
        out: run folder to create (a new or empty folder, or an earlier run folder of this
            tool), or None to write nothing. An empty path is refused.
        video: render the MP4 into the run folder (needs ``out``).
        progress: show progress bars on stderr.

    Raises:
        ConfigError: an invalid scenario, an argument of the wrong type, or an ``out`` that
            must not or cannot be written.
        InfeasibleStartError: an infeasible start without ``robot.prealign``.
        RenderError: the video could not be rendered (nothing is written).
    """
    from geofence_mujoco.runs.runner import run_scenario

    for name, flag in (("video", video), ("progress", progress)):
        if not isinstance(flag, bool):
            raise ConfigError(name, flag, "must be True or False")
    out_dir = None if out is None else path_argument(out, "out", OutputError)
    if video and out_dir is None:
        raise ConfigError("video", video, "needs out= (the MP4 is written into the run folder)")
    return run_scenario(scenario_from(scenario), out_dir, video=video, progress=progress)
