"""One call from a URDF and logs to identified parameters, a validated report and a new URDF.

:func:`identify_robot` is what ``dynid identify`` runs, as a short sequence of named steps:

1. **check the files**: every output against every input and each other, before any work;
2. **load** the robot and **read and prepare each log once** (:func:`dynid.logs.prepare_logs`:
   joint names, values, time stamps, segments), training and held-out logs alike;
3. **identify** (:func:`dynid.identification.identify`: the filter chosen automatically by default,
the
   physically consistent method);
4. **validate**: the torques the identified model and the input URDF predict, on the training
   samples and on every held-out log filtered the same way (:mod:`dynid.identification.predict`);
5. **write** the identified URDF (:func:`dynid.model.urdf_writer.write_identified_urdf`), the plots
and
   the JSON report, each atomically, only once everything else has succeeded: an error leaves no
   output file, and inputs are only read.
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from dynid._util.io import check_not_input
from dynid._util.progress import Steps
from dynid._util.threads import serial_blas
from dynid._version import __version__
from dynid.dynamics.terms import COULOMB_EPS, TERM_TABLE, JointTerms, parse_terms
from dynid.exceptions import IdentifiabilityWarning, InputError, LogFormatError, ModelError
from dynid.filters.base import DerivativeFilter
from dynid.identification import (
    LINEAR_METHODS,
    IdentificationResult,
    identify,
    resolve_filter,
)
from dynid.identification.external import DetectionSettings, ExternalTorqueDetection
from dynid.identification.fitting import FitOptions, fit
from dynid.identification.samples import support, usable_segments
from dynid.logs import Log, LogItem, PreparedLogs, as_log, log_items, log_source, prepare_with
from dynid.logs.options import LogOptions, ReaderOptions
from dynid.model.extension import ModelExtension
from dynid.model.parametrization import StandardInertial
from dynid.model.robot import Robot, load_robot
from dynid.model.urdf_writer import body_parameters
from dynid.model.write import write_identified_model
from dynid.plots.identification import plot_parameters, plot_torque_fit
from dynid.workflow.contacts import Contacts, detect, external_torques, without
from dynid.workflow.prediction import Prediction, default_filter, predict_segments, strided_rows
from dynid.workflow.report import (
    IdentificationRefused,
    IdentificationReport,
    SelfCheck,
    TorqueFit,
    torque_fit,
)

__all__ = ["METHODS", "PLOT_FILES", "identify_robot"]

#: The least-squares methods ``identify_robot`` accepts (the engine's linear methods).
METHODS = LINEAR_METHODS
#: Files ``plots=DIR`` writes.
PLOT_FILES = ("torque_fit.png", "parameters.png")
#: The self-check refuses a model whose held-out torque error exceeds the input URDF's by more
#: than this share of it (a model that only matches the input within noise is not an
#: improvement worth writing, but is not refused for rounding either).
WORSE_MARGIN = 0.01
#: ... or whose training torque error (relative RMS) is above this: a poor fit.
POOR_FIT = 0.2
#: Without --validate logs, this share of the training samples (the end of the longest segment)
#: is held out of a second fit with the chosen filter, and the self-check scores that fit there.
HOLD_OUT_SHARE = 0.2
#: The training figures count every filtered sample up to this many; a longer training log
#: (over 4 minutes at 1 kHz) is scored on every k-th, so that it is never held whole at full
#: rate with three models' torques (a 20-minute log: 1.4 GB instead of 0.7 GB).
FIGURE_SAMPLES = 250_000
#: Identifications at most: the first on every sample, the others without the external torques
#: the previous model's residual shows (:func:`_identify_around_contacts`).
CONTACT_PASSES = 2
#: How far the pilot model's spans of external torque are widened on each side before they are
#: cut out [s]: the detector's merge distance, within which two excursions are one contact.
CONTACT_MARGIN = DetectionSettings().merge_seconds
#: The joint terms of the pilot model that finds external torques before the identification.
PILOT_TERMS = ("viscous", "coulomb")

#: Time [s], measured and predicted torques [N·m] of a data set, and the samples inside spans of
#: external torque, for the torque-fit plot.
Plotted = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class _Files:
    """The inputs and outputs of one call, checked against each other (step 1)."""

    train: tuple[LogItem, ...]
    validate: tuple[LogItem, ...]
    inputs: tuple[str, ...]
    out: Path | None
    report: Path | None
    plots: Path | None

    @classmethod
    def check(
        cls,
        urdf: str | os.PathLike[str] | Robot,
        logs: LogItem | Sequence[LogItem],
        validate: LogItem | Sequence[LogItem],
        out: str | os.PathLike[str] | None,
        report: str | os.PathLike[str] | None,
        plots: str | os.PathLike[str] | None,
    ) -> _Files:
        train = log_items(logs)
        if not train:
            raise InputError("no training logs given")
        held = log_items(validate)
        inputs = tuple(os.fspath(i) for i in (*train, *held) if not isinstance(i, Log))
        files = cls(
            train=train,
            validate=held,
            inputs=inputs,
            out=None if out is None else Path(out),
            report=None if report is None else Path(report),
            plots=None if plots is None else Path(plots),
        )
        urdf_file = None if isinstance(urdf, Robot) else Path(os.fspath(urdf))
        files.protect(urdf_file if urdf_file is not None and urdf_file.exists() else None)
        for item in inputs:
            if not Path(item).exists():
                raise InputError(f"{item}: no such log file", file=item)
        return files

    def protect(self, urdf: Path | None) -> None:
        """Refuse outputs that would overwrite an input or each other, or sit in missing folders."""
        protected = [*self.inputs, *([str(urdf)] if urdf is not None else [])]
        targets = [p for p in (self.out, self.report) if p is not None]
        if self.plots is not None:
            if self.plots.exists() and not self.plots.is_dir():
                raise InputError(f"{self.plots}: --plots must be a directory", file=str(self.plots))
            targets.extend(self.plots / name for name in PLOT_FILES)
        for target in targets:
            check_not_input(target, protected)
        if self.out is not None and self.report is not None:
            check_not_input(self.report, [self.out])
        for target in (p for p in (self.out, self.report, self.plots) if p is not None):
            parent = target.parent
            if str(parent) and not parent.is_dir():
                raise InputError(
                    f"{target}: directory {parent} does not exist; create it first",
                    file=str(target),
                )


@dataclass(frozen=True)
class _Series:
    """Filtered samples of a set of segments, the measured and predicted torques (K, n) [N·m].

    ``predicted`` is the identified model's, ``prior`` the input model's, ``standard`` the
    standard part's (what a URDF/MJCF consumer reads of the written file), if it differs.
    ``external`` marks the samples inside a span of external torque (K,): plotted, shaded, and
    left out of the figures.
    """

    t: np.ndarray
    dt: float
    measured: np.ndarray
    predicted: np.ndarray
    prior: np.ndarray
    standard: np.ndarray | None
    truth: np.ndarray | None
    notes: tuple[str, ...]
    external: np.ndarray

    def torque_fit(self, label: str, sources: Sequence[str], joints: Sequence[str]) -> TorqueFit:
        k = ~self.external
        return torque_fit(
            label,
            sources,
            joints,
            self.measured[k],
            self.predicted[k],
            prior=self.prior[k],
            truth=None if self.truth is None else self.truth[k],
            standard=None if self.standard is None else self.standard[k],
        )

    @property
    def plotted(self) -> Plotted:
        return self.t, self.measured, self.predicted, self.external

    @classmethod
    def pooled(cls, parts: Sequence[_Series]) -> _Series:
        times, offset = [], 0.0
        for p in parts:
            times.append(p.t - p.t[0] + offset)
            offset = float(times[-1][-1]) + p.dt

        def joined(arrays: Sequence[np.ndarray | None]) -> np.ndarray | None:
            present = [a for a in arrays if a is not None]
            return np.concatenate(present) if len(present) == len(arrays) else None

        return cls(
            t=np.concatenate(times),
            dt=parts[-1].dt,
            measured=np.concatenate([p.measured for p in parts]),
            predicted=np.concatenate([p.predicted for p in parts]),
            prior=np.concatenate([p.prior for p in parts]),
            standard=joined([p.standard for p in parts]),
            truth=joined([p.truth for p in parts]),
            notes=tuple(n for p in parts for n in p.notes),
            external=np.concatenate([p.external for p in parts]),
        )


def series(
    models: WrittenModels,
    segments: Sequence[Log],
    est: DerivativeFilter,
    *,
    external: Sequence[np.ndarray] | None = None,
    stride: int = 1,
) -> _Series:
    """Segments filtered as in ``dynid predict``, with each model's prediction.

    Every sample away from the segment ends counts (:mod:`dynid.workflow.prediction`), so the
    validation figures are those ``dynid predict`` gives on the same log. Segments too short for
    the filter are left out (with a note). ``external``: per segment, the samples inside spans
    of external torque (:class:`dynid.workflow.contacts.Contacts`), left out of the figures.
    ``stride``: every ``stride``-th of those samples only, as the fit takes them (the training
    figures of a long log, without holding it whole at full rate).
    """
    p = predict_segments(_robots(models), segments, est, stride=stride)
    mask = np.zeros(p.t.size, dtype=bool)
    if external is not None:
        kept = [
            m[strided_rows(s, est, stride)] if stride > 1 else m
            for s, m in zip(segments, external, strict=True)
            if s.n_samples >= support(est, s.dt)
        ]
        mask = np.concatenate(kept)
    return _series(p, models, mask)


def _figure_stride(segments: Sequence[Log]) -> int:
    """Every sample for the training figures, or every k-th on logs over FIGURE_SAMPLES."""
    return max(1, -(-sum(s.n_samples for s in segments) // FIGURE_SAMPLES))


def _held_out_series(
    models: WrittenModels, segments: Sequence[Log], est: DerivativeFilter, source: str
) -> tuple[_Series, ExternalTorqueDetection | None]:
    """A held-out log's series, and the external torques the identified model finds in it."""
    p = predict_segments(_robots(models), segments, est)
    found = external_torques(models.full, p, source)
    mask = np.zeros(p.t.size, dtype=bool) if found is None else found.mask
    return _series(p, models, mask), found


