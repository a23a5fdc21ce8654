"""The Fourier basis of the design and its grid bound (dynid.excite.basis)."""

from __future__ import annotations

import numpy as np
import pytest

from dynid.excite.basis import FourierBasis, period_grid


@pytest.mark.parametrize("rest", [True, False])
def test_basis_is_periodic_with_analytic_derivatives(rest):
    basis = FourierBasis(5, 2 * np.pi * 0.2, rest)
    rng = np.random.default_rng(0)
    x = rng.standard_normal((2, basis.m))
    sp = basis.setpoint(x, np.array([0.3, -0.2]), np.array([1.0, 0.5]), ("a", "b"))
    period = 5.0
    t = np.array([0.0, period, 2 * period])
    np.testing.assert_allclose(sp.position(t)[1:], sp.position(t)[:1].repeat(2, 0), atol=1e-12)
    if rest:
        np.testing.assert_allclose(sp.velocity(t), 0.0, atol=1e-12)
        np.testing.assert_allclose(sp.acceleration(t), 0.0, atol=1e-12)
    else:
        assert np.abs(sp.velocity(t[:1])).max() > 1e-3
    # Basis matrices give the same samples as the set-point.
    tt = np.linspace(0, period, 37)
    p0, p1, p2 = basis.matrices(tt)
    half = np.array([1.0, 0.5])
    np.testing.assert_allclose(np.array([0.3, -0.2]) + (p0 @ x.T) * half, sp.position(tt))
    np.testing.assert_allclose((p1 @ x.T) * half, sp.velocity(tt), atol=1e-12)
    np.testing.assert_allclose((p2 @ x.T) * half, sp.acceleration(tt), atol=1e-12)
    h = 1e-5
    fd = (sp.position(tt + h) - sp.position(tt - h)) / (2 * h)
    np.testing.assert_allclose(fd, sp.velocity(tt), atol=1e-8)


def test_grid_bound_holds_between_samples():
    # Bernstein: a degree-H trigonometric polynomial exceeds its grid maximum by at most the
    # factor 1 / (1 - (ω_H δ)² / 8) between samples.
    rng = np.random.default_rng(3)
    h, points = 5, 12
    basis = FourierBasis(h, 1.0, False)
    grid = period_grid(2 * np.pi, points * h)
    np.testing.assert_allclose(np.diff(grid), 2 * np.pi / (points * h))
    assert grid[0] == 0.0 and grid[-1] < 2 * np.pi
    dense = np.linspace(0, 2 * np.pi, 20001)
    rho = 1 - (h * (2 * np.pi / (points * h))) ** 2 / 8
    x = rng.standard_normal((basis.m, 300)) * rng.uniform(0, 1, (basis.m, 300))
    on_grid = np.abs(basis.matrices(grid)[0] @ x).max(0)
    between = np.abs(basis.matrices(dense)[0] @ x).max(0)
    assert np.all(between <= on_grid / rho * (1 + 1e-12))
    # ... and the grid maximum is exceeded between samples (the bound is not void).
    assert np.max(between / on_grid) > 1.0 + 1e-6
