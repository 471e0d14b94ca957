"""Ctrl-C and SIGTERM for long commands: the first stops the work cleanly, a second exits at once.

The first signal raises :class:`KeyboardInterrupt` in the main thread, so the command can
stop its workers and save what has finished; from then on a second Ctrl-C or SIGTERM ends
the process at once (exit 130, one line, no traceback), for a user who does not want to
wait for the save. Worker processes are started with SIGINT ignored
(:func:`ignoring_interrupts`): a Ctrl-C in the terminal reaches the whole process group,
and only the parent is to act on it.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from contextlib import contextmanager

from geofence_mujoco.errors import EXIT_INTERRUPTED

SIGNALS = (signal.SIGINT, signal.SIGTERM)
AGAIN_MESSAGE = b"interrupted again: exiting now\n"


def _exit_now(_signum: int, _frame: object) -> None:
    os.write(2, AGAIN_MESSAGE)
    os._exit(EXIT_INTERRUPTED)


def _first_interrupt(signum: int, _frame: object) -> None:
    for sig in SIGNALS:
        signal.signal(sig, _exit_now)
    raise KeyboardInterrupt("SIGTERM" if signum == signal.SIGTERM else "")


@contextmanager
def interruptible() -> Iterator[None]:
    """Inside the block the first SIGINT or SIGTERM raises KeyboardInterrupt, a second exits at
    once; the previous handlers come back afterwards (main thread only; elsewhere a no-op)."""
    with _handlers(dict.fromkeys(SIGNALS, _first_interrupt)):
        yield


@contextmanager
def ignoring_interrupts() -> Iterator[None]:
    """Ignore SIGINT while the block starts processes, so they are born ignoring it.

    A child that starts with SIGINT ignored keeps it so (Python installs its KeyboardInterrupt
    handler only where SIGINT is not ignored), which closes the window before a pool
    initializer runs. Starting a pool takes milliseconds here; the workers' imports happen
    after the block.
    """
    with _handlers({signal.SIGINT: signal.SIG_IGN}):
        yield


@contextmanager
def _handlers(handlers: dict) -> Iterator[None]:
    """Install ``handlers`` (signal -> handler) for the block and restore the previous ones;
    a no-op outside the main thread, where Python cannot set handlers."""
    try:
        previous = {sig: signal.signal(sig, handler) for sig, handler in handlers.items()}
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        for sig, handler in previous.items():
            if handler is not None:
                signal.signal(sig, handler)
