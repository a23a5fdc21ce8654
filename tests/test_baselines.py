"""Baseline estimators and the DerivativeFilter interface that every estimator shares."""

import json

import numpy as np
import pytest
import scipy.signal

from dynid import RegressionFilter
from dynid.exceptions import FilterConfigError, SignalError
from dynid.filters import (
    ButterworthDifference,
    DerivativeFilter,
    FiniteDifference,
    SavitzkyGolay,
)

DT = 1e-3

# ---------------------------------------------------------------------------------------------
# The common interface (the identification engine relies on exactly this)

ESTIMATORS = [
    RegressionFilter(40, 3, dt=DT),
    RegressionFilter(12, 2, window="rectangular", dt=DT, edges="interp"),
    FiniteDifference(2, DT),
    SavitzkyGolay(25, 3, DT),
    ButterworthDifference(10.0, DT, order=2),
]
IDS = [e.name for e in ESTIMATORS]


@pytest.mark.parametrize("est", ESTIMATORS, ids=IDS)
def test_interface_shapes_channels_and_axes(est):
    assert isinstance(est, DerivativeFilter)
    rng = np.random.default_rng(1)
    q = np.cumsum(rng.standard_normal((700, 3)), axis=0) * 1e-3
    out = est.apply(q)
    assert out.shape == (est.order + 1, 700, 3)
    # Equal up to round-off (the order of operations may differ with the layout).
    tol = 1e-10 * np.abs(out).max(axis=(1, 2))[:, None]
    for j in range(3):
        assert np.all(np.abs(out[:, :, j] - est.apply(q[:, j])) <= tol)
    assert np.all(np.abs(est.apply(q.T, axis=1).transpose(0, 2, 1) - out) <= tol[:, :, None])


@pytest.mark.parametrize("est", ESTIMATORS, ids=IDS)
def test_interface_physical_units_on_a_slow_sine(est):
    # sin(2π t) at 1 kHz: every estimator gets the derivatives 0..2 right in the interior.
    t = np.arange(3000) * DT
    w = 2 * np.pi
    out = est.apply(np.sin(w * t))
    inner = slice(est.edge_samples + 1, t.size - est.edge_samples - 1)
    for i, exact in enumerate([np.sin(w * t), w * np.cos(w * t), -(w**2) * np.sin(w * t)]):
        err = np.max(np.abs(out[i][inner] - exact[inner])) / w**i
        assert err < 2e-3, (est.name, i, err)


@pytest.mark.parametrize("est", ESTIMATORS, ids=IDS)
def test_interface_with_dt_and_describe(est):
    other = est.with_dt(2 * DT)
    assert type(other) is type(est) and other.dt == 2 * DT and other.order == est.order
    assert other.name == est.name
    desc = json.loads(json.dumps(est.describe()))
    assert desc["name"] == est.name and desc["order"] == est.order and desc["dt"] == DT
    assert desc["edge_samples"] == est.edge_samples and est.edge_samples >= 1
    assert est.name in repr(est)


@pytest.mark.parametrize("est", ESTIMATORS, ids=IDS)
def test_interface_rejects_bad_signals(est):
    x = np.zeros((800, 2))
    x[123, 1] = np.nan
    with pytest.raises(SignalError, match="at sample 123 of channel 1"):
        est.apply(x)
    with pytest.raises(SignalError, match="needs at least"):
        est.apply(np.zeros(est.min_samples - 1))
    with pytest.raises(FilterConfigError, match="out of range"):
        est.apply(np.zeros(800), axis=2)
    est.apply(np.zeros(est.min_samples))


def test_names():
    assert FiniteDifference(2, DT).name == "finite-difference"
    assert SavitzkyGolay(50, 3, DT).name == "savgol(M=50,n=3)"
    assert ButterworthDifference(10, DT).name == "butterworth(10Hz)+central"


# ---------------------------------------------------------------------------------------------
# FiniteDifference


def test_finite_difference_stencils_are_the_classical_ones():
    fd = FiniteDifference(4, 0.1)
    np.testing.assert_allclose(fd.stencil(0), [1.0])
    np.testing.assert_allclose(fd.stencil(1), np.array([-0.5, 0, 0.5]) / 0.1, atol=1e-12)
    np.testing.assert_allclose(fd.stencil(2), np.array([1, -2, 1]) / 0.1**2, atol=1e-9)
    np.testing.assert_allclose(fd.stencil(3), np.array([-0.5, 1, 0, -1, 0.5]) / 0.1**3, atol=1e-8)
    np.testing.assert_allclose(fd.stencil(4), np.array([1, -4, 6, -4, 1]) / 0.1**4, atol=1e-7)
    assert fd.edge_samples == 2 and FiniteDifference(2).edge_samples == 1