def _robots(models: WrittenModels) -> list[Robot]:
    """The models predicted: the identified one, the input, and the standard part if any."""
    return [models.full, models.input, *([] if models.standard is None else [models.standard])]


def _series(p: Prediction, models: WrittenModels, external: np.ndarray) -> _Series:
    keep = p.interior
    # A continuous time axis over the stacked segments, for plots.
    t = p.t[keep].copy()
    segment = p.segment[keep]
    offset = 0.0
    for index in np.unique(segment):
        mask = segment == index
        t[mask] = t[mask] - t[mask][0] + offset
        offset = float(t[mask][-1]) + float(p.filter.dt)
    assert p.measured is not None
    return _Series(
        t=t,
        dt=float(p.filter.dt),
        measured=p.measured[keep],
        predicted=p.predicted[0][keep],
        prior=p.predicted[1][keep],
        standard=p.predicted[2][keep] if models.standard is not None else None,
        truth=None if p.truth is None else p.truth[keep],
        notes=p.notes,
        external=external[keep],
    )


@dataclass(frozen=True)
class WrittenModels:
    """The models of one identification: the input, the identified one, its standard part.

    Attributes:
        input: the input model, as loaded (every term it holds).
        full: the identified model, every joint term included.
        standard: the part a standard consumer of the written file reads (URDF: inertials,
            viscous and Coulomb friction; MJCF: also the armature), refitted with those terms
            only; ``None`` when the identified model has no other term (then it is the file).
        standard_result: the refit's result (``None`` with ``standard``).
    """

    input: Robot
    full: Robot
    standard: Robot | None = None
    standard_result: IdentificationResult | None = None

    @property
    def file(self) -> Robot:
        """What a standard consumer of the written file reads."""
        return self.full if self.standard is None else self.standard


