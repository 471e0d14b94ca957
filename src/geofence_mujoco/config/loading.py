"""Loading a scenario: a YAML file or a mapping, ``--set`` overrides, then the schema.

The loader walks the raw mapping section by section, rejects unknown keys with a "did you
mean" suggestion and reports the first bad value as one ConfigError naming the dotted field.
YAML is read by :mod:`geofence_mujoco.config.yamlio` (YAML 1.2 core schema, duplicate keys
refused, size, depth and alias expansion bounded).
"""

from __future__ import annotations

import dataclasses
import os
import stat
import typing
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from geofence_mujoco.config import yamlio
from geofence_mujoco.config.fields import reject_unknown_keys, type_hints
from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.errors import ConfigError

MAPPING_SCENARIO_NAME = "scenario"
"""The name of a scenario given as a mapping without a ``name`` key."""

SOURCE_ALLOWED = "must be the path (str or os.PathLike) of a scenario YAML file or a scenario mapping"
ITEM_ALLOWED = "must be a 'key=value' string, e.g. 'robot.speed=0.3'"
OVERRIDES_ALLOWED = "must be a list of 'key=value' strings (as --set), e.g. ['robot.speed=0.3']"

ScenarioSource = Scenario | Mapping[str, Any] | str | os.PathLike


def _build(cls: type, data: Any, path: str) -> Any:
    """The section ``cls`` at ``path`` from its raw mapping; an empty section (YAML's null, a
    key with nothing under it) means every key at its default."""
    if data is None and path:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path or "scenario", data, "must be a mapping of keys to values")
    hints = type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    reject_unknown_keys(data, sorted(fields), path)
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        where = f"{path}.{name}" if path else name
        kind = hints[name]
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(where, None, "is required but missing")
            if dataclasses.is_dataclass(kind):
                kwargs[name] = _build(kind, {}, where)
            continue
        kwargs[name] = _build(kind, data[name], where) if dataclasses.is_dataclass(kind) else data[name]
    return cls(**kwargs)


def parse_override(item: str, example: str = "robot.speed=0.3") -> tuple[str, Any]:
    """Split ``dotted.key=value`` and read the value as YAML (a plain string if it is not YAML).

    Raises:
        ConfigError: no ``=`` or no key, or a value that breaks the YAML limits of
            :mod:`geofence_mujoco.config.yamlio` (duplicate keys, out-of-range literals, size).
    """
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise ConfigError("--set", item, f"must look like key=value, e.g. {example}")
    try:
        value = yamlio.load(raw) if raw.strip() else ""
    except (yaml.constructor.ConstructorError, yamlio.YAMLLimitError) as err:
        raise ConfigError("--set", item, f"has an invalid value: {_yaml_problem(err)}") from None
    except yaml.YAMLError:
        value = raw
    return key.strip(), value


def apply_overrides(
    data: dict[str, Any], overrides: typing.Iterable[str], argument: str | None = None
) -> dict[str, Any]:
    """Apply ``dotted.key=value`` strings (values parsed as YAML) to a raw scenario mapping.

    Args:
        argument: the name a malformed item is reported under, as ``argument[index]`` (the
            Python API's ``overrides``); None reports the item as ``--set`` does.
    """
    for index, item in enumerate(overrides):
        try:
            key, value = parse_override(item)
        except ConfigError as err:
            if argument is None:
                raise
            raise ConfigError(f"{argument}[{index}]", err.value, err.allowed) from None
        set_dotted(data, key, value)
    return data


