r"""Accurate passband of a derivative filter: where the design's highest harmonic may lie.

The highest harmonic Hω_f must lie in the accurate passband of the filter identification will
use: :math:`\max_{i\le 2} |G_i(\omega) - (i\omega)^i| / \omega^i \le` 1 % for every ω ≤ Hω_f,
with G_i the filter's transmittance (eq. (18)).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dynid.exceptions import InputError
from dynid.filters.base import DerivativeFilter
from dynid.filters.spec import parse_filter

__all__ = ["DEFAULT_DT", "DEFAULT_FILTER", "PASSBAND_TOLERANCE", "passband_edge"]

#: Default sampling period of the logs a design is for [s] (1 kHz): the period a filter spec is
#: built at.
DEFAULT_DT = 1e-3
#: The filter the passband criterion assumes by default: the Harris filter M = 80, n = 4 (at
#: Δ = 1 ms, 80 ms of half-width: the pilot filter of the automatic filter choice).
DEFAULT_FILTER = "harris:80:4"
#: Largest relative error of G_0, G_1, G_2 accepted up to the highest harmonic.
PASSBAND_TOLERANCE = 0.01


def _response(filt: DerivativeFilter) -> Callable[[np.ndarray], np.ndarray]:
    """ω ↦ G_i(ω), i = 0..order, of a linear filter: its own formula, or its impulse response."""
    formula = getattr(filt, "frequency_response", None)
    if formula is not None:
        return lambda omega: np.asarray(formula(omega))
    # Any linear, time-invariant filter: the middle output sample of a signal far longer than
    # the edges is Σ_p h_i[p] x[p]; filtering the unit impulses gives h_i, hence
    # G_i(ω) = Σ_p h_i[p] e^{iωΔ(p - mid)}.
    half = int(getattr(filt, "edge_samples", 0)) + 64
    impulses = np.eye(2 * half + 1)
    taps = np.asarray(filt.apply(impulses, axis=0))[:, half, :]  # (order + 1, 2 half + 1)
    offsets = float(filt.dt) * (np.arange(2 * half + 1) - half)
    return lambda omega: taps @ np.exp(1j * np.outer(offsets, omega))


def passband_edge(
    filter: DerivativeFilter | str,
    tolerance: float = PASSBAND_TOLERANCE,
    *,
    dt: float = DEFAULT_DT,
    orders: int = 2,
) -> float:
    r"""Edge of the accurate passband of a derivative filter [rad/s].

    The largest ω such that for every ω' ≤ ω and every derivative i = 0..``orders``,

    .. math:: |G_i(\omega') - (i\omega')^i| \,/\, \omega'^i \le \text{tolerance},

    with :math:`G_i` the filter's transmittance (eq. (18)); scanned on a grid of 4000
    frequencies up to the Nyquist frequency π/Δ, then refined by bisection (40 halvings: the
    error at the returned edge is within rounding of the tolerance).

    Args:
        filter: a :class:`~dynid.filters.base.DerivativeFilter` of order ≥ ``orders``, or a
            :func:`~dynid.filters.spec.parse_filter` spec such as ``"harris:80:4"``.
        tolerance: largest relative error (default 1 %).
        dt: sampling period Δ [s] a spec is built at (a filter object keeps its own).
        orders: highest derivative checked (2: q̈, the one identification needs).

    Raises:
        InputError: a filter of order below ``orders``, a malformed spec
            (:class:`~dynid.exceptions.FilterConfigError`), or anything else than a filter or a
            spec.
    """
    filt = _filter(filter, dt)
    if int(filt.order) < orders:
        raise InputError(
            f"filter {filt.name} estimates derivatives up to order {filt.order}; "
            f"excitation design needs order {orders} (q̈)"
        )
    nyquist = np.pi / float(filt.dt)
    response = _response(filt)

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


def _filter(filter: DerivativeFilter | str, dt: float) -> DerivativeFilter:
    """The filter itself, or the one a spec describes at ``dt``."""
    if isinstance(filter, str):
        return parse_filter(filter, dt=dt)
    if not isinstance(filter, DerivativeFilter):
        raise InputError(
            f"passband_edge needs a derivative filter or a spec such as 'harris:80:4', got "
            f"{type(filter).__name__} {filter!r}"
        )
    return filter
