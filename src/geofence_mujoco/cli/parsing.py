"""The argument parser of every command: a bad command line is one line and exit 2."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from geofence_mujoco.errors import UsageError


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one-line :class:`UsageError` (exit 2), not usage dumps.

    Unknown arguments are refused by the parser that met them, so that a subcommand's message
    names the subcommand and its ``--help``.
    """

    def parse_known_args(
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        parsed, extras = super().parse_known_args(args, namespace)
        if extras:
            self.error(f"unrecognized arguments: {' '.join(extras)}")
        return parsed, extras

    def error(self, message: str) -> None:
        raise UsageError(f"{self.prog}: {message} (see '{self.prog} --help')")