@serial_blas
def identify_robot(
    model: str | os.PathLike[str] | Robot,
    logs: LogItem | Sequence[LogItem],
    *,
    validate: LogItem | Sequence[LogItem] = (),
    out: str | os.PathLike[str] | None = None,
    report: str | os.PathLike[str] | None = None,
    plots: str | os.PathLike[str] | None = None,
    terms: str | Iterable[str] | JointTerms = "auto",
    filter: str | DerivativeFilter = "auto",
    method: str = "consistent",
    inputs: LogOptions | None = None,
    force: bool = False,
    progress: bool = False,
) -> IdentificationReport:
    """Identify a robot's dynamic parameters from logs; optionally write the identified model.

    Args:
        model: the robot: a URDF or MJCF file, ``"arm4"``, an example-robot-data name
            (``"ur5"``), or a loaded :class:`dynid.Robot` (e.g. with locked joints,
            ``load_robot(path, lock=...)``).
        logs: training logs: file paths (CSV, NPZ, ROS bags, ...) or :class:`dynid.Log`
            objects, one or a sequence. Each is filtered on its own (never across a boundary or
            a gap).
        validate: held-out logs: the identified model predicts their torques, filtered with the
            same filter (the honest test of the model).
        out: write the identified model there, in the input's format: a copy of the input file
            whose standard elements hold the best model that format can hold (the standard
            part) and whose dynid extension holds the whole identified model
            (:mod:`dynid.model.extension`; :func:`dynid.load_robot` reads it back). Must not be
            an input.
        report: write the JSON report there.
        plots: write ``torque_fit.png`` (training and validation) and ``parameters.png``
            (identified base parameters ± 2σ against the input's) into this directory.
        terms: the joint terms: ``"auto"`` (default: each joint's terms — armature, viscous
            and Coulomb friction, torque offset, direction- and load-dependent friction,
            Stribeck — chosen from the data, see :mod:`dynid.identification.select`), the same
            terms for every joint (``"viscous+coulomb"``, ``"armature,viscous,coulomb"``,
            ``"none"``: :func:`dynid.dynamics.terms.parse_terms`), or a
            :class:`dynid.dynamics.terms.JointTerms`.
        filter: ``"auto"`` (the regressive filter's half-width and order chosen by rehearsing
            the identification on a synthetic copy of the logs), a spec such as
            ``"harris:80:4"``, ``"rectangular:M:n"``, ``"butterworth:HZ"``, ``"finite"``, or a
            derivative filter object.
        method: ``"consistent"`` (default: physically consistent standard parameters, every
            body a realisable rigid body), ``"ols"`` or ``"wls"`` (unconstrained base
            parameters; the model file is then written only if the standard parameters happen
            to be physical).
        inputs: how the logs are read and prepared (:class:`dynid.logs.LogOptions`: reader
            options, joint map, gaps, drive gains); default ``LogOptions()``.
        force: write the model even if the self-check refuses it (it predicts held-out torques
            worse than the input model, or fits the training torques poorly).
        progress: show a progress bar on stderr (only if it is a terminal).

    Returns:
        The :class:`~dynid.workflow.report.IdentificationReport` (``.result`` is the engine's
        :class:`~dynid.identification.IdentificationResult`).

    Raises:
        InputError: every bad input (missing or malformed files, joints that do not match, bad
            time stamps, NaN/Inf, a log shorter than the filter, an output equal to an input),
            as a subclass naming the file. Nothing is written then.
        IdentificationRefused: a model the self-check refuses (unless ``force``), or an
            estimate that cannot be written as a model file (``ols``/``wls`` estimates that are
            not physical; a locked subtree heavier than the body carrying it). The report and
            plots are written all the same; the exception's ``report`` holds the
            :class:`~dynid.workflow.report.IdentificationReport`.
    """
    t_start = time.perf_counter()
    if method not in METHODS:
        raise InputError(f"method must be one of {', '.join(METHODS)}, not {method!r}")
    chosen = terms if isinstance(terms, JointTerms) or terms == "auto" else parse_terms(terms)
    inputs = LogOptions() if inputs is None else inputs
    files = _Files.check(model, logs, validate, out, report, plots)
    steps = Steps(6 + len(files.train) + len(files.validate) + int(bool(files.validate)), progress)
    try:
        with steps.step("loading the model"):
            robot = model if isinstance(model, Robot) else load_robot(model)
        if robot.model_path is not None:
            files.protect(Path(robot.model_path))
        train, held = _prepared(robot, files, inputs, steps)
        result, fitted, contacts = _identify_around_contacts(
            robot, train, chosen, filter, method, steps
        )
        models = _models(robot, fitted, result, steps)
        rep, plotted = _validate(models, result, train, fitted, contacts, held, files, steps)
        with steps.step("self-check"):
            check = _self_check(models, result, fitted, rep, force)
        if check is None:
            skipped = (
                "no self-check: the training logs are too short to hold out a block for the "
                "chosen filter; give --validate logs to test the model before it is written"
            )
            rep = replace(rep, warnings=(*rep.warnings, skipped))
        rep = replace(rep, self_check=check)
        return _write(rep, plotted, models, files, method, t_start, steps)
    finally:
        steps.close()


