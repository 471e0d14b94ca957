"""The one wrapper every command runs in: how a failure or an interrupt ends a command.

A bad input is one line and exit 2, an infeasible start exit 1, a simulation error exit 3,
an unexpected error exit 3 with the "this is a bug" line, and Ctrl-C or SIGTERM one line and
exit 130 (a second one exits at once, :func:`geofence_mujoco.sweep.interrupts.interruptible`);
``--debug`` prints the traceback first. The table is :data:`geofence_mujoco.errors.EXIT_CODES`.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from geofence_mujoco.errors import EXIT_OK, InterruptedCommandError, report_failure
from geofence_mujoco.sweep.interrupts import interruptible


def guarded(parser: argparse.ArgumentParser, argv: Sequence[str]) -> int:
    """Parse ``argv`` and run the chosen command's handler; its exit code, never an exception.

    The handler is ``args.handler`` (set by each command's parser) and returns the exit code
    of a completed command (:func:`geofence_mujoco.errors.judged_exit_code`).
    """
    args = None
    with interruptible():
        try:
            args = parser.parse_args(argv)
            return args.handler(args)
        except SystemExit as exit_:  # --help, --version
            return exit_.code if isinstance(exit_.code, int) else EXIT_OK
        except BrokenPipeError:  # the reader of stdout went away (``| head``): nothing left to say
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return EXIT_OK
        except BaseException as err:
            source = None if args is None else str(args.source)
            return report_failure(err, source=source, debug=args is not None and args.debug)


@contextmanager
def on_interrupt(kept: str) -> Iterator[None]:
    """Inside the block, Ctrl-C or SIGTERM ends the command with "interrupted: ``kept``"."""
    try:
        yield
    except KeyboardInterrupt:
        raise InterruptedCommandError(kept) from None
