r"""Accurate passband of a derivative estimator: where the design's highest harmonic may lie.

The highest harmonic Hω_f must lie in the accurate passband of the filter identification will
use: :math:`\max_{i\le 2} |G_i(\omega) - (i\omega)^i| / \omega^i \le` 1 % for every ω ≤ Hω_f,
with G_i the filter's transmittance (eq. (18)).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from dynid.exceptions import InputError
from dynid.excite.defaults import PASSBAND_TOLERANCE

if TYPE_CHECKING:
    from dynid.filters.base import DerivativeFilter

__all__ = ["passband_edge"]


def _response(estimator: DerivativeFilter) -> Callable[[np.ndarray], np.ndarray]:
    """ω ↦ G_i(ω), i = 0..order, of a linear estimator: its own formula, or its impulse response."""
    formula = getattr(estimator, "frequency_response", None)
    if formula is not None:
        return lambda omega: np.asarray(formula(omega))
    # Any linear, time-invariant estimator: the middle output sample of a signal far longer than
    # the edges is Σ_p h_i[p] x[p]; filtering the unit impulses gives h_i, hence
    # G_i(ω) = Σ_p h_i[p] e^{iωΔ(p - mid)}.
    half = int(getattr(estimator, "edge_samples", 0)) + 64
    impulses = np.eye(2 * half + 1)
    taps = np.asarray(estimator.apply(impulses, axis=0))[:, half, :]  # (order + 1, 2 half + 1)
    offsets = float(estimator.dt) * (np.arange(2 * half + 1) - half)
    return lambda omega: taps @ np.exp(1j * np.outer(offsets, omega))


def passband_edge(
    estimator: DerivativeFilter, tolerance: float = PASSBAND_TOLERANCE, *, orders: int = 2
) -> float:
    r"""Edge of the accurate passband of a derivative estimator [rad/s].

    The largest ω such that for every ω' ≤ ω and every derivative i = 0..``orders``,

    .. math:: |G_i(\omega') - (i\omega')^i| \,/\, \omega'^i \le \text{tolerance},

    with :math:`G_i` the estimator's transmittance (eq. (18)); scanned on a grid of 4000
    frequencies up to the Nyquist frequency π/Δ, then refined by bisection (40 halvings: the
    error at the returned edge is within rounding of the tolerance).

    Args:
        estimator: a :class:`~dynid.filters.base.DerivativeFilter` of order ≥ ``orders``.
        tolerance: largest relative error (default 1 %).
        orders: highest derivative checked (2: q̈, the one identification needs).

    Raises:
        InputError: if the estimator's order is below ``orders``.
    """
    if int(estimator.order) < orders:
        raise InputError(
            f"filter {estimator.name} estimates derivatives up to order {estimator.order}; "
            f"excitation design needs order {orders} (q̈)"
        )
    nyquist = np.pi / float(estimator.dt)
    response = _response(estimator)

    def error(w: np.ndarray) -> np.ndarray:
        g = response(w)[: orders + 1]
        ideal = (1j * w)[None, :] ** np.arange(orders + 1)[:, None]
        return (np.abs(g - ideal) / np.abs(w)[None, :] ** np.arange(orders + 1)[:, None]).max(0)

    # A geometric grid: the error is a power of ω at low frequencies, where it is far below any
    # tolerance; the low end must not be 0 (division by ω^i).
    grid = np.geomspace(nyquist * 1e-5, nyquist, 4000)
    bad = np.flatnonzero(error(grid) > tolerance)
    if bad.size == 0:
        return float(nyquist)
    if bad[0] == 0:
        return 0.0
    lo, hi = grid[bad[0] - 1], grid[bad[0]]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if error(np.array([mid]))[0] > tolerance:
            hi = mid
        else:
            lo = mid
    return float(lo)
