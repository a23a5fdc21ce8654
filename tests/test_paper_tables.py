""":mod:`dynid.paper.tables`: the text of ``dynid paper``, from a :class:`~dynid.paper.PaperResult`.

Hand-made results (no identification) check the layout; one small real run checks that the
command prints exactly :func:`~dynid.paper.tables.format_report` of the result it computed. The
published estimates are the paper's (Cedro & Janecki, sections "Identification" and
"Identification and Measurement Noise").
"""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from dynid.paper.run import (
    PAPER_ESTIMATES,
    PAPER_FILTER_ERRORS,
    THETA_TRUE,
    PaperResult,
    PaperRow,
    TuningRow,
    excitation_spec,
)
from dynid.paper.tables import (
    PARAMETER_NAMES,
    TITLE,
    VALUE_WIDTH,
    RowStream,
    format_header,
    format_paper_rows,
    format_percent,
    format_report,
    format_row,
    format_summary,
    format_tuning,
    format_value,
    markdown_table,
)


def _row(excitation, log, method, scale, filter_name=None, seconds=0.25):
    theta = tuple(v * scale for v in THETA_TRUE)
    return PaperRow(
        log=log,
        excitation=excitation,
        method=method,
        theta=theta,
        max_rel_error=abs(scale - 1.0),
        seconds=seconds,
        filter_name=filter_name or method,
    )


def _result(rows, quick=True):
    return PaperResult(
        theta_true=THETA_TRUE,
        names=PARAMETER_NAMES,
        filter_errors=PAPER_FILTER_ERRORS,
        differentiation=None,
        rows=tuple(rows),
        excitations={
            e: excitation_spec(e, quick) for e in dict.fromkeys(r.excitation for r in rows)
        },
        logs={},
        settings={"quick": quick, "seed": 0, "start_factor": 1.3},
        seconds=12.34,
    )


@pytest.mark.parametrize(
    "value", [50.0, 0.4, 0.00819064, 47.7121, 1.6e10, 4.7e-07, -3.2e-05, 0.0, 12345.678, 99999.5]
)
def test_values_fit_their_column_and_keep_their_value(value):
    text = format_value(value)
    assert len(text) <= VALUE_WIDTH - 1
    # Rounded, not truncated: within half a unit of the last digit printed.
    mantissa, _, exponent = text.partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    unit = 10.0 ** (int(exponent or 0) - decimals)
    assert abs(float(text) - value) <= 0.5 * unit * (1 + 1e-9)


def test_values_of_the_published_estimates_are_printed_as_in_the_paper():
    cells = [format_value(v) for v in PAPER_ESTIMATES["filters, noise"]]
    assert cells == [
        "46.311",
        "25.0531",
        "14.8745",
        "5.0558",
        "0.4111",
        "0.8005",
        "0.6011",
        "0.1991",
    ]


@pytest.mark.parametrize(
    ("fraction", "text"),
    [(0.0738, "7.38 %"), (0.98, "98 %"), (1e-5, "0.001 %"), (3.2e8, "3.2e+10 %"), (0.0, "0 %")],
)
def test_percentages(fraction, text):
    assert format_percent(fraction) == text


def test_rows_line_up_with_the_header():
    row = _row("steps", "exact", "regressive-harris", 1.002, "regressive-harris(M=128,n=6)")
    line = format_row(row)
    assert len(line) == len(format_header())
    assert line.startswith("  regressive-harris auto M=128,n=6")
    assert line.endswith("0.2 %  0.25s")
    # The paper's rows: true θ, then its three estimates with their worst errors (l1 of the
    # finite differences: 0.00819 instead of 0.4, 98 % off).
    paper = format_paper_rows()
    assert len(paper) == 1 + len(PAPER_ESTIMATES)
    assert paper[-1].startswith("  paper: finite differences, noise")
    assert paper[-1].endswith("98 %")


def test_the_stream_adds_headings_where_excitation_or_log_change():
    rows = [
        _row("steps", "exact", "finite-difference", 1.0),
        _row("steps", "exact", "butterworth", 1.01),
        _row("steps", "quantized", "butterworth", 1.02),
        _row("fourier", "quantized", "butterworth", 1.03),
    ]
    stream = RowStream(quick=True)
    chunks = [stream.lines(r) for r in rows]
    assert [len(c) for c in chunks] == [3, 1, 2, 3]
    assert (
        chunks[0][0] == "\n  steps: the paper's delayed steps through a first-order low-pass, 10 s"
    )
    assert chunks[2][0] == "  quantized log"
    assert chunks[3][0].startswith("\n  fourier: multisine") and chunks[3][0].endswith(", 15 s")
    assert all(c[-1] == format_row(r) for c, r in zip(chunks, rows, strict=True))


