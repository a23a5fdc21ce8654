"""From logs to identification samples: filter each segment, trim its edges, decimate.

Every log (segment) is filtered on its own, never across a boundary. The positions go through the
filter's outputs 0..2 (q^f, q̇^f, q̈^f); the measured torque goes through the same filter's
output 0 (τ^f), so both sides of eq. (25) see the same low-pass (the paper's eq. 26).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dynid.exceptions import SignalError
from dynid.filters.regression import RegressionFilter
from dynid.logs.base import Log

if TYPE_CHECKING:
    from dynid.filters.base import DerivativeFilter

__all__ = ["Samples", "auto_stride", "filter_logs", "support", "usable_segments"]


@dataclass(frozen=True)
class Samples:
    """Filtered samples ready for the regressor.

    Attributes:
        q: filtered positions (K, n) [rad].
        dq: filtered velocities (K, n) [rad/s].
        ddq: filtered accelerations (K, n) [rad/s²].
        tau: filtered measured torques (K, n) [N·m].
        segment: index of the log each sample came from (K,).
        t: time of each sample within its log (K,) [s].
    """

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    segment: np.ndarray
    t: np.ndarray

    @property
    def n_samples(self) -> int:
        """Number of samples K."""
        return int(self.q.shape[0])

    def take(self, mask: np.ndarray) -> Samples:
        """Samples selected by a boolean mask or index array."""
        return Samples(*(getattr(self, f)[mask] for f in ("q", "dq", "ddq", "tau", "segment", "t")))


def auto_stride(filter: DerivativeFilter) -> int:
    """Default decimation after filtering: about 8 samples per filter half-width.

    The filtered signals are band-limited to the filter's passband and their noise is correlated
    over the window, so consecutive samples carry almost the same information; keeping one in
    ``edge_samples / 8`` loses little accuracy and divides the regressor cost accordingly.
    """
    return max(1, int(getattr(filter, "edge_samples", 0)) // 8)


def support(filter: DerivativeFilter, dt: float, *, trim_edges: bool = True) -> int:
    """Fewest samples a segment needs to give at least one sample through ``filter``."""
    est = filter.with_dt(dt)
    edge = int(est.edge_samples) if trim_edges else 0
    return max(2 * edge + 1, int(est.min_samples))


def usable_segments(
    logs: Sequence[Log], filter: DerivativeFilter | None, *, trim_edges: bool = True
) -> tuple[list[Log], list[str]]:
    """The logs long enough for ``filter`` and a note on those dropped (none if all fit).

    Raises:
        SignalError: no log is long enough.
    """
    if filter is None:
        return list(logs), []
    kept: list[Log] = []
    dropped: list[Log] = []
    for log in logs:
        (
            kept if log.n_samples >= support(filter, log.dt, trim_edges=trim_edges) else dropped
        ).append(log)
    if not kept:
        longest = max(logs, key=lambda s: s.n_samples)
        need = support(filter, longest.dt, trim_edges=trim_edges)
        raise SignalError(
            f"{longest.source or 'log'}: {longest.n_samples} samples "
            f"({longest.n_samples * longest.dt:.3g} s), too short for the filter {filter.name} "
            f"(needs more than {need - 1}, {need * longest.dt:.3g} s); record a longer log or give "
            "a narrower --filter",
            file=longest.source,
        )
    notes = []
    if dropped:
        total = sum(s.n_samples for s in logs)
        lost = sum(s.n_samples for s in dropped)
        notes.append(
            f"{len(dropped)} of {len(logs)} segments shorter than the filter {filter.name} "
            f"needs ({support(filter, dropped[0].dt, trim_edges=trim_edges)} samples) were "
            f"left out: {lost} of {total} samples ({100.0 * lost / total:.3g} %)"
        )
    return kept, notes


def _fir(est: DerivativeFilter) -> RegressionFilter | None:
    """``est`` if it is a finite-support filter with interior taps (chunked evaluation)."""
    return est if isinstance(est, RegressionFilter) else None


# Kept samples per block of direct evaluation, and raw samples per block of full-rate filtering:
# temporaries of a few tens of MB whatever the log's length.
_DIRECT_DOUBLES = 1 << 22
_BLOCK_SAMPLES = 1 << 16


def _filter_chunked(est: RegressionFilter, x: np.ndarray, keep: slice, outputs: int) -> np.ndarray:
    """Outputs 0..outputs-1 of ``est`` at the samples ``keep`` of ``x`` (K, n), interior only.

    Every kept sample must be at least M samples from either end (the edges are trimmed). Long
    logs are filtered block by block (each block with M samples of context on either side), so
    no full-rate output of the whole log is ever allocated. With a stride of a twelfth of the
    window or more, the kept samples are evaluated by direct correlation with the interior taps
    (measured break-even against the FFT path: ~15 taps per kept sample).
    """
    m = int(est.half_width)
    idx = np.arange(*keep.indices(x.shape[0]))
    n = x.shape[1]
    out = np.empty((outputs, idx.size, n))
    if idx.size == 0:
        return out
    stride = keep.step or 1
    if 2 * m + 1 <= 12 * stride:
        taps = np.asarray(est.kernels)[:outputs]  # (outputs, 2M + 1)
        offsets = np.arange(-m, m + 1)
        per = max(1, _DIRECT_DOUBLES // ((2 * m + 1) * n))
        for a in range(0, idx.size, per):
            sel = idx[a : a + per]
            windows = x[sel[:, None] + offsets[None, :]]  # (c, 2M + 1, n)
            out[:, a : a + sel.size] = np.moveaxis(np.tensordot(windows, taps, ([1], [1])), 2, 0)
        return out
    per = max(1, _BLOCK_SAMPLES // stride)
    for a in range(0, idx.size, per):
        sel = idx[a : a + per]
        lo, hi = int(sel[0]) - m, int(sel[-1]) + m + 1
        block = est.interior(x[lo:hi], outputs)  # output i is the estimate at sample lo + M + i
        out[:, a : a + sel.size] = block[:, sel - lo - m]
    return out


def filter_logs(
    logs: Sequence[Log],
    filter: DerivativeFilter | None,
    *,
    stride: int | None = None,
    trim_edges: bool = True,
    truth: bool = False,
) -> Samples:
    """Filter every log with ``filter`` and stack the samples.

    Args:
        logs: logs (segments) at uniform sampling periods; each is filtered separately.
        filter: a derivative filter with ``order >= 2`` (``apply``, ``with_dt``,
            ``edge_samples``); ignored when ``truth`` is true.
        stride: keep every ``stride``-th sample after filtering (default :func:`auto_stride`).
        trim_edges: drop the ``filter.edge_samples`` samples at each end of every segment, where
            the one-sided windows make the estimates noisier (default). With ``False`` they are
            used.
        truth: use the logs' ground-truth ``q_true``/``dq``/``ddq``/``tau_true`` columns instead of
            filtering (sanity checks on simulated logs).

    Raises:
        SignalError: a log too short for the filter, or lacking the truth columns.
    """
    if stride is None:
        stride = 1 if truth or filter is None else auto_stride(filter)
    if stride < 1:
        raise SignalError(f"stride must be >= 1, got {stride}")
    parts: list[tuple[np.ndarray, ...]] = []
    for index, log in enumerate(logs):
        name = log.source or f"log {index}"
        if truth or filter is None:
            if log.dq is None or log.ddq is None:
                raise SignalError(f"{name}: no ground-truth dq_/ddq_ columns", file=log.source)
            keep = slice(0, log.n_samples, stride)
            q = log.q_true if log.q_true is not None else log.q
            tau = log.tau_true if log.tau_true is not None else log.tau
            assert tau is not None  # prepared logs carry torques (currents converted)
            cols = tuple(c[keep] for c in (q, log.dq, log.ddq, tau))
        else:
            if filter.order < 2:
                raise SignalError(f"the derivative filter must give 2 derivatives: {filter}")
            est = filter.with_dt(log.dt)
            edge = int(est.edge_samples) if trim_edges else 0
            if log.n_samples <= 2 * edge + 1:
                raise SignalError(
                    f"{name}: {log.n_samples} samples, too short for the filter "
                    f"{est.name} (needs more than {2 * edge + 1}); use a longer log or a narrower "
                    "filter",
                    file=log.source,
                )
            keep = slice(edge, log.n_samples - edge, stride)
            fir = _fir(est)
            measured = log.tau
            assert measured is not None  # prepared logs carry torques (currents converted)
            finite = np.isfinite(log.q).all() and np.isfinite(measured).all()
            if fir is not None and finite and edge >= fir.half_width:
                d = _filter_chunked(fir, log.q, keep, 3)
                tau = _filter_chunked(fir, measured, keep, 1)[0]
            else:
                # Full-rate filtering (which also names any non-finite sample).
                d = est.apply(log.q, axis=0)[:, keep]
                tau = est.apply(measured, axis=0)[0][keep]
            cols = (d[0], d[1], d[2], tau)
        kept = len(range(*keep.indices(log.n_samples)))
        parts.append((*cols, np.full(kept, index), log.t[keep]))
    stacked = [np.concatenate([p[i] for p in parts]) for i in range(6)]
    return Samples(*stacked)
