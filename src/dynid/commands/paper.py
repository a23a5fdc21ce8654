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
and Butterworth settings. The library behind it is :func:`dynid.paper.run_paper`.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dynid.exceptions import InputError

__all__ = ["format_header", "format_row", "format_summary", "register", "run"]

GOAL_SECONDS = 60.0
GOAL_ERROR = 0.01

_VALUE_WIDTH = 8
_LABEL_WIDTH = 33


def register(subparsers: Any) -> None:
    """Add the ``paper`` subcommand to the ``dynid`` parser."""
    parser = subparsers.add_parser(
        "paper",
        help="reproduce the paper: filter errors and the arm4 identification table",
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
        default=1,
        metavar="N",
        help="worker processes, one excitation each (default: 1)",
    )
    parser.add_argument(
        "--tune-baselines",
        action="store_true",
        help="print the sweep behind the Savitzky-Golay and Butterworth settings, then stop",
    )
    parser.set_defaults(func=run)


def _num(value: float) -> str:
    """``value`` rounded to fit ``_VALUE_WIDTH - 1`` characters."""
    width = _VALUE_WIDTH - 1
    if not math.isfinite(value):
        return str(value)
    if value == 0 or 1e-3 <= abs(value) < 1e5:
        for digits in range(6, 0, -1):
            text = f"{value:.{digits}g}"
            if len(text) <= width:
                return text
    return f"{value:.1e}" if value > 0 else f"{value:.0e}"


def _pct(fraction: float) -> str:
    p = 100.0 * fraction
    if not math.isfinite(p):
        return f"{p} %"
    if p >= 1e3:
        return f"{p:.1e} %"
    return f"{p:.3g} %" if p >= 0.01 else f"{p:.2g} %"


def _values(theta: Sequence[float]) -> str:
    return "".join(f"{_num(v):>{_VALUE_WIDTH}}" for v in theta)


def _max_rel(theta: Sequence[float], truth: Sequence[float]) -> float:
    return max(abs(a - b) / abs(b) for a, b in zip(theta, truth, strict=True))


def format_header(names: Sequence[str]) -> str:
    """Column header of the identification table."""
    cols = "".join(f"{n:>{_VALUE_WIDTH}}" for n in names)
    return f"  {'':<{_LABEL_WIDTH}}{cols}{'max err':>10}{'time':>7}"


def format_paper_rows(truth: Sequence[float]) -> list[str]:
    """The true θ and the paper's three published estimates, as table lines."""
    from dynid.paper import PAPER_ESTIMATES

    lines = [f"  {'true θ':<{_LABEL_WIDTH}}{_values(truth)}"]
    for label, theta in PAPER_ESTIMATES.items():
        err = _pct(_max_rel(theta, truth))
        lines.append(f"  {'paper: ' + label:<{_LABEL_WIDTH}}{_values(theta)}{err:>10}")
    return lines


def format_row(row: Any) -> str:
    """One identification as a table line: method [setting], θ̂, worst error, time."""
    return (
        f"  {row.label:<{_LABEL_WIDTH}}{_values(row.theta)}{_pct(row.max_rel_error):>10}"
        f"{row.seconds:>6.2f}s"
    )


def format_filters(filter_errors: Sequence[float], experiment: Any) -> str:
    """Part 1: approximation errors [%] and the sin(10 t) experiment, next to the paper's."""
    from dynid.paper import PAPER_FILTER_ERRORS

    lines = [
        "1. Approximation errors |G_i(ω) − (iω)^i| / |(iω)^i| of eq. (18)",
        "   (Harris window eq. (20), M = 100, n = 3, Δ = 1 ms, ω = 10 rad/s)",
        f"   {'i':>2}  {'dynid':>13}  {'paper':>13}",
    ]
    for i, (ours, paper) in enumerate(zip(filter_errors, PAPER_FILTER_ERRORS, strict=True)):
        lines.append(f"   {i:>2}  {ours:>11.6g} %  {paper:>11.6g} %")
    e = experiment
    rows = {r.estimator: r for r in e.rows}
    dq = rows["finite-difference"]
    table = rows.get("regressive-harris(M=100,n=3)")
    best_h, best_r = e.best("harris"), e.best("rectangular")
    lines += [
        "",
        f"   Second derivative of sin({e.omega:g} t), Δ = {e.dt * 1e3:g} ms, {e.bits}-bit A/D over "
        f"[−1, 1], {e.duration:g} s: relative RMS error",
        f"   over the interior ({e.margin} samples left out at each end). The paper: difference "
        "quotient 11 %,",
        "   its regressive filter < 0.02 % (a 'calibration error' it does not define).",
        f"     {'difference quotient':<53}{_pct(dq.rel_rms):>10}   (energy ratio "
        f"{_pct(dq.energy)})",
    ]
    if table is not None:
        lines.append(
            f"     {table.estimator + ' (as in the paper)':<53}"
            f"{_pct(table.rel_rms):>10}   (its bias: {_pct(table.bias)})"
        )
    lines += [
        f"     {best_h.estimator + ' (best Harris)':<53}{_pct(best_h.rel_rms):>10}",
        f"     {best_r.estimator + ' (best rectangular)':<53}{_pct(best_r.rel_rms):>10}",
        "   (`dynid filters` prints all the filters and the definitions)",
    ]
    return "\n".join(lines)


