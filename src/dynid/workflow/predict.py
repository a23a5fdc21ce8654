r"""``dynid predict``: the torques a model predicts along a log, their errors, and its contacts.

The log is read and prepared as the identification prepares its held-out logs, and filtered with
the filter the model file records (:mod:`dynid.workflow.prediction`: positions through outputs
0..2, the measured torque through output 0, the model's whole inverse dynamics at every sample).
The spans of external torque along it are found as the identification finds them
(:mod:`dynid.workflow.contacts`). The figures (:class:`~dynid.workflow.report.TorqueFit`)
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
from dynid.filters.base import DerivativeFilter
from dynid.identification.external import ExternalTorque
from dynid.logs import Log, LogItem, LogOptions, as_log, log_source, prepare_with
from dynid.logs.quality import DataQuality
from dynid.model.robot import Robot, load_robot
from dynid.workflow.contacts import external_torques
from dynid.workflow.prediction import Prediction, predict_segments
from dynid.workflow.report import TorqueFit

__all__ = ["PredictionReport", "predict", "write_prediction"]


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
        fit: per-joint and overall torque errors on the interior samples outside the spans of
            external torque (as the identification's held-out figures), if the log has torques.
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
        if self.external_torque:
            lines.append("  (the figures leave out the spans listed below)")
        elif self.fit is not None:
            lines.append("  external torque: none found")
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
    prepared = prepare_with([raw], robot, inputs, dt=recorded_dt if dt is None else dt, still=True)
    segments = list(prepared)
    has_tau = all(s.tau is not None for s in segments)
    prediction = predict_segments([robot], segments, spec, measured=has_tau)
    source = log_source(log)
    external = external_torques(robot, prediction, source)
    fit = (
        None
        if prediction.measured is None
        else prediction.fit(
            "prediction", [source], exclude=None if external is None else external.mask
        )
    )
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
