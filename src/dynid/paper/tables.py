"""The paper's tables as text: what ``dynid paper`` prints and writes, from a :class:`PaperResult`.

- :func:`format_filters`: part 1, the approximation errors of eq. (18) and the sin(10 t)
  experiment next to the paper's numbers.
- :func:`format_table_intro`, :func:`format_excitation`, :func:`format_row` and
  :class:`RowStream`: part 2, the identification table, one line per row as the rows arrive
  (excitation and log headings where they change).
- :func:`format_summary`: the goals, measured.
- :func:`format_report`: all of it from a finished result (what the command streams).
- :func:`markdown_table`: the identification table in Markdown (as in the README).
- :func:`format_tuning`: the sweep of ``dynid paper --tune-baselines``.

Values are printed in ``VALUE_WIDTH - 1`` characters (:func:`format_value`), errors in percent
with three significant digits (:func:`format_percent`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from dynid.paper.experiments import DifferentiationExperiment
from dynid.paper.run import (
    BUTTERWORTH_HZ,
    MAX_EVALUATIONS,
    MAX_SAMPLES,
    PAPER_ESTIMATES,
    PAPER_FILTER_ERRORS,
    SAVGOL,
    THETA_TRUE,
    ExcitationSpec,
    PaperResult,
    PaperRow,
    TuningRow,
    excitation_spec,
)

__all__ = [
    "GOAL_ERROR",
    "GOAL_SECONDS",
    "PARAMETER_NAMES",
    "TITLE",
    "RowStream",
    "format_excitation",
    "format_filters",
    "format_header",
    "format_paper_rows",
    "format_percent",
    "format_report",
    "format_row",
    "format_summary",
    "format_table_intro",
    "format_tuning",
    "format_value",
    "markdown_table",
]

#: The issue's goal for the whole ``dynid paper`` [s] (2 cores), printed by :func:`format_summary`.
GOAL_SECONDS = 15.0
#: The goal on the worst parameter error of the automatic filter on the noisy multisine log.
GOAL_ERROR = 0.01
#: The first line ``dynid paper`` prints.
TITLE = "dynid paper: Cedro & Janecki, regressive differential filters, end to end"
#: Names of θ of the paper's arm4 (:class:`~dynid.model.parametrization.PointMassChain` order).
PARAMETER_NAMES = ("m1", "m2", "m3", "m4", "l1", "l2", "l3", "l4")

VALUE_WIDTH = 8
LABEL_WIDTH = 33


def format_value(value: float) -> str:
    """``value`` rounded to ``VALUE_WIDTH - 1`` characters (``50``, ``0.39986``, ``1.6e+10``)."""
    width = VALUE_WIDTH - 1
    if not math.isfinite(value):
        return str(value)
    if value == 0 or 1e-3 <= abs(value) < 1e5:
        for digits in range(6, 0, -1):
            text = f"{value:.{digits}g}"
            if len(text) <= width:
                return text
    return f"{value:.1e}" if value > 0 else f"{value:.0e}"


def format_percent(fraction: float) -> str:
    """A fraction in percent: three significant digits from 0.01 %, two below, ``e`` from 1000 %."""
    p = 100.0 * fraction
    if not math.isfinite(p):
        return f"{p} %"
    if p >= 1e3:
        return f"{p:.1e} %"
    return f"{p:.3g} %" if p >= 0.01 else f"{p:.2g} %"


def _values(theta: Sequence[float]) -> str:
    return "".join(f"{format_value(v):>{VALUE_WIDTH}}" for v in theta)


def _max_rel(theta: Sequence[float], truth: Sequence[float]) -> float:
    return max(abs(a - b) / abs(b) for a, b in zip(theta, truth, strict=True))


def format_header(names: Sequence[str] = PARAMETER_NAMES) -> str:
    """Column header of the identification table."""
    cols = "".join(f"{n:>{VALUE_WIDTH}}" for n in names)
    return f"  {'':<{LABEL_WIDTH}}{cols}{'max err':>10}{'time':>7}"


def format_paper_rows(truth: Sequence[float] = THETA_TRUE) -> list[str]:
    """The true θ and the paper's three published estimates, as table lines."""
    lines = [f"  {'true θ':<{LABEL_WIDTH}}{_values(truth)}"]
    for label, theta in PAPER_ESTIMATES.items():
        err = format_percent(_max_rel(theta, truth))
        lines.append(f"  {'paper: ' + label:<{LABEL_WIDTH}}{_values(theta)}{err:>10}")
    return lines


def format_row(row: PaperRow) -> str:
    """One identification as a table line: method [setting], θ̂, worst error, time."""
    return (
        f"  {row.label:<{LABEL_WIDTH}}{_values(row.theta)}{format_percent(row.max_rel_error):>10}"
        f"{row.seconds:>6.2f}s"
    )