def test_finite_difference_first_derivative_is_numpy_gradient():
    # numpy.gradient(edge_order=2): central inside, second-order one-sided at both ends.
    rng = np.random.default_rng(2)
    x = rng.standard_normal(50)
    out = FiniteDifference(2, 0.3).apply(x)
    np.testing.assert_array_equal(out[0], x)
    np.testing.assert_allclose(out[1], np.gradient(x, 0.3, edge_order=2), rtol=1e-12, atol=1e-12)
    second = (x[2:] - 2 * x[1:-1] + x[:-2]) / 0.3**2
    np.testing.assert_allclose(out[2][1:-1], second, rtol=1e-10)
    np.testing.assert_allclose(out[2][[0, -1]], second[[0, -1]], rtol=1e-10)


@pytest.mark.parametrize("i", [1, 2, 3, 4])
def test_finite_difference_is_exact_on_polynomials_of_stencil_degree(i):
    # The i-th derivative's 2p + 1 point stencil (interpolating polynomial, p = ceil(i/2)) is
    # exact up to degree 2p, edges included.
    degree = 2 * ((i + 1) // 2)
    rng = np.random.default_rng(i)
    poly = np.polynomial.Polynomial(rng.standard_normal(degree + 1))
    t = np.linspace(-1, 1, 41)
    out = FiniteDifference(4, t[1] - t[0]).apply(poly(t))
    exact = poly.deriv(i)(t)
    np.testing.assert_allclose(out[i], exact, rtol=0, atol=1e-8 * max(1, np.abs(exact).max()))


def test_finite_difference_converges_at_second_order():
    errors = []
    for dt in (0.02, 0.01):
        t = np.arange(0, 3, dt)
        out = FiniteDifference(2, dt).apply(np.sin(t))
        errors.append(np.max(np.abs(out[2][1:-1] + np.sin(t[1:-1]))))
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)


# ---------------------------------------------------------------------------------------------
# SavitzkyGolay


def test_savitzky_golay_wraps_scipy_and_equals_rectangular_interp_filter():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((300, 2))
    sg = SavitzkyGolay(10, 3, 0.01)
    out = sg.apply(x)
    for i in range(4):
        ref = scipy.signal.savgol_filter(x, 21, 3, deriv=i, delta=0.01, mode="interp", axis=0)
        np.testing.assert_allclose(out[i], ref, rtol=1e-13, atol=1e-13)
    ours = RegressionFilter(10, 3, "rectangular", dt=0.01, edges="interp").apply(x)
    np.testing.assert_allclose(ours, out, rtol=0, atol=1e-10 * np.abs(out).max())


def test_savitzky_golay_rejects_order_not_below_window():
    with pytest.raises(FilterConfigError, match="window of more than 3 samples"):
        SavitzkyGolay(1, 3)


# ---------------------------------------------------------------------------------------------
# ButterworthDifference


def test_butterworth_pipeline_is_sosfiltfilt_then_central_differences():
    rng = np.random.default_rng(4)
    x = np.cumsum(rng.standard_normal(2000)) * 1e-2
    est = ButterworthDifference(20.0, DT, order=2, filter_order=4)
    out = est.apply(x)
    sos = scipy.signal.butter(4, 20.0, fs=1 / DT, output="sos")
    smooth = scipy.signal.sosfiltfilt(sos, x)  # scipy's default padding: 3·(2·sections + 1)
    np.testing.assert_allclose(out[0], smooth, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(out[1:], FiniteDifference(2, DT).apply(smooth)[1:], rtol=1e-12)


def test_butterworth_edge_samples_cover_the_impulse_response():
    for fc in (5.0, 10.0, 50.0):
        est = ButterworthDifference(fc, DT)
        sos = scipy.signal.butter(4, fc, fs=1 / DT, output="sos")
        h = scipy.signal.sosfilt(sos, np.r_[1.0, np.zeros(20000)])
        h2 = np.abs(np.diff(h, 2))  # what the second differences see of the transient
        after = est.edge_samples - 1  # minus the one-sided difference sample
        assert h2[after:].sum() <= 1e-4 * h2.sum() < h2[after - 1 :].sum()
    assert (
        ButterworthDifference(5.0, DT).edge_samples > ButterworthDifference(10.0, DT).edge_samples
    )


@pytest.mark.parametrize(
    ("cutoff", "match"), [(0.0, "between 0 and"), (500.0, "Nyquist frequency 500"), ("x", "Hz")]
)
def test_butterworth_rejects_bad_cutoff(cutoff, match):
    with pytest.raises(FilterConfigError, match=match):
        ButterworthDifference(cutoff, DT)
    with pytest.raises(FilterConfigError, match="Nyquist"):
        ButterworthDifference(300.0, DT).with_dt(2e-3)
