"""Exception hierarchy: every message names the offending parameter and what is allowed."""

from __future__ import annotations


class GeofenceError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(GeofenceError, ValueError):
    """A user-supplied value is invalid.

    Attributes:
        field: dotted name of the offending field (``robot.speed``).
        value: the value that was given.
        allowed: what would have been accepted, in words.
    """

    def __init__(self, field: str, value: object, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r}: {allowed}")

    def prefixed(self, prefix: str) -> ConfigError:
        """Return the same error with ``prefix.`` put before the field name."""
        return ConfigError(f"{prefix}.{self.field}" if prefix else self.field, self.value, self.allowed)


class GeometryError(ConfigError):
    """The orbit and fence circles are not a pair the controller can handle."""


class InfeasibleStartError(GeofenceError):
    """The start pose violates |E(0)| < delta_T (Remark "Feasible initial conditions")."""


class SimulationError(GeofenceError):
    """The simulation diverged or MuJoCo raised a warning; the run cannot be trusted.

    Attributes:
        partial: what the loop had recorded before the failure (a ``LoopResult``), so that
            the run folder can still show it; None if nothing was recorded.
    """

    def __init__(self, message: str, partial: object | None = None) -> None:
        super().__init__(message)
        self.partial = partial


class RenderError(GeofenceError, RuntimeError):
    """Rendering or encoding the video failed (a render worker's traceback is in the message)."""
