"""Standard errors of least squares with residuals correlated from sample to sample.

The QR-reduced data keep lag-1 products, so the residual correlation of any θ is known without
another pass over the samples; it must equal the correlation computed from the explicit residual
(pairs only within one log, across chunk boundaries too). The inflated covariance must reduce to
the textbook one for independent samples, and on synthetic AR(1) residuals it must match the
spread of the estimates over many draws, where the textbook covariance is several times too
small.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynid.identification.correlation import inflation, lag1_correlation
from dynid.identification.linear import fit_reduced
from dynid.identification.reduced import ReducedData


def _ar1(rng, shape, rho):
    e = np.empty(shape)
    e[0] = rng.standard_normal(shape[1:])
    for k in range(1, shape[0]):
        e[k] = rho * e[k - 1] + np.sqrt(1 - rho**2) * rng.standard_normal(shape[1:])
    return e


def _slow_regressor(rng, k, n, p):
    t = np.linspace(0, 1, k)[:, None, None]
    freq = rng.uniform(0.5, 3.0, (1, n, p))
    phase = rng.uniform(0, 2 * np.pi, (1, n, p))
    return np.sin(2 * np.pi * freq * t + phase)


def test_residual_correlation_from_the_reduced_data_is_the_explicit_one():
    rng = np.random.default_rng(0)
    k, n, p = 900, 3, 5
    y = _slow_regressor(rng, k, n, p)
    theta = rng.standard_normal(p)
    tau = y @ theta + 0.1 * _ar1(rng, (k, n), 0.7) + 0.05
    log = np.repeat([0, 1, 2], [400, 350, 150])  # three logs
    # Chunks of 128 samples: boundaries inside logs and at a log's start.
    blocks = [(y[a : a + 128], tau[a : a + 128], log[a : a + 128]) for a in range(0, k, 128)]
    data = ReducedData.from_blocks(blocks)
    assert data.pairs == k - 3
    trial = theta + 0.01 * rng.standard_normal(p)
    e = tau - y @ trial
    same = log[1:] == log[:-1]
    for j in range(n):
        x = e[:, j]
        m = x.mean()
        expected = (np.sum((x[:-1] * x[1:])[same]) / same.sum() - m**2) / np.var(x)
        assert data.residual_correlation(trial)[j] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    # One log, one chunk: the plain lag-1 autocorrelation, up to its (K-1)/K normalisation.
    one = ReducedData.from_arrays(y, tau)
    assert one.residual_correlation(trial)[0] == pytest.approx(lag1_correlation(e[:, 0]), rel=5e-3)
    # Selecting columns keeps the products of those columns.
    sub = data.columns([0, 2, 4])
    assert sub.residual_correlation(trial[[0, 2, 4]]) == pytest.approx(
        ReducedData.from_blocks(
            [(b[0][:, :, [0, 2, 4]], b[1], b[2]) for b in blocks]
        ).residual_correlation(trial[[0, 2, 4]]),
        rel=1e-9,
    )


def test_unit_inflation_is_the_textbook_covariance_and_a_common_factor_scales_it():
    rng = np.random.default_rng(1)
    y = _slow_regressor(rng, 500, 2, 4)
    tau = y @ np.ones(4) + 0.1 * rng.standard_normal((500, 2))
    data = ReducedData.from_arrays(y, tau)
    plain = fit_reduced(data, weights=np.array([1.0, 2.0]))
    same = fit_reduced(data, weights=np.array([1.0, 2.0]), inflation=np.ones(2))
    np.testing.assert_allclose(same.cov, plain.cov, rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(same.beta, plain.beta)
    four = fit_reduced(data, weights=np.array([1.0, 2.0]), inflation=np.full(2, 4.0))
    np.testing.assert_allclose(four.cov, 4.0 * plain.cov, rtol=1e-9, atol=1e-15)


@pytest.mark.slow
def test_inflated_standard_errors_match_the_spread_under_ar1_residuals():
    rng = np.random.default_rng(2)
    k, n, p, rho = 600, 2, 3, 0.8
    y = _slow_regressor(rng, k, n, p)
    theta = np.array([1.0, -0.5, 2.0])
    estimates, textbook, corrected = [], [], []
    for _ in range(300):
        tau = y @ theta + _ar1(rng, (k, n), rho)
        data = ReducedData.from_arrays(y, tau)
        fit = fit_reduced(data)
        estimates.append(fit.beta)
        textbook.append(np.sqrt(np.diag(fit.cov)))
        factors = inflation(data.residual_correlation(fit.beta))
        corrected.append(np.sqrt(np.diag(fit_reduced(data, inflation=factors).cov)))
    spread = np.std(estimates, axis=0, ddof=1)
    # Independent-sample errors: (1 - ρ)/(1 + ρ) = 1/9 of the variance, a third of the spread.
    assert np.all(np.median(textbook, axis=0) < 0.5 * spread)
    ratio = np.median(corrected, axis=0) / spread
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio


def test_inflation_is_clipped():
    assert inflation(np.array([-0.5, 0.0, 0.5, 1.0, np.nan])) == pytest.approx(
        [1.0, 1.0, 3.0, 199.0, 1.0]
    )
    assert lag1_correlation(np.ones(10)) == 0.0 and lag1_correlation(np.arange(2.0)) == 0.0
