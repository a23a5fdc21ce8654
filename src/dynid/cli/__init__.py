"""The ``dynid`` command line: a thin layer over the library.

Each subcommand lives in ``dynid.cli.<name>``, which defines ``register(subparsers)``; it is
imported only when its command is named, so ``dynid --help`` (which lists the commands from
:data:`COMMANDS`) stays fast. Any :class:`~dynid.exceptions.DynidError` becomes one line on
stderr and exit code 2 (``--debug`` shows the traceback instead).
"""

from __future__ import annotations

import argparse
import functools
import importlib
import os
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn

from dynid._version import __version__
from dynid.exceptions import DynidError, DynidWarning

__all__ = ["build_parser", "entry", "main"]

#: Subcommands (module ``dynid.cli.<name>``) in the order ``dynid --help`` lists them, with
#: the line it shows for each.
COMMANDS: dict[str, str] = {
    "paper": "reproduce the paper: filter errors and the arm4 identification table",
    "identify": "identify a URDF robot's inertial parameters (and friction) from joint logs",
    "predict": "predict a log's joint torques with a model (identified or not) and their errors",
    "gains": "identify drive gains [N·m/A] from logs with and without a known payload",
    "payload": "identify a payload's mass, centre of mass and inertia from logs of a known robot",
    "fleet": "identify many robots over many days on Dask (local workers or a cluster); drift",
    "benchmark": "Monte Carlo: an identification over N noise draws per method, on Dask",
    "simulate": "simulate a robot under PD control and write a log (CSV/NPZ) with ground truth",
    "excite": "design an excitation trajectory (optimised Fourier series within the limits)",
    "filters": "the paper's filter results: approximation errors, the sin(10 t) experiment",
    "view": "play a log's joint motion in meshcat (live, or as a self-contained HTML file)",
    "plot": "plot a log's joint waveforms (positions and torques)",
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser: every subcommand listed, or the subcommand ``only`` with its options."""
    parser = argparse.ArgumentParser(
        prog="dynid",
        description="Identify robot dynamic parameters from joint logs with regressive "
        "differential filters (Cedro & Janecki).",
    )
    parser.add_argument("--version", action="version", version=f"dynid {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    if only is None:
        # The listing (help, no command, an unknown one) needs no command's options: the
        # library behind them is not imported, so ``dynid --help`` starts light.
        for name, summary in COMMANDS.items():
            sub.add_parser(name, help=summary)
    else:
        importlib.import_module(f"dynid.cli.{only}").register(sub)
    return parser


def _command_name(argv: Sequence[str]) -> str | None:
    """The subcommand ``argv`` names, if its first word after the global flags is one."""
    for arg in argv:
        if not arg.startswith("-"):
            return arg if arg in COMMANDS else None
        if arg not in ("--debug",):  # --help, --version, an abbreviation: the full parser
            return None
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``dynid`` command line; return the exit code (0 ok, 2 bad input)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    # A named subcommand needs only its own parser (the other modules' imports are skipped);
    # anything else (help, an unknown name) gets the parser of every subcommand.
    parser = build_parser(_command_name(argv))
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    with warnings.catch_warnings():
        warnings.showwarning = functools.partial(_show_warning, args.command)
        return _run(args)


def entry() -> NoReturn:
    """The ``dynid`` console script and ``python -m dynid``: exit with the code of :func:`main`."""
    sys.exit(main())


def _show_warning(
    command: str, message: Warning | str, category: type[Warning], *_: object
) -> None:
    """Print dynid's own warnings on one line, like its errors; others as Python prints them."""
    if issubclass(category, DynidWarning):
        print(f"dynid {command}: warning: {message}", file=sys.stderr)
    else:
        print(f"{category.__name__}: {message}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args) or 0)
    except DynidError as err:
        if args.debug:
            raise
        print(f"dynid {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"dynid {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Output piped into a pager or `head` that closed early: not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    entry()