def _prepared(
    robot: Robot, files: _Files, inputs: LogOptions, steps: Steps
) -> tuple[PreparedLogs, list[PreparedLogs]]:
    """Every log read and prepared onto the robot; the held-out ones at the training Δ.

    Held-out logs are checked (joints, values, stamps) now, not after the identification.
    """
    raw_train = [_read(item, inputs.reader, steps) for item in files.train]
    raw_held = [_read(item, inputs.reader, steps) for item in files.validate]
    for raw in (*raw_train, *raw_held):
        if raw.tau is None and raw.current is None:
            raise LogFormatError(
                f"{raw.source or 'log'}: positions only, no torques or motor currents: an "
                "identification needs them",
                file=raw.source,
            )
    train = prepare_with(raw_train, robot, inputs)
    held = [prepare_with([raw], robot, inputs, dt=train.dt) for raw in raw_held]
    return train, held


def _read(item: LogItem, reader: ReaderOptions | None, steps: Steps) -> Log:
    if isinstance(item, Log):
        return item
    with steps.step(f"reading {log_source(item)}"):
        return as_log(item, reader)


def _identify(
    robot: Robot,
    train: PreparedLogs,
    terms: str | tuple[str, ...] | JointTerms,
    spec: str | DerivativeFilter,
    method: str,
    steps: Steps,
) -> IdentificationResult:
    est = resolve_filter(spec, train.dt)
    fixed: str | JointTerms | None = "auto"
    if isinstance(terms, JointTerms):
        fixed = terms
    elif terms != "auto":
        fixed = JointTerms.uniform(robot.joint_names, terms)
    what = "identifying (automatic filter choice)" if est is None else "identifying"
    with steps.step(what), warnings.catch_warnings():
        # The report lists the identifiability warnings (result.warnings); don't repeat them.
        warnings.simplefilter("ignore", IdentifiabilityWarning)
        return identify(
            robot, list(train), filter="auto" if est is None else est, method=method, terms=fixed
        )


