"""Monte Carlo of the paper's arm4 case on a real ``distributed.LocalCluster`` against a serial run.

Every draw is seeded by (seed, draw), so the Dask run and the serial one (``workers=0``, this
process, in order) must give the same estimates, hence the same medians and quartiles.
"""

from __future__ import annotations

import csv

import pytest

from dynid.cli import main
from dynid.fleet import run_montecarlo
from dynid.paper import METHODS, THETA_TRUE

pytest.importorskip("distributed")

# 6 s of the paper's 20 s steps keep the test fast; both methods are fixed (no automatic choice).
DURATION = 6.0  # [s]
RUN = {"methods": ("regressive-rectangular", "butterworth"), "duration": DURATION, "seed": 3}


@pytest.fixture(scope="module")
def serial():
    return run_montecarlo(4, workers=0, **RUN)


def test_dask_run_matches_the_serial_run_draw_by_draw(serial):
    dask = run_montecarlo(4, workers=2, **RUN)
    assert [(r.draw, r.method) for r in dask.rows] == [(r.draw, r.method) for r in serial.rows]
    assert [r.theta for r in dask.rows] == [r.theta for r in serial.rows]
    for a, b in zip(dask.summaries, serial.summaries, strict=True):
        assert (a.median, a.q25, a.q75, a.parameter_median) == (
            b.median,
            b.q25,
            b.q75,
            b.parameter_median,
        )


def test_draws_differ_and_errors_are_relative_to_the_truth(serial):
    fixed = [r for r in serial.rows if r.method == "regressive-rectangular"]
    assert all(r.status == "ok" for r in serial.rows)
    assert len({r.theta for r in fixed}) == 4  # four different noise draws
    for r in fixed:
        assert r.truth == THETA_TRUE
        assert r.max_rel_error == pytest.approx(
            max(abs(t - s) / s for t, s in zip(r.theta, THETA_TRUE, strict=True))
        )
    s = serial.summaries[1]
    assert s.method == "butterworth" and s.q25 <= s.median <= s.q75 and s.draws == 4


def test_perturbed_arms_are_simulated_per_draw():
    result = run_montecarlo(2, ["regressive-rectangular"], duration=4.0, perturb=0.1, workers=0)
    truths = [r.truth for r in result.rows]
    assert truths[0] != truths[1] and THETA_TRUE not in truths


def test_the_command_writes_the_tables(tmp_path, capsys):
    out = tmp_path / "mc"
    argv = ["benchmark", "--draws", "2", "--methods", "butterworth", "--duration", "4"]
    assert main([*argv, "--workers", "0", "--out", str(out)]) == 0
    assert "butterworth" in capsys.readouterr().out
    with (out / "summary.csv").open() as handle:
        (row,) = csv.DictReader(handle)
    assert row["method"] == "butterworth" and row["draws"] == "2"
    with (out / "draws.csv").open() as handle:
        assert len(list(csv.DictReader(handle))) == 2


def test_bad_methods_are_one_line_and_exit_code_2(capsys):
    assert main(["benchmark", "--draws", "2", "--methods", "magic", "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert "unknown method 'magic'" in err and err.count("\n") == 1
    assert main(["benchmark", "--urdf", "ur5", "--workers", "0"]) == 2


def test_the_help_lists_every_method():
    from dynid.commands.benchmark import METHOD_HELP

    assert all(m in METHOD_HELP for m in METHODS)
