r"""External torques in logs: found along a model's prediction, and cut out of the training data.

A contact, a push or a picked-up part adds a torque no joint model explains.
:func:`external_torques` finds its spans along a :class:`~dynid.workflow.prediction.Prediction`
(the detector is :func:`dynid.identification.external.find_external_torques`); ``dynid predict``
reports them for any model and log, and :func:`dynid.workflow.identify.identify_robot` leaves
them out of the fit: :func:`detect` runs the detector on every log of a prepared set with a
model, and :func:`without` cuts each segment at the spans it found, so that the joint-term
selection, the filter choice and the least squares see only the pieces between contacts (each
piece is filtered on its own: no filter window reaches into a span).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from dynid._util.runs import true_runs
from dynid.filters.base import DerivativeFilter
from dynid.identification.external import (
    ExternalTorque,
    ExternalTorqueDetection,
    find_external_torques,
    static_friction,
)
from dynid.identification.samples import auto_stride, support
from dynid.logs import Log, log_source
from dynid.model.robot import Robot
from dynid.workflow.prediction import Prediction, predict_segments

__all__ = ["MOSTLY_CONTACT", "Contacts", "detect", "external_torques", "without"]

#: A training log whose spans of external torque cover more than this share of its time is
#: refused: what is left is too little, and too unlike the log, to stand for it.
MOSTLY_CONTACT = 0.5


def external_torques(
    robot: Robot, prediction: Prediction, source: str
) -> ExternalTorqueDetection | None:
    """The spans of external torque along ``prediction`` of ``robot`` (``None``: no torques).

    The residual is the measured torque through the filter's output 0 minus ``robot``'s
    prediction, rest is told by the filter's q̇, and the band near rest is ``robot``'s own
    friction at breakaway.
    """
    p = prediction
    if p.residual is None:
        return None
    return find_external_torques(
        p.residual,
        p.t,
        p.segment,
        p.joint_names,
        source,
        dq=p.dq,
        friction=static_friction(robot.terms, p.predicted[0]),
        half_width=p.filter.edge_samples * p.filter.dt,
        interior=p.interior,
    )


@dataclass(frozen=True)
class Contacts:
    """The external torques found in a set of segments, per log, and where each segment holds them.

    Attributes:
        detections: one :class:`ExternalTorqueDetection` per log, in input order.
        masks: for each segment of the set, True at its samples inside a span (its own length;
            all False for a segment too short for the filter, which no fit uses).
        dts: each segment's sampling period [s].
    """

    detections: tuple[ExternalTorqueDetection, ...]
    masks: tuple[np.ndarray, ...]
    dts: tuple[float, ...]

    @property
    def spans(self) -> tuple[ExternalTorque, ...]:
        """Every span, log by log, in time order within each."""
        return tuple(s for d in self.detections for s in d.spans)

    def mostly_contact(self) -> ExternalTorqueDetection | None:
        """The first log whose spans cover more than :data:`MOSTLY_CONTACT` of its time."""
        return next((d for d in self.detections if d.share > MOSTLY_CONTACT), None)

    def union(self, other: Contacts) -> Contacts:
        """Where either set of masks holds a span (the detections are ``other``'s).

        Spans found by an earlier model stay cut when a later one, fitted without them, finds
        the same contact a little shorter.
        """
        masks = tuple(a | b for a, b in zip(self.masks, other.masks, strict=True))
        return replace(other, masks=masks)

    def widened(self, seconds: float) -> Contacts:
        """Each segment's spans widened by ``seconds`` on each side (within the segment)."""
        masks = []
        for mask, dt in zip(self.masks, self.dts, strict=True):
            k = round(seconds / dt) if dt > 0 else 0
            masks.append(maximum_filter1d(mask, 2 * k + 1) if mask.any() and k > 0 else mask)
        return replace(self, masks=tuple(masks))

    def covers(self, other: Contacts, slack: float = 0.0) -> bool:
        """Whether what ``other`` masks, narrowed by ``slack`` [s] on each side, is masked here.

        The detector widens each span by its filter's half-width (the samples whose filter
        window reaches into it); a fit on pieces cut out of the segments filters each piece on
        its own, so those samples need not be cut (``slack``: that half-width).
        """
        for a, b, dt in zip(self.masks, other.masks, self.dts, strict=True):
            k = round(slack / dt) if dt > 0 else 0
            inner = minimum_filter1d(b, 2 * k + 1) if k > 0 and b.any() else b
            if (inner & ~a).any():
                return False
        return True


def detect(robot: Robot, segments: Sequence[Log], filter: DerivativeFilter) -> Contacts:
    """Run the detector on each log of ``segments`` (grouped by source) with ``robot``.

    The residual is evaluated at the identification's decimation
    (:func:`dynid.identification.samples.auto_stride`: about 8 samples per filter half-width;
    the filtered residual is band-limited to the filter's passband, and every threshold is in
    seconds), so the search costs a small share of a fit on long logs; each segment's mask is
    then read back at every sample, from the nearest sample searched.

    Args:
        robot: the model whose residual is searched (every joint term).
        segments: prepared segments (:func:`dynid.logs.prepare_logs`), with torques.
        filter: the derivative filter of the residual (the identification's).
    """
    masks = [np.zeros(s.n_samples, dtype=bool) for s in segments]
    detections: list[ExternalTorqueDetection] = []
    for source, indices in _by_source(segments).items():
        used = [i for i in indices if segments[i].n_samples >= support(filter, segments[i].dt)]
        if not used or any(segments[i].tau is None for i in used):
            continue
        stride = auto_stride(filter)
        prediction = predict_segments([robot], [segments[i] for i in used], filter, stride=stride)
        found = external_torques(robot, prediction, source)
        assert found is not None  # every segment used has torques
        for k, i in enumerate(used):
            rows = prediction.segment == k
            masks[i] = _at_every_sample(segments[i].t, prediction.t[rows], found.mask[rows])
        spans = tuple(
            _extent(span, [segments[i] for i in used], [masks[i] for i in used])
            for span in found.spans
        )
        detections.append(replace(found, spans=spans))
    return Contacts(tuple(detections), tuple(masks), tuple(float(s.dt) for s in segments))


def _extent(
    span: ExternalTorque, segments: Sequence[Log], masks: Sequence[np.ndarray]
) -> ExternalTorque:
    """``span`` with the start and end of its run in the mask read at every sample.

    The samples searched stop at the filter's edge samples; a span that reaches them reaches
    the segment's end.
    """
    for seg, mask in zip(segments, masks, strict=True):
        inside = (seg.t >= span.start) & (seg.t <= span.end) & mask
        if not inside.any():
            continue
        starts, stops = true_runs(mask)
        first = int(np.flatnonzero(inside)[0])
        a = int(starts[starts <= first][-1])
        e = int(stops[stops > first][0])
        return replace(span, start=float(seg.t[a]), end=float(seg.t[e - 1]))
    return span


def _at_every_sample(t: np.ndarray, searched: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """A mask on the samples ``searched`` read at every time of ``t``: the nearest one's."""
    if not searched.size:
        return np.zeros(t.size, dtype=bool)
    right = (
        np.clip(np.searchsorted(searched, t), 1, searched.size - 1) if searched.size > 1 else None
    )
    if right is None:
        return np.full(t.size, bool(mask[0]))
    left = right - 1
    nearest = np.where(t - searched[left] <= searched[right] - t, left, right)
    return mask[nearest]


def without(segments: Sequence[Log], contacts: Contacts) -> list[Log]:
    """``segments`` cut at the masked samples: the pieces between spans, in order.

    A piece keeps its segment's source and meta; pieces too short for a filter are dropped by
    the fit as any short segment is (:func:`dynid.identification.samples.usable_segments`).
    """
    pieces: list[Log] = []
    for seg, mask in zip(segments, contacts.masks, strict=True):
        if not mask.any():
            pieces.append(seg)
            continue
        for start, stop in zip(*true_runs(~mask), strict=True):
            if stop - start >= 2:
                pieces.append(seg.slice(int(start), int(stop)))
    return pieces


def _by_source(segments: Sequence[Log]) -> dict[str, list[int]]:
    groups: dict[str, list[int]] = {}
    for i, seg in enumerate(segments):
        groups.setdefault(log_source(seg), []).append(i)
    return groups
