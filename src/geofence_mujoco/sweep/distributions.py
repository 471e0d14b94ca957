"""Random values of one scenario key, drawn per run: ``uniform``, ``integers`` or ``choice``.

In the sweep file: ``{uniform: [lo, hi]}`` (a float, lo <= x < hi), ``{integers: [lo, hi]}``
(an integer, both ends included) or ``{choice: [a, b, ...]}`` (one of the listed values,
equally likely). Each run draws from its own numpy generator (see
:mod:`geofence_mujoco.sweep.plan`), so the draws do not depend on run order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from geofence_mujoco.errors import ConfigError
from geofence_mujoco.sweep.keys import did_you_mean

KINDS = ("uniform", "integers", "choice")
HELP = (
    "must be {uniform: [lo, hi]} (lo < hi), {integers: [lo, hi]} (integers, lo <= hi, both included) "
    "or {choice: [a, b, ...]} (a non-empty list)"
)


@dataclass(frozen=True)
class Distribution:
    """How one key is drawn.

    Attributes:
        key: the dotted scenario key.
        kind: one of :data:`KINDS`.
        params: (lo, hi) for uniform and integers; the values for choice.
    """

    key: str
    kind: str
    params: tuple[Any, ...]

    def __post_init__(self) -> None:
        where, shown = f"random.{self.key}", {self.kind: list(self.params)}
        if self.kind not in KINDS:
            raise ConfigError(where, shown, HELP + did_you_mean(self.kind, KINDS))
        if self.kind == "choice":
            if not self.params:
                raise ConfigError(where, shown, HELP)
            return
        if len(self.params) != 2:
            raise ConfigError(where, shown, HELP)
        lo, hi = self.params
        if self.kind == "uniform":
            ok = all(_real(v) and math.isfinite(v) for v in (lo, hi)) and lo < hi
        else:
            ok = all(isinstance(v, int) and not isinstance(v, bool) for v in (lo, hi)) and lo <= hi
        if not ok:
            raise ConfigError(where, shown, HELP)

    def draw(self, rng: np.random.Generator) -> Any:
        """One value, as a plain Python object."""
        if self.kind == "uniform":
            lo, hi = self.params
            return float(rng.uniform(lo, hi))
        if self.kind == "integers":
            lo, hi = self.params
            return int(rng.integers(lo, hi, endpoint=True))
        return self.params[int(rng.integers(len(self.params)))]


def parse_distribution(key: str, value: Any) -> Distribution:
    """A distribution from its YAML mapping ``{kind: params}``."""
    if not isinstance(value, dict) or len(value) != 1:
        raise ConfigError(f"random.{key}", value, HELP)
    ((kind, params),) = value.items()
    if not isinstance(params, list):
        raise ConfigError(f"random.{key}", value, HELP)
    return Distribution(key, str(kind), tuple(params))


def _real(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)
