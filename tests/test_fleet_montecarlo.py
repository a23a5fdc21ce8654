"""Monte Carlo on a real ``distributed.LocalCluster`` against a serial run: the paper's arm4 case
and the case of any robot (held-out torque error).

Every draw is seeded by (seed, draw), so the Dask run and the serial one (``workers=0``, this
process, in order) must give the same estimates, hence the same medians and quartiles.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from dynid.cli import main
from dynid.fleet import RobotCase, run_montecarlo
from dynid.identification import base_parameters, structural_regressor
from dynid.model.parametrization import StandardInertial
from dynid.model.robot import bundled_model_path, load_robot
from dynid.paper.run import METHODS, THETA_TRUE

pytest.importorskip("distributed")

# 6 s of the paper's 20 s steps keep the test fast; both methods are fixed (no automatic choice).
DURATION = 6.0  # [s]
RUN = {"methods": ("regressive-rectangular", "butterworth"), "duration": DURATION, "seed": 3}


@pytest.fixture(scope="module")
def serial():
    return run_montecarlo(4, workers=0, **RUN)


@pytest.mark.slow
def test_dask_run_matches_the_serial_run_draw_by_draw(serial):
    dask = run_montecarlo(4, workers=2, **RUN)
    assert [(r.draw, r.method) for r in dask.rows] == [(r.draw, r.method) for r in serial.rows]
    assert [r.theta for r in dask.rows] == [r.theta for r in serial.rows]
    for a, b in zip(dask.summaries, serial.summaries, strict=True):
        assert (a.median, a.q25, a.q75, a.breakdown_median) == (
            b.median,
            b.q25,
            b.q75,
            b.breakdown_median,
        )


def test_draws_differ_and_errors_are_relative_to_the_truth(serial):
    fixed = [r for r in serial.rows if r.method == "regressive-rectangular"]
    assert all(r.status == "ok" for r in serial.rows)
    assert len({r.theta for r in fixed}) == 4  # four different noise draws
    for r in fixed:
        assert r.truth == THETA_TRUE
        assert r.metric == pytest.approx(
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
    assert main(["benchmark", "--urdf", "no_such_robot.urdf", "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert "no_such_robot.urdf" in err and err.count("\n") == 1


def test_the_help_lists_every_method():
    from dynid.cli.benchmark import METHOD_HELP

    assert all(m in METHOD_HELP for m in METHODS)


# The case of any robot: the arm4's URDF read as any URDF (standard parameters, 4 joints: fast).
ARM4_URDF = str(bundled_model_path("arm4"))
ROBOT_RUN = {
    "robot": ARM4_URDF,
    "duration": 4.0,
    "seed": 1,
    "methods": ("butterworth", "harris:60:4"),
}


@pytest.fixture(scope="module")
def robot_serial():
    return run_montecarlo(3, workers=0, **ROBOT_RUN)


@pytest.mark.slow
def test_any_robot_on_dask_matches_the_serial_run(robot_serial):
    dask = run_montecarlo(3, workers=2, **ROBOT_RUN)
    assert [(r.draw, r.method, r.theta, r.metric) for r in dask.rows] == [
        (r.draw, r.method, r.theta, r.metric) for r in robot_serial.rows
    ]
    assert all(r.status == "ok" for r in dask.rows)
    assert dask.metric == "heldout_error" and len(dask.breakdown_names) == 4


def test_any_robot_is_judged_on_held_out_torques(robot_serial):
    # Every body and joint term of the start model is 1.3 × the truth, so its torques are 1.3 ×
    # the applied ones along any motion: a held-out error of exactly 30 %.
    rows = robot_serial.rows
    assert all(r.start_metric == pytest.approx(0.3, rel=1e-9) for r in rows)
    assert len({r.theta for r in rows if r.method == "butterworth"}) == 3  # three noise draws
    for r in rows:
        assert 0 < r.metric < 0.01  # far better than the start, never exact under noise
        assert r.metric <= max(r.breakdown) and r.metric >= min(r.breakdown)
    s = robot_serial.summaries[0]
    assert s.q25 <= s.median <= s.q75 and s.draws == 3 and s.failed == 0


@pytest.mark.slow
def test_exact_derivatives_without_noise_recover_the_base_parameters():
    # No noise and no quantisation, the simulation's own derivatives: the identification must
    # return the URDF's base parameters and predict the held-out motion, up to the consistent
    # estimator's small pull (weight 1e-3) towards the start model in weakly excited directions.
    result = run_montecarlo(
        1, ["exact-derivatives"], robot=ARM4_URDF, duration=3.0, noise=0.0, bits=0, workers=0
    )
    (row,) = result.rows
    assert row.status == "ok" and row.metric < 1e-5
    truth = np.asarray(row.truth)
    assert np.max(np.abs(np.asarray(row.theta) - truth)) < 2e-5 * np.max(np.abs(truth))
    case = RobotCase.of(ARM4_URDF)
    robot = load_robot(ARM4_URDF)
    pi = StandardInertial(robot).from_model(robot.model)
    base = base_parameters(structural_regressor(robot.model), StandardInertial(robot).names)
    assert truth == pytest.approx(base.from_standard(pi[: 10 * 4]), rel=1e-12)
    assert case.parameter_names == result.parameter_names


def test_perturbed_robots_are_simulated_per_draw():
    result = run_montecarlo(
        2, ["butterworth"], robot=ARM4_URDF, duration=3.0, perturb=0.2, workers=0
    )
    a, b = result.rows
    assert a.truth != b.truth and a.status == b.status == "ok"
    assert a.metric < 0.01 and b.metric < 0.01


def test_the_command_benchmarks_any_robot(tmp_path, capsys):
    out = tmp_path / "mc"
    argv = ["benchmark", "--urdf", ARM4_URDF, "--draws", "1", "--methods", "butterworth:7"]
    assert main([*argv, "--duration", "3", "--workers", "0", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "held-out motion" in text and "butterworth:7" in text
    with (out / "draws.csv").open() as handle:
        (row,) = csv.DictReader(handle)
    assert float(row["heldout_error"]) < 0.01 and float(row["start_heldout_error"]) > 0.29
    assert {"heldout_error_joint1", "heldout_error_joint4", "theta_link1.Izz"} <= set(row)
    assert float(row["truth_link1.Izz"]) == pytest.approx(51.4)


def test_a_draw_whose_robot_cannot_be_simulated_is_error_rows(monkeypatch):
    from dynid.exceptions import SimulationError

    def diverge(self, truth):
        raise SimulationError("joint2 diverged at t = 1.2 s")

    monkeypatch.setattr(RobotCase, "simulate", diverge)
    case = RobotCase.of(ARM4_URDF, duration=3.0, perturb=0.2)
    rows = case.draw(None, 0, ["butterworth", "auto"])
    assert [r.status for r in rows] == ["error", "error"]
    assert all("joint2 diverged" in r.error and len(r.truth) == 22 for r in rows)