def _identify_around_contacts(
    robot: Robot,
    train: PreparedLogs,
    terms: str | tuple[str, ...] | JointTerms,
    spec: str | DerivativeFilter,
    method: str,
    steps: Steps,
) -> tuple[IdentificationResult, PreparedLogs, Contacts]:
    """Identify from the training logs without their spans of external torque.

    A contact bends every model fitted through it, and the term selection and the filter
    choice with it, so the spans are found before any of them runs: a pilot model (the input's
    rigid bodies fitted with viscous and Coulomb friction, through the pilot filter: one
    least-squares fit; no torque offset, which would absorb a load kept over most of a log) is
    searched for external torques along each training log (:func:`dynid.workflow.contacts.detect`);
    its spans, widened by :data:`CONTACT_MARGIN` on each side (a model fitted through a push absorbs
    its flanks), are cut out of the segments; the whole identification runs once on the pieces
    between; the identified model is searched again, and if it finds samples not cut yet the
    identification runs again without them too (at most :data:`CONTACT_PASSES` identifications). The
    spans reported are the identified model's.

    Returns:
        The result; the pieces it was fitted on (the standard part and the self-check use the
        same samples); the spans, whose masks hold every sample cut or found.

    Raises:
        LogFormatError: a training log whose spans of external torque cover more than half of
            its time (:data:`dynid.workflow.contacts.MOSTLY_CONTACT`).
    """
    segments = list(train)
    with steps.step("looking for external torques"):
        pilot_filter = default_filter(train.dt)
        pilot = detect(_pilot(robot, segments, pilot_filter), segments, pilot_filter)
        _refuse_mostly_contact(pilot)
        cut = pilot.widened(CONTACT_MARGIN)
    for _ in range(CONTACT_PASSES):
        pieces = replace(train, segments=tuple(without(segments, cut)))
        result = _identify(robot, pieces, terms, spec, method, steps)
        est = _filter(result)
        found = detect(_identified(robot, result), segments, est)
        _refuse_mostly_contact(found)
        done = cut.covers(found, slack=est.edge_samples * est.dt)
        cut = cut.union(found)
        if done:
            break
    return result, pieces, cut


def _pilot(robot: Robot, segments: Sequence[Log], est: DerivativeFilter) -> Robot:
    """The pilot model of the search for external torques (see _identify_around_contacts)."""
    terms = JointTerms.uniform(robot.joint_names, PILOT_TERMS)
    param = StandardInertial(robot, terms=terms)
    found = fit(robot, segments, param, est, prior=param.from_model(robot.model), warn=False)
    return param.to_robot(robot, found.theta)


def _identified(robot: Robot, result: IdentificationResult) -> Robot:
    """The identified model of ``result``, every joint term included."""
    param = result.parametrization
    if not isinstance(param, StandardInertial):
        raise InputError("identify_robot writes standard inertial parameters only")
    return param.to_robot(robot, result.theta)


def _filter(result: IdentificationResult) -> DerivativeFilter:
    assert result.filter is not None  # identify_robot identifies with a filter
    return result.filter


def _refuse_mostly_contact(contacts: Contacts) -> None:
    found = contacts.mostly_contact()
    if found is None:
        return
    first = found.spans[0]
    raise LogFormatError(
        f"{found.log}: external torque (contacts, pushes or load changes) during "
        f"{100 * found.share:.0f} % of the log ({len(found.spans)} spans, the first "
        f"{first.start:.4g}–{first.end:.4g} s on {', '.join(first.joints)}): over half of it "
        "is not the robot's own dynamics; identify from logs without contact (dynid predict "
        "shows where the spans are)",
        file=found.log,
    )


