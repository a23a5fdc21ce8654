r"""Regressive differential filters (Cedro & Janecki, section "Regressive Differential Filters").

Around every sample :math:`k` the signal is approximated by the polynomial of eq. (5),

.. math:: p_{m-k} = a_{0k} + a_{1k}\Delta(m-k) + \dots + \tfrac{1}{n!} a_{nk}\Delta^n (m-k)^n,

fitted by the weighted least squares of eq. (6) with the window :math:`w_{m-k}`; the coefficient
:math:`a_{ik}` estimates the i-th derivative :math:`x^{(i)}(\Delta k)`. In the interior the estimate
is a FIR filter, :math:`a_i[k] = \sum_{j=-M}^{M} h_i[j]\, x[k+j]`, whose taps :attr:`kernels` are
the rows of :math:`A^{-1}\Phi^T W` (eq. (8)–(10)) and whose transmittance is eq. (18).

Numerics. The normal equations of eq. (8)–(9) in the raw basis :math:`(\Delta m)^i / i!` are
hopelessly ill-conditioned for wide windows and high orders (at W = 201, n = 7 the taps of scipy's
``savgol_coeffs`` sum to 8e-7 instead of 1). Here every fit uses Legendre polynomials of
:math:`u = (m - c)/h`, centred and scaled on the samples that carry weight, solved through a QR
factorisation of the weighted basis (Gram–Schmidt with reorthogonalisation, batched over all the
local problems); the derivatives at the evaluation point follow from the exact Legendre
derivative matrices. The filters then reproduce every polynomial of degree <= n, at the
edges too, to round-off.

Speed. The interior outputs of all n + 1 filters are computed by overlap-save block convolution
with one real forward FFT per block shared by the n + 1 kernels, in chunks of blocks so that no
large temporaries are allocated; short kernels use direct correlation instead. The 2M edge
samples always use their own exact least-squares kernels.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.fft as sfft
from numpy.polynomial import legendre as npleg

from dynid.exceptions import FilterConfigError, SignalError
from dynid.filters.base import DerivativeFilter, check_dt, check_order
from dynid.filters.windows import WindowSpec, window_name, window_weights

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["EDGE_MODES", "METHODS", "RegressionFilter"]

#: Edge treatments: eq. (6) over the existing samples, or scipy's ``mode="interp"``.
EDGE_MODES = ("truncated", "interp")
#: Interior convolution methods (``"auto"`` picks direct for short kernels, FFT otherwise).
METHODS = ("auto", "fft", "direct")

# Kernels no longer than this use direct correlation under method="auto": measured on a 2-core
# machine, np.correlate beats the shared-FFT path up to about 11 taps for n + 1 = 4 kernels.
_DIRECT_MAX_TAPS = 11
# Samples of output per chunk of FFT blocks: keeps the (n + 1) × chunk temporaries near a few MB.
_CHUNK_SAMPLES = 1 << 16
# Largest cache of dense edge kernels [bytes]; wider filters recompute their edge kernels per call.
_EDGE_CACHE_BYTES = 32 << 20


def _legendre_derivative_matrices(order: int) -> list[np.ndarray]:
    """``D[i]`` maps Legendre coefficients (0..order) to those of their i-th derivative."""
    eye = np.eye(order + 1)
    return [eye] + [npleg.legder(eye, m=i) for i in range(1, order + 1)]


def _legendre(u: np.ndarray, order: int) -> np.ndarray:
    """Legendre polynomials P_0..P_order at ``u`` (three-term recurrence): (order + 1, *u.shape)."""
    out = np.empty((order + 1, *u.shape))
    out[0] = 1.0
    if order >= 1:
        out[1] = u
    for j in range(2, order + 1):
        np.multiply((2 * j - 1) / j * u, out[j - 1], out=out[j])
        out[j] -= (j - 1) / j * out[j - 2]
    return out


def _fit_kernels(
    offsets: np.ndarray, weights: np.ndarray, order: int, dt: float, dmats: list[np.ndarray]
) -> np.ndarray:
    """Taps mapping samples at ``offsets`` to the derivatives 0..order at offset 0, P problems.

    Row p solves the weighted least-squares fit of eq. (6) of a polynomial of degree ``order``
    to the samples at the integer ``offsets[p]`` (relative to the evaluation point) with
    ``weights[p]``, and differentiates it at offset 0. The basis is Legendre in u = (m - c)/h,
    centred and scaled on the samples of non-zero weight; the weighted basis is orthonormalised
    by Gram–Schmidt with reorthogonalisation. Everything is elementwise numpy over the P
    problems (no BLAS or LAPACK calls: tiny threaded calls are very slow on a loaded machine).

    Args:
        offsets: (P, L) sample offsets.
        weights: (P, L) weights >= 0, at least order + 1 of them > 0 in every row.
        order: polynomial degree n.
        dt: sampling period Δ [s].
        dmats: :func:`_legendre_derivative_matrices` of ``order``.

    Returns:
        Array ``(P, order + 1, L)``; row i is in units of 1/dt^i. Zero weights get zero taps.
    """
    k = order + 1
    offsets = np.asarray(offsets, dtype=np.float64)
    keep = weights > 0
    lo = np.where(keep, offsets, np.inf).min(axis=1)
    hi = np.where(keep, offsets, -np.inf).max(axis=1)
    centre = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    half[half == 0] = 1.0
    u = np.where(keep, (offsets - centre[:, None]) / half[:, None], 0.0)
    sqrt_w = np.sqrt(weights)
    # Weighted basis as (P, k, L): each basis vector contiguous, orthonormalised in place.
    q = np.moveaxis(_legendre(u, order), 0, 1) * sqrt_w[:, None, :]
    r = np.zeros((offsets.shape[0], k, k))
    for j in range(k):
        v = q[:, j]
        for _ in range(2):  # "twice is enough" for orthogonality to round-off
            for i in range(j):
                c = np.einsum("pl,pl->p", q[:, i], v)
                v -= c[:, None] * q[:, i]
                r[:, i, j] += c
        norm = np.sqrt(np.einsum("pl,pl->p", v, v))
        r[:, j, j] = norm
        v /= norm[:, None]
    at_u0 = _legendre(-centre / half, order).T  # (P, k)
    evaluate = np.empty((offsets.shape[0], k, k))
    for i in range(k):
        evaluate[:, i, :] = np.einsum("pm,mj->pj", at_u0[:, : k - i], dmats[i])
        evaluate[:, i, :] /= ((half * dt) ** i)[:, None]
    # Y = evaluate · R⁻¹ (forward substitution over the columns of the upper-triangular R).
    y = np.empty_like(evaluate)
    for j in range(k):
        acc = evaluate[:, :, j].copy()
        for m in range(j):
            acc -= y[:, :, m] * r[:, m, j][:, None]
        y[:, :, j] = acc / r[:, j, j][:, None]
    # Kernel = Y · Qᵀ · diag(√w): the fitted derivatives as linear functions of the samples.
    kernels = np.einsum("pij,pjl->pil", y, q)
    kernels *= sqrt_w[:, None, :]
    return kernels


def _fit_kernel(
    offsets: np.ndarray, weights: np.ndarray, order: int, dt: float, dmats: list[np.ndarray]
) -> np.ndarray:
    """:func:`_fit_kernels` for one problem: taps ``(order + 1, len(offsets))``."""
    return _fit_kernels(offsets[None, :], np.asarray(weights)[None, :], order, dt, dmats)[0]


class RegressionFilter(DerivativeFilter):
    r"""Regressive differential filter: derivatives 0..n from local weighted polynomial fits.

    Implements eq. (5)–(10) and (18)–(21) of Cedro & Janecki. ``apply`` returns the signal and its
    derivatives 0..n in one pass, as long as the input.

    Args:
        half_width: M [samples], >= 1; the fit at sample k uses samples k - M .. k + M.
        order: n, degree of the local polynomial and highest derivative returned.
        window: weighting function, see :mod:`dynid.filters.windows`: ``"harris"`` (eq. (20)),
            ``"rectangular"`` (eq. (21), the Savitzky–Golay filter), ``"hann"``, ``"blackman"``,
            ``"gaussian"``, a callable ``w(u)`` on u = m/M in [-1, 1], or 2M + 1 weights.
        dt: sampling period Δ [s].
        edges: ``"truncated"`` (eq. (6): near the ends the fit uses only the samples that exist,
            with the window's weights there) or ``"interp"`` (the polynomial fitted at sample M
            is evaluated at samples 0..M-1, likewise at the end; with the rectangular window this
            is ``scipy.signal.savgol_filter(..., mode="interp")``).
        method: interior convolution, ``"auto"``, ``"fft"`` or ``"direct"`` (same result to
            round-off).
        workers: threads for ``scipy.fft`` (None: scipy's default).

    Raises:
        FilterConfigError: bad half-width, order, window, dt, edges or method, or an order too
            high for the number of non-zero weights (interior: 2M - 1 for the Harris window; with
            truncated edges also the one-sided fit at the first and last sample).

    Example:
        >>> f = RegressionFilter(100, 3, dt=1e-3)
        >>> q, dq, ddq, dddq = f.apply(x)  # doctest: +SKIP
    """

    def __init__(
        self,
        half_width: int,
        order: int,
        window: WindowSpec = "harris",
        dt: float = 1.0,
        edges: str = "truncated",
        *,
        method: str = "auto",
        workers: int | None = None,
    ) -> None:
        self.half_width = check_order(half_width, name="half_width", minimum=1)
        self.order = check_order(order)
        self.dt = check_dt(dt)
        if edges not in EDGE_MODES:
            raise FilterConfigError(f"edges must be one of {', '.join(EDGE_MODES)}; got {edges!r}")
        if method not in METHODS:
            raise FilterConfigError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
        if workers is not None:
            workers = check_order(workers, name="workers", minimum=1)
        self.edges = edges
        self.method = method
        self.workers = workers
        self._window_spec = window
        self.window = window_name(window)
        weights = window_weights(window, self.half_width)
        weights.flags.writeable = False
        self.weights = weights
        self._check_support()
        self.edge_samples = self.half_width
        self._dmats = _legendre_derivative_matrices(self.order)
        m = np.arange(-self.half_width, self.half_width + 1)
        kernels = _fit_kernel(m, self.weights, self.order, self.dt, self._dmats)
        kernels.flags.writeable = False
        self._kernels = kernels

    # -- construction helpers -------------------------------------------------------------------

    @classmethod
    def from_window_seconds(
        cls,
        seconds: float,
        order: int,
        dt: float,
        window: WindowSpec = "harris",
        edges: str = "truncated",
        *,
        method: str = "auto",
        workers: int | None = None,
    ) -> RegressionFilter:
        """Filter whose window spans ``seconds`` [s]: 2T = 2MΔ, so M = round(seconds / (2 dt)).

        Args:
            seconds: total duration of the window, from -T to T [s].
            order: n, highest derivative returned.
            dt: sampling period Δ [s].
            window: weighting function (see the class).
            edges: edge treatment (see the class).
            method: as in the class.
            workers: as in the class.

        Raises:
            FilterConfigError: ``seconds`` not positive or shorter than two sampling periods.
        """
        dt = check_dt(dt)
        try:
            span = float(seconds)
        except (TypeError, ValueError) as err:
            raise FilterConfigError(f"window length must be a number of seconds: {err}") from err
        if not math.isfinite(span) or span <= 0:
            raise FilterConfigError(f"window length must be positive seconds, got {seconds!r}")
        half_width = round(span / (2.0 * dt))
        if half_width < 1:
            raise FilterConfigError(
                f"window of {span:g} s is shorter than 2 sampling periods ({2 * dt:g} s); "
                "use a longer window"
            )
        return cls(
            half_width, order, window=window, dt=dt, edges=edges, method=method, workers=workers
        )

    def with_dt(self, dt: float) -> RegressionFilter:
        """The same filter (half-width in samples, window, order) for another period ``dt`` [s].

        Returns this filter itself when ``dt`` equals its own to rounding (1e-9 relative): a
        log's period estimated from its time stamps differs from the nominal one by a few ulps,
        and rebuilding the edge taps costs more than the filtering.
        """
        if abs(float(dt) - self.dt) <= 1e-9 * self.dt:
            return self
        return type(self)(
            self.half_width,
            self.order,
            window=self._window_spec,
            dt=dt,
            edges=self.edges,
            method=self.method,
            workers=self.workers,
        )

    def _check_support(self) -> None:
        need = self.order + 1
        m_half = self.half_width
        interior = int(np.count_nonzero(self.weights))
        if interior < need:
            raise FilterConfigError(
                f"order {self.order} needs at least {need} non-zero window weights, but the "
                f"{self.window} window with M = {m_half} has {interior}; increase half_width or "
                "lower the order"
            )
        if self.edges == "truncated":
            first = int(np.count_nonzero(self.weights[m_half:]))
            last = int(np.count_nonzero(self.weights[: m_half + 1]))
            if min(first, last) < need:
                raise FilterConfigError(
                    f"with edges='truncated' the one-sided fit at the first/last sample has only "
                    f"{min(first, last)} non-zero weights of the {self.window} window (M = "
                    f"{m_half}), fewer than order + 1 = {need}; increase half_width, lower the "
                    "order or use edges='interp'"
                )

    # -- description ----------------------------------------------------------------------------

    @property
    def name(self) -> str:
        """E.g. ``"regressive-harris(M=100,n=3)"`` (``+interp`` for interp edges)."""
        suffix = "+interp" if self.edges == "interp" else ""
        return f"regressive-{self.window}(M={self.half_width},n={self.order}){suffix}"

    @property
    def spec(self) -> str | None:
        """E.g. ``"harris:100:3"`` (``None`` for interp edges or a window given as numbers)."""
        if self.edges == "interp" or not isinstance(self._window_spec, str):
            return None
        return f"{self.window}:{self.half_width}:{self.order}"

    @property
    def min_samples(self) -> int:
        """Fewest samples: order + 1 (truncated edges) or 2M + 1 (interp edges)."""
        return 2 * self.half_width + 1 if self.edges == "interp" else self.order + 1

    @property
    def window_seconds(self) -> float:
        """Duration 2MΔ of the window [s]."""
        return 2 * self.half_width * self.dt

    def describe(self) -> dict[str, Any]:
        """JSON-able description (adds half_width, window, edges, method)."""
        out = super().describe()
        out.update(
            half_width=self.half_width,
            window=self.window,
            edges=self.edges,
            method=self.method,
            window_seconds=self.window_seconds,
        )
        if self.window in ("custom", "callable") or callable(self._window_spec):
            out["weights"] = [float(v) for v in self.weights]
        return out

    # -- the filter as a FIR system -------------------------------------------------------------

    @property
    def kernels(self) -> np.ndarray:
        r"""Interior taps, shape ``(order + 1, 2M + 1)``, row i in [1/s^i].

        Convention: :math:`a_i[k] = \sum_{j=-M}^{M}` ``kernels[i, j + M]`` :math:`x[k + j]`.
        """
        return self._kernels

    def interior(self, x: np.ndarray, outputs: int | None = None) -> np.ndarray:
        """Interior outputs of ``x`` (K, C) along axis 0: shape ``(outputs, K - 2M, C)``.

        Output k is the estimate at sample M + k, whose whole window lies inside ``x`` (the same
        values as ``apply(x)[:, M:K - M]``); the one-sided fits at the edges are not computed.
        For callers that drop the edges anyway (the identification trims them). ``outputs``
        (default order + 1) computes only the derivatives 0..outputs-1.

        Raises:
            SignalError: fewer than 2M + 1 samples.
        """
        arr = np.asarray(x, dtype=np.float64)
        if arr.ndim == 1:
            arr = arr[:, None]
        m_half, n_samples = self.half_width, arr.shape[0]
        if n_samples < 2 * m_half + 1:
            raise SignalError(
                f"signal has {n_samples} samples, fewer than the {2 * m_half + 1} of one window "
                f"of {self.name}",
                row=n_samples,
            )
        rows = np.ascontiguousarray(arr.T)
        n_out = self.order + 1 if outputs is None else min(int(outputs), self.order + 1)
        out = np.empty((n_out, rows.shape[0], n_samples))
        self._apply_interior(rows, out, n_out)
        return np.moveaxis(out[:, :, m_half : n_samples - m_half], 2, 1)

    def frequency_response(self, omega: ArrayLike) -> np.ndarray:
        r"""Transmittance G(ω) of eq. (18), :math:`G_i(\omega) = \sum_m h_i[m] e^{i\omega\Delta m}`.

        For :math:`x(t) = e^{i\omega t}` the interior output is :math:`a_i[k] = G_i(\omega)
        e^{i\omega\Delta k}`; the ideal differentiator has :math:`(i\omega)^i`.

        Args:
            omega: angular frequencies [rad/s], scalar or 1-D.

        Returns:
            Complex array ``(order + 1, len(omega))``.
        """
        w = np.atleast_1d(np.asarray(omega, dtype=np.float64)).reshape(-1)
        m = np.arange(-self.half_width, self.half_width + 1)
        phase = np.exp(1j * self.dt * np.outer(m, w))
        return self._kernels @ phase

    def ideal_response(self, omega: ArrayLike) -> np.ndarray:
        r"""Ideal differentiators :math:`(i\omega)^i`, i = 0..order (shape as frequency_response).

        Args:
            omega: angular frequencies [rad/s], scalar or 1-D.
        """
        w = np.atleast_1d(np.asarray(omega, dtype=np.float64)).reshape(-1)
        return (1j * w)[None, :] ** np.arange(self.order + 1)[:, None]

    # -- edges ----------------------------------------------------------------------------------

    def _edge_problems(
        self, n_samples: int, positions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Local least-squares problems of the output samples ``positions``.

        Returns:
            (first, offsets, weights): the fit at output ``positions[p]`` uses the samples
            ``first[p] + arange(L)``, L = min(N, 2M + 1), at ``offsets[p]`` (relative to the
            output sample) with ``weights[p]`` (zero outside the fit).
        """
        m_half, width = self.half_width, 2 * self.half_width + 1
        span = min(n_samples, width)
        local = np.arange(span)
        if self.edges == "interp":  # the fit of the first / last full window
            first = np.where(positions < m_half, 0, n_samples - width)
            offsets = first[:, None] + local[None, :] - positions[:, None]
            weights = np.broadcast_to(self.weights, offsets.shape).copy()
            return first, offsets, weights
        first = np.clip(positions - m_half, 0, n_samples - span)
        offsets = first[:, None] + local[None, :] - positions[:, None]
        inside = np.abs(offsets) <= m_half
        weights = np.where(inside, self.weights[np.clip(offsets + m_half, 0, width - 1)], 0.0)
        counts = np.count_nonzero(weights, axis=1)
        if np.any(counts < self.order + 1):
            bad = int(np.flatnonzero(counts < self.order + 1)[0])
            raise SignalError(
                f"signal of {n_samples} samples is too short for {self.name}: the fit at sample "
                f"{int(positions[bad])} has {int(counts[bad])} weighted samples, fewer than "
                f"order + 1 = {self.order + 1}; use a longer signal or a smaller half_width",
                row=int(positions[bad]),
            )
        return first, offsets, weights

    def _position_chunk(self, span: int) -> int:
        # Positions per batch of local problems: temporaries of ~16 MB at most.
        return max(1, (1 << 21) // (span * (self.order + 1)))

    @cached_property
    def _edge_matrices(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Dense edge taps (start, end), each ``(order + 1, M, 2M + 1)``, or None if too big.

        ``start[:, r]`` maps the first 2M + 1 samples to output r; ``end[:, r]`` maps the last
        2M + 1 samples to output N - M + r. Valid for any signal of at least 2M + 1 samples.
        """
        m_half, width = self.half_width, 2 * self.half_width + 1
        if 2 * (self.order + 1) * m_half * width * 8 > _EDGE_CACHE_BYTES:
            return None
        positions = np.r_[np.arange(m_half), np.arange(width - m_half, width)]
        _, offsets, weights = self._edge_problems(width, positions)
        taps = _fit_kernels(offsets, weights, self.order, self.dt, self._dmats)
        taps = np.ascontiguousarray(taps.transpose(1, 0, 2))  # (order + 1, 2M, 2M + 1)
        return taps[:, :m_half], taps[:, m_half:]

    def _apply_edges(self, rows: np.ndarray, out: np.ndarray) -> None:
        n_samples = rows.shape[1]
        m_half, width = self.half_width, 2 * self.half_width + 1
        if n_samples >= width and self._edge_matrices is not None:
            start, end = self._edge_matrices
            out[:, :, :m_half] = np.einsum("irj,cj->icr", start, rows[:, :width])
            out[:, :, n_samples - m_half :] = np.einsum(
                "irj,cj->icr", end, rows[:, n_samples - width :]
            )
            return
        if n_samples >= width:
            positions = np.r_[np.arange(m_half), np.arange(n_samples - m_half, n_samples)]
        else:
            positions = np.arange(n_samples)  # every sample is an edge sample
        span = min(n_samples, width)
        chunk = self._position_chunk(span)
        for p0 in range(0, positions.size, chunk):
            pos = positions[p0 : p0 + chunk]
            first, offsets, weights = self._edge_problems(n_samples, pos)
            taps = _fit_kernels(offsets, weights, self.order, self.dt, self._dmats)
            samples = rows[:, first[:, None] + np.arange(span)[None, :]]  # (C, P, L)
            out[:, :, pos] = np.einsum("pil,cpl->icp", taps, samples)

    # -- interior -------------------------------------------------------------------------------

    def _use_fft(self) -> bool:
        if self.method == "auto":
            return 2 * self.half_width + 1 > _DIRECT_MAX_TAPS
        return self.method == "fft"

    def _fft_size(self, n_valid: int) -> int:
        width = 2 * self.half_width + 1
        # Blocks of ~16 kernel lengths keep the overlap overhead near 6 %; a single block for
        # short signals.
        block = 1 << max(10, math.ceil(math.log2(16 * width)))
        return min(block, sfft.next_fast_len(n_valid + width - 1, real=True))

    def _apply_interior(
        self, rows: np.ndarray, out: np.ndarray, outputs: int | None = None
    ) -> None:
        """Interior of outputs 0..outputs-1 (default all) of ``rows`` into ``out``."""
        n_samples = rows.shape[1]
        m_half, width = self.half_width, 2 * self.half_width + 1
        n_valid = n_samples - width + 1
        n_out = self.order + 1 if outputs is None else int(outputs)
        if n_valid <= 0:
            return
        if not self._use_fft():
            for c in range(rows.shape[0]):
                for i in range(n_out):
                    out[i, c, m_half : m_half + n_valid] = np.correlate(
                        rows[c], self._kernels[i], mode="valid"
                    )
            return
        size = self._fft_size(n_valid)
        step = size - width + 1  # valid outputs per block
        # Correlation = product with the conjugate spectrum of the zero-padded taps.
        spectra = np.conj(sfft.rfft(self._kernels[:n_out], n=size, axis=-1))[:, None, :]
        n_chan = rows.shape[0]
        # Channels inside the chunk loop: the strided output lines of all channels of a chunk
        # are written while they are in cache.
        per_chunk = max(1, _CHUNK_SAMPLES // (step * n_chan))
        n_blocks = -(-n_valid // step)
        prod = np.empty((n_out, min(per_chunk, n_blocks), size // 2 + 1), dtype=np.complex128)
        for b0 in range(0, n_blocks, per_chunk):
            nb = min(per_chunk, n_blocks - b0)
            first = b0 * step
            needed = (nb - 1) * step + size
            for c in range(n_chan):
                x = rows[c]
                src = x[first:]
                if first + needed > n_samples:  # the last chunk runs past the end: zero-pad it
                    src = np.zeros(needed)
                    src[: n_samples - first] = x[first:]
                stride = src.strides[0]
                segs = np.lib.stride_tricks.as_strided(
                    src, shape=(nb, size), strides=(step * stride, stride)
                )
                spec = sfft.rfft(segs, axis=-1, workers=self.workers)
                np.multiply(spec[None, :, :], spectra, out=prod[:, :nb])
                blocks = sfft.irfft(prod[:, :nb], n=size, axis=-1, workers=self.workers)
                lo = m_half + first
                count = min(nb * step, n_valid - first)
                if count == nb * step:  # write the valid part of every block in place
                    dest = out[:, c, lo : lo + count]
                    s_out, s_smp = dest.strides
                    np.lib.stride_tricks.as_strided(
                        dest, shape=(n_out, nb, step), strides=(s_out, step * s_smp, s_smp)
                    )[...] = blocks[:, :, :step]
                else:
                    flat = blocks[:, :, :step].reshape(n_out, nb * step)
                    out[:, c, lo : lo + count] = flat[:, :count]

    # -- apply ----------------------------------------------------------------------------------

    def _apply_rows(self, rows: np.ndarray, out: np.ndarray) -> None:
        self._apply_interior(rows, out)
        self._apply_edges(rows, out)
