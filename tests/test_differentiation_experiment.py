"""The paper's sin(10 t) differentiation experiment (section "Differentiaton Results")."""

import numpy as np
import pytest

from dynid.exceptions import FilterConfigError
from dynid.filters import FiniteDifference, RegressionFilter
from dynid.paper.experiments import approximation_errors, quantize, run_differentiation_experiment


def test_quantize_is_a_16_bit_converter_over_minus_one_one():
    q = 2 / 2**16
    x = np.linspace(-1.2, 1.2, 100_001)
    y = quantize(x)
    codes = (y + 1) / q
    np.testing.assert_allclose(codes, np.round(codes), atol=1e-9)
    inside = (x >= -1) & (x <= 1 - q)
    assert np.max(np.abs(y - x)[inside]) <= q / 2 + 1e-15
    assert y.min() == -1 and y.max() == 1 - q  # clipped at full scale


@pytest.fixture(scope="module")
def experiment():
    estimators = [
        FiniteDifference(2, 1e-3),
        RegressionFilter(100, 3, dt=1e-3),
        RegressionFilter(75, 4, dt=1e-3),
        RegressionFilter(50, 4, "rectangular", dt=1e-3),
    ]
    return run_differentiation_experiment(duration=4.0, filters=estimators)


def test_difference_quotient_error_is_the_quantization_noise_prediction(experiment):
    # [1, -2, 1]/Δ² on white uniform quantization noise (variance q²/12): RMS of the error
    # sqrt(6 q²/12)/Δ², against the RMS ω²/√2 of the exact second derivative.
    q, dt, w = 2 / 2**16, 1e-3, 10.0
    predicted = np.sqrt(6 * q**2 / 12) / dt**2 / (w**2 / np.sqrt(2))
    dq = experiment.rows[0]
    assert dq.filter_name == "finite-difference"
    assert dq.rel_rms == pytest.approx(predicted, rel=0.05)
    assert dq.energy == pytest.approx(dq.rel_rms**2)


def test_regressive_bias_is_the_gain_error_of_eq18(experiment):
    # Without quantization the Harris M = 100, n = 3 filter only scales the sine by G_2(10):
    # the bias is the paper's third figure, 3.11234 %.
    row = experiment.rows[1]
    assert row.filter_name == "regressive-harris(M=100,n=3)"
    assert row.bias == pytest.approx(approximation_errors()[2], rel=1e-6)


def test_n4_filters_reach_the_papers_below_002_percent(experiment):
    assert experiment.best("harris").filter_name == "regressive-harris(M=75,n=4)"
    assert experiment.best("harris").rel_rms < 2e-4
    assert experiment.best("rectangular").rel_rms < 2e-4
    assert experiment.rows[0].rel_rms > 1000 * experiment.best("harris").rel_rms
    # Truncated edges: the error over every sample stays close to the interior one.
    for row in experiment.rows[1:]:
        assert row.rel_rms_all < 1.5 * row.rel_rms


def test_experiment_rejects_first_order_estimators():
    with pytest.raises(FilterConfigError, match="needs 2"):
        run_differentiation_experiment(duration=1.0, filters=[FiniteDifference(1, 1e-3)])
