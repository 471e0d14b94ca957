"""The local sampled-data margin: the bounds taken over where the robot is while the margin matters.

Pure numpy. The global margin (``loop.robust.sampled_margin``) takes the law's rate bounds and
the map's Lipschitz constant over the whole barrier region |E| <= delta_T. They all grow with
q = |rho - 1|, the distance from the image of the point at infinity
(``core.bounds.pole_distance_bound``), and q ranges over a factor of up to
(1 + |alpha| + delta_T) / (||alpha| - 1| - delta_T) across that region. A start the global margin
refuses has |E(0)| within that margin of delta_T. It needs a margin only until |E| has fallen to
the level the global margin accepts, e_g = delta_T - Delta_global: from there on the run is
one the global margin covers. Until then it is near its start in position, where q can be far
smaller than its worst case.

:func:`local_margin` finds that stretch by a *nominal rollout*: the scenario's own closed loop
on the ideal unicycle (the paper's model, without the plant's lag), from the start, with the
robust layer's speed ramp, speed feedback, latency and wheel saturation, and no noise
(``assembly.nominal_path``). At each sample k it widens the
positions visited up to sample 1.5 k + 0.25 s / h (the band-time extension) into the region
R_k: every point within :data:`TUBE_M` plus one hold's travel of a sample position. q over R_k
is bounded exactly (:func:`pole_distance_over_disc`), and Delta_k is the margin with the bounds
over R_k. The start is accepted at the first k where |E_k| + Delta_k <= e_g, provided max |E|
over R_k's samples + Delta_k < delta_T.

What is a bound and what is not (docs/containment.md, "The local margin"):

* worst case: the rates and the Lipschitz constant over R_k, and the hold term over them;
* statistical: the noise term (3 sigma, as in the global margin);
* *neither*: the region itself. The true path leaves the nominal one under noise, lag and
  slip, and takes longer to fall. :data:`TUBE_M` and the band-time extension
  (:data:`BAND_TIME_FACTOR`, :data:`BAND_TIME_EXTRA_S`) are allowances for that, checked
  against the deviation measured on physics (``scripts/local_margin_tube.py``), not derived.
  The local margin is therefore a derived margin over a measured region, checked by physics
  runs, not a bound.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import NamedTuple

from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.errors import ModelError
from geofence_mujoco.loop.robust import MarginTerms

TUBE_M = 0.05
"""Widening of the nominal path into the local region [m]: an allowance for how far the true
path strays from the nominal one while the margin matters. Measured on physics with 2 mm /
0.5 deg noise: at most 0.018 m over the 57 evidence runs only the local margin accepts
(``scripts/local_margin_tube.py``, ``reports/local_margin_tube.json``); not a bound."""

BAND_TIME_FACTOR = 1.5
"""The region holds the nominal path for this many times its band time ... [-]."""

BAND_TIME_EXTRA_S = 0.25
"""... plus this long [s]: the true robot can take longer than the nominal one to fall to the
global margin's level, most after a launch from rest, and must stay inside the region until it
has (``scripts/local_margin_tube.py`` measures both times on physics). An allowance, not a bound."""

HORIZON_S = 30.0
"""Longest nominal rollout [s]: a start whose |E| has not fallen to the global margin's level by
then gets no local margin."""

NominalPath = Callable[[float], Iterator[tuple[float, float, float, float]]]
"""delta' -> the nominal loop's true pose at each sample, with the forward speed it then holds:
(x [m], y [m], heading [rad], speed [m/s]), one hold apart, for at most the horizon."""


@dataclass(frozen=True)
class Allowance:
    """The measured allowances that turn the nominal path into the local region (none is a bound)."""

    tube_m: float = TUBE_M
    band_time_factor: float = BAND_TIME_FACTOR
    band_time_extra_s: float = BAND_TIME_EXTRA_S

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tube_m) and self.tube_m >= 0.0):
            raise ModelError("must be a finite number >= 0 [m]", quantity="tube_m", value=self.tube_m)
        if not (math.isfinite(self.band_time_factor) and self.band_time_factor >= 1.0):
            # Below 1 the candidate exits k = floor((n - extra) / factor) would skip samples.
            raise ModelError(
                "must be a finite number >= 1", quantity="band_time_factor", value=self.band_time_factor
            )
        if not (math.isfinite(self.band_time_extra_s) and self.band_time_extra_s >= 0.0):
            raise ModelError(
                "must be a finite number >= 0 [s]", quantity="band_time_extra_s", value=self.band_time_extra_s
            )

    def to_dict(self) -> dict:
        """Plain data for reports."""
        return dataclasses.asdict(self)


DEFAULT_ALLOWANCE = Allowance()
"""The allowances ``controller.robust.local_margin`` uses."""

MAX_FIXED_POINT_ROUNDS = 4
"""Rollouts tried to make the law's barrier delta_T - Delta agree with the margin its own
rollout needs [-]."""


class LocalRegion(NamedTuple):
    """Where the nominal rollout of a start went while its margin mattered (``summary.robust``)."""

    pole_distance_max: float
    """max |rho - 1| over the region (standard units) [-]."""
    pole_distance_start: float
    """|rho - 1| at the start [-]."""
    pole_distance_whole: float
    """1 + |alpha| + delta_T: the global margin's q [-]."""
    band_time_s: float
    """Time of the exit sample k: the nominal |E| plus the local margin first at or below e_g [s]."""
    region_time_s: float
    """Time of the last sample the region holds, ceil(band_time_factor k + band_time_extra_s /
    h) holds after the start [s]."""
    path_length_m: float
    """Length of the nominal path from the start to that sample [m]."""
    peak_error_abs: float
    """max |E| at its samples (standard units) [-]."""
    level_error_abs: float
    """e_g = delta_T - Delta_global, the level it had to reach [-]."""
    tube_m: float
    """The widening of the path into the region [m]."""

    def to_dict(self) -> dict:
        """Plain data for ``summary.json`` and ``check --json``."""
        return self._asdict()