def _native_terms(robot: Robot) -> tuple[str, ...]:
    """The joint terms the input's file format holds natively (read by standard consumers)."""
    attr = "mjcf" if robot.source_format == "mjcf" else "urdf"
    return tuple(name for name, t in TERM_TABLE.items() if getattr(t, attr) is not None)


def _models(
    robot: Robot, train: PreparedLogs, result: IdentificationResult, steps: Steps
) -> WrittenModels:
    """The identified model and, where it holds terms its file format lacks, the standard part.

    The standard part is refitted with only the format's own terms (URDF: viscous and Coulomb
    friction; MJCF: also the armature), on the same samples and with the same filter and
    method, so that a consumer who reads only the standard file gets the best model that file
    can hold, not the identified model with its other terms dropped.
    """
    full = _identified(robot, result)
    param = result.parametrization
    assert isinstance(param, StandardInertial)
    native = _native_terms(robot)
    if param.terms.eps == COULOMB_EPS and all(set(t) <= set(native) for t in param.terms.terms):
        return WrittenModels(robot, full)
    terms = JointTerms.uniform(robot.joint_names, native, prismatic=param.terms.prismatic)
    standard = StandardInertial(robot, terms=terms)
    with steps.step("refitting the standard part"):
        refit = fit(
            robot,
            list(train),
            standard,
            result.filter,
            method=result.method,
            prior=standard.from_model(robot.model),
            options=FitOptions(stride=result.stride),
            warn=False,
        )
    return WrittenModels(robot, full, standard.to_robot(robot, refit.theta), refit)


def _validate(
    models: WrittenModels,
    result: IdentificationResult,
    train: PreparedLogs,
    fitted: PreparedLogs,
    contacts: Contacts,
    held: Sequence[PreparedLogs],
    files: _Files,
    steps: Steps,
) -> tuple[IdentificationReport, dict[str, Plotted]]:
    """The report's torque fits on the training and held-out logs, and the series to plot.

    The samples inside spans of external torque count in neither: on the training logs those
    the identification left out, on each held-out log those the identified model finds there.
    """
    robot = models.input
    joints = tuple(robot.joint_names)
    est = _filter(result)
    with steps.step("predicting the training torques"):
        train_series = series(
            models, list(train), est, external=contacts.masks, stride=_figure_stride(train)
        )
    training = train_series.torque_fit("training", [log_source(i) for i in files.train], joints)
    plotted = {"training": train_series.plotted}
    validation: list[TorqueFit] = []
    total = None
    held_notes: list[str] = []
    found = list(contacts.detections)
    if held:
        with steps.step("validating"):
            parts = []
            for item, prepared in zip(files.validate, held, strict=True):
                held_notes.extend(prepared.notes)
                part, spans = _held_out_series(models, list(prepared), est, log_source(item))
                found.extend([] if spans is None else [spans])
                held_notes.extend(part.notes)
                parts.append(part)
                validation.append(part.torque_fit("validation", [log_source(item)], joints))
            pooled = _Series.pooled(parts)
            total = pooled.torque_fit("validation", [log_source(i) for i in files.validate], joints)
            plotted["validation"] = pooled.plotted
    caveats = list(result.warnings)
    notes = [*train.notes, *result.notes, *train_series.notes, *held_notes]
    rep = IdentificationReport(
        result=result,
        urdf=None if robot.model_path is None else str(robot.model_path),
        joint_names=joints,
        locked=dict(robot.locked),
        logs=tuple(log_source(i) for i in files.train),
        training=training,
        validation=tuple(validation),
        validation_total=total,
        notes=tuple(dict.fromkeys(notes)),
        warnings=tuple(caveats),
        data_quality=(*train.quality, *(q for h in held for q in h.quality)),
        samples_used=_share_used(result, fitted),
        standard=models.standard_result,
        file_format=robot.source_format,
        external_torque=tuple(s for d in found for s in d.spans),
        external_share={d.log: d.share for d in found},
    )
    return rep, plotted


def _share_used(result: IdentificationResult, fitted: PreparedLogs) -> float:
    """Share of the training logs' time the fit used: pieces long enough for the chosen filter.

    ``fitted``: the segments the fit saw (the spans of external torque cut out).
    """
    kept, _ = usable_segments(list(fitted), result.filter)
    total = sum(q.duration for q in fitted.quality) or sum(s.duration for s in fitted)
    return min(1.0, sum(s.duration for s in kept) / total) if total > 0 else 1.0


