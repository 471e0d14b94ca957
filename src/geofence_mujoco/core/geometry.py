"""Two circles, their standard form and the Möbius map that makes them concentric.

Pure numpy. Positions are complex numbers ``x + 1j*y`` in metres (world frame) or in
units of the orbit radius (standard frame of Theorem ``thm_main_theorem``).

References (labels of Singh & Jain, "Möbius Transformation-Based Circular Motion Control
for Unicycle Robots in Nonconcentric Circular Geofences"):

* Remark ``remark_coordinate_transformation``: general position -> |z| = 1, |z - lambda| = mu.
* ``mobius_roots``: lambda alpha^2 + (lambda^2 - mu^2 + 1) alpha + lambda = 0.
* ``alpha_s`` / ``alpha_l``: the roots of smaller / larger magnitude.
* ``position_trnsformed_plane``: rho = alpha (r + alpha) / (1 + alpha r).
* ``inverse_position_in_actual_plane``: r = (alpha^2 - rho) / (alpha (rho - 1)).
* ``circle_images``: |w| = |alpha| and |w| = |(lambda + alpha) / mu|.
* ``delta_transformed``: the width delta_T of the concentric annulus.
"""

from __future__ import annotations

import cmath
import enum
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Literal, NamedTuple, get_args

import numpy as np

from geofence_mujoco.errors import GeometryError, ModelError

CONCENTRIC_TOL = 1e-6
"""Smallest centre offset lambda (in orbit radii) treated as non-concentric [-]. Below it the
quadratic ``mobius_roots`` degenerates (alpha_s -> 0) and the map collapses to a point."""

TOUCH_TOL = 1e-9
"""Relative tolerance under which two circles count as touching [-]."""

MIN_GAP_ORBIT_RADII = 1e-3
"""Smallest gap between fence and orbit (R_f - r_d - |c_f - c_d| in Case I) in orbit radii
[-]. Below it delta_T is so thin that the barrier gain kappa / delta_T^2 explodes: on Example 1
a gap of 1e-4 drove |E| to 244 delta_T and omega to 3e5 rad/s at 100 Hz; 1e-3 ran cleanly."""

MIN_GAP_OVER_EXTENT = 1e-9
"""Smallest gap relative to the largest coordinate magnitude of the circles [-]. Doubles
resolve 2.2e-16 of a coordinate, so the gap is then resolved to better than 1 part in 4e6;
a 1e15 m offset of Example 1 (gap 0.08 m) resolves it to 0.2 m and turns containment into
a breach."""

Root = Literal["small", "large"]
ROOTS: tuple[Root, ...] = get_args(Root)


class Enclosure(enum.Enum):
    """Which circle lies inside the other (proof of ``thm_mapping of regions between circles``)."""

    FENCE_ENCLOSES_ORBIT = "fence_encloses_orbit"  # Case I: mu > 1 + |lambda|
    ORBIT_ENCLOSES_FENCE = "orbit_encloses_fence"  # Case II: mu < 1 - |lambda|


@dataclass(frozen=True)
class Circle:
    """A circle in the world frame.

    Attributes:
        center_xy_m: centre (x, y) [m].
        radius_m: radius [m], finite and > 0.
    """

    center_xy_m: tuple[float, float]
    radius_m: float

    def __post_init__(self) -> None:
        if len(self.center_xy_m) != 2 or not all(math.isfinite(c) for c in self.center_xy_m):
            raise ModelError(
                "must be two finite numbers [x, y]", quantity="center", value=list(self.center_xy_m)
            )
        if not (math.isfinite(self.radius_m) and self.radius_m > 0.0):
            raise ModelError("must be a finite number > 0 [m]", quantity="radius", value=self.radius_m)
        object.__setattr__(self, "center_xy_m", tuple(float(c) for c in self.center_xy_m))
        object.__setattr__(self, "radius_m", float(self.radius_m))

    @property
    def center(self) -> complex:
        """Centre as a complex number [m]."""
        return complex(*self.center_xy_m)

    def shrunk(self, margin_m: float) -> Circle:
        """The concentric circle ``margin_m`` smaller in radius."""
        return Circle(self.center_xy_m, self.radius_m - margin_m)

    def margin(self, z: complex | np.ndarray) -> float | np.ndarray:
        """Signed distance to the circle, positive inside: R - |z - c| [m]."""
        return self.radius_m - np.abs(z - self.center)

    def points(self, n: int = 256) -> np.ndarray:
        """``n`` points on the circle as complex numbers [m], for plotting and rendering."""
        angle_rad = np.linspace(0.0, 2.0 * np.pi, n)
        return self.center + self.radius_m * np.exp(1j * angle_rad)


