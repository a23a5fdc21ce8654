r"""The torques models predict along the segments of logs, and the measured ones filtered alike.

Each segment is filtered with one derivative filter, as the identification does: the positions
through outputs 0..2 (q, q̇, q̈), the measured torque through output 0. Each model's whole inverse
dynamics (:meth:`dynid.model.robot.Robot.inverse_dynamics`: rigid bodies and every joint term) is
evaluated at every sample. :class:`Prediction` is what ``dynid predict``, the identification's
validation and the search for external torques (:mod:`dynid.workflow.contacts`) share.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from dynid.exceptions import InputError, SignalError
from dynid.filters.base import DerivativeFilter
from dynid.filters.regression import RegressionFilter
from dynid.filters.spec import is_auto, parse_filter
from dynid.identification.autofilter import PILOT_SECONDS, smallest_half_width
from dynid.identification.samples import filter_logs, usable_segments
from dynid.logs import Log
from dynid.model.robot import Robot
from dynid.workflow.report import TorqueFit, torque_fit

__all__ = ["Prediction", "default_filter", "predict_segments", "strided_rows"]


@dataclass(frozen=True)
class Prediction:
    """Torques predicted along the segments of a log, and the measured ones through the filter.

    Attributes:
        joint_names: the model's joints, in column order (n).
        t: time of each sample in its log's own clock (K,) [s].
        segment: index of the segment each sample comes from (K,).
        interior: whether a sample is away from its segment's ends (the figures count these).
        q: filtered positions (K, n) [rad].
        dq: filtered velocities, the filter's output 1 (K, n) [rad/s].
        measured: measured torques through the filter's output 0 (K, n) [N·m], or ``None``.
        predicted: the model's torques (K, n) [N·m], one array per model predicted.
        filter: the derivative filter used.
        truth: the noise-free torques through the filter's output 0 (simulated logs), or
            ``None``.
        notes: segments left out (too short for the filter), one line each.
    """

    joint_names: tuple[str, ...]
    t: np.ndarray
    segment: np.ndarray
    interior: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    measured: np.ndarray | None
    predicted: tuple[np.ndarray, ...]
    filter: DerivativeFilter
    truth: np.ndarray | None = None
    notes: tuple[str, ...] = ()

    @property
    def residual(self) -> np.ndarray | None:
        """Measured − predicted by the first model (K, n) [N·m], where the log has torques."""
        return None if self.measured is None else self.measured - self.predicted[0]

    def fit(
        self,
        label: str,
        sources: Sequence[str],
        *,
        prior: int | None = None,
        exclude: np.ndarray | None = None,
    ) -> TorqueFit:
        """The torque-fit figures of the first model on the interior samples.

        Args:
            label: the data set's name.
            sources: the logs.
            prior: index of the model whose figures go in the ``prior_*`` fields.
            exclude: samples (K,) left out as well: those inside spans of external torque.

        Raises:
            InputError: the log has no torques.
        """
        if self.measured is None:
            raise InputError("the log has no torques to compare the prediction with")
        keep = self.interior if exclude is None else self.interior & ~exclude
        return torque_fit(
            label,
            sources,
            self.joint_names,
            self.measured[keep],
            self.predicted[0][keep],
            prior=None if prior is None else self.predicted[prior][keep],
        )


def default_filter(dt: float) -> RegressionFilter:
    """The filter used when a model file names none: Harris, order 4, about 80 ms wide.

    The identification's pilot filter (:data:`dynid.identification.autofilter.PILOT_SECONDS`):
    wide enough for a smooth q̈, narrow enough for the motions arms make.
    """
    half = max(round(PILOT_SECONDS / dt), smallest_half_width(4))
    return RegressionFilter(half, 4, dt=dt)


def _resolve(spec: str | DerivativeFilter | None, dt: float) -> DerivativeFilter:
    if spec is None or (isinstance(spec, str) and is_auto(spec)):
        return default_filter(dt)
    if isinstance(spec, str):
        return parse_filter(spec, dt=dt)
    return spec.with_dt(dt)


def predict_segments(
    models: Sequence[Robot],
    segments: Sequence[Log],
    filter: str | DerivativeFilter | None = None,
    *,
    measured: bool = True,
    stride: int = 1,
) -> Prediction:
    """Filter ``segments`` and predict their torques with each of ``models``.

    Args:
        models: models with the segments' joints (the first is the one :attr:`Prediction.residual`
            and :meth:`Prediction.fit` score).
        segments: uniformly sampled segments (:func:`dynid.logs.prepare_logs`), joints in the
            models' order.
        filter: the derivative filter: an object, a spec (``"harris:16:6"``), or ``None`` for
            :func:`default_filter`.
        measured: filter the segments' torques too (``False``: a log without torques).
        stride: above 1, only every ``stride``-th sample away from the segment ends, as the
            fit samples them (:func:`dynid.identification.samples.filter_logs`, block by block:
            no full-rate array of a long log is held); every sample is then interior.

    Raises:
        SignalError: no segment is long enough for the filter.
        InputError: models whose joints differ from each other.
    """
    joints = tuple(models[0].joint_names)
    for m in models[1:]:
        if tuple(m.joint_names) != joints:
            raise InputError(f"models with other joints: {', '.join(m.joint_names)}")
    est = _resolve(filter, segments[0].dt)
    kept, notes = usable_segments(segments, est)
    if stride > 1 and measured:
        return _strided(models, kept, est, stride, tuple(notes))
    parts: list[tuple[np.ndarray | None, ...]] = []
    for index, seg in enumerate(kept):
        f = est.with_dt(seg.dt)
        d = f.apply(seg.q, axis=0)
        edge = int(f.edge_samples)
        inside = np.zeros(seg.n_samples, dtype=bool)
        inside[edge : seg.n_samples - edge] = True
        tau = f.apply(seg.tau, axis=0)[0] if measured and seg.tau is not None else None
        truth = f.apply(seg.tau_true, axis=0)[0] if seg.tau_true is not None else None
        parts.append((seg.t, np.full(seg.n_samples, index), inside, d[0], d[1], d[2], tau, truth))
    t, segment, interior, q, dq, ddq = (np.concatenate([p[i] for p in parts]) for i in range(6))
    tau_f, truth_f = (_joined([p[i] for p in parts]) for i in (6, 7))
    if not interior.any():
        raise SignalError(f"no sample is away from the segment ends for the filter {est.name}")
    predicted = tuple(m.inverse_dynamics(q, dq, ddq) for m in models)
    return Prediction(
        joint_names=joints,
        t=t,
        segment=segment,
        interior=interior,
        q=q,
        dq=dq,
        measured=tau_f,
        predicted=predicted,
        filter=est,
        truth=truth_f,
        notes=tuple(notes),
    )


def _strided(
    models: Sequence[Robot],
    segments: Sequence[Log],
    est: DerivativeFilter,
    stride: int,
    notes: tuple[str, ...],
) -> Prediction:
    """The prediction at every ``stride``-th interior sample (see :func:`predict_segments`)."""
    s = filter_logs(segments, est, stride=stride)
    truth = None
    if all(seg.tau_true is not None for seg in segments):
        noise_free = [replace(seg, tau=seg.tau_true) for seg in segments]
        truth = filter_logs(noise_free, est, stride=stride).tau
    return Prediction(
        joint_names=tuple(models[0].joint_names),
        t=s.t,
        segment=s.segment,
        interior=np.ones(s.n_samples, dtype=bool),
        q=s.q,
        dq=s.dq,
        measured=s.tau,
        predicted=tuple(m.inverse_dynamics(s.q, s.dq, s.ddq) for m in models),
        filter=est,
        truth=truth,
        notes=notes,
    )


def strided_rows(segment: Log, est: DerivativeFilter, stride: int) -> slice:
    """The rows of ``segment`` that :func:`predict_segments` with ``stride`` keeps."""
    edge = int(est.with_dt(segment.dt).edge_samples)
    return slice(edge, segment.n_samples - edge, stride)


def _joined(arrays: Sequence[np.ndarray | None]) -> np.ndarray | None:
    """The arrays stacked, or ``None`` unless every one is present."""
    present = [a for a in arrays if a is not None]
    return np.concatenate(present) if present and len(present) == len(arrays) else None