def format_filters(filter_errors: Sequence[float], experiment: DifferentiationExperiment) -> str:
    """Part 1: approximation errors [%] and the sin(10 t) experiment, next to the paper's."""
    lines = [
        "1. Approximation errors |G_i(ω) − (iω)^i| / |(iω)^i| of eq. (18)",
        "   (Harris window eq. (20), M = 100, n = 3, Δ = 1 ms, ω = 10 rad/s)",
        f"   {'i':>2}  {'dynid':>13}  {'paper':>13}",
    ]
    for i, (ours, paper) in enumerate(zip(filter_errors, PAPER_FILTER_ERRORS, strict=True)):
        lines.append(f"   {i:>2}  {ours:>11.6g} %  {paper:>11.6g} %")
    e = experiment
    rows = {r.filter_name: r for r in e.rows}
    dq = rows["finite-difference"]
    table = rows.get("regressive-harris(M=100,n=3)")
    best_h, best_r = e.best("harris"), e.best("rectangular")
    pct = format_percent
    lines += [
        "",
        f"   Second derivative of sin({e.omega:g} t), Δ = {e.dt * 1e3:g} ms, {e.bits}-bit A/D over "
        f"[−1, 1], {e.duration:g} s: relative RMS error",
        f"   over the interior ({e.margin} samples left out at each end). The paper: difference "
        "quotient 11 %,",
        "   its regressive filter < 0.02 % (a 'calibration error' it does not define).",
        f"     {'difference quotient':<53}{pct(dq.rel_rms):>10}   (energy ratio {pct(dq.energy)})",
    ]
    if table is not None:
        lines.append(
            f"     {table.filter_name + ' (as in the paper)':<53}"
            f"{pct(table.rel_rms):>10}   (its bias: {pct(table.bias)})"
        )
    lines += [
        f"     {best_h.filter_name + ' (best Harris)':<53}{pct(best_h.rel_rms):>10}",
        f"     {best_r.filter_name + ' (best rectangular)':<53}{pct(best_r.rel_rms):>10}",
        "   (`dynid filters` prints all the filters and the definitions)",
    ]
    return "\n".join(lines)


def format_table_intro(
    *, start_factor: float, seed: int, names: Sequence[str] = PARAMETER_NAMES
) -> str:
    """Part 2's heading, settings, the column header and the paper's rows.

    Args:
        start_factor: the solver starts at ``start_factor`` × θ.
        seed: seed of the set-points and of the noise.
        names: the parameter names of the columns.
    """
    lines = [
        "2. arm4 identification by the inverse-model method, eq. (25)",
        f"   θ = [m1..m4 (kg), l1..l4 (m)]; the solver starts at {start_factor:g} θ; "
        "max err = max |θ̂ − θ| / θ",
        f"   logs: exact, 16-bit quantised, quantised + noise σ = 1 LSB (seed {seed}); "
        f"≤ {MAX_SAMPLES} samples and",
        f"   a solver cap of {MAX_EVALUATIONS} evaluations per row; time = wall time of each "
        "identification.",
        "   regressive-harris: automatic M, n; regressive-rectangular: fixed; savgol (cubic) and",
        "   butterworth: tuned per excitation with the truth known, on another noise draw",
        "   (dynid paper --tune-baselines).",
        "",
        format_header(names),
        *format_paper_rows(THETA_TRUE),
    ]
    return "\n".join(lines)


def format_excitation(spec: ExcitationSpec) -> str:
    """Heading of one excitation's block (it starts with an empty line)."""
    return f"\n  {spec.name}: {spec.description}, {spec.duration:g} s"


class RowStream:
    """The identification table's lines, row by row as the rows arrive.

    A row of another excitation than the previous one is preceded by the excitation's heading
    (:func:`format_excitation`), a row of another log by the log's name.

    Args:
        quick: the run's ``quick`` (the durations in the excitation headings).
    """

    def __init__(self, quick: bool = False) -> None:
        self.quick = quick
        self._excitation: str | None = None
        self._log: str | None = None

    def lines(self, row: PaperRow) -> list[str]:
        """The lines of ``row``: any headings, then :func:`format_row`."""
        out = []
        if row.excitation != self._excitation:
            self._excitation, self._log = row.excitation, None
            out.append(format_excitation(excitation_spec(row.excitation, self.quick)))
        if row.log != self._log:
            self._log = row.log
            out.append(f"  {row.log} log")
        out.append(format_row(row))
        return out


