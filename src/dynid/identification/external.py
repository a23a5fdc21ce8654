r"""External torques in a torque residual: contacts, pushes and load changes found in a log.

A stiff position controller keeps the motion on track when a person leans on the arm or the
tool bumps a fixture; the measured joint torque then holds an external term
:math:`\tau_{ext}` that no joint model explains. The residual of a model along a log,

.. math:: r = \tau^f - \hat\tau(q^f, \dot q^f, \ddot q^f),

the measured torque through the derivative filter's output 0 minus the model's torque at the
filtered motion, is the estimate that collision detection builds from a generalized-momentum
observer (Haddadin, De Luca, Albu-Schäffer, *Robot collisions: a survey on detection,
isolation, and identification*, IEEE T-RO 33(6), 2017): :math:`r = \tau_{ext}` passed
through a low-pass (there the observer's first-order filter, here the regressive filter's
output 0) plus the model error and the filtered measurement noise. This module finds where
:math:`|r|` leaves what the model error and the noise explain, per joint and in time
(:func:`find_external_torques`), as the survey's detection stage does: a threshold on each
joint's residual, made time-varying where the model is known to be uncertain.

**Threshold.** Per joint j, at sample k, a residual departs from the model when

.. math:: |r_{kj}| > c\,\sigma_j + \beta_{kj}.

* :math:`\sigma_j` is a robust scale measured on the log itself, the larger of two:

  - the noise level: 1.4826 × the median of :math:`|r_{k+M} - 2r_k + r_{k-M}|` / √6, second
    differences over the filter's half-width M. The filtered noise is decorrelated at that lag
    (white noise through the Harris and rectangular regressive filters, M = 5…170, n = 2…6:
    the estimate is its standard deviation within 5 %), while a slow drift, such as a
    controller's integral action at a held pose, cancels to first order;
  - the model error while the joint moves: 1.4826 × the median of :math:`|r_j|` over the
    samples away from rest (the spread of the model's error about zero, offsets included),
    where there are at least :data:`MIN_WINDOWS` filter windows of such samples; for a
    joint that hardly moves, 1.4826 × the median over every sample of what lies beyond the
    friction band β below, :math:`\max(|r_j| - \beta_j, 0)`: a joint the log holds still
    leaves the model's friction for it undetermined (no static friction in the model, say),
    and its residual there is model error, not a contact, unless it stands out of that level.

  Medians, not standard deviations: contacts may hold up to half of a log's samples without
  inflating the scale that is to find them.
* :math:`\beta_{kj}` is the friction the model cannot predict near rest (a time-varying
  threshold, as Sotoudehnejad & Kermani bound friction uncertainty by the motion: *Velocity-based
  variable thresholds for improving collision detection in manipulators*, ICRA 2014). Where a
  joint is at rest the static friction holds any torque within its breakaway level, so the
  model's smooth sign (zero at rest) says nothing of the torque there; and within the filter's
  half-width of rest or of a reversal the filtered torque and the model evaluated at the
  filtered speed disagree, because the sign's switch does not commute with the low-pass.
  :math:`\beta_{kj}` is the model's own friction at breakaway (:func:`static_friction`: the
  sign-dependent joint terms, Coulomb, Stribeck, direction and load-dependent friction, at a
  vanishing speed in either direction), applied at the samples within the filter's half-width
  of a speed below :attr:`DetectionSettings.rest_speed`, and 0 elsewhere. On the UR10e's
  logs without contacts the residual near rest reaches 0.4–1.1 times that level (plateaus where
  a wrist stops, doublets at reversals); the pushes of its collision runs reach 1.6–7 times it.

**Spans.** Hysteresis per joint: a span opens where the residual exceeds the threshold with
:math:`c` = :attr:`~DetectionSettings.enter` (5: beyond Gaussian noise by 6·10⁻⁷ per sample)
and lasts while it exceeds the threshold with :math:`c` = :attr:`~DetectionSettings.leave`
(3). The joints' spans are joined; spans shorter than :attr:`~DetectionSettings.min_seconds`
are dropped (on the UR10e logs without contacts, the residual's excursions at reversals are
that short; so are the spikes that quantised positions put into q̈ at slow, steady motion),
and then spans closer than :attr:`~DetectionSettings.merge_seconds` are one contact (dropping
first: isolated spikes close together are not one long contact).
A contact starts where its residual starts to rise, not where it crosses the threshold: each
joint's span is then taken back (and on) along its residual's flanks, while the magnitude
(smoothed over half the filter's half-width) keeps falling and stays above the leave level
without the friction band, by at most half the span's length (a raised-cosine bump below half
its peak lasts half as long as above it). Each span is finally widened by the filter's
half-width on both sides: a filtered sample within that distance of a contact has the contact
in its window, and those are the samples an identification must leave out.

**Kind.** A span whose residual has not returned to the model's level when its segment ends,
or that holds for :attr:`~DetectionSettings.lasting_seconds` (3 s: longer than a push or a
bump), is a ``"lasting"`` change of the load (a part picked up, a tool changed); the others
are ``"transient"`` contacts. A log that is mostly external torque has no level left to return
to: the share of its time covered (:attr:`ExternalTorqueDetection.share`) says so.

Cost: a few vectorised passes over the K × n residual (medians, run lengths, cumulative sums),
no per-sample Python loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from dynid.dynamics.terms import JointTerms
from dynid.exceptions import InputError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "DetectionSettings",
    "ExternalTorque",
    "ExternalTorqueDetection",
    "find_external_torques",
    "joint_speeds",
    "static_friction",
]

#: The median absolute deviation × this is the standard deviation of Gaussian data.
MAD_TO_SIGMA = 1.4826
#: The model error is measured on the samples away from rest only where there are at least this
#: many filter windows of them (fewer: the noise level alone sets the scale, as in a log at a
#: held pose).
MIN_WINDOWS = 4
#: Speed [rad/s] at which :func:`static_friction` evaluates the friction at breakaway, with a
#: sign that is already saturated: the viscous term it adds is negligible.
_BREAKAWAY_SPEED = 1e-9

Kind = Literal["transient", "lasting"]


@dataclass(frozen=True)
class DetectionSettings:
    """The thresholds of :func:`find_external_torques` (see the module docstring for why).

    Attributes:
        enter: a span opens where a residual exceeds ``enter`` × its scale σ (+ the friction
            band near rest).
        leave: it lasts while the residual exceeds ``leave`` × σ (+ the band).
        min_seconds: spans shorter than this are dropped [s] (before the widening by the
            filter's half-width): a push or a lean lasts longer; the shorter departures on the
            UR10e logs are friction doublets at reversals.
        merge_seconds: spans closer than this are one contact [s] (a push re-gripped).
        lasting_seconds: a span that holds this long is a lasting change of the load [s].
        rest_speed: a joint slower than this is at rest, where static friction holds the
            torque [rad/s] (the default Stribeck velocity: friction's static regime).
    """

    enter: float = 5.0
    leave: float = 3.0
    min_seconds: float = 0.2
    merge_seconds: float = 0.5
    lasting_seconds: float = 3.0
    rest_speed: float = 0.05

    def __post_init__(self) -> None:
        values = {f: getattr(self, f) for f in self.__dataclass_fields__}
        bad = [f for f, v in values.items() if not (math.isfinite(v) and v >= 0)]
        if bad:
            raise InputError(f"detection setting {bad[0]} must be a finite number >= 0")
        if not 0 < self.leave <= self.enter:
            raise InputError("detection settings: need 0 < leave <= enter")


@dataclass(frozen=True)
class ExternalTorque:
    """One span of a log where the measured torque departs from what the model explains.

    Attributes:
        log: the log's name (its source).
        start: first sample of the span, in the log's own time [s].
        end: last sample of the span, in the log's own time [s].
        joints: the joints whose residual crossed the threshold in the span.
        kind: ``"transient"`` (the residual returns to the model's level) or ``"lasting"``
            (it stays away until the log ends, or for longer than a push).
        peak: the largest residual magnitude over the span and its joints [N·m].
    """

    log: str
    start: float
    end: float
    joints: tuple[str, ...]
    kind: Kind
    peak: float

    @property
    def duration(self) -> float:
        """``end - start`` [s]."""
        return self.end - self.start

    def to_dict(self) -> dict[str, Any]:
        """``{"log", "start", "end", "joints", "kind", "peak"}`` (JSON-able)."""
        return {
            "log": self.log,
            "start": float(self.start),
            "end": float(self.end),
            "joints": list(self.joints),
            "kind": self.kind,
            "peak": float(self.peak),
        }

    def line(self) -> str:
        """One line for a terminal report."""
        return (
            f"external torque {self.start:.3f}–{self.end:.3f} s ({self.kind}, peak "
            f"{self.peak:.3g} N·m) on {', '.join(self.joints)}"
        )


@dataclass(frozen=True)
class ExternalTorqueDetection:
    """What :func:`find_external_torques` found in one log.

    Attributes:
        log: the log's name.
        spans: the spans, in time order.
        mask: True at the samples inside a span (K,): the samples to leave out of a fit.
        share: the share of the log's time the spans cover (fraction).
        scale: each joint's robust residual scale σ (n,) [N·m] (noise and model error).
        settings: the thresholds used.
    """

    log: str
    spans: tuple[ExternalTorque, ...]
    mask: np.ndarray
    share: float
    scale: np.ndarray
    settings: DetectionSettings = field(default_factory=DetectionSettings)

    def to_list(self) -> list[dict[str, Any]]:
        """The spans as JSON-able dicts (:meth:`ExternalTorque.to_dict`)."""
        return [s.to_dict() for s in self.spans]

    def lines(self) -> list[str]:
        """One line per span for a terminal report."""
        return [s.line() for s in self.spans]


def static_friction(terms: JointTerms, load: np.ndarray) -> np.ndarray:
    """The friction a model's joint terms hold at breakaway, the larger of both directions.

    The torque of the sign-dependent terms (Coulomb, Stribeck, direction- and load-dependent
    friction) just as a joint starts to slide, at a vanishing speed with the sign saturated,
    minus their torque at rest: the torque static friction may hold while the model predicts
    none. Defined through :meth:`JointTerms.torque`, so every term of
    :data:`dynid.dynamics.terms.TERM_TABLE` counts as the model defines it.

    Args:
        terms: the model's joint terms, with values (a model without terms: zeros).
        load: the rigid-body torque τ^rb of the load-dependent terms (K, n) [N·m]; near rest the
            model's own predicted torque is a close stand-in.

    Returns:
        (K, n) [N·m], ≥ 0.
    """
    load = np.asarray(load, dtype=float)
    if terms.values is None or terms.width == 0:
        return np.zeros_like(load)
    sliding = replace(terms, eps=_BREAKAWAY_SPEED * 1e-6)
    zero = np.zeros_like(load)
    rest = sliding.torque(zero, zero, load, rigid_algorithms=False)
    up = sliding.torque(zero + _BREAKAWAY_SPEED, zero, load, rigid_algorithms=False) - rest
    down = sliding.torque(zero - _BREAKAWAY_SPEED, zero, load, rigid_algorithms=False) - rest
    return np.maximum(np.abs(up), np.abs(down))


def joint_speeds(q: np.ndarray, t: np.ndarray, segment: np.ndarray) -> np.ndarray:
    """Joint speeds from positions by central differences within each segment (K, n) [rad/s].

    Enough to tell rest from motion (the filtered positions are smooth); a caller that has the
    filter's q̇ passes that instead.
    """
    q = np.asarray(q, dtype=float)
    t = np.asarray(t, dtype=float)
    same = np.diff(segment) == 0
    step = np.diff(q, axis=0) / np.where(same, np.diff(t), np.inf)[:, None]  # [rad/s]
    step[~same] = np.nan
    pad = np.full((1, q.shape[1]), np.nan)
    before, after = np.vstack([pad, step]), np.vstack([step, pad])
    both = np.stack([before, after])
    count = np.sum(~np.isnan(both), axis=0)
    return np.where(count > 0, np.nansum(both, axis=0) / np.maximum(count, 1), 0.0)


def find_external_torques(
    residual: np.ndarray,
    t: np.ndarray,
    segment: np.ndarray,
    joint_names: Sequence[str],
    log: str,
    *,
    dq: np.ndarray | None = None,
    friction: np.ndarray | None = None,
    half_width: float = 0.0,
    interior: np.ndarray | None = None,
    settings: DetectionSettings | None = None,
) -> ExternalTorqueDetection:
    """Find the spans of a log where the measured torque departs from the model's.

    The algorithm, its thresholds and their reasons are in the module docstring.

    Args:
        residual: measured − predicted torque, both through the filter's output 0 (K, n) [N·m]
            (:attr:`dynid.workflow.prediction.Prediction.residual`).
        t: each sample's time in the log's own clock (K,) [s], uniform within a segment.
        segment: the segment index of each sample (K,); spans never cross a segment boundary.
        joint_names: the n joints, in column order.
        log: the log's name, copied into each span.
        dq: joint speeds (K, n) [rad/s] (the filter's q̇, or :func:`joint_speeds`); ``None``:
            no joint is taken to be at rest and ``friction`` is not used.
        friction: the friction the model leaves undetermined at rest, (K, n) or (n,) [N·m]
            (:func:`static_friction`), applied near rest; ``None``: none.
        half_width: the filter's half-width MΔ [s]: the lag of the noise level's second
            differences, and how far each span is widened.
        interior: True at the samples away from the segment ends (K,), where the filter's
            window is whole; spans start only there. ``None``: every sample.
        settings: the thresholds (default :class:`DetectionSettings`).

    Returns:
        The :class:`ExternalTorqueDetection`: spans, per-sample mask, share of time, scales.

    Raises:
        InputError: arrays whose shapes do not match.
    """
    s = settings or DetectionSettings()
    r, t, segment, keep = _checked(residual, t, segment, joint_names, interior)
    dt = _step(t, segment)
    half = round(half_width / dt) if dt > 0 else 0
    near = _near_rest(dq, r.shape, segment, half, s.rest_speed)
    level = 0.0 if friction is None else np.abs(np.asarray(friction, dtype=float))
    band = np.where(near, np.broadcast_to(level, r.shape), 0.0)  # β [N·m]
    scale = _scale(r, segment, keep, near, half, band)
    over = np.abs(r)
    strong = (over > s.enter * scale + band) & keep[:, None]
    weak = (over > s.leave * scale + band) & keep[:, None]
    found = _hysteresis(weak, strong, segment)
    gap = round(s.merge_seconds / dt) if dt > 0 else 0
    a, e = _runs(found.any(axis=1), segment)
    long = (e - a) * dt >= s.min_seconds  # each excursion must last, before any is merged
    a, e = _merge(a[long], e[long], segment, gap)
    lasting = (e - 1 >= _last_interior(keep, segment)[a]) | ((e - a) * dt >= s.lasting_seconds)
    confirmed = _widen(a, e, segment, 0)
    tails = _to_onsets(found, np.abs(_smooth(r, segment, half // 2)), s.leave * scale, segment)
    per_joint = _hysteresis(tails, np.broadcast_to(confirmed[:, None], tails.shape), segment)
    joined = _merge(*_runs(per_joint.any(axis=1), segment), segment, gap)
    mask = _widen(*joined, segment, half)
    seen = np.where(keep[:, None], r, 0.0)  # peaks away from the filter's edge effects
    spans = _records(mask, segment, per_joint, seen, t, a, lasting, tuple(joint_names), log)
    return ExternalTorqueDetection(
        log=log,
        spans=spans,
        mask=mask,
        share=float(mask.mean()) if mask.size else 0.0,
        scale=scale,
        settings=s,
    )


def _checked(
    residual: np.ndarray,
    t: np.ndarray,
    segment: np.ndarray,
    joint_names: Sequence[str],
    interior: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The inputs as arrays, their shapes checked."""
    r = np.asarray(residual, dtype=float)
    t = np.asarray(t, dtype=float)
    segment = np.asarray(segment)
    if r.ndim != 2 or r.shape[1] != len(joint_names):
        raise InputError(
            f"residual of shape {r.shape}: need (K, {len(joint_names)}), one column per joint"
        )
    keep = np.ones(r.shape[0], dtype=bool) if interior is None else np.asarray(interior, bool)
    if t.shape != (r.shape[0],) or segment.shape != t.shape or keep.shape != t.shape:
        raise InputError(f"t, segment and interior must each have {r.shape[0]} samples")
    return r, t, segment, keep & np.all(np.isfinite(r), axis=1)


def _step(t: np.ndarray, segment: np.ndarray) -> float:
    """The sampling period Δ [s]: the median step within segments (0 if none)."""
    steps = np.diff(t)[np.diff(segment) == 0]
    return float(np.median(steps)) if steps.size else 0.0


def _near_rest(
    dq: np.ndarray | None, shape: tuple[int, ...], segment: np.ndarray, half: int, speed: float
) -> np.ndarray:
    """Where each joint is within ``half`` samples of a speed below ``speed`` (K, n)."""
    near = np.zeros(shape, dtype=bool)
    if dq is None:
        return near
    dq = np.asarray(dq, dtype=float)
    if dq.shape != shape:
        raise InputError(f"dq of shape {dq.shape}: need {shape}, like the residual")
    for j in range(shape[1]):  # over the joints; each pass is vectorised
        a, e = _runs(np.abs(dq[:, j]) < speed, segment)
        near[:, j] = _widen(a, e, segment, half)
    return near


def _scale(
    r: np.ndarray,
    segment: np.ndarray,
    keep: np.ndarray,
    resting: np.ndarray,
    half: int,
    band: np.ndarray,
) -> np.ndarray:
    """Each joint's robust scale σ (n,) [N·m]: the noise level or the model error.

    The model error is measured in motion; for a joint that hardly moves, over every sample,
    on the residual beyond the friction band (what the model's static friction cannot hold).
    """
    lag = max(half, 1)
    k = r.shape[0]
    noise = np.zeros(r.shape[1])
    if k > 2 * lag:
        same = (segment[2 * lag :] == segment[: -2 * lag]) & keep[2 * lag :] & keep[: -2 * lag]
        second = (r[2 * lag :] - 2.0 * r[lag:-lag] + r[: -2 * lag])[same & keep[lag:-lag]]
        if second.size:  # (1, -2, 1) of decorrelated samples: variance 6σ²
            noise = MAD_TO_SIGMA * np.median(np.abs(second), axis=0) / math.sqrt(6.0)
    scale = np.empty(r.shape[1])
    for j in range(r.shape[1]):  # over the joints; each a vectorised median
        moving = keep & ~resting[:, j]
        if moving.sum() >= MIN_WINDOWS * (2 * half + 1):
            model = MAD_TO_SIGMA * float(np.median(np.abs(r[moving, j])))
        elif keep.any():
            beyond = np.maximum(np.abs(r[keep, j]) - band[keep, j], 0.0)
            model = MAD_TO_SIGMA * float(np.median(beyond))
        else:
            model = 0.0
        scale[j] = max(float(noise[j]), model)
    return scale


def _runs(mask: ArrayLike, segment: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) indices of the runs of True, broken at segment boundaries."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.size:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    new_segment = np.r_[True, segment[1:] != segment[:-1]]
    start = mask & (new_segment | ~np.r_[False, mask[:-1]])
    end_after = mask & (np.r_[segment[1:] != segment[:-1], True] | ~np.r_[mask[1:], False])
    return np.flatnonzero(start), np.flatnonzero(end_after) + 1


def _hysteresis(weak: np.ndarray, strong: np.ndarray, segment: np.ndarray) -> np.ndarray:
    """Per column, the runs of ``weak`` that contain a ``strong`` sample (K, n)."""
    out = np.zeros_like(weak)
    for j in range(weak.shape[1]):  # over the joints; each pass is vectorised
        a, _ = _runs(weak[:, j], segment)
        if not a.size:
            continue
        label = np.zeros(weak.shape[0], dtype=int)
        label[a] = np.arange(1, a.size + 1)
        label = np.maximum.accumulate(label) * weak[:, j]
        hits = np.bincount(label, weights=strong[:, j], minlength=a.size + 1)
        out[:, j] = weak[:, j] & (hits[label] > 0) & (label > 0)
    return out


def _to_onsets(
    runs: np.ndarray, level: np.ndarray, floor: np.ndarray, segment: np.ndarray
) -> np.ndarray:
    """Each column's runs extended to where the residual's magnitude ``level`` stops falling.

    A contact starts where its residual starts to rise, not where it crosses the threshold:
    from a run's first sample back, and from its last sample on, while the (smoothed)
    magnitude keeps falling and stays above ``floor`` (n,), never across a segment boundary.
    """
    out = np.zeros_like(runs)
    first = np.r_[True, segment[1:] != segment[:-1]]
    last = np.r_[segment[1:] != segment[:-1], True]
    for j in range(runs.shape[1]):  # over the joints; each pass is vectorised
        a, e = _runs(runs[:, j], segment)
        if not a.size:
            continue
        m = level[:, j]
        low = m <= floor[j]
        back = np.flatnonzero(first | low | np.r_[True, m[:-1] >= m[1:]])
        ahead = np.flatnonzero(last | low | np.r_[m[1:] >= m[:-1], True])
        lo = back[np.searchsorted(back, a, side="right") - 1]
        hi = ahead[np.minimum(np.searchsorted(ahead, e - 1), ahead.size - 1)] + 1
        reach = (e - a) // 2  # a bump's rise below half its peak takes half its time above
        out[:, j] = _widen(np.maximum(lo, a - reach), np.minimum(hi, e + reach), segment, 0)
    return out


def _smooth(r: np.ndarray, segment: np.ndarray, width: int) -> np.ndarray:
    """The centred mean of ``r`` over 2·width + 1 samples within each segment (K, n).

    Near a segment's ends, where the window would cross it, the samples are left as they are.
    """
    k = r.shape[0]
    if width < 1 or k < 2 * width + 1:
        return r
    total = np.vstack([np.zeros((1, r.shape[1])), np.cumsum(r, axis=0)])
    index = np.arange(k)
    lo, hi = index - width, index + width + 1
    inside = (lo >= 0) & (hi <= k)
    lo, hi = np.clip(lo, 0, k), np.clip(hi, 0, k)
    inside &= segment[lo] == segment[hi - 1]
    mean = (total[hi] - total[lo]) / (2 * width + 1)
    return np.where(inside[:, None], mean, r)


def _merge(
    a: np.ndarray, e: np.ndarray, segment: np.ndarray, gap: int
) -> tuple[np.ndarray, np.ndarray]:
    """Runs closer than ``gap`` samples within a segment joined into one."""
    if a.size < 2:
        return a, e
    joined = ((a[1:] - e[:-1]) < gap) & (segment[a[1:]] == segment[e[:-1] - 1])
    return a[np.r_[True, ~joined]], e[np.r_[~joined, True]]


def _last_interior(keep: np.ndarray, segment: np.ndarray) -> np.ndarray:
    """For each sample, the index of its segment's last sample where ``keep`` holds (K,)."""
    index = np.where(keep, np.arange(keep.size), -1)
    starts = np.flatnonzero(np.r_[True, segment[1:] != segment[:-1]])
    last = np.maximum.reduceat(index, starts) if keep.size else index
    return np.repeat(last, np.diff(np.r_[starts, keep.size]))


def _widen(a: np.ndarray, e: np.ndarray, segment: np.ndarray, half: int) -> np.ndarray:
    """The mask of the runs [a, e) widened by ``half`` samples each side within their segment."""
    k = segment.size
    mask = np.zeros(k, dtype=bool)
    if not a.size:
        return mask
    starts = np.flatnonzero(np.r_[True, segment[1:] != segment[:-1]])
    first = np.repeat(starts, np.diff(np.r_[starts, k]))
    ends = np.r_[starts[1:], k]
    stop = np.repeat(ends, np.diff(np.r_[starts, k]))
    lo = np.maximum(a - half, first[a])
    hi = np.minimum(e + half, stop[a])
    count = np.zeros(k + 1, dtype=int)
    np.add.at(count, lo, 1)
    np.add.at(count, hi, -1)
    return np.cumsum(count[:-1]) > 0


def _records(
    mask: np.ndarray,
    segment: np.ndarray,
    per_joint: np.ndarray,
    r: np.ndarray,
    t: np.ndarray,
    onset: np.ndarray,
    lasting: np.ndarray,
    joint_names: tuple[str, ...],
    log: str,
) -> tuple[ExternalTorque, ...]:
    """One :class:`ExternalTorque` per run of the widened mask.

    ``onset`` and ``lasting``: the first sample and the kind of each run the thresholds found
    (before its flanks were added); a span holding a lasting one is lasting.
    """
    a, e = _runs(mask, segment)
    out = []
    for lo, hi in zip(a, e, strict=True):  # over the spans found (few), not the samples
        inside = (onset >= lo) & (onset < hi)
        joints = np.flatnonzero(per_joint[lo:hi].any(axis=0))
        out.append(
            ExternalTorque(
                log=log,
                start=float(t[lo]),
                end=float(t[hi - 1]),
                joints=tuple(joint_names[j] for j in joints),
                kind="lasting" if bool(lasting[inside].any()) else "transient",
                peak=float(np.max(np.abs(r[lo:hi][:, joints]))) if joints.size else 0.0,
            )
        )
    return tuple(out)
