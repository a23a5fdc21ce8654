"""RegressionFilter: the paper's eq. (5)-(21), exactness, scipy agreement, edges, bad input."""

import json
import math
from fractions import Fraction

import numpy as np
import pytest
from scipy.signal import savgol_filter

from dynid import RegressionFilter
from dynid.exceptions import DynidError, FilterConfigError, SignalError
from dynid.filters.windows import WINDOWS, window_weights
from dynid.paper.experiments import PAPER_APPROXIMATION_ERRORS, approximation_errors

# ---------------------------------------------------------------------------------------------
# The paper's numbers and formulas


def test_paper_approximation_errors_to_six_significant_digits():
    # Paper, section "Regressive Differential Filters": "For the frequency ω = 10 [rad] and
    # M = 100 the average approximation error of individual filters is respectively equal to:
    # 0.0533604%, 0.0442875%, 3.11234%, 2.84098%" (Harris window eq. (20), n = 3, Δ = 1 ms).
    filt = RegressionFilter(100, 3, window="harris", dt=1e-3)
    g = filt.frequency_response(10.0)[:, 0]
    ideal = filt.ideal_response(10.0)[:, 0]
    percent = 100 * np.abs(g - ideal) / np.abs(ideal)
    assert [f"{v:.6g}" for v in percent] == ["0.0533604", "0.0442875", "3.11234", "2.84098"]
    np.testing.assert_allclose(approximation_errors(), PAPER_APPROXIMATION_ERRORS, rtol=1e-6)


def _paper_transmittance(half_width, order, weights, dt, omega):
    # Eq. (9), (14), (18) written out in the paper's raw basis (fine for small M and n).
    m = np.arange(-half_width, half_width + 1) * dt
    fact = np.array([math.factorial(i) for i in range(order + 1)], dtype=float)
    powers = m[None, :] ** np.arange(order + 1)[:, None]
    a = (powers * weights) @ powers.T / np.outer(fact, fact)  # eq. (9)
    w_vec = (powers * weights) @ np.exp(1j * np.outer(m, omega)) / fact[:, None]  # W_i(-ω)
    return np.linalg.solve(a, w_vec)  # eq. (18): G = A⁻¹ W(ω)


@pytest.mark.parametrize("window", ["harris", "rectangular", "blackman"])
def test_frequency_response_is_eq18(window):
    half_width, order, dt = 12, 3, 0.01
    omega = np.array([0.0, 0.7, 5.0, 40.0, 250.0])
    filt = RegressionFilter(half_width, order, window=window, dt=dt)
    expected = _paper_transmittance(half_width, order, filt.weights, dt, omega)
    np.testing.assert_allclose(filt.frequency_response(omega), expected, rtol=1e-9, atol=1e-9)


def test_ideal_response_and_dc_gain():
    filt = RegressionFilter(20, 4, dt=0.002)
    omega = np.array([0.0, 3.0, 11.0])
    np.testing.assert_allclose(
        filt.ideal_response(omega), np.array([(1j * omega) ** i for i in range(5)])
    )
    g0 = filt.frequency_response(0.0)[:, 0]
    scale = np.abs(filt.kernels).sum(axis=1)
    np.testing.assert_allclose(g0 / scale, [1 / scale[0], 0, 0, 0, 0], atol=1e-13)


def test_interior_output_is_eq8_to_eq10():
    # The fitted coefficients a_ik of eq. (7)-(10) at an interior sample, solved in the raw basis.
    half_width, order, dt = 8, 3, 0.05
    rng = np.random.default_rng(11)
    x = rng.standard_normal(60)
    filt = RegressionFilter(half_width, order, window="hann", dt=dt)
    out = filt.apply(x)
    k = 30
    m = np.arange(-half_width, half_width + 1)
    w = filt.weights
    fact = np.array([math.factorial(i) for i in range(order + 1)], dtype=float)
    powers = (dt * m)[None, :] ** np.arange(order + 1)[:, None] / fact[:, None]
    a = (powers * w) @ powers.T
    b = (powers * w) @ x[k + m]
    np.testing.assert_allclose(out[:, k], np.linalg.solve(a, b), rtol=1e-10)


