"""``dynid paper`` and :mod:`dynid.paper.run`: the paper's results end to end.

Reference numbers are the paper's (Cedro & Janecki): the approximation errors of section
"Regressive Differential Filters" (0.0533604 %, 0.0442875 %, 3.11234 %, 2.84098 %) and θ and the
published estimates of sections "Identification" and "Identification and Measurement Noise".
One reduced run (``--quick``: half-length logs; the Fourier excitation; the exact and the
quantised + noise logs) is shared by the module; the README reports the full run.
"""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from dynid.cli import main
from dynid.paper.run import (
    LOGS,
    METHODS,
    PAPER_ESTIMATES,
    PAPER_FILTER_ERRORS,
    THETA_TRUE,
    PaperResult,
    PaperRow,
    excitation_spec,
    make_logs,
    run_paper,
)

PNG = b"\x89PNG\r\n\x1a\n"
QUICK = ["--quick", "--excitation", "fourier", "--logs", "exact,quantized+noise"]


def _cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    code, text, err = _cli(
        ["paper", *QUICK, "--json", str(out / "paper.json"), "--plots", str(out / "figs")]
    )
    data = json.loads((out / "paper.json").read_text()) if code == 0 else None
    return code, text, err, data, out


@pytest.fixture(scope="module")
def rows(cli_run):
    data = cli_run[3]
    return {(r["log"], r["method"]): r for r in data["rows"]}


@pytest.mark.slow
def test_cli_succeeds_and_prints_the_paper_side_by_side(cli_run):
    code, text, err, _, _ = cli_run
    assert code == 0, err
    # Section "Regressive Differential Filters": ours and the paper's, side by side.
    for value in ("0.0533604 %", "0.0442875 %", "3.11234 %", "2.84098 %"):
        assert text.count(value) == 2
    # The paper's three published estimate rows, with their worst errors (m1: 6.64 %, 7.38 %;
    # l1 of finite differences: 98 %).
    assert "paper: filters, no noise" in text and "46.6791" in text and "6.64 %" in text
    assert "paper: filters, noise" in text and "7.38 %" in text
    assert "paper: finite differences, noise" in text and "98 %" in text
    for method in METHODS:
        assert method in text
    assert "Goals:" in text and "goal ≤ 1 %" in text
    assert max(len(line) for line in text.splitlines()) <= 120


def test_json_has_exactly_the_issue_schema(cli_run):
    data = cli_run[3]
    assert set(data) == {"theta_true", "filter_errors", "rows"}
    assert data["theta_true"] == list(THETA_TRUE)
    keys = {"log", "excitation", "method", "theta", "max_rel_error", "seconds"}
    assert data["rows"], "no rows"
    for row in data["rows"]:
        assert set(row) == keys
        assert row["log"] in LOGS and row["excitation"] == "fourier"
        assert row["method"] in METHODS
        assert len(row["theta"]) == 8 and all(isinstance(v, float) for v in row["theta"])
        assert row["seconds"] > 0
        # max_rel_error is what its θ̂ says.
        theta, truth = np.array(row["theta"]), np.array(THETA_TRUE)
        assert row["max_rel_error"] == pytest.approx(np.max(np.abs(theta - truth) / truth))
    combos = [(r["log"], r["method"]) for r in data["rows"]]
    assert len(combos) == len(set(combos))
    # Exact derivatives once (the truth is the same for all logs); the other five on each log.
    assert len(combos) == 1 + 5 * 2


def test_filter_errors_are_the_papers(cli_run):
    # Paper, section "Regressive Differential Filters", all printed digits.
    np.testing.assert_allclose(cli_run[3]["filter_errors"], PAPER_FILTER_ERRORS, rtol=1e-6)


def test_exact_derivatives_recover_theta(rows):
    assert rows[("exact", "exact-derivatives")]["max_rel_error"] < 1e-6


def test_regressive_filters_within_tolerance(rows):
    # Stated tolerances on the quick Fourier logs (measured: auto ≈ 0.0002 % exact, 0.05 %
    # noisy; rectangular M = 100, n = 4 ≈ 0.3–0.4 %, its distortion of the band).
    assert rows[("exact", "regressive-harris")]["max_rel_error"] < 1e-4
    assert rows[("quantized+noise", "regressive-harris")]["max_rel_error"] < 0.01
    assert rows[("exact", "regressive-rectangular")]["max_rel_error"] < 0.01
    assert rows[("quantized+noise", "regressive-rectangular")]["max_rel_error"] < 0.01


def test_finite_differences_fail_on_the_noisy_log(rows):
    fd = rows[("quantized+noise", "finite-difference")]["max_rel_error"]
    best = min(
        rows[("quantized+noise", m)]["max_rel_error"]
        for m in ("regressive-harris", "regressive-rectangular")
    )
    # The paper's finite differences missed l1 by 98 %: ours fail at least as badly.
    assert fd > 0.5 and fd > 100 * best
    # Without noise the difference quotient is accurate: the failure is the noise's.
    assert rows[("exact", "finite-difference")]["max_rel_error"] < 1e-3


