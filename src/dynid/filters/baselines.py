"""Baseline derivative filters, with the same interface as the regressive filters.

- :class:`FiniteDifference`: the paper's "difference quotient" — the classical central
  differences (``[-1, 0, 1] / 2Δ``, ``[1, -2, 1] / Δ²``, ...), one-sided at the edges.
- :class:`SavitzkyGolay`: ``scipy.signal.savgol_filter(mode="interp")`` for every derivative.
- :class:`ButterworthDifference`: the robotics-standard pipeline of BIRDy, FloBaRoID and FIGAROH —
  a zero-phase Butterworth low-pass (``scipy.signal.sosfiltfilt``), then central differences.
"""

from __future__ import annotations

import math
from types import ModuleType
from typing import Any

import numpy as np
import scipy.ndimage

from dynid.exceptions import FilterConfigError
from dynid.filters.base import DerivativeFilter, check_dt, check_order
from dynid.filters.regression import _fit_kernel, _legendre_derivative_matrices

__all__ = ["ButterworthDifference", "FiniteDifference", "SavitzkyGolay"]


def _signal() -> ModuleType:
    """``scipy.signal``, imported on first use by the two filters that need it.

    Its import takes 0.4–0.7 s on a 2-core machine: at module top every command that reads a
    filter spec (identify, predict, payload, excite, fleet) would pay it, with the regressive
    filters too.
    """
    import scipy.signal

    return scipy.signal


def _reach(i: int) -> int:
    """Half-width p of the shortest centred stencil for the i-th derivative (2p + 1 points)."""
    return (i + 1) // 2