@dataclass(frozen=True)
class StandardFrame:
    """Similarity z~ = e^{-i phi0} (z - c_d) / r_d (Remark ``remark_coordinate_transformation``).

    It puts the orbit on the unit circle and the fence centre on the positive real axis at
    lambda = |c_f - c_d| / r_d. Headings shift by -phi0, speeds divide by r_d and turn rates
    are unchanged (time is not rescaled).
    """

    origin: complex
    scale_m: float
    rotation_rad: float

    @classmethod
    def from_circles(cls, orbit: Circle, fence: Circle) -> StandardFrame:
        """The frame in which ``orbit`` is |z| = 1 and ``fence`` is centred on the real axis."""
        offset = fence.center - orbit.center
        rotation_rad = cmath.phase(offset) if abs(offset) > 0.0 else 0.0
        return cls(orbit.center, orbit.radius_m, rotation_rad)

    @cached_property
    def to_standard_factor(self) -> complex:
        """e^{-i phi0} / r_d: what :meth:`to_standard` multiplies (z - c_d) by [1/m]."""
        return cmath.exp(-1j * self.rotation_rad) / self.scale_m

    def to_standard(self, z: complex | np.ndarray) -> complex | np.ndarray:
        """World position [m] -> standard position [orbit radii]."""
        return (z - self.origin) * self.to_standard_factor

    def from_standard(self, z_std: complex | np.ndarray) -> complex | np.ndarray:
        """Standard position [orbit radii] -> world position [m]."""
        return z_std / self.to_standard_factor + self.origin

    def heading_to_standard(self, heading_rad: float | np.ndarray) -> float | np.ndarray:
        """World heading -> standard heading [rad]."""
        return heading_rad - self.rotation_rad


class Roots(NamedTuple):
    """The two real roots of ``mobius_roots``; their product is 1 (Corollary a)."""

    alpha_s: float
    alpha_l: float


def mobius_roots(lam: float, mu: float) -> Roots:
    """Solve lambda alpha^2 + (lambda^2 - mu^2 + 1) alpha + lambda = 0 (eq. ``mobius_roots``).

    Uses the normalised form alpha^2 + b alpha + 1 = 0 (``mobius_rrot_normalized``) and the
    cancellation-free quadratic formula; the smaller root is the reciprocal of the larger.

    Raises:
        GeometryError: lambda == 0 (concentric) or the roots are not real and distinct
            (the circles touch or intersect).
    """
    if abs(lam) < CONCENTRIC_TOL:
        raise GeometryError(
            "the fence and orbit are concentric; the Möbius map needs their centres "
            f"at least {CONCENTRIC_TOL:g} orbit radii apart",
            quantity="fence.center",
            value=lam,
        )
    b = (lam * lam - mu * mu + 1.0) / lam
    disc = b * b - 4.0
    if disc <= 0.0:
        raise GeometryError("circles touch or intersect", quantity="circles", value={"lambda": lam, "mu": mu})
    big = -(b + math.copysign(math.sqrt(disc), b)) / 2.0
    return Roots(alpha_s=1.0 / big, alpha_l=big)


