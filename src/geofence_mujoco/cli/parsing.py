"""The argument parser of every command: a bad command line is one line and exit 2."""

from __future__ import annotations

import argparse

from geofence_mujoco.errors import UsageError


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one-line :class:`UsageError` (exit 2), not usage dumps."""

    def error(self, message: str) -> None:
        raise UsageError(f"{self.prog}: {message} (see '{self.prog} --help')")
