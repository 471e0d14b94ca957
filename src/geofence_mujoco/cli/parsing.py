"""The argument parser of every command: a bad command line is one line and exit 2."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from geofence_mujoco.errors import UsageError, report_failure


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one-line :class:`UsageError` (exit 2), not usage dumps."""

    def error(self, message: str) -> None:
        raise UsageError(f"{self.prog}: {message} (see '{self.prog} --help')")


def parse_or_exit_code(parser: argparse.ArgumentParser, argv: Sequence[str]) -> argparse.Namespace | int:
    """The parsed arguments, or the exit code to return: 0 after ``--help``, 2 (with the one-line
    message printed) for a bad command line."""
    try:
        return parser.parse_args(argv)
    except SystemExit as exit_:  # --help
        return int(exit_.code or 0)
    except UsageError as err:
        return report_failure(err)
