"""Grid axes of a sweep: the levels of one varied quantity, and their cartesian product.

An axis is either *keyed*, named by one dotted scenario key and listing its values (or a
numeric range), or *named*, mapping level labels to a set of overrides that change together
(``noise: {none: {...}, 2mm: {...}}``). Cells enumerate the product in file order, the last
axis varying fastest.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from geofence_mujoco.errors import ConfigError
from geofence_mujoco.sweep.keys import check_key, did_you_mean, scenario_keys

MAX_AXIS_LEVELS = 10_000
"""Most levels one axis may have [-]."""
RANGE_DIGITS = 12
"""Range values are rounded to this many decimals, so 0.1 + 2 * 0.1 reads 0.3 [-]."""
RANGE_TOL = 1e-9
"""Relative slack for the last step of a ``step`` range reaching ``to`` [-]."""
RANGE_KEYS = ("from", "to", "step", "num")
RANGE_HELP = (
    "must be a non-empty list of values, or a range {from: A, to: B, step: S} or {from: A, to: B, num: N} "
    "with A <= B, S > 0 and N >= 1 (both ends included)"
)

Override = tuple[str, Any]
"""(dotted scenario key, value)."""


@dataclass(frozen=True)
class GridAxis:
    """One axis of the grid.

    Attributes:
        name: the dotted scenario key (keyed axis) or a label without dots (named axis).
        labels: one printable label per level, distinct.
        levels: per level, the overrides it applies.
        named: True for a named axis (labels map to sets of overrides).
    """

    name: str
    labels: tuple[str, ...]
    levels: tuple[tuple[Override, ...], ...]
    named: bool = False

    def __post_init__(self) -> None:
        where = f"grid.{self.name}"
        if not self.levels or len(self.labels) != len(self.levels):
            raise ConfigError(where, list(self.labels), "must have at least one level, each with a label")
        if len(self.levels) > MAX_AXIS_LEVELS:
            raise ConfigError(where, len(self.levels), f"has too many levels (at most {MAX_AXIS_LEVELS})")
        if len(set(self.labels)) != len(self.labels):
            raise ConfigError(where, list(self.labels), "levels must be distinct")
        for level in self.levels:
            if not level:
                raise ConfigError(where, list(self.labels), "every level must set at least one key")

    @property
    def keys(self) -> tuple[str, ...]:
        """The dotted scenario keys this axis sets, in first-seen order."""
        return tuple(dict.fromkeys(k for level in self.levels for k, _ in level))


def parse_axis(name: Any, value: Any) -> GridAxis:
    """A grid axis from its YAML entry; raises ConfigError naming ``grid.<name>``.

    Args:
        name: the YAML key: a dotted scenario key, or a label for a named axis.
        value: a list or range (keyed axis), or a mapping of label -> overrides (named axis).
    """
    if not isinstance(name, str) or not name:
        raise ConfigError(f"grid.{name}", name, "axis names must be non-empty strings")
    top_level = [k for k in scenario_keys() if "." not in k]
    if "." in name or name in top_level:
        key = check_key(name, "grid")
        values = parse_values(value, f"grid.{name}")
        return GridAxis(name, tuple(_label(v) for v in values), tuple(((key, v),) for v in values))
    if not isinstance(value, dict) or not all(isinstance(v, dict) for v in value.values()):
        raise ConfigError(
            f"grid.{name}",
            value,
            "is neither a scenario key (those have dots, like 'robot.speed')"
            f"{did_you_mean(name, top_level)} nor a named axis, which maps labels to "
            "overrides, e.g. {none: {sensors.position_noise_std: 0.0}}",
        )
    labels, levels = [], []
    for label, overrides in value.items():
        labels.append(str(label))
        levels.append(tuple((check_key(k, f"grid.{name}.{label}"), v) for k, v in overrides.items()))
    return GridAxis(name, tuple(labels), tuple(levels), named=True)


def parse_values(value: Any, where: str) -> list[Any]:
    """The values of a keyed axis: a list as given, or a range expanded."""
    if isinstance(value, list):
        if not value:
            raise ConfigError(where, value, RANGE_HELP)
        return value
    if not isinstance(value, dict):
        raise ConfigError(where, value, RANGE_HELP)
    unknown = [k for k in value if k not in RANGE_KEYS]
    if unknown:
        raise ConfigError(
            where,
            value,
            f"unknown range key {unknown[0]!r}{did_you_mean(str(unknown[0]), RANGE_KEYS)}; " + RANGE_HELP,
        )
    start, stop = value.get("from"), value.get("to")
    if not (_finite(start) and _finite(stop)) or stop < start or ("step" in value) == ("num" in value):
        raise ConfigError(where, value, RANGE_HELP)
    if "num" in value:
        num = value["num"]
        if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_AXIS_LEVELS:
            raise ConfigError(where, value, RANGE_HELP + f"; N at most {MAX_AXIS_LEVELS}")
        if num == 1:
            return [start]
        return [round(start + (stop - start) * i / (num - 1), RANGE_DIGITS) for i in range(num)]
    step = value["step"]
    if not _finite(step) or step <= 0:
        raise ConfigError(where, value, RANGE_HELP)
    count = math.floor((stop - start) / step * (1.0 + RANGE_TOL) + RANGE_TOL) + 1
    if count > MAX_AXIS_LEVELS:
        raise ConfigError(where, value, f"gives {count} values; at most {MAX_AXIS_LEVELS}")
    return [round(start + i * step, RANGE_DIGITS) for i in range(count)]


def cells(axes: tuple[GridAxis, ...]) -> Iterator[tuple[int, ...]]:
    """Level indices of every cell, in order (the last axis varies fastest)."""
    return itertools.product(*(range(len(a.levels)) for a in axes))


def cell_count(axes: tuple[GridAxis, ...]) -> int:
    """Number of cells (1 for no axes)."""
    return math.prod(len(a.levels) for a in axes)


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _label(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)
