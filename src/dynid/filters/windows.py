r"""Weighting windows of the regressive differential filters (eq. (20), (21) and a few more).

A window gives the weight :math:`w_m` of the sample :math:`x_{k+m}` in the local polynomial fit of
eq. (6) around sample :math:`k`, for :math:`m = -M, \dots, M`. Every named window is a function of
:math:`u = m / M \in [-1, 1]`; the overall scale of the weights does not change the fit.

Available names (see :data:`WINDOWS`):

- ``"harris"``: eq. (20) of the paper, exactly as printed,
  :math:`w = 0.36 + 0.49\cos(\pi u) + 0.14\cos(2\pi u) + 0.01\cos(3\pi u)`. The coefficients
  sum to zero at :math:`u = \pm 1`, so :math:`w_{\pm M} = 0` and only :math:`2M - 1` samples
  carry weight.
- ``"rectangular"``: eq. (21), :math:`w = 1/(2M + 1)` (the Savitzky–Golay filter).
- ``"hann"``: :math:`w = (1 + \cos\pi u)/2` (zero at both ends).
- ``"blackman"``: :math:`w = 0.42 + 0.5\cos\pi u + 0.08\cos 2\pi u` (zero at both ends).
- ``"gaussian"``: :math:`w = \exp(-u^2 / (2\sigma^2))` with :math:`\sigma = 0.4`, i.e. a standard
  deviation of :math:`0.4 M` samples (pass a callable for another width).

A callable ``w(u)`` (vectorised over a numpy array of ``u`` in [-1, 1]) or an explicit array of
``2M + 1`` weights may be given instead of a name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Union

import numpy as np

from dynid.exceptions import FilterConfigError

__all__ = ["WINDOWS", "WindowSpec", "window_name", "window_weights"]

#: What :func:`window_weights` accepts: a name from :data:`WINDOWS`, a callable ``w(u)`` or an
#: explicit array of ``2M + 1`` weights.
WindowSpec = Union[str, Callable[[np.ndarray], np.ndarray], np.ndarray, "list[float]"]


def _harris(u: np.ndarray) -> np.ndarray:
    # Eq. (20) with t = u·M; the printed coefficients (not the classic Blackman–Harris ones).
    p = np.pi * u
    return 0.36 + 0.49 * np.cos(p) + 0.14 * np.cos(2 * p) + 0.01 * np.cos(3 * p)


def _rectangular(u: np.ndarray) -> np.ndarray:
    # Eq. (21): 1/(2M + 1); M is recovered from the number of points.
    return np.full(u.shape, 1.0 / u.size)


def _hann(u: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.cos(np.pi * u))


def _blackman(u: np.ndarray) -> np.ndarray:
    p = np.pi * u
    return 0.42 + 0.5 * np.cos(p) + 0.08 * np.cos(2 * p)


def _gaussian(u: np.ndarray) -> np.ndarray:
    return np.exp(-0.5 * (u / 0.4) ** 2)


#: Named windows, each a function of ``u = m / M`` on [-1, 1].
WINDOWS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "harris": _harris,
    "rectangular": _rectangular,
    "hann": _hann,
    "blackman": _blackman,
    "gaussian": _gaussian,
}


def window_name(window: WindowSpec) -> str:
    """Short label of a window specification: its name, ``"callable"`` or ``"custom"``."""
    if isinstance(window, str):
        return window.lower()
    if callable(window):
        name = getattr(window, "__name__", "")
        return name if name and not name.startswith("<") else "callable"
    return "custom"


def window_weights(window: WindowSpec, half_width: int) -> np.ndarray:
    r"""The ``2M + 1`` weights :math:`w_{-M}, \dots, w_M` of a window.

    Args:
        window: a name from :data:`WINDOWS` (case-insensitive), a callable ``w(u)`` evaluated at
            ``u = m / M``, or an explicit array of ``2M + 1`` weights.
        half_width: M, the half-width of the window [samples], at least 1.

    Returns:
        Array of shape ``(2M + 1,)``, non-negative, finite, not all zero. Exact zeros are kept
        (they matter: a zero weight removes the sample from the fit). Tiny negative round-off of
        a named or callable window (below 1e-12 of the largest weight) is clipped to zero.

    Raises:
        FilterConfigError: unknown name (the message lists the available ones), wrong length,
            negative or non-finite weights, all weights zero, or a callable that fails.
    """
    n_points = 2 * half_width + 1
    m = np.arange(-half_width, half_width + 1)
    u = m / half_width
    explicit = False
    if isinstance(window, str):
        key = window.lower()
        if key not in WINDOWS:
            raise FilterConfigError(
                f"unknown window {window!r}; available: {', '.join(sorted(WINDOWS))}, "
                "a callable w(u) on [-1, 1] or an array of 2M+1 weights"
            )
        w = WINDOWS[key](u)
    elif callable(window):
        try:
            w = np.asarray(window(u), dtype=float)
        except Exception as err:  # a user callable can fail in any way
            raise FilterConfigError(f"window callable failed on u in [-1, 1]: {err}") from err
        if w.shape == ():
            w = np.full(n_points, float(w))
    else:
        explicit = True
        try:
            w = np.asarray(window, dtype=float)
        except (TypeError, ValueError) as err:
            raise FilterConfigError(
                f"window must be a name, a callable or an array of numbers: {err}"
            ) from err
    w = np.array(w, dtype=float)  # a private copy: callers' arrays are never modified
    if w.shape != (n_points,):
        raise FilterConfigError(
            f"window has shape {w.shape}, expected 2M+1 = {n_points} weights "
            f"for half_width M = {half_width}"
        )
    if not np.all(np.isfinite(w)):
        bad = int(np.flatnonzero(~np.isfinite(w))[0])
        raise FilterConfigError(f"window weight {bad} (m = {bad - half_width}) is not finite")
    peak = float(np.max(np.abs(w)))
    if peak == 0.0:
        raise FilterConfigError("window weights are all zero")
    if not explicit:
        w[np.abs(w) <= 1e-12 * peak] = 0.0
    if np.any(w < 0):
        bad = int(np.flatnonzero(w < 0)[0])
        raise FilterConfigError(
            f"window weight {bad} (m = {bad - half_width}) is negative ({w[bad]:.3g}); "
            "least-squares weights must be >= 0"
        )
    return w
