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
from pathlib import Path
from typing import Any

from geofence_mujoco.errors import ConfigError, OutputError
from geofence_mujoco.results import CheckResult, RunResult
from geofence_mujoco.scenario import Scenario, apply_overrides, parse_scenario, read_yaml

MAPPING_SCENARIO_NAME = "scenario"
"""The name of a scenario given as a mapping without a ``name`` key."""

SOURCE_ALLOWED = "must be the path (str or os.PathLike) of a scenario YAML file or a scenario mapping"
ITEM_ALLOWED = "must be a 'key=value' string, e.g. 'robot.speed=0.3'"
OVERRIDES_ALLOWED = "must be a list of 'key=value' strings (as --set), e.g. ['robot.speed=0.3']"

ScenarioSource = Scenario | Mapping[str, Any] | str | os.PathLike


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
    items = _override_list(overrides)
    data, name = _raw_scenario(path, "path")
    return parse_scenario(apply_overrides(data, items, "overrides"), default_name=name)


def check(scenario: ScenarioSource) -> CheckResult:
    """The a-priori figures of ``scenario`` (``geofence-mujoco check``).

    Raises:
        ConfigError: an invalid scenario, or ``scenario`` of the wrong type.
        InfeasibleStartError: the start is at the Möbius map's pole.
    """
    from geofence_mujoco.report import a_priori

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
    from geofence_mujoco.runner import run_scenario

    for name, flag in (("video", video), ("progress", progress)):
        if not isinstance(flag, bool):
            raise ConfigError(name, flag, "must be True or False")
    out_dir = None if out is None else _path_argument(out, "out", OutputError)
    if video and out_dir is None:
        raise ConfigError("video", video, "needs out= (the MP4 is written into the run folder)")
    return run_scenario(scenario_from(scenario), out_dir, video=video, progress=progress)


def scenario_from(source: ScenarioSource, argument: str = "scenario") -> Scenario:
    """A :class:`Scenario` from a scenario, a scenario file or a scenario mapping.

    Raises:
        ConfigError: ``source`` is none of these (the message names ``argument``), or it is
            not a valid scenario.
    """
    if isinstance(source, Scenario):
        return source
    data, name = _raw_scenario(source, argument)
    return parse_scenario(data, default_name=name)


def _raw_scenario(source: object, argument: str) -> tuple[dict[str, Any], str]:
    """The raw mapping of a scenario source (a private deep copy) and its default name."""
    if isinstance(source, Mapping):
        try:
            return _copy_sections(source), MAPPING_SCENARIO_NAME
        except RecursionError:
            raise ConfigError(argument, source, "is a mapping that contains itself") from None
    path = _path_argument(source, argument, ConfigError, SOURCE_ALLOWED)
    return read_yaml(path), path.stem


def _copy_sections(value: Any) -> Any:
    """``value`` with every mapping and list copied (as dict and list), so that overrides
    never change the caller's object; other values are shared, not copied."""
    if isinstance(value, Mapping):
        return {key: _copy_sections(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_copy_sections(item) for item in value]
    return value


def _path_argument(
    value: object, argument: str, error: type[ConfigError], allowed: str | None = None
) -> Path:
    """``value`` as a Path, if it is a non-empty str or os.PathLike naming a str path."""
    allowed = allowed or "must be a non-empty path (str or os.PathLike)"
    try:
        text = os.fspath(value) if isinstance(value, str | os.PathLike) else None
    except TypeError:
        text = None
    if not isinstance(text, str):
        raise ConfigError(argument, value, allowed)
    if not text:
        raise error(argument, value, f"{allowed}; it is empty")
    return Path(text)


def _override_list(overrides: object) -> list[str]:
    """``overrides`` as a list of strings; a str, a mapping or a non-iterable is refused."""
    if overrides is None:
        return []
    if isinstance(overrides, str | bytes | Mapping) or not isinstance(overrides, Iterable):
        raise ConfigError("overrides", overrides, OVERRIDES_ALLOWED)
    items = list(overrides)
    for index, item in enumerate(items):
        if not isinstance(item, str):
            raise ConfigError(f"overrides[{index}]", item, ITEM_ALLOWED)
    return items