def classify(lam: float, mu: float) -> Enclosure:
    """Which circle encloses the other, or a GeometryError naming the configuration."""
    scale = 1.0 + abs(lam) + mu
    outer_gap = mu - (1.0 + abs(lam))
    inner_gap = (1.0 - abs(lam)) - mu
    if abs(outer_gap) <= TOUCH_TOL * scale or abs(inner_gap) <= TOUCH_TOL * scale:
        raise GeometryError(
            "the fence touches the orbit; it must enclose the orbit with a gap "
            "(fence radius > orbit radius + centre distance)",
            quantity="fence",
            value={"lambda": lam, "mu": mu},
        )
    if abs(lam) > 1.0 + mu:
        raise GeometryError(
            "the fence and orbit are disjoint; the fence must enclose the orbit",
            quantity="fence",
            value={"lambda": lam, "mu": mu},
        )
    if outer_gap > 0.0:
        return Enclosure.FENCE_ENCLOSES_ORBIT
    if inner_gap > 0.0:
        return Enclosure.ORBIT_ENCLOSES_FENCE
    raise GeometryError(
        "the fence intersects the orbit; it must enclose the orbit "
        "(fence radius > orbit radius + centre distance)",
        quantity="fence",
        value={"lambda": lam, "mu": mu},
    )


def check_resolution(orbit: Circle, fence: Circle, enclosure: Enclosure) -> None:
    """Refuse a gap too thin for the controller or for double precision.

    Raises:
        GeometryError: gap below :data:`MIN_GAP_ORBIT_RADII` orbit radii, or below
            :data:`MIN_GAP_OVER_EXTENT` of the coordinates' magnitude.
    """
    offset_m = abs(fence.center - orbit.center)
    if enclosure is Enclosure.FENCE_ENCLOSES_ORBIT:
        gap_m = fence.radius_m - orbit.radius_m - offset_m
    else:
        gap_m = orbit.radius_m - fence.radius_m - offset_m
    if gap_m < MIN_GAP_ORBIT_RADII * orbit.radius_m:
        raise GeometryError(
            f"leaves a gap of {gap_m:.3g} m between fence and orbit, below {MIN_GAP_ORBIT_RADII:g} "
            f"orbit radii ({MIN_GAP_ORBIT_RADII * orbit.radius_m:.3g} m): the barrier would be too thin "
            "to control; widen the gap",
            quantity="fence.radius",
            value=fence.radius_m,
        )
    extent_m = max(abs(c) for c in (*orbit.center_xy_m, *fence.center_xy_m)) + max(
        orbit.radius_m, fence.radius_m
    )
    if gap_m < MIN_GAP_OVER_EXTENT * extent_m:
        raise GeometryError(
            f"coordinates are too large for double precision at this gap (gap must be at least "
            f"{MIN_GAP_OVER_EXTENT:g} of the coordinates' magnitude); move the circles nearer the origin",
            quantity="circles",
            value={"gap_m": gap_m, "coordinates_up_to_m": extent_m},
        )


@dataclass(frozen=True)
class MobiusMap:
    """w = (z + alpha) / (z + 1/alpha) = alpha (z + alpha) / (1 + alpha z), in standard units."""

    alpha: float

    def forward(self, z: complex | np.ndarray) -> complex | np.ndarray:
        """rho = f(r) (eq. ``position_trnsformed_plane``)."""
        a = self.alpha
        return a * (z + a) / (1.0 + a * z)

    def inverse(self, w: complex | np.ndarray) -> complex | np.ndarray:
        """r = f^{-1}(rho) (eq. ``inverse_position_in_actual_plane``)."""
        a = self.alpha
        return (a * a - w) / (a * (w - 1.0))

    def derivative(self, z: complex | np.ndarray) -> complex | np.ndarray:
        """f'(z) = alpha (1 - alpha^2) / (1 + alpha z)^2 (eq. ``rho_dot`` with r_dot = 1)."""
        a = self.alpha
        return a * (1.0 - a * a) / (1.0 + a * z) ** 2


