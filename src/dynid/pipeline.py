"""One call from a URDF and logs to identified parameters, a validated report and a new URDF.

:func:`identify_robot` is what ``dynid identify`` runs: load the robot, read and prepare the logs
(:func:`dynid.logs.prepare_logs`), identify the standard parameters
(:func:`dynid.identify.engine.identify`, by default with the automatic filter choice and the
physically consistent estimator), predict the torques of the training and ``validate`` logs
filtered the same way, and write the identified URDF (:func:`dynid.urdf_writer.
write_identified_urdf`), the JSON report and plots. Every output is checked against the inputs
before any work starts (no output may overwrite an input), and written atomically once
everything has succeeded: an error leaves no output file, and inputs are only read.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from dynid._threads import serial_blas
from dynid.exceptions import (
    IdentifiabilityWarning,
    IdentificationError,
    InputError,
    ModelError,
    SignalError,
)
from dynid.report import IdentificationReport, TorqueFit, torque_fit

__all__ = ["ESTIMATORS", "FRICTION_MODELS", "identify_robot"]

ESTIMATORS = ("consistent", "ols", "wls")
FRICTION_MODELS = ("none", "viscous", "coulomb", "viscous+coulomb")


class _Steps:
    """A tqdm bar over the pipeline's steps, shown once a step has lasted over a second.

    Silent unless ``enabled`` and stderr is a terminal (so logs and pipes stay clean). A timer
    draws the bar one second into a step, so a long step (the automatic filter choice) shows
    what is running while it runs.
    """

    def __init__(self, total: int, enabled: bool) -> None:
        self.bar: Any = None
        self._lock = threading.Lock()
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(
                total=total,
                desc="dynid identify",
                unit="step",
                leave=False,
                file=sys.stderr,
                bar_format="{desc}: {n}/{total}{postfix} [{elapsed}]",
                delay=1e9,  # drawn by the timer only
            )

    def _show(self) -> None:
        with self._lock:
            if self.bar is not None:
                self.bar.delay = 0
                self.bar.refresh()

    @contextlib.contextmanager
    def step(self, what: str) -> Iterator[None]:
        if self.bar is None:
            yield
            return
        with self._lock:
            self.bar.set_postfix_str(what, refresh=False)
        timer = threading.Timer(1.0, self._show)
        timer.daemon = True
        timer.start()
        try:
            yield
        finally:
            timer.cancel()
            with self._lock:
                self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            with self._lock:
                self.bar.close()
            self.bar = None


def _source(item: Any) -> str:
    if isinstance(item, (str, os.PathLike)):
        return os.fspath(item)
    return str(getattr(item, "source", None) or "log")


def _paths(items: Sequence[Any]) -> list[str]:
    return [os.fspath(i) for i in items if isinstance(i, (str, os.PathLike))]


PLOT_FILES = ("torque_fit.png", "parameters.png")


def _check_outputs(
    out: Any, report: Any, plots: Any, inputs: Sequence[str], urdf_path: str | None
) -> None:
    """Refuse outputs that would overwrite an input or each other, or sit in missing folders."""
    from dynid._io import check_not_input

    protected = [*inputs, *([urdf_path] if urdf_path else [])]
    targets = [Path(p) for p in (out, report) if p is not None]
    if plots is not None:
        plots = Path(plots)
        if plots.exists() and not plots.is_dir():
            raise InputError(f"{plots}: --plots must be a directory", file=str(plots))
        targets.extend(plots / name for name in PLOT_FILES)
    for target in targets:
        check_not_input(target, protected)
    if out is not None and report is not None:
        check_not_input(report, [out])
    for target in [Path(p) for p in (out, report, plots) if p is not None]:
        parent = target.parent
        if str(parent) and not parent.is_dir():
            raise InputError(
                f"{target}: directory {parent} does not exist; create it first", file=str(target)
            )


def _read_all(items: Sequence[Any], topic: str | None) -> list[Any]:
    from dynid.logs import Log, read_log

    out = []
    for item in items:
        if isinstance(item, Log):
            out.append(item)
        elif isinstance(item, (str, os.PathLike)):
            out.append(read_log(item, topic=topic))
        else:
            raise InputError(f"a log must be a file path or a dynid Log, not {type(item).__name__}")
    return out


def _window(estimator: Any, dt: float) -> int:
    """Fewest samples a segment needs for ``estimator`` with its edges trimmed."""
    edge = int(estimator.with_dt(dt).edge_samples)
    return 2 * edge + 2


def _auto_window(dt: float) -> int:
    """Fewest samples a segment needs for the automatic filter choice to have a candidate."""
    from dynid.identify.autofilter import candidate_filters

    cands = candidate_filters(dt, 1 << 30)
    if not cands:
        return 2
    # A candidate must leave half the shortest segment after trimming (2M <= shortest / 2).
    return 4 * min(int(c.half_width) for c in cands)


def _predictions(
    robot: Any, result: Any, samples: Any, thetas: Sequence[np.ndarray]
) -> list[np.ndarray]:
    """Predicted torques (K, n) for each parameter vector (one regressor for all)."""
    from dynid.identify.engine import predict_torques
    from dynid.identify.regressor import joint_torque_regressor, regressor_options

    param = result.extra["parametrization"]
    if not param.linear:
        return [predict_torques(robot, replace(result, theta=th), samples) for th in thetas]
    model = robot.model
    y = joint_torque_regressor(
        model, model.createData(), samples.q, samples.dq, samples.ddq, **regressor_options(param)
    )
    return [np.einsum("knp,p->kn", y, th) for th in thetas]


def _series(robot: Any, result: Any, segments: Sequence[Any]) -> dict[str, Any]:
    """Filtered samples of ``segments`` as in the identification, with the predictions."""
    from dynid.identify.samples import filter_logs
    from dynid.logs import Log

    est = result.extra["filter"]
    stride = result.extra.get("stride")
    samples = filter_logs(segments, est, stride=stride)
    predicted, prior = _predictions(robot, result, samples, [result.theta, result.prior])
    truth = None
    if all(s.tau_true is not None for s in segments):
        noise_free = [
            Log(t=s.t, joint_names=s.joint_names, q=s.q, tau=s.tau_true, source=s.source)
            for s in segments
        ]
        truth = filter_logs(noise_free, est, stride=stride).tau
    # A continuous time axis over the stacked segments, for plots.
    t = samples.t.copy()
    offset = 0.0
    for index, segment in enumerate(segments):
        mask = samples.segment == index
        if np.any(mask):
            t[mask] = t[mask] - t[mask][0] + offset
            offset = float(t[mask][-1]) + float(segment.dt)
    return {
        "t": t,
        "dt": float(segments[-1].dt),
        "measured": samples.tau,
        "predicted": predicted,
        "prior": prior,
        "truth": truth,
    }


def _pool(parts: Sequence[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    offset = 0.0
    times = []
    for p in parts:
        times.append(p["t"] - p["t"][0] + offset)
        offset = float(times[-1][-1]) + p["dt"]
    out["t"] = np.concatenate(times)
    for key in ("measured", "predicted", "prior"):
        out[key] = np.concatenate([p[key] for p in parts])
    truths = [p["truth"] for p in parts]
    out["truth"] = None if any(t is None for t in truths) else np.concatenate(truths)
    return out


def _torque_fit(label: str, sources: Sequence[str], names: Sequence[str], s: dict) -> TorqueFit:
    return torque_fit(
        label, sources, names, s["measured"], s["predicted"], prior=s["prior"], truth=s["truth"]
    )


def _plotted(s: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return s["t"], s["measured"], s["predicted"]


def _friction_pairs(result: Any, param: Any, n: int) -> np.ndarray | None:
    """Identified (viscous, Coulomb) per joint for the URDF, NaN where not identified."""
    if not (param.viscous or param.coulomb):
        return None
    table = np.full((n, 2), np.nan)
    names = result.names
    for j, joint in enumerate(param.joint_names):
        if param.viscous:
            table[j, 0] = result.theta[names.index(f"{joint}.fv")]
        if param.coulomb:
            table[j, 1] = result.theta[names.index(f"{joint}.fc")]
    return table


def _plot(
    directory: Path,
    report: IdentificationReport,
    series: Mapping[str, tuple[np.ndarray, ...]],
) -> list[str]:
    from dynid.plots.identification import plot_parameters, plot_torque_fit

    directory.mkdir(exist_ok=True)
    r = report.result
    paths = []
    fit_path = directory / "torque_fit.png"
    plot_torque_fit(
        dict(series),
        report.joint_names,
        path=fit_path,
        title="measured (filtered) and predicted torques, identified model",
    )
    paths.append(str(fit_path))
    base = r.extra.get("base")
    par_path = directory / "parameters.png"
    if r.beta is not None and base is not None:
        plot_parameters(
            [f"β{i + 1}" for i in range(r.rank)],
            r.beta,
            reference=base.from_standard(r.prior),
            std=r.beta_std,
            path=par_path,
            title="base parameters: identified ± 2σ (points) and input URDF (dashed); "
            "β expressions in the report",
        )
    else:
        plot_parameters(
            r.names, r.theta, reference=r.prior, std=r.std, units=r.units, path=par_path
        )
    paths.append(str(par_path))
    return paths


@serial_blas
def identify_robot(
    urdf: Any,
    logs: Any,
    *,
    out: str | os.PathLike[str] | None = None,
    report: str | os.PathLike[str] | None = None,
    validate: Sequence[Any] = (),
    friction: str = "none",
    armature: bool = False,
    filter: Any = "auto",
    estimator: str = "consistent",
    lock: Mapping[str, float] | None = None,
    joint_map: Mapping[str, str] | None = None,
    topic: str | None = "/joint_states",
    max_gap: float = 1.5,
    plots: str | os.PathLike[str] | None = None,
    progress: bool = False,
    max_samples: int | None = None,
) -> IdentificationReport:
    """Identify a robot's dynamic parameters from logs; optionally write the identified URDF.

    Args:
        urdf: the robot: a URDF file, ``"arm4"``, an example-robot-data name (``"ur5"``), or a
            loaded :class:`dynid.Robot` (then ``lock`` is the robot's own).
        logs: training logs: file paths (CSV, NPZ, ROS bags) or :class:`dynid.Log` objects, one
            or a sequence. Each is filtered on its own (never across a boundary or a gap).
        out: write the identified URDF there (a copy of the input with the identified
            ``<inertial>`` of every moving link and, with ``friction``, ``<dynamics damping
            friction>``). Must not be an input.
        report: write the JSON report there.
        validate: held-out logs: the identified model predicts their torques, filtered with the
            same filter (the honest test of the model).
        friction: ``"none"``, ``"viscous"``, ``"coulomb"`` or ``"viscous+coulomb"`` per joint.
        armature: identify the rotor inertia of every joint too (reported; a URDF has no field
            for it).
        filter: ``"auto"`` (the regressive filter's half-width and order chosen by rehearsing
            the identification on a synthetic copy of the logs), a spec such as
            ``"harris:80:4"``, ``"rectangular:M:n"``, ``"butterworth:HZ"``, ``"finite"``, or a
            derivative estimator object.
        estimator: ``"consistent"`` (default: physically consistent standard parameters, every
            body a realisable rigid body), ``"ols"`` or ``"wls"`` (unconstrained base
            parameters; the URDF is then written only if the standard parameters happen to be
            physical).
        lock: joints to remove from the model, locked at the given positions [rad] (gripper
            fingers the logs do not contain).
        joint_map: log joint name → URDF joint name.
        topic: ROS bags: the ``sensor_msgs/JointState`` topic (``None``: the only one).
        max_gap: steps longer than ``max_gap`` sampling periods split a log into segments.
        plots: write ``torque_fit.png`` (training and validation) and ``parameters.png``
            (identified base parameters ± 2σ against the input URDF's) into this directory.
        progress: show a progress bar on stderr (only if it is a terminal).
        max_samples: cap on the samples used after decimation (default: the engine's).

    Returns:
        The :class:`~dynid.report.IdentificationReport` (``.result`` is the engine's
        :class:`~dynid.identify.result.IdentificationResult`).

    Raises:
        InputError: every bad input (missing or malformed files, joints that do not match, bad
            time stamps, NaN/Inf, a log shorter than the filter, an output equal to an input),
            as a subclass naming the file. Nothing is written then.
        IdentificationError: an estimate that cannot be written as a URDF (``ols``/``wls``
            estimates that are not physical; a locked subtree heavier than the body carrying
            it). The report and plots are written all the same; the exception's ``report``
            attribute holds the :class:`~dynid.report.IdentificationReport`.
    """
    from dynid.identify.engine import MAX_SAMPLES, identify
    from dynid.logs import Log, prepare_logs
    from dynid.parametrization import StandardInertial
    from dynid.robot import Robot, load_robot

    t_start = time.perf_counter()
    if estimator not in ESTIMATORS:
        raise InputError(f"estimator must be one of {', '.join(ESTIMATORS)}, not {estimator!r}")
    if friction not in FRICTION_MODELS:
        raise InputError(f"friction must be one of {', '.join(FRICTION_MODELS)}, not {friction!r}")
    if not (np.isfinite(max_gap) and max_gap > 1.0):
        raise InputError(f"max_gap must be a number of sampling periods above 1, not {max_gap}")
    train_items = [logs] if isinstance(logs, (str, os.PathLike, Log)) else list(logs)
    if not train_items:
        raise InputError("no training logs given")
    val_items = [validate] if isinstance(validate, (str, os.PathLike, Log)) else list(validate)
    inputs = _paths(train_items) + _paths(val_items)
    urdf_file = None if isinstance(urdf, Robot) else os.fspath(urdf)
    if urdf_file is not None and Path(urdf_file).exists():
        protected_urdf: str | None = urdf_file
    else:
        protected_urdf = None
    _check_outputs(out, report, plots, inputs, protected_urdf)
    for item in inputs:
        if not Path(item).exists():
            raise InputError(f"{item}: no such log file", file=item)

    steps = _Steps(5 + len(train_items) + len(val_items) + int(bool(val_items)), progress)
    try:
        with steps.step("loading the URDF"):
            robot = urdf if isinstance(urdf, Robot) else load_robot(urdf, lock=dict(lock or {}))
        urdf_path = None if robot.urdf_path is None else str(robot.urdf_path)
        if out is not None and urdf_path is not None:
            _check_outputs(out, report, plots, inputs, urdf_path)
        raw_train = []
        for item in train_items:
            with steps.step(f"reading {_source(item)}"):
                raw_train.extend(_read_all([item], topic))
        raw_val = []
        for item in val_items:
            with steps.step(f"reading {_source(item)}"):
                raw_val.extend(_read_all([item], topic))
        with steps.step("preparing the logs"):
            common = {"joint_map": joint_map, "lock": robot.locked, "max_gap": max_gap}
            first = prepare_logs(raw_train, robot, **common)
            if raw_val:
                # Joints, values and stamps of held-out logs are checked now, not after the
                # identification.
                prepare_logs(raw_val, robot, dt=first.dt, **common)
            if isinstance(filter, str) and filter.strip().lower() == "auto":
                est: Any = "auto"
                window = _auto_window(first.dt)
            elif isinstance(filter, str):
                from dynid.filters.spec import parse_filter

                est = parse_filter(filter, dt=first.dt)
                window = _window(est, first.dt)
            else:
                est = filter
                window = _window(est, first.dt)
            prepared = prepare_logs(raw_train, robot, min_samples=max(window, 2), **common)
        param = StandardInertial(robot, armature=armature, friction=friction)
        with (
            steps.step(
                "identifying (automatic filter choice)" if isinstance(est, str) else "identifying"
            ),
            warnings.catch_warnings(),
        ):
            # The report lists the identifiability warnings (result.warnings); don't repeat them.
            warnings.simplefilter("ignore", IdentifiabilityWarning)
            try:
                result = identify(
                    robot,
                    list(prepared),
                    parametrization=param,
                    estimator=est,
                    method=estimator,
                    max_samples=MAX_SAMPLES if max_samples is None else max_samples,
                )
            except ValueError as err:
                if isinstance(err, InputError):
                    raise
                # The engine's own ValueErrors (e.g. no candidate filter fits) are about the
                # data, not a bug worth a traceback.
                names = ", ".join(_source(i) for i in train_items)
                raise SignalError(f"{names}: cannot identify: {err}") from err
        names = tuple(robot.joint_names)
        with steps.step("predicting the training torques"):
            train_series = _series(robot, result, list(prepared))
            training = _torque_fit(
                "training", [_source(i) for i in train_items], names, train_series
            )
        validation: list[TorqueFit] = []
        series = {"training": _plotted(train_series)}
        val_notes: list[str] = []
        total = None
        if raw_val:
            with steps.step("validating"):
                chosen = result.extra["filter"]
                parts = []
                for raw in raw_val:
                    prep = prepare_logs(
                        [raw],
                        robot,
                        dt=prepared.dt,
                        min_samples=_window(chosen, prepared.dt),
                        **common,
                    )
                    val_notes.extend(prep.notes)
                    part = _series(robot, result, list(prep))
                    parts.append(part)
                    validation.append(_torque_fit("validation", [_source(raw)], names, part))
                pooled = _pool(parts)
                total = _torque_fit("validation", [_source(i) for i in val_items], names, pooled)
                series["validation"] = _plotted(pooled)
        notes = list(result.warnings)
        if armature:
            notes.append(
                "armature identified (see the report's parameters) but not written: a URDF has no "
                "field for rotor inertia"
            )
        outputs: dict[str, Any] = {}
        if out is not None:
            outputs["urdf"] = os.fspath(out)
        if report is not None:
            outputs["report"] = os.fspath(report)
        rep = IdentificationReport(
            result=result,
            urdf=urdf_path,
            joint_names=tuple(robot.joint_names),
            locked=dict(robot.locked),
            logs=tuple(_source(i) for i in train_items),
            training=training,
            validation=tuple(validation),
            validation_total=total,
            notes=tuple(dict.fromkeys([*prepared.notes, *val_notes])),
            warnings=tuple(notes),
            outputs=outputs,
        )
        refused: IdentificationError | None = None
        with steps.step("writing"):
            if out is not None:
                try:
                    _write_urdf(out, robot, rep, param, inputs, estimator)
                except IdentificationError as err:
                    # The estimate is valid, only not as a URDF: keep the report and plots.
                    refused = err
                    del outputs["urdf"]
                    rep = replace(rep, warnings=(*rep.warnings, str(err)))
            if plots is not None:
                outputs["plots"] = _plot(Path(plots), rep, series)
            rep = replace(rep, outputs=outputs, seconds=time.perf_counter() - t_start)
            if report is not None:
                rep.write_json(report)
    finally:
        steps.close()
    if refused is not None:
        refused.report = rep  # type: ignore[attr-defined]
        raise refused
    return rep


def _write_urdf(
    out: Any,
    robot: Any,
    rep: IdentificationReport,
    param: Any,
    inputs: Sequence[str],
    estimator: str,
) -> None:
    from dynid.urdf_writer import write_identified_urdf

    if robot.urdf_path is None:
        raise InputError(f"{out}: the robot was not loaded from a URDF file, so none is written")
    try:
        write_identified_urdf(
            robot.urdf_path,
            out,
            robot,
            rep.body_parameters,
            friction=_friction_pairs(rep.result, param, len(robot.joint_names)),
            protect=inputs,
        )
    except ModelError as err:
        what = str(err).split("; pass allow_nonphysical")[0]
        if estimator != "consistent":
            raise IdentificationError(
                f"{out}: not written: the {estimator} estimate is not physical ({what}); use the "
                "default --estimator consistent for a URDF"
            ) from err
        if robot.locked:
            # The writer keeps the locked links' inertials and subtracts them from the identified
            # body that carries them; the consistent estimate constrains the whole body only.
            raise IdentificationError(
                f"{out}: not written: {what}, after subtracting the inertials of the locked "
                f"links ({', '.join(robot.locked)}) that the URDF keeps; log those joints and "
                "identify them instead of locking them, or correct their inertials"
            ) from err
        raise