def test_plots_are_written(cli_run):
    figs = cli_run[4] / "figs"
    names = sorted(p.name for p in figs.iterdir())
    assert names == [
        "fig1_frequency_response.png",
        "fig4_waveforms_fourier.png",
        "parameter_errors_fourier.png",
    ]
    for name in names:
        data = (figs / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 20_000


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--logs", "exact,noisy"], "--logs: unknown 'noisy'"),
        (["--methods", "magic"], "--methods: unknown 'magic'"),
        (["--start", "-1"], "--start must be > 0"),
        (["--jobs", "0"], "--jobs must be at least 1"),
        (["--json", "missing/dir/x.json"], "does not exist"),
    ],
)
def test_bad_options_exit_2_with_one_line(argv, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = _cli(["paper", *argv])
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and message in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_plots_path_that_is_a_file_exits_2(tmp_path):
    target = tmp_path / "file.txt"
    target.write_text("keep")
    code, _, err = _cli(["paper", "--plots", str(target)])
    assert code == 2 and "not a directory" in err and target.read_text() == "keep"


def test_unknown_excitation_is_an_argparse_error():
    with pytest.raises(SystemExit) as exc, contextlib.redirect_stderr(io.StringIO()):
        main(["paper", "--excitation", "ramp"])
    assert exc.value.code == 2


def test_logs_are_the_simulators_measurements():
    """The three logs equal ``simulate`` with the matching ``Measurement`` and seed (and the
    paper's one RK4 step per sample)."""
    from dynid.model.robot import load_robot
    from dynid.simulation.measurement import Measurement
    from dynid.simulation.simulator import RK4, default_setpoint, simulate

    robot = load_robot("arm4")
    spec = excitation_spec("steps", quick=True)
    logs = make_logs(robot, spec, seed=3)
    sp = default_setpoint(robot, "steps", spec.duration, seed=3)
    direct = simulate(
        robot,
        sp,
        spec.duration,
        measurement=Measurement(),
        seed=3,
        integrator=RK4(samples_per_step=1),
    )
    np.testing.assert_array_equal(logs["quantized+noise"].q, direct.q)
    np.testing.assert_array_equal(logs["quantized+noise"].tau, direct.tau)
    np.testing.assert_array_equal(logs["exact"].q, direct.q_true)
    lsb = 2 * np.pi / 2**16
    steps = np.diff(np.unique(logs["quantized"].q[:, 0]))
    np.testing.assert_allclose(steps / lsb, np.round(steps / lsb), atol=1e-6)
    assert not np.array_equal(logs["quantized"].q, logs["quantized+noise"].q)


def test_start_below_the_truth_gives_the_same_answer(rows):
    """Started 30 % below instead of 30 % above, the solver reaches the same θ̂."""
    low = run_paper(
        excitations=("fourier",),
        logs=("exact", "quantized+noise"),
        methods=("exact-derivatives", "butterworth"),
        quick=True,
        start_factor=0.7,
    )
    for log, method in (("exact", "exact-derivatives"), ("quantized+noise", "butterworth")):
        theta = np.array(low.row(log, "fourier", method).theta)
        np.testing.assert_allclose(theta, rows[(log, method)]["theta"], rtol=1e-6)


def test_bad_library_arguments():
    from dynid.exceptions import InputError

    with pytest.raises(InputError, match="unknown excitation 'ramp'"):
        run_paper(excitations=("ramp",))
    with pytest.raises(InputError, match="unknown method"):
        run_paper(methods=("nope",))
    with pytest.raises(InputError, match="start factor"):
        run_paper(start_factor=0.0)


# Figures on a hand-made result: they must show exactly the rows they are given.


def _result(excitation: str, log) -> PaperResult:
    truth = np.array(THETA_TRUE)
    specs = {
        "regressive-harris": ("regressive-harris(M=128,n=6)", 1.001),
        "finite-difference": ("finite-difference", 3.0),
        "butterworth": ("butterworth(7Hz)+central", 0.99),
        "exact-derivatives": ("ground truth", 1.0),
    }
    rows = tuple(
        PaperRow(
            log="quantized+noise",
            excitation=excitation,
            method=method,
            theta=tuple(truth * scale),
            max_rel_error=abs(scale - 1.0),
            seconds=0.1,
            filter_name=name,
        )
        for method, (name, scale) in specs.items()
    )
    return PaperResult(
        theta_true=THETA_TRUE,
        names=("m1", "m2", "m3", "m4", "l1", "l2", "l3", "l4"),
        filter_errors=PAPER_FILTER_ERRORS,
        differentiation=None,
        rows=rows,
        excitations={excitation: excitation_spec(excitation, quick=True)},
        logs={excitation: log},
        settings={"quick": True},
        seconds=1.0,
    )


@pytest.fixture(scope="module")
def short_log():
    from dynid.model.robot import load_robot

    spec = excitation_spec("steps", quick=True)
    return make_logs(load_robot("arm4"), spec, logs=("quantized+noise",))["quantized+noise"]


def test_error_figure_bars_are_the_rows_errors(short_log):
    from dynid.paper.plots import method_errors, plot_paper_errors

    result = _result("fourier", short_log)
    log, errors = method_errors(result, "fourier")
    assert log == "quantized+noise"
    assert list(errors) == [
        "regressive-harris auto M=128,n=6",
        "finite-difference",
        "butterworth 7Hz",
    ]
    fig = plot_paper_errors(result, "fourier")
    heights = np.array([p.get_height() for p in fig.axes[0].patches]).reshape(3, 8)
    np.testing.assert_allclose(heights, [[0.1] * 8, [200.0] * 8, [1.0] * 8], rtol=1e-9)
    assert "fourier excitation, quantized+noise log" in fig.axes[0].get_title()


def test_error_figure_adds_the_papers_noisy_estimates_for_steps(short_log):
    from dynid.paper.plots import plot_paper_errors

    fig = plot_paper_errors(_result("steps", short_log), "steps")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[-2:] == ["paper: filters, noise", "paper: finite differences, noise"]
    heights = np.array([p.get_height() for p in fig.axes[0].patches]).reshape(5, 8)
    truth = np.array(THETA_TRUE)
    fd = 100 * np.abs(np.array(PAPER_ESTIMATES["finite differences, noise"]) - truth) / truth
    np.testing.assert_allclose(heights[4], fd)
    assert heights[4, 4] == pytest.approx(97.952, abs=1e-3)  # l1: 0.00819 instead of 0.4


@pytest.mark.slow
def test_written_figures_show_the_waveforms(short_log, tmp_path):
    from dynid.model.robot import load_robot
    from dynid.paper.plots import write_paper_figures
    from dynid.plots.trajectories import plot_waveforms

    result = _result("steps", short_log)
    paths = write_paper_figures(result, tmp_path / "figs")
    assert [p.name for p in paths] == [
        "fig1_frequency_response.png",
        "fig4_waveforms_steps.png",
        "parameter_errors_steps.png",
    ]
    assert all(p.read_bytes().startswith(PNG) for p in paths)
    # Fig. 4 is plot_waveforms of the log: one line per joint holding its positions.
    fig = plot_waveforms(short_log, robot=load_robot("arm4"))
    lines = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("joint")]
    assert len(lines) == 4
    for j, line in enumerate(lines):
        np.testing.assert_array_equal(line.get_ydata(), short_log.q[:, j])


