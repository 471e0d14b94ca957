"""Random start poses: a position in the fence disc or an annulus, a heading in the window.

In the sweep file (section ``start``)::

    position: {region: disc, margin: 0.05}        # uniform by area, at least 5 cm from the fence
    position: {region: annulus, inner: 0.3, outer: 1.2}   # radii about the fence centre [m]
    position: fixed                               # the base scenario's x, y
    heading: feasible        # uniform inside the Möbius feasible window at the drawn position
    heading: uniform         # uniform over [-180, 180) deg
    heading: fixed           # the base scenario's heading
    redraw: 100              # with heading: feasible, redraw a position that has no feasible
                             # heading up to this many times (0: the sample is infeasible)

Positions are drawn uniformly by area. The feasible window is the set of headings with
|E(0)| < delta_T (:func:`geofence_mujoco.core.feasibility.heading_window`); its edges are kept
at a relative :data:`WINDOW_SHRINK` of its width, so rounding never lands a draw outside.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from geofence_mujoco.config.fields import did_you_mean, reject_unknown_keys
from geofence_mujoco.core.feasibility import HeadingWindow, wrap_angle
from geofence_mujoco.errors import ConfigError

REGIONS = ("fixed", "disc", "annulus")
HEADINGS = ("fixed", "uniform", "feasible")
WINDOW_SHRINK = 1e-9
"""Share of the feasible window's width kept clear of its two edges [-]."""
MAX_RIM_TRIES = 1000
"""Redraws allowed for a point that rounding put on or outside the fence [-]."""


@dataclass(frozen=True)
class StartSampler:
    """How each run's start pose is drawn.

    Attributes:
        region: where positions come from, one of :data:`REGIONS`.
        margin_m: ``disc``: distance kept from the fence [m].
        inner_m: ``annulus``: inner radius about the fence centre [m].
        outer_m: ``annulus``: outer radius about the fence centre [m].
        heading: how headings are drawn, one of :data:`HEADINGS`.
        redraw: ``feasible``: how many times a position without feasible heading is redrawn.
    """

    region: str = "fixed"
    margin_m: float = 0.0
    inner_m: float = 0.0
    outer_m: float = math.inf
    heading: str = "fixed"
    redraw: int = 0

    def __post_init__(self) -> None:
        if self.region not in REGIONS:
            raise ConfigError(
                "start.position.region",
                self.region,
                f"must be one of {list(REGIONS)}" + did_you_mean(str(self.region), REGIONS),
            )
        if self.heading not in HEADINGS:
            raise ConfigError(
                "start.heading",
                self.heading,
                f"must be one of {list(HEADINGS)}" + did_you_mean(str(self.heading), HEADINGS),
            )
        if not (_real(self.margin_m) and 0.0 <= self.margin_m < math.inf):
            raise ConfigError("start.position.margin", self.margin_m, "must be a finite number >= 0 [m]")
        if self.region == "annulus" and not (
            _real(self.inner_m) and _real(self.outer_m) and 0.0 <= self.inner_m < self.outer_m < math.inf
        ):
            raise ConfigError(
                "start.position",
                {"inner": self.inner_m, "outer": self.outer_m},
                "an annulus needs finite radii 0 <= inner < outer [m]",
            )
        if isinstance(self.redraw, bool) or not isinstance(self.redraw, int) or self.redraw < 0:
            raise ConfigError("start.redraw", self.redraw, "must be an integer >= 0")
        if self.redraw and (self.heading != "feasible" or self.region == "fixed"):
            raise ConfigError(
                "start.redraw", self.redraw, "needs heading: feasible and a random position region"
            )

    @property
    def draws_position(self) -> bool:
        """True if x, y are drawn (robot.start.x and .y then belong to the sampler)."""
        return self.region != "fixed"

    @property
    def draws_heading(self) -> bool:
        """True if the heading is drawn (robot.start.heading_deg belongs to the sampler)."""
        return self.heading != "fixed"

    def radii(self, fence_radius_m: float) -> tuple[float, float]:
        """(inner, outer) radii about the fence centre that positions are drawn from [m].

        Raises:
            ConfigError: the region does not fit inside this fence.
        """
        if self.region == "disc":
            if self.margin_m >= fence_radius_m:
                raise ConfigError(
                    "start.position.margin",
                    self.margin_m,
                    f"must be smaller than the fence radius {fence_radius_m:g} m",
                )
            return 0.0, fence_radius_m - self.margin_m
        if self.outer_m > fence_radius_m:
            raise ConfigError(
                "start.position.outer", self.outer_m, f"must be <= the fence radius {fence_radius_m:g} m"
            )
        return self.inner_m, self.outer_m


