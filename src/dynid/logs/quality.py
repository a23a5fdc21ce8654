r"""Data quality of a log: what a real robot's log holds besides the motion, measured per log.

* **Quantisation** (:func:`quantization_step`): the grid step of a channel whose values all lie
  on a grid (an encoder's or A/D converter's resolution, or the precision a file was printed with).
* **Noise** (:func:`noise_floor`): the white-noise level of each channel, from the residuals of a
  cubic through each sample's four neighbours at their own stamps (so that jitter and the
  motion's curvature do not count as noise).
* **Stale samples** (:func:`find_stale`): a driver that republishes the previous state repeats
  every position exactly. For each maximal run of samples whose positions (all joints) equal
  those of the sample before the run, the held value is compared with the straight line, in time,
  from that last genuine sample to the first different one after the run; the run is stale when in
  some joint the difference exceeds the tolerance of :func:`stale_tolerance` (3 quantisation
  steps, 3 σ of noise, or 2 % of the joint's typical move per sample, whichever is largest).
  A robot at rest repeats its positions too, but its motion leaves and resumes smoothly, so the
  line from before the stop to the first sample after it stays within the sensor's resolution:
  real stops, and quantised slow motion that repeats a value for a few samples, are left alone.
  The relative floor (2 % of a typical move) keeps noise-free logs (a simulator's, whose
  resolution is that of a float) from counting a smooth restart as staleness (its first move is
  ~aΔ²/2, a fraction aΔ/(2v) of a typical move vΔ: 0.5 % at 1 kHz, a = 10 rad/s², v = 1 rad/s);
  a held value that close to the line changes nothing the derivative filters can see.
* **Clipping** (:func:`saturation`): the share of samples sitting exactly at a channel's extreme.

:class:`DataQuality` gathers these, with the timing figures of :mod:`dynid.logs.timing`, for one
log; :func:`dynid.logs.prepare_logs` returns one per input log.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dynid._util.runs import true_runs

__all__ = [
    "STILL_RANGE",
    "DataQuality",
    "find_stale",
    "noise_floor",
    "quantization_step",
    "repeat_runs",
    "resolution",
    "saturation",
    "stale_tolerance",
]

#: A joint whose positions span less than this is still [rad] (or [m]).
STILL_RANGE = 1e-2
#: Stale-sample tolerance in quantisation steps and in noise standard deviations.
STALE_STEPS = 3.0
#: Stale-sample tolerance floor, as a fraction of the joint's median move per sample.
STALE_MOVE = 0.02
#: Longer logs estimate the stale-sample tolerance on this many samples (in
#: TOLERANCE_BLOCKS blocks spread over the log): a per-joint noise level and resolution need
#: no more, and the full-length temporaries of a 20-minute, 1 kHz log took ~0.3 GB.
TOLERANCE_SAMPLES = 200_000
TOLERANCE_BLOCKS = 10
#: A torque channel sitting at its extreme in more than this share of samples is reported.
SATURATION_REPORTED = 0.01


def quantization_step(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Grid step and offset of each column of ``x`` (K, n) whose values all lie on a grid.

    A column is quantised with step δ when every value is offset + k·δ for integers k (to 1e-6 δ);
    δ is the smallest difference between distinct values. Columns that are not, and columns with
    nearly as many distinct values as samples (≥ 90 %: the grid is then too fine to matter):
    step 0.

    Returns:
        (step, offset), each (n,), in the units of ``x``.
    """
    x = np.asarray(x, dtype=float)
    step = np.zeros(x.shape[1])
    offset = np.zeros(x.shape[1])
    for j in range(x.shape[1]):
        u = np.unique(x[:, j])
        if u.size < 3:
            continue
        d = float(np.min(np.diff(u)))
        k = (u - u[0]) / d
        if d > 0 and np.max(np.abs(k - np.round(k))) < 1e-6 and u.size < 0.9 * x.shape[0]:
            step[j] = d
            offset[j] = u[0] - d * np.floor(u[0] / d)
    return step, offset