def _write(
    rep: IdentificationReport,
    plotted: Mapping[str, Plotted],
    models: WrittenModels,
    files: _Files,
    method: str,
    t_start: float,
    steps: Steps,
) -> IdentificationReport:
    outputs: dict[str, str | list[str]] = {}
    if files.out is not None:
        outputs["model"] = os.fspath(files.out)
    if files.report is not None:
        outputs["report"] = os.fspath(files.report)
    # The most specific reason first: an unconstrained estimate that is no rigid body cannot be
    # a model file whatever the self-check says.
    refusal = _not_physical(rep, method) if files.out is not None else None
    check = rep.self_check
    if refusal is None and check is not None and not check.forced:
        refusal = check.refusal
    if refusal is None and check is not None and check.forced:
        forced = f"written despite the self-check: {check.refusal}"
        rep = replace(rep, warnings=(*rep.warnings, forced))
    with steps.step("writing"):
        if files.out is not None and refusal is None:
            refusal, written_notes = _write_model(files.out, models, rep, files.inputs, method)
            if written_notes:
                rep = replace(rep, warnings=(*rep.warnings, *written_notes))
        if refusal is not None and "model" in outputs:
            # The estimate exists, only not as a model file worth writing: keep the report.
            del outputs["model"]
            rep = replace(rep, warnings=(*rep.warnings, refusal))
        if files.plots is not None:
            outputs["plots"] = _plot(files.plots, rep, plotted)
        rep = replace(rep, outputs=outputs, seconds=time.perf_counter() - t_start)
        if files.report is not None:
            rep.write_json(files.report)
    if refusal is not None:
        raise IdentificationRefused(refusal, report=rep)
    return rep


def _not_physical(rep: IdentificationReport, estimator: str) -> str | None:
    """Why an ``ols``/``wls`` estimate cannot be a URDF (a body that is no rigid body), if so."""
    if estimator == "consistent":
        return None
    bad = rep.result.nonphysical_bodies(tol=-1e-10)
    if not bad:
        return None
    shown = ", ".join(bad[:3]) + (", ..." if len(bad) > 3 else "")
    return (
        f"not written: the {estimator} estimate is not physical (bodies {shown}: negative mass "
        "or an inertia no rigid body has); use the default --estimator consistent for a URDF"
    )