@pytest.mark.slow
def test_frozen_baseline_settings_are_near_the_best_of_their_sweep():
    """SAVGOL / BUTTERWORTH_HZ come from tune_baselines: on a (quick) calibration log they stay
    within 2× of the best setting of the sweep."""
    from dynid.paper.run import (
        BUTTERWORTH_GRID,
        BUTTERWORTH_HZ,
        SAVGOL,
        SAVGOL_GRID,
        tune_baselines,
    )

    rows = tune_baselines(excitations=("fourier",), quick=True)
    for method, grid, used in (
        ("savgol", SAVGOL_GRID, SAVGOL["fourier"][0]),
        ("butterworth", BUTTERWORTH_GRID, BUTTERWORTH_HZ["fourier"]),
    ):
        sel = {r.setting: r.max_rel_error for r in rows if r.method == method}
        assert sorted(sel) == sorted(float(g) for g in grid)
        assert all(np.isfinite(v) and v > 0 for v in sel.values())
        assert sel[float(used)] <= 2 * min(sel.values())


@pytest.mark.slow
def test_worker_processes_give_the_serial_rows():
    kwargs = {
        "logs": ("exact",),
        "methods": ("exact-derivatives", "butterworth"),
        "quick": True,
    }
    serial = run_paper(**kwargs)
    streamed = []
    parallel = run_paper(jobs=2, progress=streamed.append, **kwargs)
    assert streamed == list(parallel.rows)  # in table order, each once
    assert [(r.excitation, r.method) for r in parallel.rows] == [
        (e, m) for e in ("steps", "fourier") for m in ("exact-derivatives", "butterworth")
    ]
    # Bitwise equal by construction: every process runs BLAS on one thread, whatever ``jobs``.
    for a, b in zip(serial.rows, parallel.rows, strict=True):
        np.testing.assert_array_equal(a.theta, b.theta)
    assert list(parallel.logs) == ["steps", "fourier"]


def test_markdown_table_lists_every_row(tmp_path):
    from dynid.paper.run import run_paper
    from dynid.paper.tables import markdown_table

    result = run_paper(
        quick=True, excitations=("fourier",), logs=("exact",), methods=("exact-derivatives",)
    )
    text = markdown_table(result)
    lines = text.strip().splitlines()
    assert lines[0].startswith("| excitation | log | method (setting) | m1")
    assert len(lines) == 2 + 1 + 3 + len(result.rows)
    assert "exact-derivatives" in lines[-1] and "fourier" in lines[-1]


def test_default_jobs_are_the_usable_cpus_capped():
    import os

    from dynid.cli.paper import MAX_DEFAULT_JOBS, default_jobs

    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert default_jobs() == max(1, min(cpus or 1, MAX_DEFAULT_JOBS))