@dataclass(frozen=True)
class GeofenceGeometry:
    """An orbit, a fence and a chosen root: the fixed part of the paper's construction.

    Attributes:
        orbit: desired circle C (world frame).
        fence: geofence C' (world frame), already shrunk by any fence margin.
        root: ``"small"`` for alpha_s (trajectory-constraining, P1) or ``"large"`` for
            alpha_l (obstacle-avoidance, P2).

    Raises:
        GeometryError: concentric, touching, intersecting or disjoint circles.
    """

    orbit: Circle
    fence: Circle
    root: Root = "small"

    def __post_init__(self) -> None:
        if self.root not in ROOTS:
            raise ModelError(f"must be one of {list(ROOTS)}", quantity="root", value=self.root)
        try:
            enclosure = classify(self.lam, self.mu)
            mobius_roots(self.lam, self.mu)
        except GeometryError as err:
            raise self._in_world_terms(err) from None
        check_resolution(self.orbit, self.fence, enclosure)

    def _in_world_terms(self, err: GeometryError) -> GeometryError:
        """``err`` (in the standard form's lambda and mu) restated with the circles as given."""
        fence, orbit = self.fence, self.orbit
        if err.quantity == "fence.center":
            return GeometryError(err.reason, quantity="fence.center", value=list(fence.center_xy_m))
        offset_m = abs(fence.center - orbit.center)
        gap_m = fence.radius_m - orbit.radius_m - offset_m
        return GeometryError(
            f"{err.reason.split(';')[0]}: the orbit has centre {list(orbit.center_xy_m)} and radius "
            f"{orbit.radius_m:g} m, {offset_m:.4g} m from the fence's centre, so the gap fence radius "
            f"- orbit radius - centre distance is {gap_m:.4g} m; the fence must enclose the orbit "
            "with a gap > 0",
            quantity="fence",
            value={"center": list(fence.center_xy_m), "radius": fence.radius_m},
        )

    def require_fence_encloses_orbit(self) -> None:
        """Raise GeometryError unless the fence encloses the orbit (what the controller needs)."""
        if self.enclosure is not Enclosure.FENCE_ENCLOSES_ORBIT:
            raise GeometryError(
                "lies inside the orbit (Case II of thm_mapping of regions between circles); "
                "this controller needs the fence to enclose the orbit",
                quantity="fence",
                value={"center": list(self.fence.center_xy_m), "radius": self.fence.radius_m},
            )

    @cached_property
    def frame(self) -> StandardFrame:
        """World <-> standard frame."""
        return StandardFrame.from_circles(self.orbit, self.fence)

    @cached_property
    def lam(self) -> float:
        """lambda: fence-centre offset in orbit radii (>= 0 in the standard frame)."""
        return abs(self.fence.center - self.orbit.center) / self.orbit.radius_m

    @cached_property
    def mu(self) -> float:
        """mu: fence radius in orbit radii."""
        return self.fence.radius_m / self.orbit.radius_m

    @cached_property
    def enclosure(self) -> Enclosure:
        """Case I (fence encloses orbit) or Case II (orbit encloses fence)."""
        return classify(self.lam, self.mu)

    @cached_property
    def roots(self) -> Roots:
        """alpha_s and alpha_l."""
        return mobius_roots(self.lam, self.mu)

    @cached_property
    def alpha(self) -> float:
        """The chosen root."""
        return self.roots.alpha_s if self.root == "small" else self.roots.alpha_l

    @cached_property
    def sign_delta(self) -> float:
        """sgn(Delta), Delta = 1/alpha - alpha (appears in ``e_gamma_final``)."""
        return math.copysign(1.0, 1.0 / self.alpha - self.alpha)

    @cached_property
    def mobius(self) -> MobiusMap:
        """The map f of eq. ``mobius_transformation`` with the chosen root."""
        return MobiusMap(self.alpha)

    @cached_property
    def orbit_image_radius(self) -> float:
        """|alpha|: radius of f(C) (eq. ``circle_images``)."""
        return abs(self.alpha)

    @cached_property
    def fence_image_radius(self) -> float:
        """|(lambda + alpha) / mu|: radius of f(C') (eq. ``circle_images``)."""
        return abs((self.lam + self.alpha) / self.mu)

    @cached_property
    def delta_T(self) -> float:
        """Uniform gap between the concentric images (eq. ``delta_transformed``)."""
        return abs(self.fence_image_radius - self.orbit_image_radius)

    def to_transformed(self, z_world: complex | np.ndarray) -> complex | np.ndarray:
        """World position [m] -> transformed-plane position rho."""
        return self.mobius.forward(self.frame.to_standard(z_world))

    def from_transformed(self, rho: complex | np.ndarray) -> complex | np.ndarray:
        """Transformed-plane position rho -> world position [m]."""
        return self.frame.from_standard(self.mobius.inverse(rho))
