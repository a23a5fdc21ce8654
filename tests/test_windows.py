"""Weighting windows of the regressive filters: eq. (20), eq. (21) and the extra named windows."""

import numpy as np
import pytest

from dynid.exceptions import DynidError, FilterConfigError
from dynid.filters.windows import WINDOWS, window_name, window_weights


@pytest.mark.parametrize("half_width", [1, 2, 7, 100])
def test_harris_is_eq20_with_zero_end_weights(half_width):
    # Paper, section "Regressive Differential Filters", eq. (20), t in samples on [-M, M].
    m = np.arange(-half_width, half_width + 1)
    c = np.pi * m / half_width
    expected = 0.36 + 0.49 * np.cos(c) + 0.14 * np.cos(2 * c) + 0.01 * np.cos(3 * c)
    w = window_weights("harris", half_width)
    interior = slice(1, -1)
    np.testing.assert_allclose(w[interior], expected[interior], rtol=0, atol=1e-15)
    assert w[0] == 0.0 and w[-1] == 0.0  # 0.36 - 0.49 + 0.14 - 0.01 = 0 exactly
    assert w[half_width] == pytest.approx(1.0)
    assert np.count_nonzero(w) == 2 * half_width - 1


def test_rectangular_is_eq21():
    w = window_weights("rectangular", 10)
    np.testing.assert_array_equal(w, np.full(21, 1 / 21))


@pytest.mark.parametrize("name", sorted(WINDOWS))
def test_named_windows_are_symmetric_nonnegative_and_peak_at_centre(name):
    w = window_weights(name, 25)
    np.testing.assert_array_equal(w, w[::-1])
    assert np.all(w >= 0)
    assert np.argmax(w) == 25 or name == "rectangular"


def test_hann_blackman_vanish_at_ends_and_gaussian_width():
    for name in ("hann", "blackman"):
        w = window_weights(name, 8)
        assert w[0] == 0.0 and w[-1] == 0.0
    g = window_weights("gaussian", 10)
    assert g[-1] == pytest.approx(np.exp(-0.5 / 0.4**2))
    assert g[10] == 1.0


def test_names_are_case_insensitive():
    np.testing.assert_array_equal(window_weights("Harris", 5), window_weights("harris", 5))
    assert window_name("HANN") == "hann"


def test_callable_is_evaluated_at_u_equal_m_over_m():
    seen = []

    def tri(u):
        seen.append(u.copy())
        return 1 - np.abs(u)

    w = window_weights(tri, 4)
    np.testing.assert_allclose(seen[0], np.arange(-4, 5) / 4)
    np.testing.assert_allclose(w, [0, 0.25, 0.5, 0.75, 1, 0.75, 0.5, 0.25, 0])
    assert window_name(tri) == "tri"


def test_constant_callable_broadcasts():
    np.testing.assert_array_equal(window_weights(lambda u: 2.0, 3), np.full(7, 2.0))


def test_explicit_array_is_copied_not_modified():
    weights = np.array([0.0, 1.0, 2.0, 1.0, 0.0])
    w = window_weights(weights, 2)
    w[2] = 99
    assert weights[2] == 2.0
    assert window_name(weights) == "custom"


def test_unknown_name_lists_available_windows():
    with pytest.raises(FilterConfigError) as info:
        window_weights("hamming", 5)
    message = str(info.value)
    for name in WINDOWS:
        assert name in message
    assert isinstance(info.value, ValueError) and isinstance(info.value, DynidError)


@pytest.mark.parametrize(
    ("window", "match"),
    [
        (np.ones(6), "expected 2M\\+1 = 5"),
        (np.ones((5, 1)), "expected 2M\\+1 = 5"),
        (np.array([1.0, 1.0, -0.5, 1.0, 1.0]), "weight 2 \\(m = 0\\) is negative"),
        (np.array([1.0, np.nan, 1.0, 1.0, 1.0]), "weight 1 \\(m = -1\\) is not finite"),
        (np.zeros(5), "all zero"),
        (["a", "b", "c", "d", "e"], "array of numbers"),
        (lambda u: 1 / 0, "callable failed"),
        (lambda u: np.ones(3), "expected 2M\\+1 = 5"),
    ],
)
def test_bad_windows_raise(window, match):
    with pytest.raises(FilterConfigError, match=match):
        window_weights(window, 2)


def test_lambda_is_labelled_callable():
    assert window_name(lambda u: 1 - u**2) == "callable"
