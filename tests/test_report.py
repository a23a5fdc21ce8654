"""``dynid.workflow.report``: torque-fit figures against their definitions, the JSON, the table."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dynid import RegressionFilter, identify_robot, load_robot
from dynid.identification.result import FilterSelection
from dynid.simulation.simulator import default_setpoint, simulate
from dynid.workflow.report import TorqueFit, torque_fit

NAMES = ("a", "b", "c")


def arrays(seed=0, k=500):
    rng = np.random.default_rng(seed)
    measured = rng.standard_normal((k, 3)) * [10.0, 1.0, 0.1]
    predicted = measured + rng.standard_normal((k, 3)) * [0.1, 0.02, 0.01]
    return measured, predicted


def test_figures_match_their_definitions():
    measured, predicted = arrays()
    prior = measured * 1.1
    truth = measured + 0.001
    fit = torque_fit("x", ["f.csv"], NAMES, measured, predicted, prior=prior, truth=truth)
    rms = np.sqrt((measured**2).mean(axis=0))
    res = np.sqrt(((measured - predicted) ** 2).mean(axis=0))
    np.testing.assert_allclose(fit.torque_rms, rms)
    np.testing.assert_allclose(fit.residual_rms, res)
    np.testing.assert_allclose(fit.nrmse, res / rms)
    # Overall: all joints pooled, i.e. the RMS ratio of the flattened arrays (same K per joint).
    flat = np.linalg.norm(measured - predicted) / np.linalg.norm(measured)
    assert fit.relative_rms == pytest.approx(flat, rel=1e-12)
    # A prior 10 % too large on every sample: NRMSE exactly 0.1 on every joint and overall.
    np.testing.assert_allclose(fit.prior_nrmse, 0.1, rtol=1e-12)
    assert fit.prior_relative_rms == pytest.approx(0.1, rel=1e-12)
    truth_res = np.sqrt(((truth - predicted) ** 2).mean(axis=0))
    np.testing.assert_allclose(fit.truth_nrmse, truth_res / np.sqrt((truth**2).mean(axis=0)))
    np.testing.assert_allclose(
        fit.prior_truth_nrmse,
        np.sqrt(((truth - prior) ** 2).mean(axis=0)) / np.sqrt((truth**2).mean(axis=0)),
    )


@pytest.mark.parametrize("scale", [1e-3, 2.0, 1e4])
def test_figures_are_scale_invariant_and_zero_for_a_perfect_fit(scale):
    measured, predicted = arrays(seed=1)
    a = torque_fit("x", [], NAMES, measured, predicted)
    b = torque_fit("x", [], NAMES, scale * measured, scale * predicted)
    np.testing.assert_allclose(a.nrmse, b.nrmse, rtol=1e-12)
    assert a.relative_rms == pytest.approx(b.relative_rms, rel=1e-12)
    perfect = torque_fit("x", [], NAMES, measured, measured)
    assert perfect.relative_rms == 0.0 and np.all(perfect.nrmse == 0.0)


def test_joint_without_torque_is_null_in_json():
    measured, predicted = arrays()
    measured[:, 1] = 0.0
    predicted[:, 1] = 0.0
    fit = torque_fit("x", ["f"], NAMES, measured, predicted)
    assert np.isnan(fit.nrmse[1])
    d = json.loads(json.dumps(fit.to_dict(), allow_nan=False))
    assert d["joints"][1]["nrmse"] is None and d["joints"][0]["nrmse"] > 0
    assert "truth_relative_rms" not in d  # no truth given, no truth figures


def test_shapes_must_agree():
    with pytest.raises(ValueError, match="must be"):
        torque_fit("x", [], NAMES, np.zeros((4, 3)), np.zeros((4, 2)))


@pytest.fixture(scope="module")
def logs():
    robot = load_robot("arm4")
    return robot, [
        simulate(robot, default_setpoint(robot, "fourier", 4.0, seed=s), 4.0, seed=s)
        for s in (0, 1)
    ]


@pytest.fixture(scope="module")
def report(logs):
    robot, (train, held) = logs
    return identify_robot(robot, [train], validate=[held, held], filter="harris:200:6")


def test_training_figures_are_the_model_on_every_filtered_sample(report, logs):
    # The definition, computed here from its parts: the log through the filter (outputs 0..2 of
    # the positions, 0 of the torque), the M samples at each end left out, the identified model's
    # whole inverse dynamics at every other sample.
    robot, (train, _) = logs
    r = report.result
    model = r.parametrization.to_robot(robot, r.theta)
    f = RegressionFilter(200, 6, dt=train.dt)
    d = f.apply(train.q, axis=0)[:, 200:-200]
    tau = f.apply(train.tau, axis=0)[0][200:-200]
    residual = tau - model.inverse_dynamics(d[0], d[1], d[2])
    assert report.training.n_samples == tau.shape[0]
    rms = np.sqrt(np.mean(residual**2, axis=0))
    np.testing.assert_allclose(report.training.residual_rms, rms, rtol=1e-9)
    np.testing.assert_allclose(report.training.torque_rms, np.sqrt(np.mean(tau**2, axis=0)))
    # The engine scores its own decimated samples: the same residual, statistically.
    np.testing.assert_allclose(report.training.residual_rms, r.residual_rms, rtol=0.2)


def test_pooled_validation_of_identical_logs_equals_each(report):
    one, two = report.validation
    total = report.validation_total
    np.testing.assert_allclose(one.nrmse, two.nrmse)
    np.testing.assert_allclose(total.nrmse, one.nrmse, rtol=1e-12)
    assert total.n_samples == 2 * one.n_samples
    assert isinstance(total, TorqueFit) and total.truth_nrmse is not None


def test_json_report(report, tmp_path):
    path = report.write_json(tmp_path / "r.json")
    d = json.loads(path.read_text())
    assert path.read_text() == report.to_json()
    r = report.result
    assert d["rank"] == r.rank and len(d["base_parameters"]) == r.rank
    first = d["base_parameters"][0]
    assert set(first) == {
        "expression",
        "value",
        "std",
        "rel_std_percent",
        "poorly_identified",
        "excited",
    }
    assert first["expression"] == r.base_names[0]
    assert d["filter"]["name"] == "regressive-harris(M=200,n=6)"
    assert d["robot"]["joints"] == ["joint1", "joint2", "joint3", "joint4"]
    assert len(d["validation"]) == 2 and d["validation_total"]["n_samples"] > 0
    assert d["training"]["relative_rms"] == pytest.approx(report.training.relative_rms)
    assert d["physically_consistent"] is True
    assert d["condition_number"] == pytest.approx(r.condition_number)


def test_table(report):
    text = report.table()
    r = report.result
    assert "filter: regressive-harris(M=200,n=6)" in text
    assert f"base parameters: {r.rank}" in text
    assert "β1 " in text and f"β{r.rank} " in text
    for joint in report.joint_names:
        assert joint in text
    assert f"{100 * report.validation_total.relative_rms:.4g}" in text
    assert "vs truth" in text  # the simulated logs carry their noise-free torques


def test_table_lists_filter_scores_best_first(report):
    selection = FilterSelection(
        chosen="f2", candidates=("f1", "f2", "f3"), scores=(0.3, 0.1, 0.2), criterion="test"
    )
    result = type(report.result)(**{**report.result.__dict__, "filter_selection": selection})
    from dataclasses import replace

    lines = replace(report, result=result)._filter_lines()
    assert "chosen automatically" in lines[0]
    assert lines[1].split()[:3] == ["*", "1.", "f2"]
    assert lines[2].split()[:2] == ["2.", "f3"] and lines[3].split()[:2] == ["3.", "f1"]


def test_poorly_identified_warnings_collapse_in_the_table(report):
    from dataclasses import replace

    warnings = (
        "base parameter 'x' is poorly identified (rel. std 80 %)",
        "base parameter 'y' is poorly identified (rel. std 90 %)",
        "joint joint4 barely moves (range 0.001 rad): the parameters it alone excites are "
        "poorly identified",
    )
    text = replace(report, warnings=warnings).table()
    assert "warning: 2 base parameters poorly identified" in text
    assert "warning: joint joint4 barely moves" in text


def test_honest_parameter_report():
    """Relative stds beyond REL_STD_CAP are 'indistinguishable from zero', not 1e35 %."""
    from dynid.identification.result import REL_STD_CAP, _rel

    rel = _rel(np.array([1e-3, 1e-3, 1.0]), np.array([1e-30, 0.0, 4.0]))
    assert np.isinf(rel[0]) and np.isinf(rel[1]) and rel[2] == pytest.approx(25.0)
    assert REL_STD_CAP >= 1e3