def _hold_out(segments: Sequence[Log], share: float, need: int) -> tuple[list[Log], Log] | None:
    """The segments less a held-out block, and that block.

    The block is the last ``share`` of all samples, cut off the end of the longest segment
    (at most half of it); None when either part would be shorter than ``need`` samples.
    """
    total = sum(s.n_samples for s in segments)
    longest = max(range(len(segments)), key=lambda i: segments[i].n_samples)
    seg = segments[longest]
    size = min(int(np.ceil(share * total)), seg.n_samples // 2)
    cut = seg.n_samples - size
    if size < need or cut < need:
        return None
    rest = [*segments[:longest], seg.slice(0, cut), *segments[longest + 1 :]]
    return rest, seg.slice(cut, seg.n_samples)


def _self_check(
    models: WrittenModels,
    result: IdentificationResult,
    train: PreparedLogs,
    rep: IdentificationReport,
    force: bool,
) -> SelfCheck | None:
    """Score what is written on data it was not fitted on, against the input (see SelfCheck).

    Both the identified model and, where it differs, the standard part of the file are judged.
    """
    robot = models.input
    training = rep.training.relative_rms
    total = rep.validation_total
    if total is not None:
        where = "the --validate logs"
        scored = total
    else:
        est = result.filter
        need = 2 if est is None else support(est, train.dt) + 1
        split = _hold_out(list(train), HOLD_OUT_SHARE, need)
        if split is None or result.parametrization is None or est is None:
            return None  # too little data to hold a block out (the report says so)
        rest, block = split
        held = _refit(models, result, rest)
        scored = series(held, [block], est, stride=_figure_stride([block])).torque_fit(
            "held out", [], robot.joint_names
        )
        share = 100 * HOLD_OUT_SHARE
        where = (
            f"the last {share:.0f} % of the training samples ({block.source or 'log'}, "
            f"{block.n_samples} samples from t = {block.t[0]:.4g} s, fitted without them)"
        )
    identified, prior = scored.relative_rms, scored.prior_relative_rms
    standard = scored.standard_relative_rms
    assert prior is not None
    refusal = None
    kind = "URDF" if robot.source_format == "urdf" else "MJCF"
    worse = [
        (what, value)
        for what, value in (("identified model", identified), (f"{kind} alone", standard))
        if value is not None and value > (1.0 + WORSE_MARGIN) * prior
    ]
    if worse:
        what, value = worse[0]
        refusal = (
            f"the {what} predicts the held-out torques worse than the input model "
            f"({100 * value:.3g} % against {100 * prior:.3g} % on {where}): not written; "
            "check the torque units and signs and the joint map, give logs that move every "
            "joint, or pass --force to write it anyway"
        )
    elif training > POOR_FIT:
        refusal = (
            f"the identified model leaves {100 * training:.3g} % of the training torque "
            f"unexplained (above {100 * POOR_FIT:.0f} %): not written; likely joint friction "
            "the model lacks (try --friction viscous+coulomb), torques in the wrong unit or "
            "sign, or joints mixed up; --force writes it anyway"
        )
    return SelfCheck(
        held_out=where,
        identified=identified,
        input=prior,
        training=training,
        refusal=refusal,
        forced=force and refusal is not None,
        standard=standard,
    )


def _refit(
    models: WrittenModels, result: IdentificationResult, rest: Sequence[Log]
) -> WrittenModels:
    """The identified model (and standard part) fitted again on ``rest`` alone."""
    robot = models.input

    def again(found: IdentificationResult) -> tuple[Robot, IdentificationResult]:
        param = found.parametrization
        assert isinstance(param, StandardInertial)
        check = fit(
            robot,
            rest,
            param,
            found.filter,
            method=found.method,
            prior=found.prior,
            options=FitOptions(stride=found.stride),
            warn=False,
        )
        return param.to_robot(robot, check.theta), check

    full, _ = again(result)
    if models.standard_result is None:
        return WrittenModels(robot, full)
    standard, refit = again(models.standard_result)
    return WrittenModels(robot, full, standard, refit)


def _write_model(
    out: Path,
    models: WrittenModels,
    rep: IdentificationReport,
    inputs: Sequence[str],
    method: str,
) -> tuple[str | None, list[str]]:
    """Write the model file (URDF or MJCF, as the input); why it cannot be, and notes.

    The file's standard elements hold the standard part (the refit with the format's own
    terms), which any URDF/MJCF consumer reads; the dynid extension
    (:mod:`dynid.model.extension`) holds the whole identified model, which
    :func:`dynid.load_robot` reads back, with the filter and sampling period it was identified
    with (``dynid predict`` uses them).
    """
    robot = models.input
    if robot.model_path is None:
        raise InputError(f"{out}: the robot was not loaded from a model file, so none is written")
    written = models.file
    est = rep.result.filter
    provenance = {"dynid": __version__, "dt": repr(float(est.dt))} if est is not None else {}
    if est is not None and est.spec is not None:
        provenance["filter"] = est.spec
    extension = ModelExtension.from_models(
        models.full.terms, models.full.model, written.model, provenance
    )
    values = written.terms.value_of()
    per_joint = {
        term: {j: values[j].get(term, 0.0) for j in robot.joint_names}
        for term in ("armature", "viscous", "coulomb")
    }
    try:
        result = write_identified_model(
            robot.model_path,
            out,
            robot,
            body_parameters(written.model),
            armature=per_joint["armature"] if robot.source_format == "mjcf" else None,
            viscous=per_joint["viscous"],
            coulomb=per_joint["coulomb"],
            protect=inputs,
            extension=extension,
        )
    except ModelError as err:
        what = str(err).split("; pass allow_nonphysical")[0]
        if method != "consistent":
            return (
                f"{out}: not written: the {method} estimate is not physical ({what}); use the "
                "default --estimator consistent for a model file"
            ), []
        if robot.locked:
            # The writer keeps the locked links' inertials and subtracts them from the identified
            # body that carries them; the consistent estimate constrains the whole body only.
            return (
                f"{out}: not written: {what}, after subtracting the inertials of the locked "
                f"links ({', '.join(robot.locked)}) that the file keeps; log those joints and "
                "identify them instead of locking them, or correct their inertials"
            ), []
        raise
    return None, list(result.notes)


def _plot(
    directory: Path, report: IdentificationReport, plotted: Mapping[str, Plotted]
) -> list[str]:
    directory.mkdir(exist_ok=True)
    r = report.result
    fit_path = directory / "torque_fit.png"
    plot_torque_fit(
        dict(plotted),
        report.joint_names,
        path=fit_path,
        title="measured (filtered) and predicted torques, identified model",
    )
    par_path = directory / "parameters.png"
    if r.beta is not None and r.base is not None and r.prior is not None:
        plot_parameters(
            [f"β{i + 1}" for i in range(r.rank)],
            r.beta,
            reference=r.base.from_standard(r.prior),
            std=r.beta_std,
            path=par_path,
            title="base parameters: identified ± 2σ (points) and input URDF (dashed); "
            "β expressions in the report",
        )
    else:
        plot_parameters(
            r.names, r.theta, reference=r.prior, std=r.std, units=r.units, path=par_path
        )
    return [str(fit_path), str(par_path)]