class FiniteDifference(DerivativeFilter):
    r"""Central finite differences (the paper's "difference quotient"), one-sided at the edges.

    The i-th derivative uses the shortest centred stencil of :math:`2p + 1` points,
    :math:`p = \lceil i/2 \rceil`, i.e. the derivative at the centre of the polynomial
    interpolating those points: :math:`(x_{k+1} - x_{k-1}) / 2\Delta`,
    :math:`(x_{k+1} - 2x_k + x_{k-1})/\Delta^2`,
    :math:`(x_{k+2} - 2x_{k+1} + 2x_{k-1} - x_{k-2}) / 2\Delta^3`, ... — all second-order accurate.
    In the first and last p samples the same interpolating polynomial through the first (last)
    2p + 1 samples is differentiated at the edge sample instead (one-sided stencils, e.g.
    :math:`(-3x_0 + 4x_1 - x_2)/2\Delta`). Index 0 is the signal itself.

    Args:
        order: highest derivative returned (>= 0).
        dt: sampling period Δ [s].
    """

    def __init__(self, order: int, dt: float = 1.0) -> None:
        self.order = check_order(order)
        self.dt = check_dt(dt)
        self.edge_samples = _reach(self.order)
        # stencils[i]: (2p + 1) × (2p + 1); row r gives the derivative at point r of the stencil.
        self._stencils: list[np.ndarray] = []
        for i in range(self.order + 1):
            p = _reach(i)
            width = 2 * p + 1
            dmats = _legendre_derivative_matrices(2 * p)
            rows = [
                _fit_kernel(np.arange(width) - r, np.ones(width), 2 * p, self.dt, dmats)[i]
                for r in range(width)
            ]
            self._stencils.append(np.array(rows))

    @property
    def name(self) -> str:
        """``"finite-difference"``."""
        return "finite-difference"

    @property
    def spec(self) -> str | None:
        """``"finite"`` for the second-order stencil :func:`parse_filter` builds."""
        return "finite" if self.order == 2 else None

    @property
    def min_samples(self) -> int:
        """2p + 1 samples for the highest derivative (3 for orders 1 and 2)."""
        return 2 * _reach(self.order) + 1

    def with_dt(self, dt: float) -> FiniteDifference:
        """The same differences for another sampling period ``dt`` [s]."""
        return FiniteDifference(self.order, dt)

    def stencil(self, i: int) -> np.ndarray:
        """Centred taps of the i-th derivative [1/s^i], ``a_i[k] = sum_j taps[j + p] x[k + j]``."""
        stencils = self._stencils[check_order(i, name="derivative")]
        return stencils[stencils.shape[0] // 2].copy()

    def _apply_rows(self, rows: np.ndarray, out: np.ndarray) -> None:
        n = rows.shape[1]
        out[0] = rows

        for i in range(1, self.order + 1):
            st = self._stencils[i]
            p = st.shape[0] // 2
            # correlate1d's origin 0 centres the stencil; its boundary values are replaced below.
            scipy.ndimage.correlate1d(rows, st[p], axis=1, output=out[i], mode="nearest")
            out[i, :, :p] = rows[:, : 2 * p + 1] @ st[:p].T
            out[i, :, n - p :] = rows[:, n - 2 * p - 1 :] @ st[p + 1 :].T


class SavitzkyGolay(DerivativeFilter):
    """``scipy.signal.savgol_filter(x, 2M + 1, n, deriv=i, delta=dt, mode="interp")``, i = 0..n.

    The rectangular-window regressive filter with ``edges="interp"``, computed by scipy (one
    call per derivative). Edge estimates (M samples each side) are extrapolations of the fit at
    the M-th sample.

    Args:
        half_width: M [samples]; the window has 2M + 1 samples.
        order: n, polynomial degree and highest derivative, < 2M + 1.
        dt: sampling period Δ [s].
    """

    def __init__(self, half_width: int, order: int, dt: float = 1.0) -> None:
        self.half_width = check_order(half_width, name="half_width", minimum=1)
        self.order = check_order(order)
        self.dt = check_dt(dt)
        if self.order >= 2 * self.half_width + 1:
            raise FilterConfigError(
                f"order {self.order} needs a window of more than {self.order} samples; "
                f"half_width {self.half_width} gives {2 * self.half_width + 1}"
            )
        self.edge_samples = self.half_width

    @property
    def name(self) -> str:
        """E.g. ``"savgol(M=50,n=3)"``."""
        return f"savgol(M={self.half_width},n={self.order})"

    @property
    def spec(self) -> str | None:
        """E.g. ``"savgol:50:3"``."""
        return f"savgol:{self.half_width}:{self.order}"

    @property
    def min_samples(self) -> int:
        """2M + 1 (``mode="interp"`` fits the first and last full windows)."""
        return 2 * self.half_width + 1

    def with_dt(self, dt: float) -> SavitzkyGolay:
        """The same filter (half-width in samples) for another sampling period ``dt`` [s]."""
        return SavitzkyGolay(self.half_width, self.order, dt)

    def describe(self) -> dict[str, Any]:
        """JSON-able description (adds half_width)."""
        return {**super().describe(), "half_width": self.half_width}

    def _apply_rows(self, rows: np.ndarray, out: np.ndarray) -> None:
        width = 2 * self.half_width + 1
        for i in range(self.order + 1):
            out[i] = _signal().savgol_filter(
                rows, width, self.order, deriv=i, delta=self.dt, mode="interp", axis=-1
            )


class ButterworthDifference(DerivativeFilter):
    """Zero-phase Butterworth low-pass, then central differences (BIRDy, FloBaRoID, FIGAROH).

    ``scipy.signal.sosfiltfilt`` (odd extension at the ends, ``padlen = 3·(2·sections + 1)``)
    filters the signal; :class:`FiniteDifference` differentiates the result. Index 0 is the
    filtered signal, so torques filtered with ``apply(tau)[0]`` see the same low-pass.

    Args:
        cutoff_hz: cut-off frequency of the low-pass [Hz], below the Nyquist frequency 1/(2Δ).
        dt: sampling period Δ [s].
        order: highest derivative returned.
        filter_order: order of the Butterworth filter (each pass; filtfilt doubles it).

    Attributes:
        edge_samples: length of the filter's start-up transient: the samples after which the
            tail of the order-th difference of the (one-pass) impulse response holds less than
            1e-4 of its absolute sum, plus the one-sided stencil reach of the differences. (At
            the ends the odd extension of ``sosfiltfilt`` matches the signal only to first order;
            for sin(2πt) at 1 kHz and 10 Hz the second-derivative error starts at ~260 % and is
            below 0.1 % after these samples.)
    """

    def __init__(
        self, cutoff_hz: float, dt: float = 1.0, order: int = 2, filter_order: int = 4
    ) -> None:
        self.dt = check_dt(dt)
        self.order = check_order(order)
        self.filter_order = check_order(filter_order, name="filter_order", minimum=1)
        try:
            fc = float(cutoff_hz)
        except (TypeError, ValueError) as err:
            raise FilterConfigError(f"cutoff_hz must be a number of Hz: {err}") from err
        nyquist = 0.5 / self.dt
        if not math.isfinite(fc) or not 0.0 < fc < nyquist:
            raise FilterConfigError(
                f"cutoff_hz must lie between 0 and the Nyquist frequency {nyquist:g} Hz "
                f"(dt = {self.dt:g} s); got {cutoff_hz!r}"
            )
        self.cutoff_hz = fc

        self._sos = _signal().butter(
            self.filter_order, fc, btype="low", fs=1.0 / self.dt, output="sos"
        )
        self._padlen = 3 * (2 * self._sos.shape[0] + 1)
        self._fd = FiniteDifference(self.order, self.dt)
        self.edge_samples = self._transient_samples() + self._fd.edge_samples

    def _transient_samples(self) -> int:
        # 30 time constants of the slowest pole, whose real part is ω_c·sin(π / 2N); capped.
        slowest = 2 * math.pi * self.cutoff_hz * math.sin(math.pi / (2 * self.filter_order))
        n = int(min(2_000_000, max(64, 30.0 / (slowest * self.dt))))
        impulse = np.zeros(n)
        impulse[0] = 1.0
        h = np.abs(np.diff(_signal().sosfilt(self._sos, impulse), self.order))
        tail = np.cumsum(h[::-1])[::-1]
        settled = tail <= 1e-4 * tail[0]
        return int(np.argmax(settled)) if settled.any() else n

    @property
    def name(self) -> str:
        """E.g. ``"butterworth(10Hz)+central"``."""
        return f"butterworth({self.cutoff_hz:g}Hz)+central"

    @property
    def spec(self) -> str | None:
        """E.g. ``"butterworth:10"`` (the defaults of :func:`parse_filter` only)."""
        default = ButterworthDifference(self.cutoff_hz, self.dt)
        same = (self.order, self.filter_order) == (default.order, default.filter_order)
        return f"butterworth:{self.cutoff_hz!r}" if same else None

    @property
    def min_samples(self) -> int:
        """More than ``padlen`` samples (sosfiltfilt) and enough for the differences."""
        return max(self._padlen + 1, self._fd.min_samples)

    def with_dt(self, dt: float) -> ButterworthDifference:
        """The same cut-off [Hz] and orders for another sampling period ``dt`` [s]."""
        return ButterworthDifference(self.cutoff_hz, dt, self.order, self.filter_order)

    def describe(self) -> dict[str, Any]:
        """JSON-able description (adds cutoff_hz, filter_order)."""
        return {
            **super().describe(),
            "cutoff_hz": self.cutoff_hz,
            "filter_order": self.filter_order,
        }

    def _apply_rows(self, rows: np.ndarray, out: np.ndarray) -> None:
        smooth = _signal().sosfiltfilt(self._sos, rows, axis=-1, padlen=self._padlen)
        self._fd._apply_rows(np.ascontiguousarray(smooth), out)