def set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    """Set ``a.b.c`` in a raw scenario mapping, creating sections as needed."""
    parts = key.split(".")
    node = data
    for i, part in enumerate(parts[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(".".join(parts[: i + 1]), child, "is not a section; cannot set a key in it")
        node = child
    node[parts[-1]] = value


def _yaml_problem(err: yaml.YAMLError) -> str:
    mark = getattr(err, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    return f"{getattr(err, 'problem', None) or 'syntax error'}{where}"


def _read_regular_file(path: Path, limit: int) -> bytes:
    """Up to ``limit`` bytes of ``path``; ConfigError unless it is a regular file.

    The file is opened without blocking and checked on the open descriptor, so a FIFO with
    no writer (or a device, a folder) is refused at once instead of hanging the read.
    """
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    try:
        regular = stat.S_ISREG(os.fstat(fd).st_mode)
    except OSError:
        os.close(fd)
        raise
    if not regular:
        os.close(fd)
        raise ConfigError(
            "scenario", str(path), "is not a regular file (a folder, FIFO or device); give a YAML file"
        )
    with os.fdopen(fd, "rb") as fh:
        return fh.read(limit)


def read_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping with :func:`yamlio.load`; ConfigError on a missing or bad file."""
    p = Path(path)
    try:
        raw = _read_regular_file(p, yamlio.MAX_INPUT_BYTES + 1)
        text = raw.decode("utf-8")
    except FileNotFoundError:
        raise ConfigError("scenario", str(p), "file not found") from None
    except ConfigError:
        raise
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise ConfigError("scenario", str(p), f"cannot be read ({err.__class__.__name__})") from None
    if len(raw) > yamlio.MAX_INPUT_BYTES:
        raise ConfigError("scenario", str(p), f"is larger than {yamlio.MAX_INPUT_BYTES} bytes; not read")
    try:
        data = yamlio.load(text)
    except yaml.YAMLError as err:
        raise ConfigError("scenario", str(p), f"is not valid YAML: {_yaml_problem(err)}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError("scenario", str(p), "must be a YAML mapping (key: value lines)")
    return data


def parse_scenario(data: dict[str, Any], default_name: str = "scenario") -> Scenario:
    """Validate a raw mapping into a :class:`Scenario`."""
    data = dict(data)
    data.setdefault("name", default_name)
    return _build(Scenario, data, "")


def load_scenario(
    source: str | os.PathLike | Mapping[str, Any],
    overrides: Iterable[str] | None = (),
    *,
    argument: str = "scenario",
    overrides_argument: str | None = None,
) -> Scenario:
    """Read (a YAML file, or a mapping with its content), override and validate a scenario.

    Args:
        source: the scenario file, or a mapping (not changed; its name defaults to
            :data:`MAPPING_SCENARIO_NAME`).
        overrides: ``"dotted.key=value"`` strings (as ``--set``), applied in order; None for
            none. A single string is refused (it would be read one character at a time).
        argument: the name ``source`` is reported under when it is of the wrong type.
        overrides_argument: the name the overrides are reported under (``overrides[1]``); None
            reports a malformed item as ``--set`` does.

    Raises:
        ConfigError: an argument of the wrong type, a missing file, bad YAML or an invalid value.
    """
    items = _override_list(overrides, overrides_argument or "--set")
    data, name = _raw_scenario(source, argument)
    return parse_scenario(apply_overrides(data, items, overrides_argument), default_name=name)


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
    path = path_argument(source, argument, ConfigError, SOURCE_ALLOWED)
    return _anchor_file_keys(read_yaml(path), path.parent), path.stem


FILE_KEYS = (("robot", "plant_facts"),)
"""Scenario keys that name a file: a relative path in a scenario file is relative to its folder."""


def _anchor_file_keys(data: dict[str, Any], folder: Path) -> dict[str, Any]:
    """``data`` with each relative path of :data:`FILE_KEYS` made absolute against ``folder``
    (the scenario file's), so the scenario means the same file from any working folder and in
    the run folder's ``scenario.yaml``. Other values are left for the schema to judge; a
    ``--set`` value is applied afterwards, so it stays relative to the working folder."""
    for section, key in FILE_KEYS:
        node = data.get(section)
        value = node.get(key) if isinstance(node, dict) else None
        if isinstance(value, str) and value and "\0" not in value and not os.path.isabs(value):
            node[key] = os.path.abspath(os.path.join(folder, value))
    return data


def _copy_sections(value: Any) -> Any:
    """``value`` with every mapping and list copied (as dict and list), so that overrides
    never change the caller's object; other values are shared, not copied."""
    if isinstance(value, Mapping):
        return {key: _copy_sections(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_copy_sections(item) for item in value]
    return value


def path_argument(value: object, argument: str, error: type[ConfigError], allowed: str | None = None) -> Path:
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


def _override_list(overrides: object, argument: str) -> list[str]:
    """``overrides`` as a list of strings; a str, a mapping or a non-iterable is refused."""
    if overrides is None:
        return []
    if isinstance(overrides, str | bytes | Mapping) or not isinstance(overrides, Iterable):
        raise ConfigError(argument, overrides, OVERRIDES_ALLOWED)
    items = list(overrides)
    for index, item in enumerate(items):
        if not isinstance(item, str):
            raise ConfigError(f"{argument}[{index}]", item, ITEM_ALLOWED)
    return items
