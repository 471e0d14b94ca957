"""The flags several commands share, each defined once with one help text.

A command adds the ones it takes; the words that differ between commands (the file a
``--set`` edits, the default folder of ``--out``) are arguments, the rest of each help text is
fixed here.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_source(parser: argparse.ArgumentParser, metavar: str, what: str) -> None:
    """The input file, the positional argument of every command (``args.source``)."""
    parser.add_argument("source", metavar=metavar, type=Path, help=what)


def add_set(parser: argparse.ArgumentParser, example: str) -> None:
    """``--set KEY=VALUE`` (repeatable): change a value of the input file (``args.overrides``)."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"override a value of the input file, e.g. --set {example} (repeatable)",
    )


def add_debug(parser: argparse.ArgumentParser) -> None:
    """``--debug``: print the traceback before the one-line message of an error."""
    parser.add_argument("--debug", action="store_true", help="print the traceback of an error")


def add_out(parser: argparse.ArgumentParser, default: str, *, as_path: bool = False) -> None:
    """``--out DIR``: the output folder, new or one this tool wrote before (``args.out``)."""
    parser.add_argument(
        "--out",
        type=Path if as_path else None,
        default=None,
        metavar="DIR",
        help=f"output folder to create, or one this tool wrote before (default {default})",
    )


def add_workers(parser: argparse.ArgumentParser, what: str) -> None:
    """``--workers N``: how many processes do the command's parallel work (``args.workers``)."""
    parser.add_argument(
        "--workers", type=int, default=None, help=f"worker processes ({what}; default: all cores)"
    )


def add_scheduler(parser: argparse.ArgumentParser, default: str) -> None:
    """``--scheduler ADDRESS``: the Dask scheduler to run on (``args.scheduler``)."""
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help=f"Dask scheduler address to run on, e.g. tcp://10.0.0.5:8786 (default: {default})",
    )


def add_progress(parser: argparse.ArgumentParser) -> None:
    """``--progress`` / ``--no-progress`` (``args.progress``: True, False, or None for "when
    stderr is a terminal")."""
    bar = parser.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress", dest="progress", action="store_const", const=True, help="always show progress bars"
    )
    bar.add_argument(
        "--no-progress",
        dest="progress",
        action="store_const",
        const=False,
        help="never show progress bars (default: show them when stderr is a terminal)",
    )


def add_video(parser: argparse.ArgumentParser) -> None:
    """``--no-video`` and ``--video PATH`` (``args.no_video``, ``args.video``)."""
    parser.add_argument("--no-video", action="store_true", help="skip the MP4")
    parser.add_argument("--video", type=Path, default=None, help="write the MP4 here (any folder)")
