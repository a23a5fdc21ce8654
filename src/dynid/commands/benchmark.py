r"""``dynid benchmark``: Monte Carlo of the paper's identification over N noise draws, on Dask.

Example::

    dynid benchmark --urdf arm4 --draws 1000 --methods regressive-rectangular,butterworth \
        --out mc_results --workers 2
"""

from __future__ import annotations

import argparse
from typing import Any

from dynid.commands.fleet import _positive_int

__all__ = ["register", "run"]

#: Kept here (no import of dynid.paper at --help time); checked against dynid.paper.METHODS.
METHOD_HELP = (
    "regressive-rectangular (the fixed regressive filter, M = 100), regressive-harris (the "
    "automatic filter choice), butterworth, savgol, finite-difference, exact-derivatives"
)


def _methods(text: str) -> list[str]:
    out = [m.strip() for m in text.split(",") if m.strip()]
    if not out:
        raise argparse.ArgumentTypeError("no method given")
    return out


def register(subparsers: Any) -> None:
    """Add the ``benchmark`` subcommand."""
    p = subparsers.add_parser(
        "benchmark",
        help="Monte Carlo: the paper's identification over N noise draws per method, on Dask",
        description="Simulate the paper's arm4 once, measure it N times (16-bit A/D, noise "
        "σ = 1 LSB, each draw its own seed; optionally a perturbed arm per draw), identify each "
        "draw with each method on Dask (local workers or --scheduler), and report the "
        "distribution of the max relative parameter error per method (median, IQR). Writes "
        "OUT/draws.csv and OUT/summary.csv. Needs pip install 'dynid[fleet]'.",
    )
    p.add_argument(
        "--urdf",
        default="arm4",
        help="the robot: arm4 (the paper's case; the only one supported so far)",
    )
    p.add_argument("--draws", type=_positive_int, default=100, metavar="N", help="noise draws")
    p.add_argument(
        "--methods",
        type=_methods,
        default=["regressive-rectangular", "butterworth"],
        metavar="M1,M2",
        help=f"comma-separated methods: {METHOD_HELP} (default regressive-rectangular,butterworth)",
    )
    p.add_argument("--excitation", choices=("steps", "fourier"), default="steps")
    p.add_argument(
        "--duration", type=float, default=None, metavar="S", help="log length [s] (default 20)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the set-point and the draws")
    p.add_argument(
        "--perturb",
        type=float,
        default=0.0,
        metavar="SIGMA",
        help="also perturb the arm per draw: θ (1 + SIGMA·N(0,1)), simulated anew (default 0)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local Dask worker processes (default: one per CPU; 0: this process, no Dask)",
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler")
    p.add_argument("--out", metavar="DIR", help="write DIR/draws.csv and DIR/summary.csv")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid benchmark``."""
    from pathlib import Path

    from dynid.commands.fleet import default_workers
    from dynid.exceptions import InputError
    from dynid.fleet.montecarlo import run_montecarlo

    if args.urdf != "arm4":
        raise InputError(
            f"--urdf {args.urdf}: the Monte Carlo runs the paper's arm4 case only (--urdf arm4)"
        )
    if args.workers is not None and args.workers < 0:
        raise InputError(f"--workers must be >= 0, not {args.workers}")
    if args.out is not None:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise InputError(f"{out}: --out must be a directory", file=str(out))
        if not out.parent.is_dir():
            raise InputError(f"{out}: directory {out.parent} does not exist; create it first")
    result = run_montecarlo(
        args.draws,
        args.methods,
        excitation=args.excitation,
        duration=args.duration,
        seed=args.seed,
        perturb=args.perturb,
        workers=default_workers() if args.workers is None else args.workers,
        scheduler=args.scheduler,
        progress=True,
    )
    if args.out is not None:
        Path(args.out).mkdir(exist_ok=True)
        result.write(args.out)
    print(result.summary())
    return 0
