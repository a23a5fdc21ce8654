"""The accurate passband of a derivative filter (dynid.excite.passband)."""

from __future__ import annotations

import numpy as np
import pytest

from dynid.exceptions import InputError
from dynid.excite import PASSBAND_TOLERANCE, passband_edge
from dynid.filters import RegressionFilter, SavitzkyGolay

# The bisection stops where the error equals the tolerance to rounding: evaluated again on
# another grid (another array shape, another summation order) it may exceed the tolerance by a
# few ulps (0.010000000000000188 with numpy 2.4.6).
ROUNDING = 1e-9


def _error(f: RegressionFilter, w: np.ndarray) -> np.ndarray:
    """max_i |G_i(ω) - (iω)^i| / ω^i of eq. (18), against the ideal differentiators."""
    g = f.frequency_response(w)
    return np.max([np.abs(g[i] - (1j * w) ** i) / w**i for i in range(3)], axis=0)


def test_passband_edge_is_the_first_crossing_of_the_tolerance():
    f = RegressionFilter(80, 4, window="harris", dt=1e-3)
    edge = passband_edge(f, 0.01)
    assert _error(f, np.linspace(1e-3, edge, 2000)).max() <= 0.01 * (1 + ROUNDING)
    assert _error(f, np.array([edge * 1.001]))[0] > 0.01
    # A wider window has a narrower accurate passband.
    assert passband_edge(RegressionFilter(160, 4, dt=1e-3)) < edge
    assert PASSBAND_TOLERANCE == 0.01 and passband_edge(f) == edge


def test_passband_of_an_estimator_without_formula_is_read_off_its_impulse_response():
    # scipy's Savitzky-Golay filter is the rectangular-window regressive filter (eq. (21)).
    sg = SavitzkyGolay(50, 4, 1e-3)
    rect = RegressionFilter(50, 4, window="rectangular", dt=1e-3)
    assert not hasattr(sg, "frequency_response")
    assert passband_edge(sg) == pytest.approx(passband_edge(rect), rel=1e-6)


def test_passband_needs_second_derivatives():
    with pytest.raises(InputError, match="order 2"):
        passband_edge(RegressionFilter(20, 1, dt=1e-3))


def test_a_spec_is_parsed_at_dt_and_anything_else_refused_in_one_line():
    f = RegressionFilter(80, 4, window="harris", dt=1e-3)
    assert passband_edge("harris:80:4") == passband_edge(f)
    # The edge scales with the sampling rate: the same spec at 2 ms has half the passband.
    assert passband_edge("harris:80:4", dt=2e-3) == pytest.approx(passband_edge(f) / 2, rel=1e-9)
    with pytest.raises(InputError, match="unknown filter 'harris80'; expected ") as info:
        passband_edge("harris80")
    assert "\n" not in str(info.value)
    with pytest.raises(InputError, match="needs a derivative filter or a spec") as info:
        passband_edge(80)  # type: ignore[arg-type]
    assert "\n" not in str(info.value)