@dataclass(frozen=True)
class StartDraw:
    """One drawn start.

    Attributes:
        x_m: x of the start [m].
        y_m: y of the start [m].
        heading_deg: heading of the start [deg].
        redraws: positions rejected for having no feasible heading [-].
        infeasible: why no start could be drawn (no feasible heading left), else None.
    """

    x_m: float
    y_m: float
    heading_deg: float
    redraws: int = 0
    infeasible: str | None = None

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (self.x_m, self.y_m, self.heading_deg)) or self.redraws < 0:
            raise ValueError(f"invalid start draw {self}")


def parse_start(value: Any) -> StartSampler:
    """A sampler from the ``start`` section of a sweep file."""
    if value is None:
        return StartSampler()
    if not isinstance(value, dict):
        raise ConfigError("start", value, "must be a mapping with position, heading and redraw")
    reject_unknown_keys(value, ("position", "heading", "redraw"), "start")
    position = value.get("position", "fixed")
    if isinstance(position, str):
        position = {"region": position}
    if not isinstance(position, dict):
        raise ConfigError("start.position", position, "must be fixed, disc, or a mapping with region")
    names = {"region": "region", "margin": "margin_m", "inner": "inner_m", "outer": "outer_m"}
    reject_unknown_keys(position, names, "start.position")
    region = position.get("region", "disc")
    kwargs = {names[k]: v for k, v in position.items() if k != "region"}
    wanted = {"disc": {"margin_m"}, "annulus": {"inner_m", "outer_m"}, "fixed": set()}.get(region, set())
    extra = set(kwargs) - wanted
    if extra:
        raise ConfigError(
            "start.position", position, f"region {region!r} takes only {sorted(k[:-2] for k in wanted)}"
        )
    if region == "annulus" and "outer_m" not in kwargs:
        raise ConfigError("start.position.outer", None, "is required for an annulus [m]")
    return StartSampler(
        region=region, heading=value.get("heading", "fixed"), redraw=value.get("redraw", 0), **kwargs
    )


def draw_start(
    sampler: StartSampler,
    rng: np.random.Generator,
    fence_center_xy_m: tuple[float, float],
    fence_radius_m: float,
    base: tuple[float, float, float],
    window_at: Callable[[float, float], HeadingWindow],
) -> StartDraw:
    """Draw one start pose.

    Args:
        sampler: the ``start`` section.
        rng: this run's start generator.
        fence_center_xy_m: centre of the (true) fence [m].
        fence_radius_m: radius of the (true) fence [m].
        base: the base scenario's (x [m], y [m], heading [deg]), kept where nothing is drawn.
        window_at: the Möbius feasible window at a position.
    """
    x, y, heading_deg = base
    inner, outer = sampler.radii(fence_radius_m) if sampler.draws_position else (0.0, 0.0)
    redraws = 0
    while True:
        if sampler.draws_position:
            x, y = _position(rng, fence_center_xy_m, fence_radius_m, inner, outer)
        if sampler.heading == "uniform":
            heading_deg = float(rng.uniform(-180.0, 180.0))
        elif sampler.heading == "feasible":
            window = window_at(x, y)
            if window.width_rad <= 0.0:
                if redraws < sampler.redraw:
                    redraws += 1
                    continue
                return StartDraw(
                    x, y, heading_deg, redraws,
                    f"no feasible heading at ({x:.4f}, {y:.4f}) m"
                    + (f" after {redraws} redraws" if redraws else ""),
                )  # fmt: skip
            offset = (float(rng.random()) - 0.5) * window.width_rad * (1.0 - WINDOW_SHRINK)
            heading_deg = math.degrees(wrap_angle(window.best_heading_rad + offset))
        return StartDraw(x, y, heading_deg, redraws)


def _position(
    rng: np.random.Generator,
    center: tuple[float, float],
    fence_radius_m: float,
    inner_m: float,
    outer_m: float,
) -> tuple[float, float]:
    for _ in range(MAX_RIM_TRIES):
        radius = math.sqrt(inner_m**2 + float(rng.random()) * (outer_m**2 - inner_m**2))
        angle = float(rng.uniform(-math.pi, math.pi))
        x, y = center[0] + radius * math.cos(angle), center[1] + radius * math.sin(angle)
        if abs(complex(x, y) - complex(*center)) < fence_radius_m:
            return x, y
    raise ConfigError("start.position", {"outer": outer_m}, "draws keep landing on the fence; shrink it")


def _real(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)
