"""Dotted names of a scenario's settable values (``robot.start.x``), read off its dataclasses.

A sweep file names scenario values by these dotted keys; this module lists them (so a typo
gets a "did you mean"), and reads a value back from a validated
:class:`~geofence_mujoco.config.schema.Scenario`, where it has its checked type (a float field
given as ``1`` reads back as ``1.0``).
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from collections.abc import Iterable
from typing import Any

from geofence_mujoco.config.fields import did_you_mean
from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.errors import ConfigError

RESERVED_KEYS = ("name", "version")
"""Scenario keys a sweep may not set: the sweep names every run itself."""


@functools.cache
def scenario_keys() -> tuple[str, ...]:
    """Every leaf of the scenario schema as a dotted key, in schema order."""
    return tuple(_leaves(Scenario, ""))


def _leaves(cls: type, prefix: str) -> Iterable[str]:
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        name = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(hints[f.name]):
            yield from _leaves(hints[f.name], f"{name}.")
        else:
            yield name


def check_key(key: Any, field: str) -> str:
    """Return ``key`` if it is a settable scenario key, else raise ConfigError at ``field``.

    Args:
        key: the dotted key as written in the sweep file.
        field: where the key sits in the sweep file, for the message (``grid``).
    """
    if not isinstance(key, str) or key not in scenario_keys():
        hint = did_you_mean(key, scenario_keys()) if isinstance(key, str) else ""
        raise ConfigError(f"{field}.{key}", key, f"unknown scenario key; keys look like 'robot.speed'{hint}")
    if key in RESERVED_KEYS:
        raise ConfigError(f"{field}.{key}", key, "is set by the sweep itself and cannot be varied")
    return key


def read_value(scenario: Scenario, key: str) -> Any:
    """The value of a dotted key in a validated scenario (tuples become lists)."""
    value: Any = scenario
    for part in key.split("."):
        value = getattr(value, part)
    return list(value) if isinstance(value, tuple) else value
