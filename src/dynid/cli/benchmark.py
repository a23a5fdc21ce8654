r"""``dynid benchmark``: Monte Carlo of an identification over N noise draws per method, on Dask.

Examples::

    dynid benchmark --urdf arm4 --draws 1000 --methods regressive-rectangular,butterworth \
        --out mc_results --workers 2
    dynid benchmark --urdf ur5 --draws 100 --methods auto,butterworth:7,savgol:35:3
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from dynid.cli import COMMANDS
from dynid.cli.fleet import default_workers, positive_int
from dynid.exceptions import InputError
from dynid.fleet.montecarlo import run_montecarlo

__all__ = ["register", "run"]

#: The methods as ``--help`` describes them (the tests check them against
#: :data:`dynid.paper.run.METHODS`).
METHOD_HELP = (
    "regressive-rectangular (the fixed regressive filter, M = 100), regressive-harris (the "
    "automatic filter choice), butterworth, savgol, finite-difference (the paper's settings), "
    "exact-derivatives, or any --filter spec of dynid identify (auto, harris:M:n, "
    "rectangular:M:n, savgol:M:n, butterworth:HZ, finite)"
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
        help=COMMANDS["benchmark"],
        description="Simulate a robot once, measure it N times (16-bit A/D, noise σ = 1 LSB, "
        "each draw its own seed; optionally a perturbed robot per draw), identify each draw "
        "with each method on Dask (local workers or --scheduler), and report the distribution "
        "of the error per method (median, IQR). For arm4, the paper's case: θ = masses and "
        "lengths, started 30 % off, error = max relative parameter error. For any other robot "
        "(a URDF or MJCF file, or an example-robot-data name such as ur5): standard parameters "
        "and joint terms identified as dynid identify does by default from a model 30 % off, "
        "error = relative error of the torques predicted on a held-out motion. Writes "
        "OUT/draws.csv and OUT/summary.csv. Needs pip install 'dynid[fleet]'.",
    )
    p.add_argument(
        "--urdf",
        default="arm4",
        metavar="ROBOT",
        help="the robot: arm4 (the paper's case, default), a URDF or MJCF file, or an "
        "example-robot-data name",
    )
    p.add_argument("--draws", type=positive_int, default=100, metavar="N", help="noise draws")
    p.add_argument(
        "--methods",
        type=_methods,
        default=None,
        metavar="M1,M2",
        help=f"comma-separated methods: {METHOD_HELP} (default regressive-rectangular,butterworth "
        "for arm4, auto,butterworth otherwise)",
    )
    p.add_argument(
        "--excitation",
        choices=("steps", "fourier"),
        default=None,
        help="the motion (default: steps for arm4, the paper's; fourier otherwise)",
    )
    p.add_argument(
        "--duration", type=float, default=None, metavar="S", help="log length [s] (default 20)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the set-point and the draws")
    p.add_argument(
        "--perturb",
        type=float,
        default=0.0,
        metavar="SIGMA",
        help="also perturb the robot per draw, simulated anew (default 0): arm4's θ (1 + "
        "SIGMA·N(0,1)); another robot's masses and inertias × (1 ± U(SIGMA)), centres of mass "
        "± U(0.1·SIGMA) m",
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
        robot=args.urdf,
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
