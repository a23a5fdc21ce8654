r"""The torques a model predicts along logs: ``dynid predict`` and the identification's validation.

Each segment of a log is filtered with one derivative filter, as the identification does: the
positions through outputs 0..2 (q, q̇, q̈), the measured torque through output 0. The model's
whole inverse dynamics (:meth:`dynid.model.robot.Robot.inverse_dynamics`: rigid bodies and every
joint term) is evaluated at every sample. The figures (:class:`~dynid.workflow.report.TorqueFit`)
count the samples away from the segment ends, where the filter's windows are whole (the
identification drops the same edge samples), so that ``dynid predict`` on a held-out log gives
the figures the identification report gave for it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from dynid._util.io import atomic_path, check_not_input
from dynid._version import __version__
from dynid.exceptions import InputError, SignalError
from dynid.filters.base import DerivativeFilter
from dynid.filters.regression import RegressionFilter
from dynid.filters.spec import is_auto, parse_filter
from dynid.identification.autofilter import PILOT_SECONDS, smallest_half_width
from dynid.identification.external import (
    ExternalTorque,
    ExternalTorqueDetection,
    find_external_torques,
    joint_speeds,
    static_friction,
)
from dynid.identification.samples import usable_segments
from dynid.logs import Log, LogItem, LogOptions, as_log, log_source, prepare_logs
from dynid.logs.quality import DataQuality
from dynid.model.robot import Robot, load_robot
from dynid.workflow.report import TorqueFit, torque_fit

__all__ = [
    "Prediction",
    "PredictionReport",
    "default_filter",
    "predict",
    "predict_segments",
    "write_prediction",
]


@dataclass(frozen=True)
class Prediction:
    """Torques predicted along the segments of a log, and the measured ones through the filter.

    Attributes:
        joint_names: the model's joints, in column order (n).
        t: time of each sample in its log's own clock (K,) [s].
        segment: index of the segment each sample comes from (K,).
        interior: whether a sample is away from its segment's ends (the figures count these).
        q: filtered positions (K, n) [rad].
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
    measured: np.ndarray | None
    predicted: tuple[np.ndarray, ...]
    filter: DerivativeFilter
    truth: np.ndarray | None = None
    notes: tuple[str, ...] = ()

    @property
    def residual(self) -> np.ndarray | None:
        """Measured − predicted by the first model (K, n) [N·m], where the log has torques."""
        return None if self.measured is None else self.measured - self.predicted[0]

    def fit(self, label: str, sources: Sequence[str], *, prior: int | None = None) -> TorqueFit:
        """The torque-fit figures of the first model on the interior samples.

        Args:
            label: the data set's name.
            sources: the logs.
            prior: index of the model whose figures go in the ``prior_*`` fields.

        Raises:
            InputError: the log has no torques.
        """
        if self.measured is None:
            raise InputError("the log has no torques to compare the prediction with")
        keep = self.interior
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
    parts: list[tuple[np.ndarray, ...]] = []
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
        measured=tau_f,
        predicted=predicted,
        filter=est,
        truth=truth_f,
        notes=tuple(notes),
    )


def _joined(arrays: Sequence[np.ndarray | None]) -> np.ndarray | None:
    """The arrays stacked, or ``None`` unless every one is present."""
    present = [a for a in arrays if a is not None]
    return np.concatenate(present) if present and len(present) == len(arrays) else None


