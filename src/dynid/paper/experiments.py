r"""The paper's differentiation experiments.

From the sections "Regressive Differential Filters" and "Differentiaton Results" of the paper:

1. :func:`approximation_errors`: the relative error :math:`|G_i(\omega) - (i\omega)^i| /
   |(i\omega)^i|` of the filters of eq. (18) at one frequency; for the Harris window, M = 100,
   n = 3, Δ = 1 ms, ω = 10 rad/s the paper gives 0.0533604 %, 0.0442875 %, 3.11234 %, 2.84098 %.
2. :func:`run_differentiation_experiment`: the second derivative of :math:`x(t) = \sin(10 t)`
   (eq. (22)) sampled at Δ = 1 ms by a 16-bit A/D converter over [-1, 1], by the difference
   quotient and by regressive filters. The paper reports a "calibration error" of 11 % for the
   difference quotient and below 0.02 % for its regressive filter without defining the error, so
   several definitions are computed (see :class:`DifferentiationRow`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from dynid.exceptions import FilterConfigError
from dynid.filters.base import DerivativeFilter
from dynid.filters.baselines import ButterworthDifference, FiniteDifference
from dynid.filters.regression import RegressionFilter
from dynid.filters.windows import WindowSpec

__all__ = [
    "PAPER_APPROXIMATION_ERRORS",
    "DifferentiationExperiment",
    "DifferentiationRow",
    "approximation_errors",
    "default_filters",
    "quantize",
    "run_differentiation_experiment",
]

#: The paper's four relative approximation errors (Harris, M = 100, n = 3, Δ = 1 ms, ω = 10 rad/s),
#: as fractions, for i = 0..3.
PAPER_APPROXIMATION_ERRORS = (0.0533604e-2, 0.0442875e-2, 3.11234e-2, 2.84098e-2)

ERROR_DEFINITION = (
    "e = estimate - exact second derivative (-ω² sin ωt); rel. RMS = sqrt(Σe² / Σ(x'')²) over the "
    "interior (the first and last `margin` samples left out, the same samples for every "
    "filter); 'all' is the same over every sample, edges included; max = max|e| / max|x''|; "
    "energy = Σe² / Σ(x'')² (the squared rel. RMS, a quadratic criterion like eq. (25)); bias = "
    "rel. RMS of the same filter on the unquantized signal"
)


def approximation_errors(
    half_width: int = 100,
    order: int = 3,
    window: WindowSpec = "harris",
    dt: float = 1e-3,
    omega: float = 10.0,
) -> np.ndarray:
    r"""Relative errors :math:`|G_i(\omega) - (i\omega)^i| / |(i\omega)^i|`, i = 0..order.

    Args:
        half_width: M [samples].
        order: n.
        window: window of the filter (see :mod:`dynid.filters.windows`).
        dt: sampling period Δ [s].
        omega: angular frequency ω [rad/s], > 0.

    Returns:
        Array ``(order + 1,)`` of fractions (multiply by 100 for %).
    """
    if not omega > 0:
        raise FilterConfigError(f"omega must be > 0 rad/s, got {omega!r}")
    filt = RegressionFilter(half_width, order, window=window, dt=dt)
    g = filt.frequency_response([omega])[:, 0]
    ideal = filt.ideal_response([omega])[:, 0]
    return np.abs(g - ideal) / np.abs(ideal)


def quantize(x: np.ndarray, bits: int = 16, lo: float = -1.0, hi: float = 1.0) -> np.ndarray:
    """Ideal A/D conversion: round to the nearest of 2^bits levels spaced (hi - lo)/2^bits apart.

    Codes run from ``lo`` to ``hi - q`` (a two's-complement converter over [-1, 1): -1 is a code,
    +1 clips to 1 - q), q = (hi - lo) / 2^bits; the error is uniform in [-q/2, q/2] inside the
    range.

    Args:
        x: analog samples [V, or the signal's unit].
        bits: resolution of the converter.
        lo: lower end of the input range.
        hi: upper end of the input range.
    """
    q = (hi - lo) / 2.0**bits
    codes = np.clip(np.round((np.asarray(x, dtype=float) - lo) / q), 0, 2**bits - 1)
    return lo + codes * q


@dataclass(frozen=True)
class DifferentiationRow:
    """Errors of one filter of the second derivative (fractions; see ``ERROR_DEFINITION``).

    Attributes:
        filter_name: the filter's name (``DerivativeFilter.name``).
        window: window name for regressive filters, else None.
        half_width: M for regressive filters, else None.
        order: polynomial degree n for regressive filters, else None.
        rel_rms: relative RMS error over the interior.
        rel_rms_all: relative RMS error over every sample, edges included.
        rel_max: max |e| over the interior / max |x''|.
        energy: Σe² / Σ(x'')² over the interior.
        bias: relative RMS error over the interior without quantization (the filter's own
            distortion of the sine).
    """

    filter_name: str
    window: str | None
    half_width: int | None
    order: int | None
    rel_rms: float
    rel_rms_all: float
    rel_max: float
    energy: float
    bias: float


@dataclass(frozen=True)
class DifferentiationExperiment:
    """Result of :func:`run_differentiation_experiment`.

    Attributes:
        omega: angular frequency of the sine [rad/s].
        dt: sampling period [s].
        bits: A/D resolution.
        duration: signal length [s].
        margin: samples left out at each end for the interior errors.
        rows: one row per filter.
        definition: how the errors are defined.
        paper: the paper's figures for comparison (fractions).
    """

    omega: float
    dt: float
    bits: int
    duration: float
    margin: int
    rows: tuple[DifferentiationRow, ...]
    definition: str = ERROR_DEFINITION
    paper: dict[str, float] = field(
        default_factory=lambda: {"difference_quotient": 0.11, "regressive_at_most": 0.0002}
    )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dictionary."""
        out = asdict(self)
        out["rows"] = [asdict(r) for r in self.rows]
        return out

    def best(self, window: str) -> DifferentiationRow:
        """The regressive filter with this window of smallest interior relative RMS error."""
        rows = [r for r in self.rows if r.window == window]
        if not rows:
            raise KeyError(window)
        return min(rows, key=lambda r: r.rel_rms)


def default_filters(dt: float = 1e-3) -> list[DerivativeFilter]:
    """The filters of the experiment table.

    The difference quotient, regressive filters (Harris and rectangular windows, M = 25..150,
    n = 2, 3, 4) and the Butterworth baseline at 10 and 5 Hz, all for the period ``dt`` [s].
    """
    out: list[DerivativeFilter] = [FiniteDifference(2, dt)]
    for window in ("harris", "rectangular"):
        for order in (2, 3, 4):
            for half_width in (25, 50, 75, 100, 150):
                out.append(RegressionFilter(half_width, order, window=window, dt=dt))
    out += [ButterworthDifference(10.0, dt, order=2), ButterworthDifference(5.0, dt, order=2)]
    return out


def run_differentiation_experiment(
    omega: float = 10.0,
    dt: float = 1e-3,
    bits: int = 16,
    duration: float = 10.0,
    filters: Sequence[DerivativeFilter] | None = None,
    margin: int | None = None,
) -> DifferentiationExperiment:
    """Second derivative of sin(ωt), quantized by a ``bits``-bit A/D over [-1, 1] (eq. (22)).

    Args:
        omega: ω [rad/s].
        dt: sampling period Δ [s].
        bits: A/D resolution.
        duration: length of the signal [s], t = 0, Δ, ..., duration.
        filters: filters of order >= 2 with this ``dt`` (default :func:`default_filters`).
        margin: samples left out at each end for the interior errors (default: the largest
            ``edge_samples`` of the filters, at least 1).

    Returns:
        The table of errors, one row per filter.
    """
    ests = list(default_filters(dt) if filters is None else filters)
    for est in ests:
        if est.order < 2:
            raise FilterConfigError(f"{est.name} has order {est.order}; the experiment needs 2")
    t = np.arange(round(duration / dt) + 1) * dt
    clean = np.sin(omega * t)
    measured = quantize(clean, bits)
    exact = -(omega**2) * clean
    if margin is None:
        margin = max(1, *(int(e.edge_samples) for e in ests))
    if 2 * margin >= t.size:
        raise FilterConfigError(
            f"margin of {margin} samples leaves no interior in {t.size} samples; use a longer "
            "duration"
        )
    inner = slice(margin, t.size - margin)
    ref_energy = float(np.sum(exact[inner] ** 2))
    ref_energy_all = float(np.sum(exact**2))
    ref_max = float(np.max(np.abs(exact[inner])))
    rows = []
    for est in ests:
        both = est.apply(np.stack([measured, clean], axis=1))[2]
        err = both[:, 0] - exact
        err_clean = both[:, 1] - exact
        energy = float(np.sum(err[inner] ** 2)) / ref_energy
        reg = est if isinstance(est, RegressionFilter) else None
        rows.append(
            DifferentiationRow(
                filter_name=est.name,
                window=reg.window if reg is not None else None,
                half_width=reg.half_width if reg is not None else None,
                order=reg.order if reg is not None else None,
                rel_rms=float(np.sqrt(energy)),
                rel_rms_all=float(np.sqrt(np.sum(err**2) / ref_energy_all)),
                rel_max=float(np.max(np.abs(err[inner]))) / ref_max,
                energy=energy,
                bias=float(np.sqrt(np.sum(err_clean[inner] ** 2) / ref_energy)),
            )
        )
    return DifferentiationExperiment(
        omega=float(omega),
        dt=float(dt),
        bits=int(bits),
        duration=float(t[-1]),
        margin=int(margin),
        rows=tuple(rows),
    )
