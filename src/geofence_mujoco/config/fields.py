"""The scenario's field framework: self-checking dataclass fields and the :class:`Section` base.

Every field of a section carries its own check (a range with a finite maximum, a choice, a
pair of coordinates); a section checks them all on construction and names the dotted field
in its :class:`~geofence_mujoco.errors.ConfigError`, so ``dataclasses.replace`` can no more
build an invalid scenario than the YAML loader can.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import numbers
import re
import typing
from dataclasses import field
from typing import Any

import numpy as np

from geofence_mujoco.errors import ConfigError

AUTO = "auto"
"""The value of a key whose number the tool derives (``controller.kappa``, ``max_gain``)."""
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")
"""A scenario name (it becomes a folder name): matched whole, at most 100 characters."""
MAX_COORDINATE_M = 1e6
"""Largest |x| or |y| of a centre or start [m]; geometry.py also checks the gap resolves."""


def _is_real(value: Any) -> bool:
    """A real number: Python's or numpy's ints and floats (``np.float32(0.5)``), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _is_integer(value: Any) -> bool:
    """An integer: Python's or numpy's (``np.int64(3)``), not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)


def _number(value: Any, path: str, what: str, allow_inf: bool = False) -> float:
    if not _is_real(value):
        raise ConfigError(path, value, f"must be {what}")
    try:
        x = float(value)
    except OverflowError:
        raise ConfigError(path, value, f"must be {what}") from None
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise ConfigError(path, value, f"must be {what}")
    return x


def num(
    default: Any = dataclasses.MISSING,
    *,
    doc: str,
    gt: float | None = None,
    ge: float | None = None,
    le: float | None = None,
    unit: str = "",
    allow_inf: bool = False,
) -> Any:
    parts = []
    if gt is not None:
        parts.append(f"> {gt:g}")
    if ge is not None:
        parts.append(f">= {ge:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    what = (
        ("a number" if allow_inf else "a finite number")
        + (" " + " and ".join(parts) if parts else "")
        + (" or .inf" if allow_inf else "")
        + (f" [{unit}]" if unit else "")
        + (" or null (the preset's value)" if default is None else "")
    )

    def check(value: Any, path: str) -> float | None:
        if value is None and default is None:
            return None
        x = _number(value, path, what, allow_inf)
        if (
            (gt is not None and not x > gt)
            or (ge is not None and not x >= ge)
            or (le is not None and not x <= le and not (allow_inf and math.isinf(x)))
        ):
            raise ConfigError(path, value, f"must be {what}")
        return x

    return _spec(default, check, doc=doc, allowed=what, unit=unit)


def num_or_auto(default: Any = dataclasses.MISSING, *, doc: str, gt: float, le: float, unit: str = "") -> Any:
    inner = num(doc=doc, gt=gt, le=le, unit=unit).metadata
    number = inner["check"]

    def check(value: Any, path: str) -> float | str:
        if value == AUTO:
            return AUTO
        try:
            return number(value, path)
        except ConfigError as err:
            raise ConfigError(path, value, f"{err.allowed} or 'auto'") from None

    return _spec(default, check, doc=doc, allowed=f"{inner['allowed']} or auto", unit=unit)


def integer(default: Any = dataclasses.MISSING, *, doc: str, ge: int = 0, le: int, unit: str = "") -> Any:
    what = f"an integer >= {ge} and <= {le}"

    def check(value: Any, path: str) -> int:
        if not _is_integer(value) or not ge <= value <= le:
            raise ConfigError(path, value, f"must be {what}")
        return int(value)

    return _spec(default, check, doc=doc, allowed=what, unit=unit)


def flag(default: Any = dataclasses.MISSING, *, doc: str) -> Any:
    def check(value: Any, path: str) -> bool:
        if not isinstance(value, bool):
            raise ConfigError(path, value, "must be true or false")
        return value

    return _spec(default, check, doc=doc, allowed="true or false")


def choice(default: Any, kind: Any, *, doc: str) -> Any:
    """A field whose allowed values are the members of the ``Literal`` type ``kind``."""
    options = typing.get_args(kind)

    def check(value: Any, path: str) -> str:
        if value not in options:
            hint = did_you_mean(value, options) if isinstance(value, str) else ""
            raise ConfigError(path, value, f"must be one of {list(options)}{hint}")
        return value

    return _spec(default, check, doc=doc, allowed=" | ".join(options))


def xy(default: Any = dataclasses.MISSING, *, doc: str) -> Any:
    what = f"a list of two finite numbers [x, y], each in [-{MAX_COORDINATE_M:g}, {MAX_COORDINATE_M:g}] [m]"

    def check(value: Any, path: str) -> tuple[float, float]:
        if not isinstance(value, list | tuple | np.ndarray) or len(value) != 2:
            raise ConfigError(path, value, f"must be {what}")
        pair = tuple(_number(v, path, what) for v in value)
        if any(abs(v) > MAX_COORDINATE_M for v in pair):
            raise ConfigError(path, value, f"must be {what}")
        return pair

    return _spec(default, check, doc=doc, allowed=what, unit="m")


def name_text(default: Any = dataclasses.MISSING, *, doc: str) -> Any:
    what = (
        "a name of letters, digits, '_', '.', '-' (no spaces), starting with a letter or digit, "
        "at most 100 characters"
    )

    def check(value: Any, path: str) -> str:
        if not isinstance(value, str) or not NAME_PATTERN.fullmatch(value):
            raise ConfigError(path, value, f"must be {what}")
        return value

    return _spec(default, check, doc=doc, allowed=what)


def path_text(default: Any = dataclasses.MISSING, *, doc: str) -> Any:
    what = (
        "a relative file path inside the run folder ending in .mp4, like 'videos/run.mp4' "
        "(no '..', no absolute path; empty for video.mp4; use --video to write elsewhere)"
    )

    def check(value: Any, path: str) -> str:
        if value == "":
            return value
        parts = value.split("/") if isinstance(value, str) else []
        if (
            not parts
            or not value.endswith(".mp4")
            or value.startswith("/")
            or any(p in ("", ".", "..") for p in parts)
            or not all(c.isprintable() and c != "\\" for c in value)
            or len(value) > 255
        ):
            raise ConfigError(path, value, f"must be {what}")
        return value

    return _spec(default, check, doc=doc, allowed=what)


def _spec(
    default: Any, check: typing.Callable[[Any, str], Any], *, doc: str, allowed: str, unit: str = ""
) -> Any:
    """A field with its check, its one-line description, allowed values and unit (the README's
    YAML reference is generated from these)."""
    return field(default=default, metadata={"check": check, "doc": doc, "allowed": allowed, "unit": unit})


def section(default_factory: Any = None, *, doc: str) -> Any:
    meta = {"doc": doc}
    if default_factory is None:
        return field(metadata=meta)
    return field(default_factory=default_factory, metadata=meta)


SUGGESTION_CUTOFF = 0.6
"""Similarity (difflib ratio) above which a known name is suggested for a misspelt one [-]."""


def did_you_mean(word: str, options: typing.Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest option, or an empty string."""
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=SUGGESTION_CUTOFF)
    return f" (did you mean {close[0]!r}?)" if close else ""


