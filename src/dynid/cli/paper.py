"""``dynid paper``: the paper's results end to end, with its published numbers side by side.

1. The four approximation errors of eq. (18) at ω = 10 rad/s (Harris, M = 100, n = 3) and the
   second derivative of a 16-bit sin(10 t) (the paper's difference-quotient and regressive-filter
   errors).
2. The arm4 identification: θ̂ of every derivative method — exact derivatives, regressive filters
   (Harris, automatic choice; rectangular, fixed), finite differences, Savitzky–Golay, Butterworth
   + differences — on the exact, the 16-bit-quantised and the quantised + noise (σ = 1 LSB) logs
   of two excitations (the paper's delayed steps; a band-limited multisine), next to the paper's
   three published estimates.

``--json FILE`` writes {theta_true, filter_errors, rows}, ``--plots DIR`` Fig. 1, Fig. 4 and the
parameter errors per method. ``--tune-baselines`` prints the sweep that fixed the Savitzky–Golay
and Butterworth settings. The library behind it is :func:`dynid.paper.run.run_paper`; the tables are
:mod:`dynid.paper.tables`.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Sequence
from pathlib import Path

from dynid._util.io import atomic_path
from dynid._util.optional import require
from dynid.cli import COMMANDS
from dynid.exceptions import InputError
from dynid.paper.experiments import DifferentiationExperiment
from dynid.paper.plots import write_paper_figures
from dynid.paper.run import LOGS, METHODS, PaperRow, run_paper, tune_baselines
from dynid.paper.tables import (
    TITLE,
    RowStream,
    format_filters,
    format_summary,
    format_table_intro,
    format_tuning,
    markdown_table,
)
from dynid.plots._figure import figure

__all__ = ["register", "run"]

#: Most worker processes by default: the rows of the automatic filter choice (six in the full
#: table) take most of the time, and each worker costs its own imports.
MAX_DEFAULT_JOBS = 6


def default_jobs() -> int:
    """Worker processes of ``dynid paper`` without ``--jobs``: one per usable CPU, at most 6."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, MAX_DEFAULT_JOBS))


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``paper`` subcommand to the ``dynid`` parser."""
    parser = subparsers.add_parser(
        "paper",
        help=COMMANDS["paper"],
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--json", metavar="FILE", help="write theta_true, filter_errors, rows")
    parser.add_argument(
        "--markdown", metavar="FILE", help="write the identification table as Markdown"
    )
    parser.add_argument(
        "--plots", metavar="DIR", help="write Fig. 1, Fig. 4 and the parameter errors into DIR"
    )
    parser.add_argument(
        "--excitation",
        choices=("steps", "fourier", "both"),
        default="both",
        help="which excitation to identify from (default: both)",
    )
    parser.add_argument(
        "--logs",
        default="exact,quantized,quantized+noise",
        metavar="LIST",
        help="comma-separated logs: exact, quantized, quantized+noise (default: all three)",
    )
    parser.add_argument(
        "--methods",
        default=None,
        metavar="LIST",
        help="comma-separated methods (default: all): exact-derivatives, regressive-harris, "
        "regressive-rectangular, finite-difference, savgol, butterworth",
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of the set-points and the noise (default: 0)"
    )
    parser.add_argument(
        "--start",
        type=float,
        default=1.3,
        metavar="FACTOR",
        help="the solver starts at FACTOR × θ on every parameter (default: 1.3, 30 %% off)",
    )
    parser.add_argument(
        "--quick", action="store_true", help="half-length logs (a smoke test, not the paper)"
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help=f"worker processes sharing out the rows; 1: none (default: one per CPU, at most "
        f"{MAX_DEFAULT_JOBS})",
    )
    parser.add_argument(
        "--tune-baselines",
        action="store_true",
        help="print the sweep behind the Savitzky-Golay and Butterworth settings, then stop",
    )
    parser.set_defaults(func=run)


def _parse_list(text: str | None, allowed: Sequence[str], what: str) -> tuple[str, ...]:
    if text is None:
        return tuple(allowed)
    items = tuple(s.strip() for s in text.split(",") if s.strip())
    bad = [s for s in items if s not in allowed]
    if bad or not items:
        raise InputError(
            f"--{what}: unknown {bad[0]!r}" if bad else f"--{what}: empty list",
        )
    return items


def _check_outputs(args: argparse.Namespace) -> tuple[Path | None, Path | None]:
    plots_dir = Path(args.plots) if args.plots else None
    if plots_dir is not None and plots_dir.exists() and not plots_dir.is_dir():
        raise InputError(f"--plots {plots_dir}: exists and is not a directory", file=str(plots_dir))
    if plots_dir is not None and not plots_dir.exists() and not plots_dir.parent.is_dir():
        raise InputError(
            f"--plots {plots_dir}: directory {plots_dir.parent} does not exist; create it first",
            file=str(plots_dir),
        )
    if plots_dir is not None:
        require(figure)  # without matplotlib, before the run rather than after it
    json_path = Path(args.json) if args.json else None
    if json_path is not None:
        if json_path.is_dir():
            raise InputError(f"--json {json_path}: is a directory", file=str(json_path))
        parent = json_path.parent
        same_as_plots = plots_dir is not None and parent.resolve() == plots_dir.resolve()
        if not (parent.is_dir() or same_as_plots):
            raise InputError(
                f"--json {json_path}: directory {parent} does not exist; create it first",
                file=str(json_path),
            )
    return plots_dir, json_path


def _tune(args: argparse.Namespace, excitations: Sequence[str]) -> int:
    rows = tune_baselines(
        excitations=excitations, seed=args.seed, start_factor=args.start, quick=args.quick
    )
    print(format_tuning(rows, seed=args.seed))
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``dynid paper``; return the exit code."""
    if not (math.isfinite(args.start) and args.start > 0):
        raise InputError(f"--start must be > 0, got {args.start:g}")
    jobs = default_jobs() if args.jobs is None else args.jobs
    if jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {jobs}")
    excitations = ("steps", "fourier") if args.excitation == "both" else (args.excitation,)
    logs = _parse_list(args.logs, LOGS, "logs")
    methods = _parse_list(args.methods, METHODS, "methods")
    plots_dir, json_path = _check_outputs(args)
    if args.tune_baselines:
        return _tune(args, excitations)

    print(TITLE + "\n")
    stream = RowStream(args.quick)

    def show_filters(filter_errors: Sequence[float], experiment: DifferentiationExperiment) -> None:
        print(format_filters(filter_errors, experiment) + "\n", flush=True)
        print(format_table_intro(start_factor=args.start, seed=args.seed), flush=True)

    def show_row(row: PaperRow) -> None:
        print("\n".join(stream.lines(row)), flush=True)

    result = run_paper(
        excitations=excitations,
        logs=logs,
        methods=methods,
        seed=args.seed,
        start_factor=args.start,
        quick=args.quick,
        jobs=jobs,
        progress=show_row,
        on_filters=show_filters,
    )
    print(format_summary(result))
    if plots_dir is not None:
        written = write_paper_figures(result, plots_dir)
        print("\nwrote:\n" + "\n".join(f"  {p}" for p in written))
    if json_path is not None:
        with atomic_path(json_path) as tmp:
            tmp.write_text(result.to_json(), encoding="utf-8")
        print(f"wrote {json_path}")
    if args.markdown:
        with atomic_path(args.markdown) as tmp:
            tmp.write_text(markdown_table(result), encoding="utf-8")
        print(f"wrote {args.markdown}")
    return 0