def test_summary_states_whether_the_goals_are_met():
    met = _result(
        [
            _row("fourier", "quantized+noise", "regressive-harris", 1.005),
            _row("fourier", "quantized+noise", "finite-difference", 3.0),
        ]
    )
    text = format_summary(met)
    assert "fourier: worst parameter 0.5 % (goal ≤ 1 %): met" in text
    assert "200 % (fourier): fail, as in the paper" in text
    assert text.endswith("whole run: 12.3 s (--quick)")
    missed = _result([_row("fourier", "quantized+noise", "regressive-harris", 1.02)], quick=False)
    text = format_summary(missed)
    assert "(goal ≤ 1 %): NOT met" in text
    assert "finite differences" not in text
    assert "whole run: 12.3 s (goal ≤ 15 s)" in text


def test_markdown_table_has_the_papers_rows_then_ours():
    rows = [_row("steps", "exact", "savgol", 1.1, "savgol(M=25,n=3)")]
    lines = markdown_table(_result(rows)).splitlines()
    assert lines[0] == (
        "| excitation | log | method (setting) | m1 | m2 | m3 | m4 | l1 | l2 | l3 | l4 "
        "| max err | time |"
    )
    assert lines[1] == "|---|---|---|" + "---:|" * 10
    assert lines[2] == "| | | **true θ** | 50 | 25 | 15 | 5 | 0.4 | 0.8 | 0.6 | 0.2 | | |"
    assert len(lines) == 3 + len(PAPER_ESTIMATES) + len(rows)
    cells = [c.strip() for c in lines[-1].strip("|").split("|")]
    assert cells[:3] == ["steps", "exact", "savgol M=25,n=3"]
    np.testing.assert_allclose([float(c) for c in cells[3:11]], np.array(THETA_TRUE) * 1.1)
    assert cells[11:] == ["10 %", "0.25s"]


def test_tuning_sweep_names_the_best_setting_and_the_one_used():
    rows = [TuningRow("fourier", "savgol", m, err) for m, err in ((25, 0.05), (35, 0.04))]
    rows += [TuningRow("fourier", "butterworth", hz, err) for hz, err in ((5.0, 0.02), (7.0, 0.01))]
    lines = format_tuning(rows, seed=4).splitlines()
    assert lines[1] == "(noise seed 5; the table uses seed 4); the truth is known"
    assert lines[2].split() == ["fourier", "savgol", "M", "25", "35"]
    assert lines[3].split() == ["max", "err", "5", "%", "4", "%"]
    assert lines[4].strip() == "best M = 35; the table uses M = 35"
    assert lines[7].strip() == "best 7 Hz; the table uses 7 Hz"


@pytest.mark.slow
def test_the_command_prints_the_report_of_its_result(monkeypatch, tmp_path):
    """``dynid paper`` streams exactly format_report of the result it computed; --json and
    --markdown hold PaperResult.to_json and markdown_table."""
    import dynid.cli.paper
    from dynid.cli import main

    computed = []
    run_paper = dynid.cli.paper.run_paper

    def spy(**kwargs):
        computed.append(run_paper(**kwargs))
        return computed[-1]

    monkeypatch.setattr(dynid.cli.paper, "run_paper", spy)
    out = io.StringIO()
    argv = ["paper", "--quick", "--excitation", "fourier", "--logs", "exact,quantized"]
    argv += ["--methods", "exact-derivatives,butterworth"]
    argv += ["--json", str(tmp_path / "p.json"), "--markdown", str(tmp_path / "p.md")]
    with contextlib.redirect_stdout(out):
        assert main(argv) == 0
    (result,) = computed
    text = out.getvalue()
    report = format_report(result)
    assert text.startswith(TITLE + "\n\n1. Approximation errors")
    assert text == report + f"wrote {tmp_path / 'p.json'}\nwrote {tmp_path / 'p.md'}\n"
    assert (tmp_path / "p.json").read_text(encoding="utf-8") == result.to_json()
    assert json.loads(result.to_json()) == result.to_dict()
    assert (tmp_path / "p.md").read_text(encoding="utf-8") == markdown_table(result)
    assert [format_row(r) in report for r in result.rows] == [True] * 3
