r"""``dynid fleet``: identify every row of a manifest on Dask; results, drift per robot, plots.

Example::

    dynid fleet manifest.csv --out fleet_results --workers 4
    dynid fleet manifest.csv --out fleet_results --scheduler tcp://10.0.0.5:8786

The manifest is a CSV with the header ``robot,urdf,log,date`` (optional ``validate`` and
per-row ``friction``, ``armature``, ``filter``, ``method``, ``max_gap``); paths are relative
to it. A rerun with the same ``--out`` skips the items already identified.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

from dynid.cli import COMMANDS
from dynid.fleet.manifest import ItemOptions
from dynid.fleet.run import run_fleet

__all__ = ["default_workers", "positive_int", "register", "run"]


def default_workers() -> int:
    """Local worker processes without ``--workers``: one per usable CPU."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, not {text}")
    return value


def register(subparsers: Any) -> None:
    """Add the ``fleet`` subcommand."""
    p = subparsers.add_parser(
        "fleet",
        help=COMMANDS["fleet"],
        description="Identify every row of a manifest (CSV: robot,urdf,log,date[,validate]"
        "[,friction,armature,filter,method,max_gap]; paths relative to the manifest) on Dask "
        "distributed: a local cluster of --workers processes, or any running cluster with "
        "--scheduler. Writes OUT/results.csv and OUT/results.parquet (a row per item: status, "
        "error, validation figures, every identified parameter and its standard error), "
        "OUT/drift.csv (each robot's joint terms between consecutive dates, a change beyond "
        "--drift-sigma standard errors flagged) and OUT/drift_<robot>.png. A failing item is "
        "an error row; a rerun skips the items done. Needs pip install 'dynid[fleet]'.",
    )
    p.add_argument("manifest", metavar="MANIFEST.csv", help="the manifest")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        metavar="N",
        help="worker processes of the local Dask cluster (default: one per CPU)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster (e.g. tcp://HOST:8786) instead of a local one; "
        "its workers need dynid and the files under the same paths",
    )
    p.add_argument(
        "--friction",
        choices=("auto", "none", "viscous", "coulomb", "viscous+coulomb"),
        default="auto",
        help="friction model of rows that leave the friction cell empty (default auto)",
    )
    p.add_argument(
        "--armature",
        action="store_const",
        const=True,
        default=None,
        help="identify the rotor inertias (rows that leave the armature cell empty)",
    )
    p.add_argument(
        "--filter",
        default="auto",
        metavar="SPEC",
        help="derivative filter of rows that leave the filter cell empty (default auto; see "
        "dynid identify --help)",
    )
    p.add_argument(
        "--method",
        "--estimator",
        dest="method",
        choices=("consistent", "ols", "wls"),
        default="consistent",
        help="least-squares method of rows that leave the method cell empty (default "
        "consistent; --estimator is the same option)",
    )
    p.add_argument(
        "--drift-sigma",
        type=_positive_float,
        default=3.0,
        metavar="K",
        help="flag a change between consecutive identifications beyond K combined standard "
        "errors (default 3)",
    )
    p.add_argument(
        "--drift-parameters",
        choices=("joint", "all"),
        default="joint",
        help="parameters the drift compares: joint terms (default: armature, friction, "
        "offsets) or all (the inertial parameters' standard errors are not calibrated between "
        "trajectories)",
    )
    p.add_argument(
        "--retry-errors",
        action="store_true",
        help="identify again the items a previous run recorded as errors",
    )
    p.add_argument("--no-plots", action="store_true", help="do not write the drift figures")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid fleet``."""
    defaults = ItemOptions(
        friction=args.friction,
        armature=args.armature,
        filter=args.filter,
        method=args.method,
    )
    result = run_fleet(
        args.manifest,
        args.out,
        workers=default_workers() if args.workers is None else args.workers,
        scheduler=args.scheduler,
        defaults=defaults,
        drift_sigma=args.drift_sigma,
        drift_parameters=args.drift_parameters,
        retry_errors=args.retry_errors,
        plots=not args.no_plots,
        progress=True,
    )
    print(result.summary())
    return 0
