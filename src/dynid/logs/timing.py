r"""Sampling-time repair: the uniform period Δ that the regressive filters assume (paper, eq. (2)).

The filters of Cedro & Janecki work on samples :math:`x(\Delta k)`, :math:`k = 1..K` (eq. (2)),
equally spaced. Real logs are not:

* **Jitter** — steps that differ from Δ by more than ``uniform_tol``·Δ (default 0.1 %): the
  segment is resampled onto :math:`t_0 + k\Delta` by interpolation (ignoring 5–40 % jitter would
  cost about 0.2 % of q and 1–1.5 % of q̈ after filtering). The default is Akima's piecewise cubic
  (``scipy.interpolate.Akima1DInterpolator``): on noise-free smooth signals its error after
  filtering is 8–57× (q) and 3–18× (q̈) below linear interpolation's, and unlike a global cubic
  spline it does not amplify noise where two stamps nearly coincide (the spline adds 20 % to the
  q̈ error at Gaussian jitter σ = 0.3 Δ with encoder noise); with encoder-level noise every method
  but the spline sits at the noise floor. ``benchmarks/log_resampling.py`` measures all of them.
  The stamps are trusted as the true sampling instants.
* **Gaps** — a step longer than ``max_gap``·Δ (default 1.5, i.e. any missing sample) splits the log
  into segments; each is filtered on its own, never across the gap, so no data are invented.
* **Time going back or repeating** — an error naming the sample (never sorted or dropped silently).

Δ of a log is the mean of its steps that are not gaps (the median decides what a gap is); segments
shorter than ``min_samples`` are dropped and reported.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from typing import Literal

import numpy as np

from dynid.exceptions import InputError, LogFormatError
from dynid.logs._checks import check_increasing
from dynid.logs.base import SIGNALS, Log

__all__ = [
    "INTERPOLATIONS",
    "find_segments",
    "nominal_dt",
    "regularize",
    "require_samples",
    "resample",
]

Interpolation = Literal["akima", "linear", "cubic"]
INTERPOLATIONS = ("akima", "linear", "cubic")


def nominal_dt(t: np.ndarray, max_gap: float = 1.5) -> float:
    """Nominal sampling period Δ [s] of stamps ``t``.

    Steps longer than ``max_gap`` times the median step are gaps and do not count. A step of more
    than 1.5 median steps that is not a gap (``max_gap`` > 1.5) counts as that many periods
    (missing samples). Δ is then the total time over the number of periods: unbiased under
    jitter, where the median is not, and under missing samples, where the plain mean is not.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        raise LogFormatError("fewer than 2 samples: no sampling period")
    step = np.diff(t)
    ratio = step / np.median(step)
    regular = ratio <= max_gap
    periods = np.where(ratio > 1.5, np.rint(ratio), 1.0)[regular]
    return float(np.sum(step[regular]) / np.sum(periods))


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


