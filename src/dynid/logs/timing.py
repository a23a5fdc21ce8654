r"""Sampling-time repair: the uniform period Δ that the regressive filters assume (paper, eq. (2)).

The filters of Cedro & Janecki work on samples :math:`x(\Delta k)`, :math:`k = 1..K` (eq. (2)),
equally spaced. Real logs are not:

* **Jitter and dropouts** — steps that differ from Δ by more than ``uniform_tol``·Δ (default
  0.1 %), or span several periods (missing samples): the segment is resampled onto
  :math:`t_0 + k\Delta` by interpolation (ignoring 5–40 % jitter would cost about 0.2 % of q and
  1–1.5 % of q̈ after filtering). The default is Akima's piecewise cubic
  (``scipy.interpolate.Akima1DInterpolator``): on noise-free smooth signals its error after
  filtering is 8–57× (q) and 3–18× (q̈) below linear interpolation's, and unlike a global cubic
  spline it does not amplify noise where two stamps nearly coincide (the spline adds 20 % to the
  q̈ error at Gaussian jitter σ = 0.3 Δ with encoder noise); with encoder-level noise every method
  but the spline sits at the noise floor. ``benchmarks/log_resampling.py`` measures all of them.
  The stamps are trusted as the true sampling instants.
* **Gaps** — a step is a gap only where the motion cannot be interpolated across it. The motion's
  bandwidth :math:`f_m` (:func:`motion_bandwidth`: the frequency below which :math:`1 - 10^{-6}`
  of the positions' power lies, the worst joint) sets the longest step bridged,
  :math:`h_{max} = 1/(8 f_m)`, clamped to [2.5 Δ, 0.25 s] (:func:`gap_threshold`); longer steps
  split the log into segments, each filtered on its own, never across the gap. Across
  :math:`h = 1/(8 f)` a sinusoid of frequency f is interpolated by Akima within ~1 % of its
  amplitude and by a cubic within ~0.1 % (measured with 1 kHz samples either side); at the
  :math:`1/(4 f)` first considered, Akima's error reached 6 %, which is too much where the
  excitation's highest harmonic is strong (a component at :math:`f_m` itself carries at most
  :math:`10^{-3}` of the amplitude). A fixed ``max_gap`` (a multiple of the median step) can be
  given instead, as before: 1.5 splits at every missing sample.
* **Time going back or repeating** — an error naming the sample (never sorted or dropped silently).

Δ of a log is its mean step outside gaps, a step of several periods counting as that many
(:func:`nominal_dt`); segments shorter than ``min_samples`` are dropped and reported.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from dynid.exceptions import InputError, LogFormatError
from dynid.logs._checks import check_increasing
from dynid.logs.base import SIGNALS, Log, Signals
from dynid.logs.quality import STILL_RANGE, noise_floor

__all__ = [
    "BANDWIDTH_POWER",
    "BRIDGE_CYCLES",
    "INTERPOLATIONS",
    "MAX_BRIDGE",
    "MIN_BRIDGE",
    "GapThreshold",
    "TimingRepair",
    "find_segments",
    "gap_threshold",
    "motion_bandwidth",
    "nominal_dt",
    "repair_timing",
    "require_samples",
    "resample",
]

Interpolation = Literal["akima", "linear", "cubic"]
INTERPOLATIONS = ("akima", "linear", "cubic")

#: Share of the positions' power below the motion's bandwidth f_m.
BANDWIDTH_POWER = 1 - 1e-6
#: h_max · f_m: the longest step bridged, in periods of the bandwidth.
BRIDGE_CYCLES = 1 / 8
#: Shortest automatic h_max, in periods Δ (a dropped sample or two is always bridged).
MIN_BRIDGE = 2.5
#: Longest automatic h_max [s].
MAX_BRIDGE = 0.25
# motion_bandwidth: spectral windows of about this long [s], at most this many.
_SPECTRUM_SECONDS = 10.0
_MAX_WINDOWS = 24


def nominal_dt(t: np.ndarray, max_gap: float = 1.5, *, threshold: float | None = None) -> float:
    """Nominal sampling period Δ [s] of stamps ``t``.

    Steps longer than ``max_gap`` times the median step (or than ``threshold`` seconds, if
    given) are gaps and do not count. A step of more than 1.5 median steps that is not a gap
    counts as that many periods (missing samples). Δ is then the total time over the number of
    periods: unbiased under jitter, where the median is not, and under missing samples, where
    the plain mean is not.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise LogFormatError("fewer than 2 samples: no sampling period")
    step = np.diff(t)
    median = np.median(step)
    ratio = step / median
    regular = step <= (max_gap * median if threshold is None else threshold)
    if not regular.any():
        regular = ratio <= 1.5
    periods = np.where(ratio > 1.5, np.rint(ratio), 1.0)[regular]
    return float(np.sum(step[regular]) / np.sum(periods))


