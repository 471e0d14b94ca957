"""``geofence-mujoco``: the one front door, a parser with a subcommand per module of this package.

check, run, compare, view, sweep, map and identify share their flags (:mod:`.options`), run inside one
wrapper for failures and interrupts (:mod:`.guard`) and decide their exit code in one function
(:func:`geofence_mujoco.errors.judged_exit_code`); the table is
:data:`geofence_mujoco.errors.EXIT_CODES`. Every message is one line; ``--debug`` adds the
traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from geofence_mujoco import __version__
from geofence_mujoco.cli import check, compare, identify, run, sweep, view
from geofence_mujoco.cli import map as map_
from geofence_mujoco.cli.guard import guarded
from geofence_mujoco.cli.parsing import OneLineParser

SUBCOMMANDS = (check, run, compare, view, sweep, map_, identify)
"""The modules of the subcommands, in the order ``--help`` lists them."""


def parser() -> argparse.ArgumentParser:
    """The top-level parser: ``--version`` and one subparser per module of :data:`SUBCOMMANDS`."""
    top = OneLineParser(
        prog="geofence-mujoco",
        description="Möbius geofence controller on a unicycle / MuJoCo Khepera IV.",
        epilog="'geofence-mujoco COMMAND --help' describes a command and its flags.",
    )
    top.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = top.add_subparsers(dest="command", required=True, metavar="COMMAND", title="commands")
    for module in SUBCOMMANDS:
        module.add_parser(sub)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code (never raises).

    After MuJoCo's viewer has been open (``view``), the process ends here with the code
    (:func:`geofence_mujoco.viewer.session.exit_now`): a normal interpreter exit would segfault.
    """
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    code = guarded(parser(), argv)
    session = sys.modules.get("geofence_mujoco.viewer.session")
    if session is not None and session.VIEWER_OPENED:
        session.exit_now(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