def reject_unknown_keys(data: dict[str, Any], allowed: typing.Iterable[str], path: str = "") -> None:
    """Raise ConfigError at ``path.key`` for the first key of ``data`` not in ``allowed``."""
    allowed = list(allowed)
    for key in data:
        if key not in allowed:
            raise ConfigError(
                f"{path}.{key}" if path else str(key),
                data[key],
                f"unknown key; allowed: {allowed}{did_you_mean(str(key), allowed)}",
            )


@functools.cache
def type_hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


class Section:
    """A scenario section that checks every field on construction.

    Each scalar field carries its check (:func:`num`, :func:`choice`, ...), each nested section must
    be an instance of its class, so ``dataclasses.replace`` can no more build an invalid
    scenario than the YAML loader can. Every section class sits at one place in a scenario,
    :attr:`PATH`, so its errors name the dotted field (``robot.speed``) however it was built;
    :meth:`_validate` holds a section's checks across fields.
    """

    PATH: typing.ClassVar[str] = ""
    """Where the section sits in a scenario (``robot.start``); empty for the scenario itself."""

    def __post_init__(self) -> None:
        try:
            self._check_fields()
            self._validate()
        except ConfigError as err:
            raise err.prefixed(self.PATH) from None

    def _check_fields(self) -> None:
        hints = type_hints(type(self))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            check = f.metadata.get("check")
            if check is not None:
                object.__setattr__(self, f.name, check(value, f.name))
                continue
            kind = hints[f.name]
            if dataclasses.is_dataclass(kind) and not isinstance(value, kind):
                raise ConfigError(f.name, value, f"must be a {kind.__name__} section")

    def _validate(self) -> None:
        """Checks that involve several fields (none by default)."""