def write_prediction(
    prediction: Prediction,
    out: str | os.PathLike[str],
    *,
    protect: Sequence[str] = (),
    external: np.ndarray | None = None,
) -> Path:
    """Write the prediction as a dynid log CSV, atomically (``out`` must not be an input).

    Columns: ``t``, ``segment``, ``edge`` (1 for the samples near a segment end, which the
    figures leave out), ``external`` (with ``external``, the mask of
    :func:`~dynid.identification.external.find_external_torques`: 1 inside a span of external
    torque), ``q_<joint>`` (filtered), ``tau_<joint>`` (predicted) and, where the log has
    torques, ``residual_<joint>`` (measured − predicted, both through the filter).
    """
    check_not_input(out, list(protect))
    p = prediction
    columns = {"t": p.t, "segment": p.segment.astype(float), "edge": (~p.interior).astype(float)}
    if external is not None:
        columns["external"] = np.asarray(external, dtype=float)
    for j, name in enumerate(p.joint_names):
        columns[f"q_{name}"] = p.q[:, j]
    for j, name in enumerate(p.joint_names):
        columns[f"tau_{name}"] = p.predicted[0][:, j]
    residual = p.residual
    if residual is not None:
        for j, name in enumerate(p.joint_names):
            columns[f"residual_{name}"] = residual[:, j]
    path = Path(out)
    table = np.column_stack(list(columns.values()))
    with atomic_path(path) as tmp:
        np.savetxt(tmp, table, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")
    return path


@dataclass(frozen=True)
class PredictionReport:
    """What ``dynid predict`` (and :func:`predict`) produce for one model and one log.

    Attributes:
        model: the model file (or ``None`` for a :class:`~dynid.model.robot.Robot` given).
        log: the log's source.
        prediction: the filtered samples and the model's torques.
        fit: per-joint and overall torque errors on the interior samples, if the log has torques.
        notes: what was done to the log (resampling, segments), one line each.
        data_quality: the log's data quality.
        outputs: what was written (``"prediction"``, ``"report"``).
        external_torque: the spans where the measured torque departs from the model's
            (contacts, pushes, load changes: :mod:`dynid.identification.external`).
    """

    model: str | None
    log: str
    prediction: Prediction
    fit: TorqueFit | None
    notes: tuple[str, ...] = ()
    data_quality: tuple[DataQuality, ...] = ()
    outputs: Mapping[str, str] = field(default_factory=dict)
    external_torque: tuple[ExternalTorque, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The JSON report: the filter, the figures (``relative_rms``, per joint), notes.

        ``data_quality`` holds ``logs`` (the log's data quality) and ``external_torque`` (the
        spans, :meth:`~dynid.identification.external.ExternalTorque.to_dict`).
        """
        return {
            "dynid_version": __version__,
            "model": self.model,
            "log": self.log,
            "filter": {"name": self.prediction.filter.name},
            "joints": list(self.prediction.joint_names),
            "n_samples": int(self.prediction.t.size),
            "fit": None if self.fit is None else self.fit.to_dict(),
            "data_quality": {
                "logs": [q.to_dict() for q in self.data_quality],
                "external_torque": [e.to_dict() for e in self.external_torque],
            },
            "notes": list(self.notes),
            "outputs": dict(self.outputs),
        }

    def json_text(self) -> str:
        """The JSON report as text."""
        return json.dumps(self.to_dict(), indent=2, ensure_ascii=False, allow_nan=False) + "\n"

    def write_json(self, path: str | os.PathLike[str]) -> Path:
        """Write the JSON report atomically."""
        out = Path(path)
        text = self.json_text()
        with atomic_path(out) as tmp:
            tmp.write_text(text, encoding="utf-8")
        return out

    def table(self) -> str:
        """The terminal report."""
        p = self.prediction
        lines = [
            f"dynid predict: {self.model or 'model'} along {self.log}, {p.t.size} samples, "
            f"filter {p.filter.name}"
        ]
        if self.fit is None:
            lines.append("  the log has no torques: prediction only")
        else:
            f = self.fit
            lines.append(
                "  torque error, NRMSE per joint [%] = RMS(τf - τ̂) / RMS(τf), τf the measured "
                "torque through the filter's output 0"
            )
            lines.append(f"  {'joint':<24} {'τ RMS [N·m]':>12} {'NRMSE %':>10}")
            for j, name in enumerate(f.joint_names):
                lines.append(f"  {name:<24} {f.torque_rms[j]:>12.4g} {100 * f.nrmse[j]:>10.4g}")
            lines.append(f"  {'overall (relative RMS)':<24} {'':>12} {100 * f.relative_rms:>10.4g}")
        lines.extend(e.line() for e in self.external_torque)
        lines.extend(f"note: {n}" for n in self.notes)
        lines.extend(f"wrote {k}: {v}" for k, v in self.outputs.items())
        return "\n".join(lines)


def predict(
    model: str | os.PathLike[str] | Robot,
    log: LogItem,
    *,
    filter: str | DerivativeFilter | None = None,
    out: str | os.PathLike[str] | None = None,
    report: str | os.PathLike[str] | None = None,
    inputs: LogOptions | None = None,
    dt: float | None = None,
) -> PredictionReport:
    """The torques ``model`` predicts along ``log``, with their errors where the log has torques.

    The log is read and prepared as ``dynid identify`` prepares its logs, filtered with
    ``filter`` (default: the one the model file records, as ``dynid identify`` writes it, else
    :func:`default_filter`), and the whole model's inverse dynamics evaluated at every sample.
    On a held-out log of an identification, with the identification's filter, the figures are
    those of its report.
    The spans where the measured torque departs from the model's (contacts, pushes, load
    changes: :func:`~dynid.identification.external.find_external_torques`) are reported too:
    offline collision detection on a log. A log at a held pose is accepted.

    Args:
        model: a model file (URDF/MJCF, identified by dynid or not), a name :func:`load_robot`
            knows, or a :class:`~dynid.model.robot.Robot`.
        log: a log file or :class:`~dynid.logs.Log`.
        filter: the derivative filter (object or spec such as ``"harris:16:6"``).
        out: write the prediction CSV there (:func:`write_prediction`).
        report: write the JSON report there.
        inputs: how the log is read and prepared (:class:`dynid.logs.LogOptions`: reader
            options, joint map, gaps, drive gains for logs of motor currents).
        dt: resample the log onto this period [s] (default: the one the model file records
            with its filter, as the identification prepared its held-out logs; else the log's
            own).

    Raises:
        InputError: a log whose joints do not match the model, an output onto an input, and
            every bad input of reading the log and the model. Nothing is written then.
    """
    robot = model if isinstance(model, Robot) else load_robot(model)
    protect = [os.fspath(i) for i in (model, log) if isinstance(i, (str, os.PathLike))]
    if robot.model_path is not None:
        protect.append(os.fspath(robot.model_path))
    for target in (t for t in (out, report) if t is not None):
        check_not_input(target, protect)
    if out is not None and report is not None:
        check_not_input(report, [out])
    inputs = LogOptions() if inputs is None else inputs
    # A log of positions alone is predicted too (without errors).
    raw = log if isinstance(log, Log) else as_log(log, replace(inputs.reader, motion_only=True))
    spec, recorded_dt = (filter, None) if filter is not None else _recorded_filter(robot)
    prepared = prepare_logs(
        [raw],
        robot,
        joint_map=inputs.joint_map,
        drive_gains=inputs.drive_gains,
        max_gap=inputs.max_gap,
        dt=recorded_dt if dt is None else dt,
        still=True,
    )
    segments = list(prepared)
    has_tau = all(s.tau is not None for s in segments)
    prediction = predict_segments([robot], segments, spec, measured=has_tau)
    source = log_source(log)
    fit = prediction.fit("prediction", [source]) if prediction.measured is not None else None
    external = _external_torque(robot, prediction, source)
    outputs: dict[str, str] = {}
    if out is not None:
        outputs["prediction"] = os.fspath(out)
    if report is not None:
        outputs["report"] = os.fspath(report)
    rep = PredictionReport(
        model=None if robot.model_path is None else str(robot.model_path),
        log=source,
        prediction=prediction,
        fit=fit,
        notes=tuple(dict.fromkeys([*prepared.notes, *prediction.notes])),
        data_quality=tuple(prepared.quality),
        outputs=outputs,
        external_torque=() if external is None else external.spans,
    )
    # Everything that can fail is done before the first file is written.
    text = rep.json_text() if report is not None else None
    if out is not None:
        mask = None if external is None else external.mask
        write_prediction(prediction, out, protect=protect, external=mask)
    if report is not None and text is not None:
        with atomic_path(Path(report)) as tmp:
            tmp.write_text(text, encoding="utf-8")
    return rep


def _recorded_filter(robot: Robot) -> tuple[str | None, float | None]:
    """The filter spec and sampling period [s] the model file records, if any.

    ``dynid identify`` records the filter it identified with and the period of the samples it
    filtered (its held-out logs were resampled onto it).
    """
    provenance = getattr(robot, "provenance", None) or {}
    dt = provenance.get("dt")
    return provenance.get("filter"), None if dt is None else float(dt)


def _external_torque(
    robot: Robot, prediction: Prediction, source: str
) -> ExternalTorqueDetection | None:
    """The spans of external torque along the prediction (``None`` for a log without torques)."""
    p = prediction
    if p.residual is None:
        return None
    return find_external_torques(
        p.residual,
        p.t,
        p.segment,
        p.joint_names,
        source,
        dq=joint_speeds(p.q, p.t, p.segment),
        friction=static_friction(robot.terms, p.predicted[0]),
        half_width=p.filter.edge_samples * p.filter.dt,
        interior=p.interior,
    )