def resolution(x: np.ndarray) -> np.ndarray:
    """Resolution of each column of ``x`` (K, n): the grid step of its sample-to-sample changes.

    Unlike :func:`quantization_step` this sees a grid however finely the channel moves on it (a
    fast joint read by an encoder visits a new value nearly every sample): a column has
    resolution δ when every non-zero change is a whole multiple of δ (to 1e-3 δ, at least 20
    changes), δ being the smallest change divided by the smallest m ≤ 16 that makes it so (a
    fast channel may never move by a single step). Otherwise 0.
    """
    x = np.asarray(x, dtype=float)
    out = np.zeros(x.shape[1])
    change = np.abs(np.diff(x, axis=0))
    for j in range(x.shape[1]):
        c = change[:, j]
        c = c[c > 0]
        if c.size < 20:
            continue
        head = c[:200]  # a quick test first: continuous channels fail on a few changes
        for m in range(1, 17):
            d = float(c.min()) / m
            if np.max(np.abs(head / d - np.round(head / d))) >= 1e-3:
                continue
            if np.max(np.abs(c / d - np.round(c / d))) < 1e-3:
                out[j] = d
                break
    return out


def noise_floor(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """White-noise standard deviation of each column of ``x`` (K, n) sampled at stamps ``t`` [s].

    Each interior sample is predicted by the cubic through its two neighbours on either side, at
    their stamps; the residual of white noise σ has the standard deviation σ·√(1 + Σℓ²) (ℓ the
    cubic's Lagrange weights), and σ is the median absolute normalised residual / 0.6745 (robust
    to outliers such as stale samples). Smooth motion leaves residuals of order h⁴·x⁗.

    Returns:
        σ (n,), in the units of ``x``; 0 for fewer than 5 samples.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.size < 5:
        return np.zeros(x.shape[1])
    n = t.size
    nodes = [slice(0, n - 4), slice(1, n - 3), slice(3, n - 1), slice(4, n)]
    ti = t[2 : n - 2]
    pred = np.zeros((n - 4, x.shape[1]))
    norm = np.ones(n - 4)
    for a, node in enumerate(nodes):
        w = np.ones(n - 4)
        for b, other in enumerate(nodes):
            if a != b:
                w *= (ti - t[other]) / (t[node] - t[other])
        pred += w[:, None] * x[node]
        norm += w**2
    resid = np.abs(x[2 : n - 2] - pred) / np.sqrt(norm)[:, None]
    return np.median(resid, axis=0) / 0.6745


def repeat_runs(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Maximal runs of samples whose positions (every column of ``q``) equal the sample before.

    Returns:
        (start, stop): run k covers samples ``start[k]:stop[k]``, all equal to sample
        ``start[k] - 1``; ``stop[k]`` is the first different sample (``K`` if the log ends in the
        run).
    """
    q = np.asarray(q, dtype=float)
    same = np.all(q[1:] == q[:-1], axis=1)
    start, stop = true_runs(same)
    return start + 1, stop + 1


def stale_tolerance(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Per-joint tolerance [rad] of :func:`find_stale` for positions ``q`` (K, n) at stamps ``t``.

    The largest of: 3 resolution steps (:func:`resolution`), 3 σ of noise (:func:`noise_floor`
    on the samples that differ from their predecessor), 2 % of the joint's median non-zero move
    per sample, and 1e-12 of its largest magnitude (float rounding).
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.size > TOLERANCE_SAMPLES:
        # Per-joint statistics need no more than this many samples: evenly spread blocks.
        size = TOLERANCE_SAMPLES // TOLERANCE_BLOCKS
        starts = np.linspace(0, t.size - size, TOLERANCE_BLOCKS).astype(int)
        pick = np.concatenate([np.arange(a, a + size) for a in starts])
        t, q = t[pick], q[pick]
    fresh = np.r_[True, np.any(q[1:] != q[:-1], axis=1)]
    change = np.abs(np.diff(q[fresh], axis=0))
    move = np.array([np.median(c[c > 0]) if np.any(c > 0) else 0.0 for c in change.T])
    return np.maximum.reduce(
        [
            STALE_STEPS * resolution(q),
            STALE_STEPS * noise_floor(t[fresh], q[fresh]),
            STALE_MOVE * move,
            1e-12 * np.max(np.abs(q), axis=0, initial=1.0),
        ]
    )


def find_stale(t: np.ndarray, q: np.ndarray, tol: np.ndarray | None = None) -> np.ndarray:
    """Stale samples of positions ``q`` (K, n) at stamps ``t`` [s] (see the module docstring).

    Args:
        t: strictly increasing stamps (K,) [s].
        q: positions (K, n) [rad].
        tol: per-joint tolerance (n,) [rad]; default :func:`stale_tolerance`.

    Returns:
        Boolean mask (K,): True for the samples of every stale run. A run that lasts to the end
        of the log has no sample after it to compare with and is never stale.
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    stale = np.zeros(t.size, dtype=bool)
    start, stop = repeat_runs(q)
    inside = stop < t.size
    start, stop = start[inside], stop[inside]
    if start.size == 0:
        return stale
    tol = stale_tolerance(t, q) if tol is None else np.asarray(tol, dtype=float)
    before, after = start - 1, stop
    # The held value differs most from the line at the run's last sample.
    frac = (t[stop - 1] - t[before]) / (t[after] - t[before])
    diff = np.abs(q[after] - q[before]) * frac[:, None]
    hit = np.any(diff > tol, axis=1)
    marks = np.zeros(t.size + 1, dtype=np.int32)
    np.add.at(marks, start[hit], 1)
    np.add.at(marks, stop[hit], -1)
    return np.cumsum(marks[:-1]) > 0


def saturation(x: np.ndarray) -> np.ndarray:
    """Share of the samples of each column of ``x`` (K, n) equal to its maximum or its minimum.

    A clipped channel sits at its extreme for many samples; an unclipped one reaches it once or
    a few times. Constant columns: 0 (nothing to clip; a stuck channel is another problem).
    """
    x = np.asarray(x, dtype=float)
    hi, lo = x.max(axis=0), x.min(axis=0)
    share = (np.sum(x == hi, axis=0) + np.sum(x == lo, axis=0)) / x.shape[0]
    return np.where(hi > lo, share, 0.0)


def _json(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, (tuple, list)):
        return [_json(v) for v in value]
    if isinstance(value, dict):
        return {k: _json(v) for k, v in value.items()}
    return value


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:.4g} ms"


@dataclass(frozen=True)
class DataQuality:
    """What one log holds besides the motion: sampling, stale samples, gaps, resolution, clipping.

    Attributes:
        source: the log's file (or ``"log"``).
        joint_names: the joints, in the order of every per-joint field (the robot's order).
        n_samples: samples in the log as read.
        duration: time from the first to the last stamp [s].
        rate: nominal sampling rate 1/Δ [Hz].
        dt: nominal sampling period Δ [s] (mean step, dropouts counted as several periods).
        jitter_rms: RMS of each step's deviation from a whole number of periods, as a fraction of
            Δ (steps that split the log excluded).
        jitter_max: the largest such deviation, as a fraction of Δ.
        dropouts: steps of two periods or more that were bridged by interpolation (missing
            samples, stale samples not counted).
        stale: stale samples found and removed (:func:`find_stale`).
        stale_fraction: ``stale / n_samples``.
        gaps: steps where the log was split: after removing stale samples, those longer than
            ``gap_threshold`` (a given ``max_gap`` applies to the stamps as logged, and the holes
            of removed samples are bridged up to 0.25 s).
        longest_gap: the longest step split at (after removing stale samples) [s]; 0 without
            gaps.
        longest_step: the longest step after removing stale samples, gap or not [s].
        gap_threshold: the longest step bridged by interpolation [s].
        gap_rule: how ``gap_threshold`` was decided, in a few words.
        bandwidth: the motion's bandwidth f_m [Hz] behind an automatic threshold, else None.
        segments_kept: segments handed on (the identification may drop more later).
        segments_dropped: segments shorter than ``min_samples``, dropped.
        samples_kept_fraction: share of the samples read that lie in kept segments (stale ones
            not counted).
        position_step: quantisation step of each joint's positions [rad] (0: none found).
        torque_step: quantisation step of each joint's torques [N·m] (0: none found).
        range: span of each joint's positions [rad].
        still_joints: joints whose range is below :data:`STILL_RANGE`.
        saturated: share of samples at which each torque channel sits at its extreme value.
    """

    source: str
    joint_names: tuple[str, ...]
    n_samples: int
    duration: float
    rate: float
    dt: float
    jitter_rms: float
    jitter_max: float
    dropouts: int
    stale: int
    stale_fraction: float
    gaps: int
    longest_gap: float
    longest_step: float
    gap_threshold: float
    gap_rule: str
    bandwidth: float | None
    segments_kept: int
    segments_dropped: int
    samples_kept_fraction: float
    position_step: tuple[float, ...]
    torque_step: tuple[float, ...]
    range: tuple[float, ...]
    still_joints: tuple[str, ...]
    saturated: tuple[float, ...]

    def per_joint(self, values: Sequence[float]) -> dict[str, float]:
        """``{joint: value}`` for one of the per-joint fields."""
        return dict(zip(self.joint_names, (float(v) for v in values), strict=True))

    def to_dict(self) -> dict[str, Any]:
        """The fields as JSON-able values (per-joint fields as ``{joint: value}``, NaN → None)."""
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if name in ("position_step", "torque_step", "range", "saturated"):
                value = self.per_joint(value)
            elif isinstance(value, tuple):
                value = list(value)
            out[name] = _json(value)
        return out

    def lines(self) -> list[str]:
        """A few short lines for the terminal: sampling, then only what is worth a look."""
        out = [
            f"{self.source}: {self.n_samples} samples, {self.duration:.4g} s at {self.rate:.4g} Hz "
            f"(Δ = {_ms(self.dt)}), jitter RMS {_pct(self.jitter_rms)}, max "
            f"{_pct(self.jitter_max)} of Δ"
        ]
        bridged = f"steps up to {_ms(self.gap_threshold)} bridged ({self.gap_rule})"
        if self.gaps:
            bridged += f"; split at {self.gaps} gap{'s' if self.gaps > 1 else ''} (longest "
            bridged += f"{self.longest_gap:.4g} s)"
        out.append(f"  {bridged}")
        if self.stale:
            out.append(
                f"  {self.stale} stale samples ({_pct(self.stale_fraction)}: positions repeated "
                "while moving) removed and interpolated"
            )
        if self.dropouts:
            out.append(f"  {self.dropouts} dropouts (missing samples) interpolated")
        if self.segments_dropped or self.samples_kept_fraction < 0.999:
            out.append(
                f"  {self.segments_kept} segments kept, {self.segments_dropped} dropped (too "
                f"short): {_pct(self.samples_kept_fraction)} of the samples kept"
            )
        steps = {
            n: f"{s:.3g}" for n, s in zip(self.joint_names, self.position_step, strict=True) if s
        }
        if len(set(steps.values())) == 1 and len(steps) == len(self.joint_names):
            out.append(f"  position resolution {next(iter(steps.values()))} rad (every joint)")
        elif steps:
            listed = ", ".join(f"{n} {s}" for n, s in steps.items())
            out.append(f"  position resolution [rad]: {listed}")
        if self.still_joints:
            out.append(
                f"  still joints (range < {STILL_RANGE:g} rad): {', '.join(self.still_joints)}"
            )
        clipped = [
            f"{n} {_pct(s)}"
            for n, s in zip(self.joint_names, self.saturated, strict=True)
            if s > SATURATION_REPORTED
        ]
        if clipped:
            out.append(f"  torque at its extreme value (clipped?): {', '.join(clipped)}")
        return out