def format_table_intro(result_settings: dict[str, Any], names: Sequence[str]) -> str:
    """Part 2's heading, settings and the paper's rows."""
    from dynid.paper import THETA_TRUE

    s = result_settings
    lines = [
        "2. arm4 identification by the inverse-model method, eq. (25)",
        f"   θ = [m1..m4 (kg), l1..l4 (m)]; the solver starts at {s['start_factor']:g} θ; "
        "max err = max |θ̂ − θ| / θ",
        f"   logs: exact, 16-bit quantised, quantised + noise σ = 1 LSB (seed {s['seed']}); "
        f"≤ {s['max_samples']} samples and",
        f"   a solver cap of {s['max_evaluations']} evaluations per row; time = wall time of each "
        "identification.",
        "   regressive-harris: automatic M, n; regressive-rectangular: fixed; savgol (cubic) and",
        "   butterworth: tuned per excitation with the truth known, on another noise draw",
        "   (dynid paper --tune-baselines).",
        "",
        format_header(names),
        *format_paper_rows(THETA_TRUE),
    ]
    return "\n".join(lines)


def format_excitation(spec: Any) -> str:
    """Heading of one excitation's block."""
    return f"\n  {spec.name}: {spec.description}, {spec.duration:g} s"


def format_summary(result: Any) -> str:
    """The issue's goals, measured."""
    lines = ["", "Goals:"]
    noisy = [r for r in result.rows if r.log == "quantized+noise"]
    harris = {r.excitation: r for r in noisy if r.method == "regressive-harris"}
    fd = {r.excitation: r for r in noisy if r.method == "finite-difference"}
    if "fourier" in harris:
        r = harris["fourier"]
        verdict = "met" if r.max_rel_error <= GOAL_ERROR else "NOT met"
        lines.append(
            f"  regressive filters, quantized+noise, fourier: worst parameter "
            f"{_pct(r.max_rel_error)} (goal ≤ 1 %): {verdict}"
        )
    if "steps" in harris:
        r = harris["steps"]
        lines.append(
            f"  regressive filters, quantized+noise, steps: worst parameter "
            f"{_pct(r.max_rel_error)} (paper's filters with noise: 7.38 %)"
        )
    if fd:
        worst = ", ".join(f"{_pct(r.max_rel_error)} ({e})" for e, r in fd.items())
        best = min(
            (r for r in noisy if r.method.startswith("regressive")),
            key=lambda r: r.max_rel_error,
            default=None,
        )
        fails = best is None or all(r.max_rel_error > 10 * best.max_rel_error for r in fd.values())
        lines.append(
            f"  finite differences, quantized+noise: worst parameter {worst}: "
            f"{'fail, as in the paper' if fails else 'do NOT fail'} (its l1: 98 % off)"
        )
    full = not result.settings["quick"]
    lines.append(
        f"  whole run: {result.seconds:.1f} s"
        + (f" (goal < {GOAL_SECONDS:g} s)" if full else " (--quick)")
    )
    return "\n".join(lines)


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
    from dynid.paper import BUTTERWORTH_HZ, SAVGOL, tune_baselines

    rows = tune_baselines(
        excitations=excitations, seed=args.seed, start_factor=args.start, quick=args.quick
    )
    print("Baseline sweep: worst parameter error on the quantized+noise calibration log")
    print(f"(noise seed {args.seed + 1}; the table uses seed {args.seed}); the truth is known")
    for excitation in excitations:
        for method, unit in (("savgol", "M"), ("butterworth", "Hz")):
            sel = [r for r in rows if r.excitation == excitation and r.method == method]
            best = min(sel, key=lambda r: r.max_rel_error)
            used = SAVGOL[excitation][0] if method == "savgol" else BUTTERWORTH_HZ[excitation]

            def show(value: float, unit: str = unit) -> str:
                return f"M = {value:g}" if unit == "M" else f"{value:g} Hz"

            print(
                f"  {excitation:<8}{method:<12}{unit:<8}"
                + "".join(f"{r.setting:>10g}" for r in sel)
            )
            print(
                f"  {'':<20}{'max err':<8}" + "".join(f"{_pct(r.max_rel_error):>10}" for r in sel)
            )
            print(f"  {'':<20}best {show(best.setting)}; the table uses {show(used)}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run ``dynid paper``; return the exit code."""
    from dynid._io import atomic_path
    from dynid.paper import (
        LOGS,
        MAX_EVALUATIONS,
        MAX_SAMPLES,
        METHODS,
        excitation_spec,
        run_paper,
    )

    if not (math.isfinite(args.start) and args.start > 0):
        raise InputError(f"--start must be > 0, got {args.start:g}")
    if args.jobs < 1:
        raise InputError(f"--jobs must be at least 1, got {args.jobs}")
    excitations = ("steps", "fourier") if args.excitation == "both" else (args.excitation,)
    logs = _parse_list(args.logs, LOGS, "logs")
    methods = _parse_list(args.methods, METHODS, "methods")
    plots_dir, json_path = _check_outputs(args)
    if args.tune_baselines:
        return _tune(args, excitations)

    print("dynid paper: Cedro & Janecki, regressive differential filters, end to end\n")
    names = ("m1", "m2", "m3", "m4", "l1", "l2", "l3", "l4")
    settings = {
        "start_factor": args.start,
        "seed": args.seed,
        "max_samples": MAX_SAMPLES,
        "max_evaluations": MAX_EVALUATIONS,
    }
    state: dict[str, str | None] = {"excitation": None, "log": None}

    def show_filters(filter_errors: Sequence[float], experiment: Any) -> None:
        print(format_filters(filter_errors, experiment) + "\n", flush=True)
        print(format_table_intro(settings, names), flush=True)

    def show_row(row: Any) -> None:
        if row.excitation != state["excitation"]:
            state["excitation"], state["log"] = row.excitation, None
            print(format_excitation(excitation_spec(row.excitation, args.quick)))
        if row.log != state["log"]:
            state["log"] = row.log
            print(f"  {row.log} log")
        print(format_row(row), flush=True)

    streamed = args.jobs == 1 or len(excitations) == 1
    result = run_paper(
        excitations=excitations,
        logs=logs,
        methods=methods,
        seed=args.seed,
        start_factor=args.start,
        quick=args.quick,
        jobs=args.jobs,
        progress=show_row if streamed else None,
        on_filters=show_filters,
    )
    if not streamed:
        for row in result.rows:
            show_row(row)
    print(format_summary(result))
    if plots_dir is not None:
        from dynid.plots.paper import write_paper_figures

        written = write_paper_figures(result, plots_dir)
        print("\nwrote:\n" + "\n".join(f"  {p}" for p in written))
    if json_path is not None:
        with atomic_path(json_path) as tmp:
            tmp.write_text(json.dumps(result.to_dict(), indent=2) + "\n", encoding="utf-8")
        print(f"wrote {json_path}")
    if args.markdown:
        with atomic_path(args.markdown) as tmp:
            tmp.write_text(markdown_table(result), encoding="utf-8")
        print(f"wrote {args.markdown}")
    return 0


def markdown_table(result: Any) -> str:
    """The identification table as Markdown: the paper's rows, then ours (as in the README)."""
    from dynid.paper import PAPER_ESTIMATES

    names = result.names
    head = "| excitation | log | method (setting) | " + " | ".join(names) + " | max err | time |"
    lines = [head, "|---|---|---|" + "---:|" * (len(names) + 2)]
    truth = result.theta_true
    lines.append("| | | **true θ** | " + " | ".join(_num(v) for v in truth) + " | | |")
    for label, theta in PAPER_ESTIMATES.items():
        tag = "no noise" if "no noise" in label else "noise"
        err = _pct(_max_rel(theta, truth))
        method = "regressive filters" if label.startswith("filters") else "finite differences"
        cells = " | ".join(_num(v) for v in theta)
        lines.append(f"| paper's steps | {tag} | **paper**: {method} | {cells} | {err} | |")
    for row in result.rows:
        cells = " | ".join(_num(v) for v in row.theta)
        lines.append(
            f"| {row.excitation} | {row.log} | {row.label} | {cells} | "
            f"{_pct(row.max_rel_error)} | {row.seconds:.2f}s |"
        )
    return "\n".join(lines) + "\n"