# ---------------------------------------------------------------------------------------------
# Kernels: exactness, symmetry


def _exact_kernel(offsets, weights, order, deriv):
    # Weighted least squares in exact rational arithmetic (weights taken as exact binary floats).
    ws = [Fraction(float(v)) for v in weights]
    ms = [Fraction(int(v)) for v in offsets]
    n = order + 1
    gram = [
        [sum(w * m ** (a + b) for w, m in zip(ws, ms, strict=True)) for b in range(n)]
        for a in range(n)
    ]
    rhs = [Fraction(int(r == deriv)) for r in range(n)]
    aug = [[*row, rhs[r]] for r, row in enumerate(gram)]
    for col in range(n):
        piv = next(r for r in range(col, n) if aug[r][col] != 0)
        aug[col], aug[piv] = aug[piv], aug[col]
        for r in range(n):
            if r != col and aug[r][col] != 0:
                f = aug[r][col] / aug[col][col]
                aug[r] = [u - f * v for u, v in zip(aug[r], aug[col], strict=True)]
    coef = [aug[r][n] / aug[r][r] for r in range(n)]
    return np.array(
        [
            float(w * sum(c * m**j for j, c in enumerate(coef)) * math.factorial(deriv))
            for w, m in zip(ws, ms, strict=True)
        ]
    )


@pytest.mark.parametrize(
    ("window", "half_width", "order"), [("rectangular", 24, 4), ("harris", 20, 5)]
)
def test_kernels_match_exact_rational_least_squares(window, half_width, order):
    # scipy.signal.savgol_coeffs(49, 4) is off by 4.5e-11 (relative) here; ours must be exact.
    filt = RegressionFilter(half_width, order, window=window)
    m = np.arange(-half_width, half_width + 1)
    for i in range(order + 1):
        exact = _exact_kernel(m, filt.weights, order, i)
        np.testing.assert_allclose(filt.kernels[i], exact, rtol=0, atol=1e-14 * np.abs(exact).max())


@pytest.mark.parametrize(("window", "order"), [("gaussian", 7), ("harris", 5), ("hann", 8)])
def test_one_sided_edge_taps_match_exact_rational_least_squares(window, order):
    # The taps of the truncated fit at the first sample (eq. (6) over samples 0..M), read off
    # the filter's impulse responses, against the exact weighted least-squares solution.
    half_width, n_samples, dt = 9, 21, 0.5
    filt = RegressionFilter(half_width, order, window=window, dt=dt)
    taps = filt.apply(np.eye(n_samples), axis=0)[:, 0, :]  # output sample 0, every input sample
    offsets = np.arange(half_width + 1)
    for i in range(order + 1):
        exact = _exact_kernel(offsets, filt.weights[half_width:], order, i) / dt**i
        np.testing.assert_allclose(
            taps[i, : half_width + 1], exact, rtol=0, atol=1e-14 * np.abs(exact).max()
        )
        assert np.all(taps[i, half_width + 1 :] == 0)


def test_wide_high_order_kernels_keep_their_moments():
    # scipy's savgol_coeffs(201, 7) taps sum to 8e-7; the moment conditions must hold here.
    for half_width, order in [(100, 7), (500, 8)]:
        filt = RegressionFilter(half_width, order, window="rectangular")
        m = np.arange(-half_width, half_width + 1) / half_width
        for i in range(order + 1):
            for j in range(order + 1):
                # sum_m h_i[m] m^j / j! = δ_ij in units of M^i.
                moment = filt.kernels[i] @ m**j * half_width**i / math.factorial(j)
                assert moment == pytest.approx(float(i == j), abs=1e-9)


