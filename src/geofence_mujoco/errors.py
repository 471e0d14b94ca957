"""Exception hierarchy and the one exit-code table of every command.

Every message names the offending parameter and what is allowed, on one line, with the
offending value shortened (:func:`shorten`) so that a hostile input cannot flood the
terminal.
"""

from __future__ import annotations

import reprlib
import sys
import traceback
from typing import NamedTuple, TextIO

EXIT_OK = 0
EXIT_BREACH_OR_INFEASIBLE = 1
EXIT_INVALID_INPUT = 2
EXIT_SIMULATION_ERROR = 3
EXIT_INTERRUPTED = 130  # 128 + SIGINT, the shell convention

EXIT_CODES: dict[int, str] = {
    EXIT_OK: "success (every run stayed inside the fence)",
    EXIT_BREACH_OR_INFEASIBLE: "the run, check or sweep completed, but the fence was breached or the start "
    "is infeasible",
    EXIT_INVALID_INPUT: "invalid input, including a bad command line and an output path that must not or "
    "cannot be written: nothing is written",
    EXIT_SIMULATION_ERROR: "the simulation diverged or MuJoCo warned (the run folder records it in "
    "`summary.json`: `status`, `warnings`, `error`), rendering failed, or an unexpected error (a bug)",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C or SIGTERM); no half-written run folder is left, a sweep resumes",
}
"""The one exit-code table of every command (the README's table is generated from it)."""

MAX_VALUE_CHARS = 100
"""Longest rendering of an offending value inside a message [characters]."""
MAX_MESSAGE_CHARS = 400
"""Longest message line a command prints [characters]."""

_REPR = reprlib.Repr()
_REPR.maxlevel = 3
_REPR.maxdict = _REPR.maxlist = _REPR.maxtuple = _REPR.maxset = 6
_REPR.maxstring = _REPR.maxother = MAX_VALUE_CHARS
_REPR.maxlong = 40


def shorten(value: object, limit: int = MAX_VALUE_CHARS) -> str:
    """``repr(value)`` bounded in size and work (nested and long values are elided)."""
    try:
        text = _REPR.repr(value)
    except Exception:  # a repr that fails must not hide the message it belongs to
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def plural(count: int, noun: str) -> str:
    """``1 heading``, ``2 headings``."""
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


def one_line(text: str, limit: int = MAX_MESSAGE_CHARS) -> str:
    """``text`` on one line (whitespace runs collapsed), cut to ``limit`` characters."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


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
        super().__init__(f"{one_line(field, MAX_VALUE_CHARS)} = {shorten(value)}: {allowed}")

    def prefixed(self, prefix: str) -> ConfigError:
        """Return the same error with ``prefix.`` put before the field name."""
        return type(self)(f"{prefix}.{self.field}" if prefix else self.field, self.value, self.allowed)


class ModelError(GeofenceError, ValueError):
    """A mathematical or model object got numbers it cannot use (maths and model layers).

    It names the quantity in the maths layer's own words (``kappa``, ``fence.radius``), never
    a scenario field; the scenario layer turns it into a :class:`ConfigError` that names the
    field (:func:`geofence_mujoco.config.schema.config_error`).

    Attributes:
        quantity: the offending quantity, in the raising class's terms, or None.
        value: its value.
        reason: what is wrong or allowed, in words.
    """

    def __init__(self, reason: str, *, quantity: str | None = None, value: object = None) -> None:
        self.quantity = quantity
        self.value = value
        self.reason = reason
        super().__init__(reason if quantity is None else f"{quantity} = {shorten(value)}: {reason}")


class GeometryError(ModelError):
    """The orbit and fence circles are not a pair the controller can handle."""


class OutputError(ConfigError):
    """An output path must not or cannot be written (exit 2, like any invalid input)."""


class UsageError(GeofenceError):
    """The command line itself is wrong (unknown option, conflicting flags): exit 2."""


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


class InterruptedCommandError(GeofenceError):
    """A command stopped on Ctrl-C or SIGTERM (exit 130); the message says what was kept."""


class Judged(NamedTuple):
    """What a completed command judged: the runs whose outcome decides its exit code.

    Attributes:
        n_runs: runs judged [-].
        n_breached: judged runs that left the fence, or starts found infeasible [-].
        n_failed: judged runs stopped early by a simulation error [-].
    """

    n_runs: int
    n_breached: int = 0
    n_failed: int = 0


def judged_exit_code(judged: Judged) -> int:
    """The exit code of a completed command: 3 when a judged run failed, else 1 when one breached
    the fence (or a start is infeasible), else 0. Every command decides its code here."""
    if judged.n_failed:
        return EXIT_SIMULATION_ERROR
    return EXIT_BREACH_OR_INFEASIBLE if judged.n_breached else EXIT_OK


def run_exit_code(*, finished: bool, contained: bool) -> int:
    """The exit code of one run: 3 when the loop stopped early, else 1 for a breach, else 0."""
    return judged_exit_code(Judged(1, n_breached=int(not contained), n_failed=int(not finished)))


def exit_code_for(err: BaseException) -> int:
    """The exit code of a command that stopped with ``err`` (see the EXIT_* constants)."""
    if isinstance(err, KeyboardInterrupt | InterruptedCommandError):
        return EXIT_INTERRUPTED
    if isinstance(err, ConfigError | ModelError | UsageError):
        return EXIT_INVALID_INPUT
    if isinstance(err, InfeasibleStartError):
        return EXIT_BREACH_OR_INFEASIBLE
    return EXIT_SIMULATION_ERROR


def report_failure(
    err: BaseException, *, source: str | None = None, debug: bool = False, stream: TextIO | None = None
) -> int:
    """Print the one-line message of ``err`` (the traceback first if ``debug``); return its exit code.

    Args:
        err: what stopped the command.
        source: the input file, named in messages about invalid input.
        debug: print the traceback too (``--debug``, for bug reports).
        stream: where to print (default stderr).
    """
    stream = sys.stderr if stream is None else stream
    if isinstance(err, KeyboardInterrupt):
        text = f"interrupted ({err})" if str(err) else "interrupted"
    elif isinstance(err, InterruptedCommandError):
        text = f"interrupted: {err}"
    elif isinstance(err, ConfigError | ModelError):
        text = f"error: {source}: {err}" if source else f"error: {err}"
    elif isinstance(err, UsageError):
        text = f"error: {err}"
    elif isinstance(err, InfeasibleStartError):
        text = f"infeasible start: {err}"
    elif isinstance(err, SimulationError):
        text = f"simulation error: {err}"
    elif isinstance(err, RenderError):
        text = f"video error: {str(err).strip().splitlines()[0] if str(err).strip() else err!r}"
        text += " (the run folder was not written)"
    else:
        text = (
            f"error: unexpected {type(err).__name__}: {err} (this is a bug; rerun with --debug "
            "for the traceback and report it)"
        )
    if debug:
        traceback.print_exception(err, file=stream)
    print(one_line(text), file=stream)
    return exit_code_for(err)