class LocalMargin(NamedTuple):
    """A start's local margin and the region it was taken over."""

    margin: MarginTerms
    region: LocalRegion


def pole_distance_over_disc(law: MobiusLaw, pole_distance: float, radius_m: float) -> float:
    """max |rho - 1| over the world disc of ``radius_m`` around a point where it is ``pole_distance``.

    rho - 1 = (alpha^2 - 1) / (1 + alpha z) in standard units (z in orbit radii), and over a
    disc of radius t about z, |1 + alpha z'| >= |1 + alpha z| - |alpha| t. So the bound is
    exact: q / (1 - |alpha| t q / |1 - alpha^2|), and inf where the disc reaches the pole.
    """
    a = abs(law.geometry.alpha)
    reach = a * (radius_m / law.geometry.orbit.radius_m) * pole_distance / abs(1.0 - a * a)
    return pole_distance / (1.0 - reach) if reach < 1.0 else math.inf


def local_margin(
    law: MobiusLaw,
    start_xy_m: tuple[float, float],
    nominal_path: NominalPath,
    margin_for: Callable[[float], MarginTerms],
    *,
    level_error_abs: float,
    hold_s: float,
    allowance: Allowance = DEFAULT_ALLOWANCE,
) -> LocalMargin | None:
    """The local margin of a start (module docstring), or None where it gives none.

    Args:
        law: the scenario's law (its geometry and delta_T; the barrier does not matter).
        start_xy_m: the start position (x, y) [m].
        nominal_path: the nominal loop from the start, under the law with a given barrier.
        margin_for: the sampled-data margin with its bounds over |rho - 1| <= q.
        level_error_abs: e_g, the |E| from which the global margin covers the run.
        hold_s: the control period [s].
        allowance: the tube and the band-time extension of the region.

    The law's barrier delta' = delta_T - Delta changes the rollout a little (through kappa and
    the knee of the capped gain), so the rollout is repeated with the barrier its own margin
    gives until the margin stops changing (at most :data:`MAX_FIXED_POINT_ROUNDS` rollouts);
    where the gain cap binds all through the band the second rollout repeats the first.
    """
    _, q_start = _error_and_pole_distance(law, *start_xy_m, 0.0)
    total = margin_for(pole_distance_over_disc(law, q_start, allowance.tube_m)).total
    for _ in range(MAX_FIXED_POINT_ROUNDS):
        if total >= law.delta_T:
            return None
        found = _rollout(
            law, nominal_path(law.delta_T - total), margin_for, level_error_abs, hold_s, allowance
        )
        if found is None:
            return None
        if found.margin.total == total:
            return found
        total = found.margin.total
    return None


def _error_and_pole_distance(
    law: MobiusLaw, x_m: float, y_m: float, heading_rad: float
) -> tuple[float, float]:
    """(|E|, |rho - 1|) of a world pose."""
    state = law.transformed_state(x_m, y_m, heading_rad)
    return abs(complex(state.error)), abs(complex(state.rho) - 1.0)


def _rollout(
    law: MobiusLaw,
    path: Iterator[tuple[float, float, float, float]],
    margin_for: Callable[[float], MarginTerms],
    level: float,
    hold_s: float,
    allowance: Allowance,
) -> LocalMargin | None:
    """Follow one nominal path (module docstring); None where it leaves no room or never
    reaches ``level``.

    Sample k is a candidate exit once the path has been read to sample
    ceil(band_time_factor k + band_time_extra_s / h): the region of that candidate is the path
    up to there, and the margin is taken over it.
    """
    delta_T = law.delta_T
    tube_m = allowance.tube_m
    extra_steps = allowance.band_time_extra_s / hold_s
    errors: list[float] = []
    q_start = q_region = peak = path_m = 0.0
    last_candidate = -1
    for step, (x, y, heading, speed_mps) in enumerate(path):
        error, q = _error_and_pole_distance(law, x, y, heading)
        errors.append(error)
        q_start = q if step == 0 else q_start
        travel_m = abs(speed_mps) * hold_s
        # Every point within the tube plus this hold's travel of a sample.
        q_region = max(q_region, pole_distance_over_disc(law, q, tube_m + travel_m))
        peak = max(peak, error)
        candidate = math.floor((step - extra_steps) / allowance.band_time_factor)
        if candidate > last_candidate:
            last_candidate = candidate
            margin = margin_for(q_region)
            if peak + margin.total >= delta_T:
                return None
            if errors[candidate] + margin.total <= level:
                region = LocalRegion(
                    pole_distance_max=q_region,
                    pole_distance_start=q_start,
                    pole_distance_whole=1.0 + abs(law.geometry.alpha) + delta_T,
                    band_time_s=candidate * hold_s,
                    region_time_s=step * hold_s,
                    path_length_m=path_m,
                    peak_error_abs=peak,
                    level_error_abs=level,
                    tube_m=tube_m,
                )
                return LocalMargin(margin, region)
        path_m += travel_m
    return None
