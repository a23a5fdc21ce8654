"""``dynid filters``: the paper's filter results — approximation errors and the sin(10 t) table.

Prints the four relative approximation errors of the Harris filter (M = 100, n = 3, Δ = 1 ms,
ω = 10 rad/s) next to the paper's, and the errors of the second derivative of a quantized
sin(10 t) for the difference quotient, regressive filters and the Butterworth baseline.
``--plots DIR`` writes the paper's Fig. 1 and Fig. 2 as PNG files, ``--json FILE`` the numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from dynid._util.io import atomic_path
from dynid._util.optional import require
from dynid.cli import COMMANDS
from dynid.exceptions import InputError
from dynid.paper.experiments import (
    PAPER_APPROXIMATION_ERRORS,
    DifferentiationExperiment,
    approximation_errors,
    run_differentiation_experiment,
)
from dynid.paper.filter_plots import plot_boundary_effect, plot_frequency_response
from dynid.plots._figure import figure

if TYPE_CHECKING:
    import numpy as np

__all__ = ["register", "run"]

FIG1 = "fig1_frequency_response.png"
FIG2 = "fig2_boundary_effect.png"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``filters`` subcommand to the ``dynid`` parser."""
    parser = subparsers.add_parser(
        "filters",
        help=COMMANDS["filters"],
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--plots", metavar="DIR", help=f"write {FIG1} and {FIG2} into DIR")
    parser.add_argument("--json", metavar="FILE", help="write every number as JSON to FILE")
    parser.add_argument(
        "--duration",
        type=float,
        default=10.0,
        metavar="S",
        help="length of the sin(10 t) signal [s] (default: 10)",
    )
    parser.set_defaults(func=run)


_HEADERS = ("rel RMS", "all", "max", "energy", "bias")


def _pct(value: float) -> str:
    return f"{100 * value:.3g} %"


def format_report(
    errors: Sequence[float] | np.ndarray, experiment: DifferentiationExperiment
) -> str:
    """The text printed by ``dynid filters``."""
    lines = [
        "Approximation errors |G_i(ω) - (iω)^i| / |(iω)^i| of eq. (18)",
        "(Harris window eq. (20), M = 100, n = 3, Δ = 1 ms, ω = 10 rad/s)",
        f"  {'i':>2}  {'dynid':>12}  {'paper':>12}",
    ]
    for i, (ours, paper) in enumerate(zip(errors, PAPER_APPROXIMATION_ERRORS, strict=True)):
        lines.append(f"  {i:>2}  {100 * ours:>10.6g} %  {100 * paper:>10.6g} %")
    e = experiment
    lines += [
        "",
        f"Second derivative of sin({e.omega:g} t), Δ = {e.dt * 1e3:g} ms, {e.bits}-bit A/D over "
        f"[-1, 1], t = 0..{e.duration:g} s",
        f"interior = all but {e.margin} samples at each end; bias = same filter, no quantization",
        "errors in % of the exact second derivative:",
        f"  {'estimator':<36}" + "".join(f"{h:>11}" for h in _HEADERS),
    ]
    for r in e.rows:
        cells = (r.rel_rms, r.rel_rms_all, r.rel_max, r.energy, r.bias)
        lines.append(f"  {r.filter_name:<36}" + "".join(f"{100 * v:>11.4g}" for v in cells))
    dq = next(r for r in e.rows if r.filter_name == "finite-difference")
    best_h, best_r = e.best("harris"), e.best("rectangular")
    lines += [
        "",
        "Paper: difference quotient 11 %, regressive filter < 0.02 % (a 'calibration error' it "
        "does not define).",
        f"dynid, rel. RMS: difference quotient {_pct(dq.rel_rms)} (energy ratio "
        f"{_pct(dq.energy)}, the closest to 11 % of these definitions);",
        f"  best Harris {best_h.filter_name} {_pct(best_h.rel_rms)}, best rectangular "
        f"{best_r.filter_name} {_pct(best_r.rel_rms)}.",
        *textwrap.wrap(f"Definitions: {e.definition}.", width=100),
    ]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid filters``; return the exit code."""
    if not (math.isfinite(args.duration) and args.duration >= 1.0):
        raise InputError(f"--duration must be at least 1 s, got {args.duration:g}")
    plots_dir = Path(args.plots) if args.plots else None
    if plots_dir is not None and plots_dir.exists() and not plots_dir.is_dir():
        raise InputError(f"--plots {plots_dir}: exists and is not a directory", file=str(plots_dir))
    if plots_dir is not None:
        require(figure)  # without matplotlib, before any work
    json_path = Path(args.json) if args.json else None
    parent_ok = json_path is None or json_path.parent.is_dir()
    if json_path is not None and plots_dir is not None:
        parent_ok = parent_ok or json_path.parent.resolve() == plots_dir.resolve()
    if not parent_ok and json_path is not None:
        raise InputError(
            f"--json {json_path}: directory {json_path.parent} does not exist; create it first",
            file=str(json_path),
        )

    errors = approximation_errors()
    experiment = run_differentiation_experiment(duration=args.duration)
    print(format_report(errors, experiment))

    if plots_dir is not None:
        plots_dir.mkdir(parents=True, exist_ok=True)
        written = [
            plot_frequency_response(plots_dir / FIG1),
            plot_boundary_effect(plots_dir / FIG2),
        ]
        print("\nwrote " + ", ".join(str(p) for p in written))
    if json_path is not None:
        payload = {
            "approximation_errors": {
                "settings": {
                    "window": "harris",
                    "half_width": 100,
                    "order": 3,
                    "dt": 1e-3,
                    "omega": 10.0,
                },
                "dynid": [float(v) for v in errors],
                "paper": list(PAPER_APPROXIMATION_ERRORS),
            },
            "differentiation": experiment.to_dict(),
        }
        with atomic_path(json_path) as tmp:
            tmp.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {json_path}")
    return 0