def format_summary(result: PaperResult) -> str:
    """The issue's goals, measured (it starts with an empty line)."""
    pct = format_percent
    lines = ["", "Goals:"]
    noisy = [r for r in result.rows if r.log == "quantized+noise"]
    harris = {r.excitation: r for r in noisy if r.method == "regressive-harris"}
    fd = {r.excitation: r for r in noisy if r.method == "finite-difference"}
    if "fourier" in harris:
        r = harris["fourier"]
        verdict = "met" if r.max_rel_error <= GOAL_ERROR else "NOT met"
        lines.append(
            f"  regressive filters, quantized+noise, fourier: worst parameter "
            f"{pct(r.max_rel_error)} (goal ≤ 1 %): {verdict}"
        )
    if "steps" in harris:
        r = harris["steps"]
        lines.append(
            f"  regressive filters, quantized+noise, steps: worst parameter "
            f"{pct(r.max_rel_error)} (paper's filters with noise: 7.38 %)"
        )
    if fd:
        worst = ", ".join(f"{pct(r.max_rel_error)} ({e})" for e, r in fd.items())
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
        + (f" (goal ≤ {GOAL_SECONDS:g} s)" if full else " (--quick)")
    )
    return "\n".join(lines)


def format_report(result: PaperResult) -> str:
    """Everything ``dynid paper`` prints for ``result``, as one text (ending in a newline).

    The command prints the same pieces as they are computed: the title, :func:`format_filters`,
    :func:`format_table_intro`, the rows through a :class:`RowStream`, and
    :func:`format_summary`.
    """
    stream = RowStream(result.settings["quick"])
    parts = [
        TITLE + "\n",
        format_filters(result.filter_errors, result.differentiation) + "\n",
        format_table_intro(
            start_factor=result.settings["start_factor"],
            seed=result.settings["seed"],
            names=result.names,
        ),
        *(line for row in result.rows for line in stream.lines(row)),
        format_summary(result),
    ]
    return "\n".join(parts) + "\n"


def markdown_table(result: PaperResult) -> str:
    """The identification table as Markdown: the paper's rows, then ours (as in the README)."""
    num, pct = format_value, format_percent
    names = result.names
    head = "| excitation | log | method (setting) | " + " | ".join(names) + " | max err | time |"
    lines = [head, "|---|---|---|" + "---:|" * (len(names) + 2)]
    truth = result.theta_true
    lines.append("| | | **true θ** | " + " | ".join(num(v) for v in truth) + " | | |")
    for label, theta in PAPER_ESTIMATES.items():
        tag = "no noise" if "no noise" in label else "noise"
        err = pct(_max_rel(theta, truth))
        method = "regressive filters" if label.startswith("filters") else "finite differences"
        cells = " | ".join(num(v) for v in theta)
        lines.append(f"| paper's steps | {tag} | **paper**: {method} | {cells} | {err} | |")
    for row in result.rows:
        cells = " | ".join(num(v) for v in row.theta)
        lines.append(
            f"| {row.excitation} | {row.log} | {row.label} | {cells} | "
            f"{pct(row.max_rel_error)} | {row.seconds:.2f}s |"
        )
    return "\n".join(lines) + "\n"


def format_tuning(rows: Sequence[TuningRow], *, seed: int) -> str:
    """The sweep of :func:`dynid.paper.run.tune_baselines` and the settings the table uses.

    Args:
        rows: the sweep, as returned by ``tune_baselines``.
        seed: the table's noise seed (the sweep used ``seed + 1``).
    """
    lines = [
        "Baseline sweep: worst parameter error on the quantized+noise calibration log",
        f"(noise seed {seed + 1}; the table uses seed {seed}); the truth is known",
    ]
    excitations = list(dict.fromkeys(r.excitation for r in rows))
    for excitation in excitations:
        for method, unit in (("savgol", "M"), ("butterworth", "Hz")):
            sel = [r for r in rows if r.excitation == excitation and r.method == method]
            if not sel:
                continue
            best = min(sel, key=lambda r: r.max_rel_error)
            used = SAVGOL[excitation][0] if method == "savgol" else BUTTERWORTH_HZ[excitation]

            def show(value: float, unit: str = unit) -> str:
                return f"M = {value:g}" if unit == "M" else f"{value:g} Hz"

            lines.append(
                f"  {excitation:<8}{method:<12}{unit:<8}"
                + "".join(f"{r.setting:>10g}" for r in sel)
            )
            lines.append(
                f"  {'':<20}{'max err':<8}"
                + "".join(f"{format_percent(r.max_rel_error):>10}" for r in sel)
            )
            lines.append(f"  {'':<20}best {show(best.setting)}; the table uses {show(used)}")
    return "\n".join(lines)