@pytest.mark.parametrize("window", sorted(WINDOWS))
@pytest.mark.parametrize("order", [0, 1, 2, 3, 4, 5])
def test_kernels_of_symmetric_windows_are_even_or_odd(window, order):
    filt = RegressionFilter(30, order, window=window, dt=0.01)
    for i, kern in enumerate(filt.kernels):
        np.testing.assert_allclose(kern[::-1], (-1) ** i * kern, atol=1e-12 * np.abs(kern).max())
    assert filt.kernels.shape == (order + 1, 61)


def test_orders_two_and_three_share_a0_and_a2_for_symmetric_windows():
    k2 = RegressionFilter(40, 2, dt=0.01).kernels
    k3 = RegressionFilter(40, 3, dt=0.01).kernels
    np.testing.assert_allclose(k3[[0, 2]], k2[[0, 2]], rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# Polynomial exactness (edges included), property style


def _check_polynomial(rng, half_width, order, n_samples, window, edges, dt=1e-3):
    filt = RegressionFilter(half_width, order, window=window, dt=dt, edges=edges)
    t = np.arange(n_samples) * dt + rng.uniform(-5, 5)
    centre = t.mean()
    # Local scale of the fits: the polynomial is O(1) over one window (or the whole signal).
    scale = min(half_width, (n_samples - 1) / 2) * dt
    poly = np.polynomial.Polynomial(rng.standard_normal(order + 1))
    s = (t - centre) / scale
    x = poly(s)
    out = filt.apply(x)
    assert out.shape == (order + 1, n_samples)
    floor = None
    for i in range(order + 1):
        exact = poly.deriv(i)(s) / scale**i
        err = np.abs(out[i] - exact)
        if np.max(err) < 1e-9 * np.max(np.abs(exact)):
            continue
        # Steep one-sided fits of high order (edge taps up to ~1000x the interior ones) amplify
        # rounding: of x itself and of the taps, which are exact to ~1e-15 of the largest one
        # (see test_kernels_match_exact_rational_least_squares). Then the error must stay within
        # a small multiple of the round-off scale eps·sum_j |h_kj|·|x_j| of each output k, the
        # taps h_kj read off the filter's impulse responses.
        if floor is None:
            taps = filt.apply(np.eye(n_samples), axis=0)  # taps[i, k, j]: output k, sample j
            floor = np.finfo(float).eps * np.abs(taps) @ np.abs(x)
        worst = np.max(err / floor[i])
        assert worst < 1000, (window, half_width, order, n_samples, edges, i, worst)


@pytest.mark.parametrize("window", ["harris", "rectangular", "gaussian"])
@pytest.mark.parametrize("edges", ["truncated", "interp"])
def test_exact_on_polynomials_at_half_width_500_order_8(window, edges):
    rng = np.random.default_rng(500)
    _check_polynomial(rng, 500, 8, 1001 + 250, window, edges)


@pytest.mark.parametrize("seed", range(12))
def test_exact_on_random_polynomials(seed):
    rng = np.random.default_rng(seed)
    window = str(rng.choice(sorted(WINDOWS)))
    edges = str(rng.choice(["truncated", "interp"]))
    half_width = int(rng.choice([1, 2, 3, 5, 9, 30, 80, 200]))
    zero_ends = window in ("harris", "hann", "blackman")
    nonzero_edge = half_width if zero_ends else half_width + 1
    max_order = min(8, (2 * half_width - 2 if zero_ends else 2 * half_width))
    if edges == "truncated":
        max_order = min(max_order, nonzero_edge - 1)
    if max_order < 0:
        window, max_order = "rectangular", min(8, half_width)
    order = int(rng.integers(0, max_order + 1))
    n_samples = 2 * half_width + 1 + int(rng.integers(0, half_width + 1))
    _check_polynomial(rng, half_width, order, n_samples, window, edges)


@pytest.mark.parametrize(
    ("half_width", "order", "n_samples"), [(50, 3, 40), (50, 6, 80), (10, 2, 3)]
)
def test_exact_on_polynomials_for_signals_shorter_than_the_window(half_width, order, n_samples):
    rng = np.random.default_rng(n_samples)
    _check_polynomial(rng, half_width, order, n_samples, "rectangular", "truncated")
    if n_samples > 2 * order + 2:
        _check_polynomial(rng, half_width, order, n_samples, "harris", "truncated")


# ---------------------------------------------------------------------------------------------
# Edges


def _weighted_polyfit_derivatives(samples, offsets, weights, order, dt):
    keep = weights > 0
    coef = np.polyfit(offsets[keep] * dt, samples[keep], order, w=np.sqrt(weights[keep]))
    return np.array(
        [
            np.polyval(np.polyder(coef, i), 0.0) if i else np.polyval(coef, 0.0)
            for i in range(order + 1)
        ]
    )


@pytest.mark.parametrize("window", ["harris", "rectangular", "hann"])
def test_truncated_edges_are_eq6_over_existing_samples(window):
    half_width, order, dt = 7, 3, 0.1
    rng = np.random.default_rng(3)
    x = rng.standard_normal(40)
    out = RegressionFilter(half_width, order, window=window, dt=dt).apply(x)
    w = window_weights(window, half_width)
    for k in [0, 1, 3, 6, 33, 38, 39]:
        lo, hi = max(0, k - half_width), min(x.size - 1, k + half_width)
        offsets = np.arange(lo, hi + 1) - k
        expected = _weighted_polyfit_derivatives(
            x[lo : hi + 1], offsets, w[offsets + half_width], order, dt
        )
        np.testing.assert_allclose(out[:, k], expected, rtol=1e-9, atol=1e-9)


def test_interp_edges_evaluate_the_first_and_last_full_fit():
    half_width, order, dt = 6, 3, 0.1
    rng = np.random.default_rng(4)
    x = rng.standard_normal(30)
    out = RegressionFilter(half_width, order, window="harris", dt=dt, edges="interp").apply(x)
    w = window_weights("harris", half_width)
    for k in [0, 2, 5, 24, 27, 29]:
        start = 0 if k < half_width else x.size - 2 * half_width - 1
        offsets = np.arange(start, start + 2 * half_width + 1) - k
        expected = _weighted_polyfit_derivatives(
            x[start : start + 2 * half_width + 1], offsets, w, order, dt
        )
        np.testing.assert_allclose(out[:, k], expected, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("half_width", list(range(1, 26)))
def test_rectangular_interp_equals_scipy_savgol_filter(half_width):
    # scipy.signal.savgol_filter(x, 2M + 1, n, deriv=i, delta=dt, mode="interp"), W <= 51, n <= 4.
    rng = np.random.default_rng(half_width)
    x = rng.standard_normal(130)
    dt = 0.02
    for order in range(min(4, 2 * half_width) + 1):
        out = RegressionFilter(half_width, order, "rectangular", dt=dt, edges="interp").apply(x)
        for i in range(order + 1):
            ref = savgol_filter(x, 2 * half_width + 1, order, deriv=i, delta=dt, mode="interp")
            np.testing.assert_allclose(out[i], ref, rtol=0, atol=1e-10 * np.abs(ref).max())


@pytest.mark.parametrize("edges", ["truncated", "interp"])
def test_time_reversal_mirrors_the_edges(edges):
    rng = np.random.default_rng(5)
    x = rng.standard_normal(300)
    filt = RegressionFilter(40, 4, dt=0.01, edges=edges)
    fwd, back = filt.apply(x), filt.apply(x[::-1])
    for i in range(5):
        np.testing.assert_allclose(
            back[i][::-1], (-1) ** i * fwd[i], atol=1e-9 * np.abs(fwd[i]).max()
        )


# ---------------------------------------------------------------------------------------------
# Linearity, methods, layout


@pytest.mark.parametrize("edges", ["truncated", "interp"])
@pytest.mark.parametrize("method", ["fft", "direct"])
def test_linearity(edges, method):
    rng = np.random.default_rng(6)
    x, y = rng.standard_normal((2, 500))
    a, b = 2.5, -0.75
    filt = RegressionFilter(20, 3, "blackman", dt=0.01, edges=edges, method=method)
    lhs = filt.apply(a * x + b * y)
    rhs = a * filt.apply(x) + b * filt.apply(y)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-10 * np.abs(rhs).max())


@pytest.mark.parametrize(
    ("half_width", "n_samples"), [(3, 7), (3, 1000), (40, 81), (40, 82), (40, 5000), (100, 70001)]
)
def test_fft_and_direct_methods_agree(half_width, n_samples):
    rng = np.random.default_rng(n_samples)
    x = np.cumsum(rng.standard_normal(n_samples))
    fft = RegressionFilter(half_width, 3, "gaussian", dt=0.01, method="fft").apply(x)
    direct = RegressionFilter(half_width, 3, "gaussian", dt=0.01, method="direct").apply(x)
    for i in range(4):
        np.testing.assert_allclose(fft[i], direct[i], rtol=0, atol=1e-11 * np.abs(direct[i]).max())


def test_channels_and_axes():
    rng = np.random.default_rng(7)
    q = rng.standard_normal((400, 3))
    filt = RegressionFilter(15, 2, dt=0.005)
    out = filt.apply(q)
    assert out.shape == (3, 400, 3) and out.flags.c_contiguous
    for j in range(3):
        np.testing.assert_allclose(out[:, :, j], filt.apply(q[:, j]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(filt.apply(q.T, axis=1), out.transpose(0, 2, 1), atol=1e-12)
    np.testing.assert_allclose(filt.apply(q.T, axis=-1), out.transpose(0, 2, 1), atol=1e-12)
    cube = rng.standard_normal((2, 300, 4))
    out3 = filt.apply(cube, axis=1)
    assert out3.shape == (3, 2, 300, 4)
    np.testing.assert_allclose(out3[:, 1, :, 2], filt.apply(cube[1, :, 2]), atol=1e-12)


def test_input_is_not_modified_and_integers_are_accepted():
    x = np.arange(50) ** 2
    before = x.copy()
    out = RegressionFilter(5, 2, dt=1.0).apply(x)
    np.testing.assert_array_equal(x, before)
    np.testing.assert_allclose(out[2], 2.0, rtol=1e-10)
    assert out.dtype == np.float64


# ---------------------------------------------------------------------------------------------
# Construction helpers and description


def test_from_window_seconds_and_with_dt():
    filt = RegressionFilter.from_window_seconds(0.2, 3, dt=1e-3, window="rectangular")
    assert filt.half_width == 100 and filt.window == "rectangular"
    assert filt.window_seconds == pytest.approx(0.2)
    other = filt.with_dt(2e-3)
    assert type(other) is RegressionFilter and other.dt == 2e-3 and other.half_width == 100
    for i in range(4):
        np.testing.assert_allclose(other.kernels[i], filt.kernels[i] / 2**i, rtol=1e-12)
    with pytest.raises(FilterConfigError, match="shorter than 2 sampling periods"):
        RegressionFilter.from_window_seconds(0.001, 1, dt=1e-3)
    with pytest.raises(FilterConfigError, match="positive seconds"):
        RegressionFilter.from_window_seconds(-1.0, 1, dt=1e-3)


def test_name_and_describe_are_json_able():
    filt = RegressionFilter(80, 4, dt=0.002)
    assert filt.name == "regressive-harris(M=80,n=4)"
    assert filt.edge_samples == 80
    desc = json.loads(json.dumps(filt.describe()))
    assert desc["name"] == filt.name and desc["half_width"] == 80 and desc["dt"] == 0.002
    custom = RegressionFilter(2, 1, window=[1, 2, 3, 2, 1], edges="interp")
    assert custom.name == "regressive-custom(M=2,n=1)+interp"
    assert json.loads(json.dumps(custom.describe()))["weights"] == [1, 2, 3, 2, 1]
    assert filt.kernels.flags.writeable is False


# ---------------------------------------------------------------------------------------------
# Bad input


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"half_width": 0, "order": 1}, "half_width must be an integer >= 1"),
        ({"half_width": 2.5, "order": 1}, "half_width must be an integer"),
        ({"half_width": 5, "order": -1}, "order must be an integer >= 0"),
        ({"half_width": 5, "order": True}, "order must be an integer"),
        ({"half_width": 5, "order": 1, "dt": 0.0}, "dt must be a positive"),
        ({"half_width": 5, "order": 1, "dt": float("nan")}, "dt must be a positive"),
        ({"half_width": 5, "order": 1, "dt": "fast"}, "dt must be a positive"),
        ({"half_width": 5, "order": 1, "window": "kaiser"}, "available: blackman, gaussian"),
        ({"half_width": 5, "order": 1, "edges": "valid"}, "edges must be one of"),
        ({"half_width": 5, "order": 1, "method": "magic"}, "method must be one of"),
        # Harris: w(±M) = 0, so 2M - 1 = 3 weighted samples in the interior for M = 2.
        ({"half_width": 2, "order": 3, "edges": "interp"}, "needs at least 4 non-zero"),
        # ... and only M = 4 at the one-sided edge fits for M = 4.
        ({"half_width": 4, "order": 4}, "edges='truncated' the one-sided fit"),
    ],
)
def test_bad_configuration(kwargs, match):
    with pytest.raises(FilterConfigError, match=match) as info:
        RegressionFilter(**kwargs)
    assert isinstance(info.value, ValueError) and isinstance(info.value, DynidError)


