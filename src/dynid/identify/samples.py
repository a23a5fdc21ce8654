"""From logs to identification samples: filter each segment, trim its edges, decimate.

Every log (segment) is filtered on its own, never across a boundary. The positions go through the
estimator's outputs 0..2 (q^f, q̇^f, q̈^f); the measured torque goes through the same estimator's
output 0 (τ^f), so both sides of eq. (25) see the same low-pass (the paper's eq. 26).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dynid.exceptions import SignalError
from dynid.logs.base import Log

__all__ = ["Samples", "auto_stride", "filter_logs"]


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


def auto_stride(estimator: Any) -> int:
    """Default decimation after filtering: about 8 samples per filter half-width.

    The filtered signals are band-limited to the filter's passband and their noise is correlated
    over
    the window, so consecutive samples carry almost the same information; keeping one in
    ``edge_samples / 8`` loses little accuracy and divides the regressor cost accordingly.
    """
    return max(1, int(getattr(estimator, "edge_samples", 0)) // 8)


def _decimated(est: Any, edge: int, stride: int) -> bool:
    """Whether to evaluate only the kept samples, by direct correlation with the interior taps.

    Only for estimators with interior ``kernels`` whose edges are trimmed (every kept sample is
    then an interior one): the cost is (K / stride)·(2M + 1) per output instead of a full-rate
    FFT filtering of K samples, less once the stride is a twelfth of the window or more (the
    cap on samples makes it so for long logs).
    """
    m = getattr(est, "half_width", None)
    # Measured break-even: (2M + 1) / stride ≈ 15 taps per kept sample against the FFT path.
    return m is not None and hasattr(est, "kernels") and edge >= m and 2 * m + 1 <= 12 * stride


def _interior_at(est: Any, x: np.ndarray, keep: slice, outputs: int) -> np.ndarray:
    """Outputs 0..outputs-1 of ``est`` at the samples ``keep`` of ``x`` (K, n) [units/s^i]."""
    m = int(est.half_width)
    taps = np.asarray(est.kernels)[:outputs]  # (outputs, 2M + 1)
    windows = np.lib.stride_tricks.sliding_window_view(x, 2 * m + 1, axis=0)  # (K-2M, n, 2M+1)
    start, stop, step = keep.indices(x.shape[0])
    sel = windows[start - m : stop - m : step]
    return np.moveaxis(np.tensordot(sel, taps, axes=([2], [1])), -1, 0)


def filter_logs(
    logs: Sequence[Log],
    estimator: Any,
    *,
    stride: int | None = None,
    trim_edges: bool = True,
    truth: bool = False,
) -> Samples:
    """Filter every log with ``estimator`` and stack the samples.

    Args:
        logs: logs (segments) at uniform sampling periods; each is filtered separately.
        estimator: a derivative estimator with ``order >= 2`` (``apply``, ``with_dt``,
            ``edge_samples``); ignored when ``truth`` is true.
        stride: keep every ``stride``-th sample after filtering (default :func:`auto_stride`).
        trim_edges: drop the ``estimator.edge_samples`` samples at each end of every segment, where
            the one-sided windows make the estimates noisier (default). With ``False`` they are
            used.
        truth: use the logs' ground-truth ``q_true``/``dq``/``ddq``/``tau_true`` columns instead of
            filtering (sanity checks on simulated logs).

    Raises:
        SignalError: a log too short for the filter, or lacking the truth columns.
    """
    if stride is None:
        stride = 1 if truth else auto_stride(estimator)
    if stride < 1:
        raise SignalError(f"stride must be >= 1, got {stride}")
    parts: list[tuple[np.ndarray, ...]] = []
    for index, log in enumerate(logs):
        name = log.source or f"log {index}"
        if truth:
            if log.dq is None or log.ddq is None:
                raise SignalError(f"{name}: no ground-truth dq_/ddq_ columns", file=log.source)
            keep = slice(0, log.n_samples, stride)
            q = log.q_true if log.q_true is not None else log.q
            tau = log.tau_true if log.tau_true is not None else log.tau
            cols = tuple(c[keep] for c in (q, log.dq, log.ddq, tau))
        else:
            if estimator.order < 2:
                raise SignalError(f"the derivative estimator must give 2 derivatives: {estimator}")
            est = estimator.with_dt(log.dt)
            edge = int(est.edge_samples) if trim_edges else 0
            if log.n_samples <= 2 * edge + 1:
                raise SignalError(
                    f"{name}: {log.n_samples} samples, too short for the filter "
                    f"{est.name} (needs more than {2 * edge + 1}); use a longer log or a narrower "
                    "filter",
                    file=log.source,
                )
            keep = slice(edge, log.n_samples - edge, stride)
            finite = np.isfinite(log.q).all() and np.isfinite(log.tau).all()
            if finite and _decimated(est, edge, stride):
                d = _interior_at(est, log.q, keep, 3)
                tau = _interior_at(est, log.tau, keep, 1)[0]
            else:
                # Full-rate filtering (which also names any non-finite sample).
                d = est.apply(log.q, axis=0)[:, keep]
                tau = est.apply(log.tau, axis=0)[0][keep]
            cols = (d[0], d[1], d[2], tau)
        kept = len(range(*keep.indices(log.n_samples)))
        parts.append((*cols, np.full(kept, index), log.t[keep]))
    stacked = [np.concatenate([p[i] for p in parts]) for i in range(6)]
    return Samples(*stacked)