def find_segments(t: np.ndarray, max_gap: float = 1.5) -> list[tuple[int, int]]:
    """Index ranges ``[start, stop)`` between steps longer than ``max_gap``·Δ (Δ = median step)."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return [(0, int(t.size))]
    step = np.diff(t)
    cuts = np.flatnonzero(step > max_gap * np.median(step)) + 1
    bounds = [0, *cuts.tolist(), int(t.size)]
    return list(itertools.pairwise(bounds))


def _interpolate(x: np.ndarray, y: np.ndarray, xi: np.ndarray, method: str) -> np.ndarray:
    if method == "linear" or x.size < 3:
        k = np.clip(np.searchsorted(x, xi, side="right") - 1, 0, x.size - 2)
        w = ((xi - x[k]) / (x[k + 1] - x[k]))[:, None]
        return y[k] * (1 - w) + y[k + 1] * w
    from scipy.interpolate import Akima1DInterpolator, CubicSpline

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
    fields = {name: yi[:, i * n : (i + 1) * n] for i, name in enumerate(present)}
    return replace(log, t=t[0] + xi, **fields)


def regularize(
    log: Log,
    *,
    dt: float | None = None,
    max_gap: float = 1.5,
    uniform_tol: float = 1e-3,
    interpolation: Interpolation = "akima",
    min_samples: int = 2,
) -> tuple[list[Log], list[str]]:
    """Split ``log`` at gaps and resample jittery segments onto a uniform period.

    Args:
        log: the log.
        dt: the period Δ [s] of every output segment; default: this log's nominal period
            (:func:`nominal_dt`).
        max_gap: a step longer than ``max_gap`` times the log's median step splits the log.
        uniform_tol: a segment whose steps all lie within ``uniform_tol``·Δ of Δ is kept as it is
            (no interpolation); otherwise it is resampled.
        interpolation: ``"akima"``, ``"linear"`` or ``"cubic"``.
        min_samples: segments with fewer samples are dropped (reported in the notes).

    Returns:
        The segments (each with ``meta`` keys ``segment``, ``n_segments``, ``dt``, ``resampled``,
        ``interpolation``, ``jitter``, ``t_range``) and notes for the user.

    Raises:
        LogFormatError: time stamps that repeat or go back, or no segment of ``min_samples``.
        InputError: invalid options.
    """
    source = log.source or "log"
    if not max_gap > 1:
        raise InputError(f"max_gap must exceed 1 (a multiple of the period Δ), not {max_gap}")
    if not (0 <= uniform_tol < 1):
        raise InputError(f"uniform_tol must lie in [0, 1), not {uniform_tol}")
    if interpolation not in INTERPOLATIONS:
        raise InputError(
            f"interpolation must be one of {', '.join(INTERPOLATIONS)}, not {interpolation!r}"
        )
    require_samples(log, min_samples)
    check_increasing(log.t, source)
    own = nominal_dt(log.t, max_gap)
    target = own if dt is None else float(dt)
    if not (np.isfinite(target) and target > 0):
        raise InputError(f"dt must be a positive number of seconds, not {dt}")
    notes: list[str] = []
    ranges = find_segments(log.t, max_gap)
    if len(ranges) > 1:
        step = np.diff(log.t)
        gaps = step[step > max_gap * np.median(step)]
        k = int(np.argmax(step))
        notes.append(
            f"{source}: {len(gaps)} gap{'s' if len(gaps) > 1 else ''} longer than {max_gap:g} Δ "
            f"(Δ = {_ms(own)}; longest {_ms(step[k])} at t = {log.t[k]:.6g} s): split into "
            f"{len(ranges)} segments, each filtered on its own"
        )
    if abs(target - own) > uniform_tol * target:
        notes.append(
            f"{source}: sampled every {_ms(own)}: resampled to the common Δ = {_ms(target)} by "
            f"{interpolation} interpolation"
        )
    segments: list[Log] = []
    dropped: list[str] = []
    worst = 0.0
    for a, b in ranges:
        seg = log.slice(a, b)
        steps = np.diff(seg.t)
        jitter = float(np.max(np.abs(steps - target)) / target) if steps.size else 0.0
        resampled = steps.size > 0 and jitter > uniform_tol
        if resampled:
            worst = max(worst, jitter)
            seg = resample(seg, target, method=interpolation)
        if seg.n_samples < min_samples:
            dropped.append(f"t = {seg.t[0]:.6g}–{seg.t[-1]:.6g} s ({seg.n_samples} samples)")
            continue
        meta = dict(seg.meta)
        meta.update(
            dt=target,
            resampled=bool(resampled),
            interpolation=interpolation if resampled else None,
            jitter=jitter,
            t_range=(float(seg.t[0]), float(seg.t[-1])),
        )
        segments.append(replace(seg, meta=meta))
    if worst > 0 and abs(target - own) <= uniform_tol * target:
        all_steps = np.concatenate([np.diff(log.t[a:b]) for a, b in ranges])
        rms = float(np.sqrt(np.mean((all_steps - target) ** 2)) / target)
        notes.append(
            f"{source}: sampling jitter up to {100 * worst:.3g} % of Δ = {_ms(target)} (RMS "
            f"{100 * rms:.3g} %): resampled onto a uniform grid by {interpolation} interpolation"
        )
    if dropped:
        notes.append(
            f"{source}: dropped {len(dropped)} segment{'s' if len(dropped) > 1 else ''} shorter "
            f"than {min_samples} samples: {'; '.join(dropped[:3])}"
            + ("; ..." if len(dropped) > 3 else "")
        )
    if not segments:
        longest = max(b - a for a, b in ranges)
        raise LogFormatError(
            f"{source}: no stretch between gaps has the {min_samples} samples needed (longest: "
            f"{longest}); record without gaps or raise max_gap",
            file=log.source,
        )
    for i, seg in enumerate(segments):
        segments[i] = replace(seg, meta={**seg.meta, "segment": i, "n_segments": len(segments)})
    return segments, notes


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.4g} ms"