def test_harris_orders_allowed_by_the_effective_support():
    RegressionFilter(4, 3)  # one-sided edge fit: 4 weighted samples
    RegressionFilter(4, 6, edges="interp")  # interior: 2M - 1 = 7 weighted samples
    RegressionFilter(1, 2, window="rectangular", edges="interp")  # 3 samples, 3 coefficients
    RegressionFilter(1, 1, window="rectangular")  # 2 samples at the edges, 2 coefficients


def test_non_finite_value_names_sample_and_channel():
    x = np.zeros((100, 3))
    x[70, 2] = np.inf
    x[42, 1] = np.nan
    with pytest.raises(SignalError, match=r"\(nan\) at sample 42 of channel 1") as info:
        RegressionFilter(5, 2).apply(x)
    assert info.value.row == 42 and info.value.column == 1
    with pytest.raises(SignalError, match="at sample 3;"):
        RegressionFilter(5, 2).apply([0, 1, 2, np.nan, 4, 5, 6])
    with pytest.raises(SignalError, match=r"at sample 42 of channel \(1, 0\)"):
        RegressionFilter(5, 2).apply(x[:, :, None])


@pytest.mark.parametrize(
    ("signal", "filt", "axis", "err", "match"),
    [
        (np.zeros(20), RegressionFilter(5, 2), 1, FilterConfigError, "axis 1 is out of range"),
        (np.zeros(20), RegressionFilter(5, 2), 0.5, FilterConfigError, "axis must be an integer"),
        (np.zeros(2), RegressionFilter(5, 2), 0, SignalError, "needs at least 3"),
        (np.zeros(10), RegressionFilter(5, 2, edges="interp"), 0, SignalError, "at least 11"),
        (np.zeros(20, complex), RegressionFilter(5, 2), 0, SignalError, "complex"),
        (np.array(1.0), RegressionFilter(5, 2), 0, SignalError, "scalar"),
        (["a", "b", "c"], RegressionFilter(1, 1, "rectangular"), 0, SignalError, "real numbers"),
        # A window with a hole: in a 2-sample signal the fit at sample 0 has 1 weighted sample.
        (np.zeros(2), RegressionFilter(2, 1, window=[1, 0, 1, 0, 1]), 0, SignalError, "too short"),
    ],
)
def test_bad_signals(signal, filt, axis, err, match):
    with pytest.raises(err, match=match):
        filt.apply(signal, axis=axis)