@dataclass(frozen=True)
class GapThreshold:
    """The longest step of a log bridged by interpolation; longer steps split it.

    Attributes:
        seconds: h_max [s].
        rule: how it was decided, in a few words (for reports).
        bandwidth: the motion's bandwidth f_m [Hz] behind an automatic threshold; None for a
            given ``max_gap`` (or when no joint moves).
        max_gap: the multiple of the median step given instead of the automatic rule, if any.
    """

    seconds: float
    rule: str
    bandwidth: float | None = None
    max_gap: float | None = None


def motion_bandwidth(t: np.ndarray, q: np.ndarray, *, power: float = BANDWIDTH_POWER) -> float:
    """Bandwidth f_m [Hz] of the motion ``q`` (K, n) sampled at stamps ``t`` [s].

    The power spectral density of every joint that moves (range ≥
    :data:`~dynid.logs.quality.STILL_RANGE`) is averaged over windows of about 10 s (a power of
    two of median steps h, half-overlapping, at most 24 spread over the log, never across a step
    longer than :data:`MAX_BRIDGE`): in each, the positions are resampled onto the step h by a
    cubic spline (across dropouts its error is 4–100× below Akima's, which would show as spurious
    high-frequency power), detrended (linear) and tapered by a Kaiser window (β = 14: side lobes
    1e-10 below the main lobe). The noise floor — the larger of the spectrum's median over the
    upper half band and 1.5 times the white-noise level 2σ²h (σ from
    :func:`~dynid.logs.quality.noise_floor`) — is subtracted twice over; f_m is where the
    remaining power reaches ``power`` of its total, the largest over the joints.

    Returns:
        f_m [Hz]; NaN when no joint moves or the log is too short for a spectrum (16 samples).
    """
    # Imported here, not at the top: scipy.interpolate takes ~0.5 s to import on this project's
    # 2-core machine, and commands that only write or read logs (dynid simulate, plot) never
    # resample; dynid simulate's 20x real time would not hold with it.
    from scipy.interpolate import CubicSpline

    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    moving = np.flatnonzero(np.ptp(q, axis=0) >= STILL_RANGE) if t.size else np.array([], int)
    if t.size < 16 or moving.size == 0:
        return float("nan")
    q = q[:, moving]
    step = np.diff(t)
    h = float(np.median(step))
    bounds = [0, *(np.flatnonzero(step > MAX_BRIDGE) + 1).tolist(), t.size]
    pieces = [(a, b) for a, b in itertools.pairwise(bounds) if b - a >= 4]
    if not pieces:
        return float("nan")
    target = 2 ** int(np.ceil(np.log2(max(_SPECTRUM_SECONDS / h, 64))))
    nper = min(target, max(int(np.floor((t[b - 1] - t[a]) / h + 1e-9)) + 1 for a, b in pieces))
    if nper < 16:
        return float("nan")
    span = (nper - 1) * h
    starts = [
        (float(start), a, b)
        for a, b in pieces
        for start in np.arange(t[a], t[b - 1] - span + 1e-9 * h, span / 2)
    ]
    if len(starts) > _MAX_WINDOWS:
        pick = np.unique(np.round(np.linspace(0, len(starts) - 1, _MAX_WINDOWS)).astype(int))
        starts = [starts[i] for i in pick]
    grid = np.arange(nper) * h
    taper = np.kaiser(nper, 14.0)
    ramp = grid - grid.mean()
    power_sum = np.zeros((nper // 2 + 1, q.shape[1]))
    sigmas = []
    for start, a, b in starts:
        i0 = max(int(np.searchsorted(t, start)) - 3, a)
        i1 = min(int(np.searchsorted(t, start + span, side="right")) + 3, b)
        x = t[i0:i1] - start
        y = CubicSpline(x, q[i0:i1], axis=0)(grid)
        y -= y.mean(axis=0) + np.outer(ramp, ramp @ y / (ramp @ ramp))  # linear detrend
        power_sum += np.abs(np.fft.rfft(taper[:, None] * y, axis=0)) ** 2
        sigmas.append(noise_floor(x, q[i0:i1]))
    freq = np.fft.rfftfreq(nper, h)
    psd = 2.0 * h * power_sum / (len(starts) * np.sum(taper**2))  # one-sided density
    white = 2.0 * np.median(sigmas, axis=0) ** 2 * h
    floor = np.maximum(np.median(psd[freq >= freq[-1] / 2], axis=0), 1.5 * white)
    excess = np.maximum(psd - 2.0 * floor, 0.0)
    cum = np.cumsum(excess, axis=0)
    best = 0.0
    for j in range(cum.shape[1]):
        if cum[-1, j] <= 0:
            continue
        k = int(np.searchsorted(cum[:, j], power * cum[-1, j]))
        best = max(best, float(freq[min(k, freq.size - 1)]))
    return best if best > 0 else float("nan")


def gap_threshold(
    t: np.ndarray,
    q: np.ndarray | None = None,
    *,
    max_gap: float | None = None,
    dt: float | None = None,
) -> GapThreshold:
    r"""The longest step of a log to bridge by interpolation (see the module docstring).

    Args:
        t: stamps (K,) [s], strictly increasing.
        q: positions (K, n) [rad]; needed by the automatic rule.
        max_gap: None (default): automatic, :math:`h_{max} = 1/(8 f_m)` clamped to
            [2.5 Δ, 0.25 s]; a number: ``max_gap`` times the median step (the former rule).
        dt: the log's nominal period Δ [s] for the clamp (default :func:`nominal_dt`).

    Raises:
        InputError: ``max_gap`` not above 1, or the automatic rule without positions.
    """
    t = np.asarray(t, dtype=float)
    if max_gap is not None:
        if not (np.isfinite(max_gap) and max_gap > 1):
            raise InputError(f"max_gap must exceed 1 (a multiple of the period Δ), not {max_gap}")
        median = float(np.median(np.diff(t))) if t.size > 1 else 0.0
        return GapThreshold(
            max_gap * median, f"max_gap = {max_gap:g} Δ, given", max_gap=float(max_gap)
        )
    if q is None:
        raise InputError("the automatic gap threshold needs the positions q")
    own = float(dt) if dt is not None else nominal_dt(t, threshold=MAX_BRIDGE)
    lo, hi = MIN_BRIDGE * own, max(MAX_BRIDGE, MIN_BRIDGE * own)
    f_m = motion_bandwidth(t, q)
    if not np.isfinite(f_m):
        return GapThreshold(lo, f"{MIN_BRIDGE:g} Δ: no motion to measure a bandwidth on")
    h = BRIDGE_CYCLES / f_m
    why = f"motion bandwidth {f_m:.3g} Hz"
    rule = f"1/({1 / BRIDGE_CYCLES:g} f_m)"
    if h < lo:
        return GapThreshold(lo, f"{why}, {rule} = {_ms(h)} raised to {MIN_BRIDGE:g} Δ", f_m)
    if h > hi:
        return GapThreshold(hi, f"{why}, {rule} = {_ms(h)} capped at {hi:g} s", f_m)
    return GapThreshold(h, f"{why}, h_max = {rule}", f_m)


def require_samples(log: Log, min_samples: int) -> None:
    """Raise unless ``log`` has at least ``min_samples`` (≥ 2) samples.

    Raises:
        InputError: ``min_samples`` below 2.
        LogFormatError: a shorter log.
    """
    if int(min_samples) != min_samples or min_samples < 2:
        raise InputError(f"min_samples must be an integer of at least 2, not {min_samples}")
    if log.n_samples < min_samples:
        source = log.source or "log"
        raise LogFormatError(
            f"{source}: {log.n_samples} samples, fewer than the {min_samples} needed (the "
            "derivative filter's window); record a longer log or choose a shorter filter",
            file=log.source,
        )


def find_segments(
    t: np.ndarray, max_gap: float = 1.5, *, threshold: float | None = None
) -> list[tuple[int, int]]:
    """Index ranges ``[start, stop)`` between gaps.

    A gap is a step longer than ``max_gap``·Δ (Δ = median step), or than ``threshold`` [s] if
    given.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return [(0, int(t.size))]
    step = np.diff(t)
    limit = max_gap * np.median(step) if threshold is None else threshold
    cuts = np.flatnonzero(step > limit) + 1
    bounds = [0, *cuts.tolist(), int(t.size)]
    return list(itertools.pairwise(bounds))


def _interpolate(x: np.ndarray, y: np.ndarray, xi: np.ndarray, method: str) -> np.ndarray:
    if method == "linear" or x.size < 3:
        k = np.clip(np.searchsorted(x, xi, side="right") - 1, 0, x.size - 2)
        w = ((xi - x[k]) / (x[k + 1] - x[k]))[:, None]
        return y[k] * (1 - w) + y[k + 1] * w
    from scipy.interpolate import Akima1DInterpolator, CubicSpline  # see motion_bandwidth

    if method == "akima":
        return Akima1DInterpolator(x, y, axis=0)(xi)
    return CubicSpline(x, y, axis=0)(xi)


def resample(log: Log, dt: float, *, method: Interpolation = "akima") -> Log:
    r"""Resample ``log`` onto the grid :math:`t_0 + k\Delta`, :math:`t_0 + k\Delta \le t_{K-1}`.

    Every signal (q, τ and the optional ones) is interpolated the same way.

    Args:
        log: the log (strictly increasing ``t``).
        dt: the period Δ [s].
        method: ``"akima"`` (default), ``"linear"`` or ``"cubic"`` (not-a-knot spline).
    """
    if method not in INTERPOLATIONS:
        raise InputError(
            f"interpolation must be one of {', '.join(INTERPOLATIONS)}, not {method!r}"
        )
    t = log.t
    x = t - t[0]
    # The last grid point may overshoot the last stamp by rounding: clamp it inside.
    n_out = int(np.floor(x[-1] / dt + 1e-9)) + 1
    xi = np.minimum(np.arange(n_out) * dt, x[-1])
    present = [name for name in SIGNALS if getattr(log, name) is not None]
    y = np.hstack([getattr(log, name) for name in present])
    yi = _interpolate(x, y, xi, method)
    n = log.n_joints
    fields: Signals = {}
    for i, name in enumerate(present):
        fields[name] = yi[:, i * n : (i + 1) * n]
    return replace(log, t=t[0] + xi, **fields)


@dataclass(frozen=True)
class TimingRepair:
    """What :func:`repair_timing` did to one log.

    Attributes:
        segments: the uniform segments kept, in time order.
        notes: what was done, one line each, for the user.
        threshold: the gap threshold used.
        dt: the log's own nominal period Δ [s] (:func:`nominal_dt` outside gaps).
        target: the period of the segments [s].
        gaps: steps longer than the threshold (where the log was split).
        longest_gap: the longest of them [s]; 0 without gaps.
        longest_step: the longest step, gap or not [s].
        kept: samples of the input log that lie in kept segments.
        dropped: segments dropped as shorter than ``min_samples``.
    """

    segments: tuple[Log, ...]
    notes: tuple[str, ...]
    threshold: GapThreshold
    dt: float
    target: float
    gaps: int
    longest_gap: float
    longest_step: float
    kept: int
    dropped: int


def repair_timing(
    log: Log,
    *,
    dt: float | None = None,
    max_gap: float | None = None,
    gap: GapThreshold | None = None,
    uniform_tol: float = 1e-3,
    interpolation: Interpolation = "akima",
    min_samples: int = 2,
    logged: np.ndarray | None = None,
) -> TimingRepair:
    """Split ``log`` at gaps and resample jittery segments onto a uniform period.

    Args:
        log: the log.
        dt: the period Δ [s] of every output segment; default: this log's nominal period
            (:func:`nominal_dt`).
        max_gap: None (default): gaps decided from the motion (:func:`gap_threshold`); a number:
            a step longer than ``max_gap`` times the log's median step splits the log.
        gap: a threshold already decided (overrides ``max_gap``).
        logged: the stamps as logged [s], when samples were removed from ``log`` (stale ones). A
            given ``max_gap`` then applies to these, the stamps a device delivered: the holes
            left by removed samples are bridged like jitter, up to :data:`MAX_BRIDGE`. (The
            automatic threshold applies to every step alike: it is where interpolation holds.)
        uniform_tol: a segment whose steps all lie within ``uniform_tol``·Δ of Δ is kept as it is
            (no interpolation); otherwise it is resampled.
        interpolation: ``"akima"``, ``"linear"`` or ``"cubic"``.
        min_samples: segments with fewer samples are dropped (reported in the notes).

    Returns:
        The :class:`TimingRepair`; each segment's ``meta`` has the keys ``segment``,
        ``n_segments``, ``dt``, ``resampled``, ``interpolation``, ``jitter``, ``t_range``,
        ``gap_threshold`` [s].

    Raises:
        LogFormatError: time stamps that repeat or go back, or no segment of ``min_samples``.
        InputError: invalid options.
    """
    source = log.source or "log"
    _check_options(max_gap, uniform_tol, interpolation)
    require_samples(log, min_samples)
    check_increasing(log.t, source)
    if gap is None:
        gap = gap_threshold(log.t, log.q, max_gap=max_gap)
    own = nominal_dt(log.t, threshold=gap.seconds)
    target = own if dt is None else float(dt)
    if not (np.isfinite(target) and target > 0):
        raise InputError(f"dt must be a positive number of seconds, not {dt}")
    step = np.diff(log.t)
    split = _splits(log, step, gap, logged)
    bounds = [0, *(np.flatnonzero(split) + 1).tolist(), log.n_samples]
    ranges = list(itertools.pairwise(bounds))
    gaps = step[split]
    notes = []
    if len(ranges) > 1:
        k = int(np.flatnonzero(split)[np.argmax(gaps)])
        limit = (
            f"{gap.max_gap:g} Δ" if gap.max_gap is not None else f"{_ms(gap.seconds)} ({gap.rule})"
        )
        notes.append(
            f"{source}: {len(gaps)} gap{'s' if len(gaps) > 1 else ''} longer than {limit} "
            f"(Δ = {_ms(own)}; longest {_ms(step[k])} at t = {log.t[k]:.6g} s): split into "
            f"{len(ranges)} segments, each filtered on its own"
        )
    resampled_to = abs(target - own) > uniform_tol * target
    if resampled_to:
        notes.append(
            f"{source}: sampled every {_ms(own)}: resampled to the common Δ = {_ms(target)} by "
            f"{interpolation} interpolation"
        )
    pieces = _Pieces(target, uniform_tol, interpolation, min_samples, gap.seconds)
    for a, b in ranges:
        pieces.add(log, a, b)
    notes.extend(pieces.notes(log, ranges, source, resampled_to))
    if not pieces.segments:
        longest = max(b - a for a, b in ranges)
        raise LogFormatError(
            f"{source}: no stretch between gaps has the {min_samples} samples needed (longest: "
            f"{longest}); record without gaps or raise max_gap",
            file=log.source,
        )
    n = len(pieces.segments)
    segments = [
        replace(seg, meta={**seg.meta, "segment": i, "n_segments": n})
        for i, seg in enumerate(pieces.segments)
    ]
    return TimingRepair(
        segments=tuple(segments),
        notes=tuple(notes),
        threshold=gap,
        dt=own,
        target=target,
        gaps=int(gaps.size),
        longest_gap=float(gaps.max()) if gaps.size else 0.0,
        longest_step=float(step.max()) if step.size else 0.0,
        kept=pieces.kept,
        dropped=len(pieces.dropped),
    )


def _check_options(max_gap: float | None, uniform_tol: float, interpolation: str) -> None:
    if max_gap is not None and not max_gap > 1:
        raise InputError(f"max_gap must exceed 1 (a multiple of the period Δ), not {max_gap}")
    if not (0 <= uniform_tol < 1):
        raise InputError(f"uniform_tol must lie in [0, 1), not {uniform_tol}")
    if interpolation not in INTERPOLATIONS:
        raise InputError(
            f"interpolation must be one of {', '.join(INTERPOLATIONS)}, not {interpolation!r}"
        )


def _splits(log: Log, step: np.ndarray, gap: GapThreshold, logged: np.ndarray | None) -> np.ndarray:
    """Which steps of ``log`` (K - 1,) split it: the gaps (see :func:`repair_timing`)."""
    if gap.max_gap is None or logged is None or logged.size <= log.n_samples:
        return step > gap.seconds
    logged = np.asarray(logged, dtype=float)
    long = np.flatnonzero(np.diff(logged) > gap.seconds)
    # A logged gap lies inside the step of log ending at the first sample after it.
    split = np.zeros(step.size, dtype=bool)
    split[np.searchsorted(log.t, logged[long + 1]) - 1] = True
    return split | (step > max(gap.seconds, MAX_BRIDGE))


class _Pieces:
    """The segments of one log between gaps, each kept as it is, resampled, or dropped."""

    def __init__(
        self, target: float, tol: float, interpolation: Interpolation, min_samples: int, gap: float
    ) -> None:
        self.target, self.tol, self.interpolation = target, tol, interpolation
        self.min_samples, self.gap = min_samples, gap
        self.segments: list[Log] = []
        self.dropped: list[str] = []
        self.kept = 0
        self.worst = 0.0  # the largest jitter of a resampled segment [Δ]

    def add(self, log: Log, a: int, b: int) -> None:
        """Samples ``a:b`` of ``log``, between two gaps."""
        seg = log.slice(a, b)
        steps = np.diff(seg.t)
        jitter = float(np.max(np.abs(steps - self.target)) / self.target) if steps.size else 0.0
        resampled = steps.size > 0 and jitter > self.tol
        if resampled:
            self.worst = max(self.worst, jitter)
            seg = resample(seg, self.target, method=self.interpolation)
        if seg.n_samples < self.min_samples:
            self.dropped.append(f"t = {seg.t[0]:.6g}–{seg.t[-1]:.6g} s ({seg.n_samples} samples)")
            return
        self.kept += b - a
        meta = dict(seg.meta)
        meta.update(
            dt=self.target,
            resampled=bool(resampled),
            interpolation=self.interpolation if resampled else None,
            jitter=jitter,
            t_range=(float(seg.t[0]), float(seg.t[-1])),
            gap_threshold=self.gap,
        )
        self.segments.append(replace(seg, meta=meta))

    def notes(
        self, log: Log, ranges: list[tuple[int, int]], source: str, resampled_to: bool
    ) -> list[str]:
        """What was done: jitter resampled (unless the whole log was), segments dropped."""
        notes = []
        if self.worst > 0 and not resampled_to:
            all_steps = np.concatenate([np.diff(log.t[a:b]) for a, b in ranges])
            rms = float(np.sqrt(np.mean((all_steps - self.target) ** 2)) / self.target)
            notes.append(
                f"{source}: sampling jitter up to {100 * self.worst:.3g} % of Δ = "
                f"{_ms(self.target)} (RMS {100 * rms:.3g} %): resampled onto a uniform grid by "
                f"{self.interpolation} interpolation"
            )
        if self.dropped:
            n = len(self.dropped)
            notes.append(
                f"{source}: dropped {n} segment{'s' if n > 1 else ''} shorter than "
                f"{self.min_samples} samples: {'; '.join(self.dropped[:3])}"
                + ("; ..." if n > 3 else "")
            )
        return notes


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.4g} ms"
