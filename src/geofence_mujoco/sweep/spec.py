"""The sweep file, version 1: what to run, validated into a frozen :class:`SweepSpec`.

See :mod:`geofence_mujoco.sweep` for the schema. Every problem is one
:class:`~geofence_mujoco.errors.ConfigError` naming the sweep-file field (``grid.robot.sped``,
``samples``) with a "did you mean" where one fits. Values meant for the scenario are only
checked here for their shape; :mod:`geofence_mujoco.sweep.plan` checks them by building
every scenario.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from geofence_mujoco.config.fields import NAME_PATTERN, reject_unknown_keys
from geofence_mujoco.config.loading import parse_override, read_yaml, set_dotted
from geofence_mujoco.config.schema import MAX_SEED
from geofence_mujoco.errors import ConfigError
from geofence_mujoco.sweep.distributions import Distribution, parse_distribution
from geofence_mujoco.sweep.grid import GridAxis, Override, cell_count, parse_axis
from geofence_mujoco.sweep.keys import check_key, did_you_mean
from geofence_mujoco.sweep.starts import StartSampler, parse_start

SWEEP_VERSION = 1
TOP_KEYS = (
    "version",
    "name",
    "base",
    "seed",
    "samples",
    "paired",
    "set",
    "grid",
    "random",
    "start",
    "groups",
)
KEYED_SECTIONS = ("set", "grid", "random")
"""Sections whose keys are whole dotted scenario keys (``--set grid.robot.speed=[0.3]``)."""
MAX_RUNS = 2_000_000
"""Most runs one sweep may plan [-]."""
START_KEYS = {"position": ("robot.start.x", "robot.start.y"), "heading": ("robot.start.heading_deg",)}
"""Scenario keys that belong to the start sampler when it draws positions / headings."""


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file.

    Attributes:
        name: the sweep's name (output folder ``runs/sweeps/<name>/``).
        source: the sweep file.
        base_path: the base scenario file.
        base: the base scenario as read (a raw mapping; copied before every use).
        seed: root of every random draw (``numpy.random.SeedSequence`` entropy) [-].
        samples: random draws per grid cell [-].
        paired: True: sample j of every cell uses the same random streams (common random
            numbers, so cells differ only where their settings do); False: one stream per run.
        fixed: overrides applied to every run, in file order.
        axes: the grid, in file order.
        random: keys drawn per run, sorted by key.
        start: how start poses are drawn.
        groups: report tables, each a tuple of axis names.
    """

    name: str
    source: Path
    base_path: Path
    base: dict[str, Any] = field(repr=False)
    seed: int = 0
    samples: int = 1
    paired: bool = True
    fixed: tuple[Override, ...] = ()
    axes: tuple[GridAxis, ...] = ()
    random: tuple[Distribution, ...] = ()
    start: StartSampler = field(default_factory=StartSampler)
    groups: tuple[tuple[str, ...], ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not NAME_PATTERN.fullmatch(self.name):
            raise ConfigError(
                "name", self.name, "must be a name of letters, digits, '_', '.', '-' (no spaces)"
            )
        limits = (("seed", self.seed, 0, MAX_SEED), ("samples", self.samples, 1, MAX_RUNS))
        for what, value, low, high in limits:
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise ConfigError(what, value, f"must be an integer >= {low} and <= {high}")
        if not isinstance(self.paired, bool):
            raise ConfigError("paired", self.paired, "must be true or false")
        owner: dict[str, str] = {}
        sampled = [k for part, keys in START_KEYS.items() for k in keys if self._start_draws(part)]
        for key in sampled:
            owner[key] = "start"
        sources = [("set", k) for k, _ in self.fixed]
        sources += [(f"grid.{a.name}", k) for a in self.axes for k in a.keys]
        sources += [(f"random.{d.key}", d.key) for d in self.random]
        for where, key in sources:
            if key in owner and owner[key] != where:
                raise ConfigError(
                    where if where != "set" else f"set.{key}",
                    key,
                    f"is already set by {owner[key]}; each scenario key may come from one place only",
                )
            owner[key] = where
        names = [a.name for a in self.axes]
        for group in self.groups:
            if not group or len(set(group)) != len(group):
                raise ConfigError("groups", list(group), "each group must list distinct grid axis names")
            for axis in group:
                if axis not in names:
                    raise ConfigError(
                        "groups", axis, f"must name grid axes {names}" + did_you_mean(str(axis), names)
                    )
        if self.n_runs > MAX_RUNS:
            raise ConfigError("samples", self.samples, f"gives {self.n_runs} runs; at most {MAX_RUNS}")

    def _start_draws(self, part: str) -> bool:
        return self.start.draws_position if part == "position" else self.start.draws_heading

    @property
    def n_cells(self) -> int:
        """Grid cells [-]."""
        return cell_count(self.axes)

    @property
    def n_runs(self) -> int:
        """Planned runs: cells x samples [-]."""
        return self.n_cells * self.samples

    @property
    def varied_keys(self) -> tuple[str, ...]:
        """Scenario keys that can differ between runs: grid, random and start keys."""
        keys = [k for a in self.axes for k in a.keys] + [d.key for d in self.random]
        keys += [k for part, ks in START_KEYS.items() for k in ks if self._start_draws(part)]
        return tuple(dict.fromkeys(keys))


def load_sweep(path: str | Path, overrides: list[str] | tuple[str, ...] = ()) -> SweepSpec:
    """Read, override (``KEY=VALUE`` strings, see :func:`apply_overrides`) and validate."""
    path = Path(path)
    try:
        data = read_yaml(path)
    except ConfigError as err:
        raise ConfigError("sweep", err.value, err.allowed) from None
    return parse_sweep(apply_overrides(data, overrides), path)


def apply_overrides(data: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Apply ``key=value`` strings (values parsed as YAML) to a raw sweep mapping.

    In ``set``, ``grid`` and ``random`` everything after the section is one scenario key
    (``grid.robot.speed=[0.3, 0.5]``); elsewhere dots separate levels
    (``start.position.margin=0.1``).
    """
    for item in overrides:
        key, value = parse_override(item, example="samples=10")
        head, _, rest = key.partition(".")
        if head in KEYED_SECTIONS and rest:
            section = data.setdefault(head, {})
            if not isinstance(section, dict):
                raise ConfigError(head, section, "is not a section; cannot set a key in it")
            section[rest] = value
        else:
            set_dotted(data, key, value)
    return data


def parse_sweep(data: dict[str, Any], source: Path) -> SweepSpec:
    """Validate a raw sweep mapping read from ``source``."""
    reject_unknown_keys(data, TOP_KEYS)
    version = data.get("version", SWEEP_VERSION)
    if version != SWEEP_VERSION or isinstance(version, bool):
        raise ConfigError("version", version, f"must be {SWEEP_VERSION}")
    base_path, base = _base(data.get("base"), source)
    axes = tuple(parse_axis(name, value) for name, value in _section(data, "grid").items())
    random = tuple(
        parse_distribution(check_key(key, "random"), value)
        for key, value in sorted(_section(data, "random").items(), key=lambda kv: str(kv[0]))
    )
    fixed = tuple((check_key(key, "set"), value) for key, value in _section(data, "set").items())
    return SweepSpec(
        name=data.get("name", _default_name(source)),
        source=source,
        base_path=base_path,
        base=base,
        seed=data.get("seed", 0),
        samples=data.get("samples", 1),
        paired=data.get("paired", True),
        fixed=fixed,
        axes=axes,
        random=random,
        start=parse_start(data.get("start")),
        groups=_groups(data.get("groups"), axes),
    )


def _base(value: Any, source: Path) -> tuple[Path, dict[str, Any]]:
    if not isinstance(value, str) or not value:
        raise ConfigError("base", value, "is required: the base scenario file, relative to the sweep file")
    path = source.parent / value
    if not path.exists():
        raise ConfigError("base", value, f"file not found (looked for {path.resolve()})")
    try:
        return path, read_yaml(path)
    except ConfigError as err:
        raise ConfigError("base", value, f"{err.allowed} ({path})") from None


def _section(data: dict[str, Any], name: str) -> dict[str, Any]:
    value = data.get(name)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(name, value, "must be a mapping of dotted scenario keys, e.g. robot.speed: 0.3")
    return value


def _groups(value: Any, axes: tuple[GridAxis, ...]) -> tuple[tuple[str, ...], ...]:
    if value is None:
        return (tuple(a.name for a in axes),) if axes else ()
    if not isinstance(value, list):
        raise ConfigError("groups", value, "must be a list of groups, each an axis name or a list of them")
    groups = []
    for entry in value:
        group = [entry] if isinstance(entry, str) else entry
        if not isinstance(group, list) or not all(isinstance(g, str) for g in group):
            raise ConfigError("groups", entry, "each group must be an axis name or a list of axis names")
        groups.append(tuple(group))
    return tuple(groups)


def _default_name(source: Path) -> str:
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", source.stem) or "sweep"
    return name if name[0].isalnum() else f"s{name}"
