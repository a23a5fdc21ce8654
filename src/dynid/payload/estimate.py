r"""Identify a payload from logs of a robot carrying it, the robot's model known.

The logs' torques, less what the known robot needs for the same motion, are the payload's:

.. math:: \tau^f - \tau_{robot}(q^f, \dot q^f, \ddot q^f) = Y_P(q^f, \dot q^f, \ddot q^f)\,\pi_P,

with the filtered samples of :func:`dynid.identification.filter_logs` (positions through outputs
0..2 of the derivative filter, torques through output 0, eq. 26), :math:`\tau_{robot}` of
:mod:`dynid.payload.known` (the rigid bodies and joint terms held fixed: friction is kept from
the robot's identification, not refitted) and :math:`Y_P` the 10 columns of the payload link's
body in the joint-torque regressor (:mod:`dynid.payload.frame`). The steps:

1. **least squares** of :math:`\pi_P`, ordinary then weighted by each joint's residual
   (Gautier's weights, :func:`dynid.identification.linear.joint_weights`);
2. **excitation check**: the mass and centre of mass must be determined (every direction of
   them identified, relative mass error and COM error within :data:`MAX_MASS_STD` and
   :data:`MAX_COM_STD` at one standard error), else the logs do not move the payload enough and
   nothing is returned; an inertia that is poorly determined is a warning;
3. **physical consistency**: if the estimate is no rigid body (its pseudo-inertia not positive
   definite), the closest physical one by the single-body log-Cholesky fit
   (:func:`dynid.identification.consistent.fit_consistent_reduced`);
4. with load-dependent friction among the joint terms, the load is the rigid-body torque of the
   robot *and* the payload: one refit with the first estimate's load (as the engine does);
5. the result in the link's frame: mass, centre of mass, inertia about the centre of mass, with
   standard errors, and the torque fits with and without the payload.

The derivative filter is given (a spec) or chosen automatically on the loaded logs, by the
rehearsal of :func:`dynid.identification.choose_filter` for identifying the whole robot from them.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from dynid._util.threads import serial_blas
from dynid.exceptions import InputError, SignalError
from dynid.filters.base import DerivativeFilter
from dynid.identification.autofilter import choose_filter
from dynid.identification.consistent import (
    ConsistentSolver,
    fit_consistent_reduced,
    nearest_consistent,
)
from dynid.identification.engine import resolve_filter
from dynid.identification.fitting import MAX_SAMPLES
from dynid.identification.linear import LinearFit, fit_reduced, joint_weights
from dynid.identification.reduced import ReducedData
from dynid.identification.regressor import joint_torque_regressor
from dynid.identification.result import FilterSelection
from dynid.identification.samples import Samples, auto_stride, filter_logs, usable_segments
from dynid.logs import (
    Log,
    LogItem,
    LogOptions,
    PreparedLogs,
    as_log,
    log_items,
    log_source,
    prepare_with,
)
from dynid.model.parametrization import StandardInertial
from dynid.model.robot import Robot, load_robot
from dynid.payload.frame import PayloadFrame, payload_frame, rigid_body
from dynid.payload.known import KnownRobot, known_robot
from dynid.payload.result import PayloadResult
from dynid.workflow.report import TorqueFit, torque_fit

__all__ = ["MAX_COM_STD", "MAX_MASS_STD", "identify_payload"]

#: The logs must determine the mass within this relative standard error ...
MAX_MASS_STD = 0.02
#: ... and the centre of mass within this standard error (largest axis) [m].
MAX_COM_STD = 0.005
#: An inertia whose standard errors exceed this share of its largest principal moment is
#: reported as poorly determined (a warning: the mass and COM are still good).
POOR_INERTIA = 0.5
#: Pseudo-inertias whose smallest eigenvalue is below this share of the largest are no rigid
#: body for the purpose of step 3 (rounding of a point mass is not a reason to constrain).
CONSISTENT = 1e-12
#: The prior of the inertia in directions the logs do not excite: a solid sphere of this
#: radius [m] at the estimated COM, each element with a standard deviation of m·PRIOR_SIZE².
PRIOR_RADIUS = 0.05
PRIOR_SIZE = 0.1
#: Samples per regressor chunk.
CHUNK = 4096


@dataclass(frozen=True)
class _Along:
    """The payload's regressor and the known robot's rigid-body torque along filtered samples."""

    y: np.ndarray  # (K, n, 10) the payload body's columns
    rigid: np.ndarray  # (K, n) [N·m] the robot's rigid-body torque
    samples: Samples
    truth: np.ndarray | None  # (K, n) [N·m] filtered noise-free torques (simulated logs)

    @classmethod
    def of(
        cls,
        robot: Robot,
        known: KnownRobot,
        frame: PayloadFrame,
        samples: Samples,
        truth: np.ndarray | None,
    ) -> _Along:
        model = robot.model
        data = model.createData()
        k, n = samples.q.shape
        y = np.empty((k, n, 10))
        rigid = np.empty((k, n))
        for a in range(0, k, CHUNK):
            sl = slice(a, a + CHUNK)
            full = joint_torque_regressor(
                model, data, samples.q[sl], samples.dq[sl], samples.ddq[sl]
            )
            y[sl] = full[:, :, frame.columns]
            rigid[sl] = full @ known.rigid
        return cls(y=y, rigid=rigid, samples=samples, truth=truth)

    def robot_torque(self, known: KnownRobot, payload: np.ndarray | None = None) -> np.ndarray:
        """The known robot's torque (K, n) [N·m]; ``payload`` loads its load-dependent terms."""
        load = self.rigid if payload is None else self.rigid + self.y @ payload
        return self.rigid + known.joint_torque(self.samples.dq, self.samples.ddq, load=load)


def _samples(
    segments: Sequence[Log], est: DerivativeFilter, max_samples: int | None
) -> tuple[Samples, np.ndarray | None, list[str]]:
    """Filtered samples of the usable segments, their filtered noise-free torques if simulated."""
    kept, notes = usable_segments(segments, est)
    stride = auto_stride(est)
    if max_samples is not None:
        total = sum(s.n_samples for s in kept)
        stride = max(stride, -(-total // max_samples))
    samples = filter_logs(kept, est, stride=stride)
    truth = None
    if all(s.tau_true is not None for s in kept):
        truth = filter_logs([replace(s, tau=s.tau_true) for s in kept], est, stride=stride).tau
    return samples, truth, notes


def _consistent(pi: np.ndarray) -> bool:

    ev = np.linalg.eigvalsh(pin.PseudoInertia.FromDynamicParameters(pi).toMatrix())
    return bool(ev[0] > CONSISTENT * max(ev[-1], 1e-300))


@dataclass(frozen=True)
class _Estimate:
    """The payload's parameters (joint frame) and what the data say of them."""

    pi: np.ndarray  # (10,) the estimate
    fit: LinearFit  # the weighted least squares of the data alone (its covariance)
    constrained: bool  # whether the physical-consistency constraint was active
    com_std: np.ndarray  # (3,) [m] in the link's frame
    inertia_std: np.ndarray  # (3, 3) [kg·m²] in the link's frame


def _prior(pi: np.ndarray) -> np.ndarray:
    """A solid sphere of radius :data:`PRIOR_RADIUS` with the mass and COM of ``pi``."""
    m = float(pi[0])
    inertia = 0.4 * m * PRIOR_RADIUS**2 * np.eye(3)
    return np.asarray(pin.Inertia(m, pi[1:4] / m, inertia).toDynamicParameters(), dtype=float)


def _estimate(data: ReducedData, frame: PayloadFrame, sources: Sequence[str]) -> _Estimate:
    """Steps 1-3 of the module docstring: least squares, excitation check, consistency."""
    ols = fit_reduced(data)
    weights = joint_weights(rms=ols.residual_rms)
    wls = fit_reduced(data, weights=weights)
    _check_excitation(wls, frame, sources)
    m = float(wls.beta[0])
    # Standard errors of the COM and the inertia about it, in the link's frame (first order).
    _, _, _, jac = rigid_body(frame, wls.beta)
    # The COM depends on the mass and first moment only: an inertia direction the logs do not
    # excite at all (infinite variance) leaves it determined.
    com_std = _propagate(wls.cov[:4, :4], jac[:3, :4])
    inertia_std = _propagate(wls.cov, jac[3:]).reshape(3, 3)
    if float(np.max(com_std)) > MAX_COM_STD:
        raise SignalError(
            f"{', '.join(sources)}: the logs do not determine the centre of mass of the payload "
            f"on {frame.link}: standard errors {', '.join(f'{1e3 * s:.3g}' for s in com_std)} mm "
            f"(needs {1e3 * MAX_COM_STD:.3g} mm or better); record the robot carrying it "
            f"through a motion that turns {frame.link} in every direction (e.g. `dynid excite`)"
        )
    # Inertia directions the logs barely excite would take any value (the least-squares
    # solution in them is noise, 1e9 kg·m² seen with one joint moving): a weak prior, a solid
    # sphere at the estimated COM with a standard deviation of m·PRIOR_SIZE² per element,
    # holds them. Excited directions move by (their std / the prior's)² of their distance from
    # the prior: on the UR5 of tests/test_payload.py the inertia moved by 6e-5 (relative), the
    # mass and COM by 1e-9.
    a, b = data.stacked(weights)
    prior = _prior(wls.beta)
    scale = 1.0 / (m * PRIOR_SIZE**2)
    rows = np.zeros((6, 10))
    rows[:, 4:] = scale * np.eye(6)
    pi = np.linalg.lstsq(np.vstack([a, rows]), np.r_[b, scale * prior[4:]], rcond=None)[0]
    constrained = not _consistent(pi)
    if constrained:
        target = float(np.sum(data.residual_ss(wls.beta) * weights**2))
        start = nearest_consistent(pi)
        solver = ConsistentSolver(target=target)
        pi = fit_consistent_reduced(data, 1, prior, weights=weights, start=start, solver=solver).pi
    return _Estimate(pi, wls, constrained, com_std, inertia_std)


def _check_excitation(fit: LinearFit, frame: PayloadFrame, sources: Sequence[str]) -> None:
    """Refuse logs that do not determine the payload's mass (the COM is checked later)."""
    logs = ", ".join(sources)
    hint = (
        "record the robot carrying the payload through a motion that turns and accelerates "
        f"{frame.link} (e.g. `dynid excite`), with every joint up to {frame.joint} moving"
    )
    if np.any(fit.unidentified[:4]):
        raise SignalError(
            f"{logs}: the logs do not move the payload on {frame.link} enough to tell its mass "
            f"and centre of mass (some of their directions are not excited at all); {hint}"
        )
    m = float(fit.beta[0])
    sd = float(np.sqrt(max(fit.cov[0, 0], 0.0)))
    if not m > 0 or sd > MAX_MASS_STD * m:
        raise SignalError(
            f"{logs}: the logs do not determine a payload on {frame.link}: mass {m:.4g} ± "
            f"{sd:.2g} kg (one standard error; needs {100 * MAX_MASS_STD:.0f} % or better); "
            f"check --link, or {hint}"
        )


def _warnings(found: _Estimate, inertia: np.ndarray, frame: PayloadFrame) -> list[str]:
    """A poorly determined inertia, an estimate on the physical-consistency bound."""
    out = []
    largest = float(np.max(np.linalg.eigvalsh(inertia)))
    worst = float(np.max(found.inertia_std))
    if worst > POOR_INERTIA * max(largest, 1e-300):
        how = (
            f"standard errors up to {worst:.2g} kg·m², its largest principal moment "
            f"{largest:.2g} kg·m²"
            if worst < 1e3 * largest
            else "the logs hardly excite some of its directions"
        )
        out.append(
            f"the payload's inertia is poorly determined ({how}; directions the logs do not "
            f"excite stay near a solid sphere of {100 * PRIOR_RADIUS:.0f} cm radius): its mass "
            f"and centre of mass are good; a motion with faster rotations of {frame.link} in "
            "every direction would determine it"
        )
    if found.constrained:
        out.append(
            "the least-squares estimate was no rigid body: the payload given is the closest "
            "physical one (on the physical-consistency bound)"
        )
    return out


def _propagate(cov: np.ndarray, jac: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(cov)):
        return np.full(jac.shape[0], np.inf)
    return np.sqrt(np.maximum(np.diag(jac @ cov @ jac.T), 0.0))


def _fit(
    label: str,
    sources: Sequence[str],
    joints: Sequence[str],
    along: _Along,
    known: KnownRobot,
    payload: np.ndarray,
) -> TorqueFit:
    """Torque fit with the payload; the ``prior`` is the robot without it.

    With load-dependent friction the robot's own terms carry the payload's load as well: the
    prediction with the payload includes that, the one without does not.
    """
    predicted = along.robot_torque(known, payload) + along.y @ payload
    return torque_fit(
        label,
        sources,
        joints,
        along.samples.tau,
        predicted,
        prior=along.robot_torque(known),
        truth=along.truth,
    )


@serial_blas
def identify_payload(
    robot: str | os.PathLike[str] | Robot,
    logs: LogItem | Sequence[LogItem],
    link: str,
    *,
    validate: LogItem | Sequence[LogItem] = (),
    filter: str | DerivativeFilter = "auto",
    robot_report: str | os.PathLike[str] | Mapping[str, object] | None = None,
    inputs: LogOptions | None = None,
    max_samples: int | None = MAX_SAMPLES,
) -> PayloadResult:
    """Identify the payload fixed to ``link`` from logs of the robot carrying it.

    Args:
        robot: the robot *without* the payload, its model known (e.g. identified before by
            ``dynid identify``, whose model file holds every identified joint term): a URDF or
            MJCF file, an example-robot-data name, or a :class:`dynid.Robot` (e.g. with locked
            joints, ``load_robot(path, lock=...)``). Its rigid bodies and joint terms are held
            fixed.
        logs: training logs of the robot carrying the payload: file paths (CSV, NPZ, ROS bags)
            or :class:`dynid.Log` objects.
        link: the link the payload is fixed to (a URDF link name; the COM and inertia are given
            in its frame).
        validate: held-out logs of the loaded robot: the torque fit with and without the payload.
        filter: ``"auto"`` (default: chosen by rehearsing the identification on a synthetic
            copy of the logs) or a spec such as ``"harris:80:4"``, or a derivative filter.
        robot_report: the JSON report of the robot's identification (``dynid identify
            --report``): its joint terms override the model file's.
        inputs: how the logs are read and prepared (:class:`dynid.logs.LogOptions`).
        max_samples: cap on the samples fitted after decimation.

    Returns:
        The :class:`~dynid.payload.PayloadResult`.

    Raises:
        InputError: bad input: unknown link (the message lists the links), a link no joint
            moves, missing or malformed logs or report, logs that do not move the payload enough
            to determine its mass and centre of mass (:class:`~dynid.exceptions.SignalError`).
    """
    t0 = time.perf_counter()
    train_items, held_items = log_items(logs), log_items(validate)
    if not train_items:
        raise InputError("no training logs given")
    model_robot = robot if isinstance(robot, Robot) else load_robot(robot)
    frame = payload_frame(model_robot, link)
    known = known_robot(model_robot, robot_report)
    train, held = _prepared(model_robot, train_items, held_items, inputs or LogOptions())
    segments = [s.select(model_robot.joint_names) for s in train]
    est = resolve_filter(filter, train.dt)
    selection: FilterSelection | None = None
    if est is None:
        param = StandardInertial(model_robot, terms=known.terms)
        start = np.concatenate([known.rigid, known.values])
        est, selection = choose_filter(model_robot, segments, param, start=start)
    samples, truth, notes = _samples(segments, est, max_samples)
    if samples.n_samples < 2:
        raise SignalError("too few samples left after trimming the filter's edges")
    along = _Along.of(model_robot, known, frame, samples, truth)
    tau_robot = along.robot_torque(known)
    data = ReducedData.from_arrays(along.y, samples.tau - tau_robot)
    sources = [log_source(i) for i in train_items]
    found = _estimate(data, frame, sources)
    if known.terms.needs_load:
        # The load of load-dependent friction is the rigid-body torque with the payload.
        tau_robot = along.robot_torque(known, found.pi)
        data = ReducedData.from_arrays(along.y, samples.tau - tau_robot)
        found = _estimate(data, frame, sources)
    joints = tuple(model_robot.joint_names)
    training = _fit("training", sources, joints, along, known, found.pi)
    validation = None
    if held:
        parts = []
        for prepared in held:
            segs = [s.select(joints) for s in prepared]
            held_samples, held_truth, held_notes = _samples(segs, est, None)
            notes.extend(held_notes)
            parts.append(_Along.of(model_robot, known, frame, held_samples, held_truth))
        sources_held = [log_source(i) for i in held_items]
        validation = _fit("validation", sources_held, joints, _pool(parts), known, found.pi)
    notes = [*train.notes, *(n for h in held for n in h.notes), *notes]
    mass, com, inertia, _ = rigid_body(frame, found.pi)
    std10 = np.sqrt(np.maximum(np.diag(found.fit.cov), 0.0))
    return PayloadResult(
        link=frame.link,
        joint=frame.joint,
        mass=mass,
        com=com,
        inertia=inertia,
        mass_std=float(std10[0]),
        com_std=found.com_std,
        inertia_std=found.inertia_std,
        parameters=np.asarray(found.pi, dtype=float),
        parameters_std=std10,
        constrained=found.constrained,
        filter=est.name,
        filter_selection=selection,
        n_samples=samples.n_samples,
        condition_number=found.fit.condition_number,
        training=training,
        validation=validation,
        known=known,
        urdf=None if model_robot.model_path is None else str(model_robot.model_path),
        logs=tuple(sources),
        validate=tuple(log_source(i) for i in held_items),
        warnings=(*known.warnings, *_warnings(found, inertia, frame)),
        notes=tuple(dict.fromkeys(notes)),
        seconds=time.perf_counter() - t0,
    )


def _prepared(
    robot: Robot,
    train_items: Sequence[LogItem],
    held_items: Sequence[LogItem],
    inputs: LogOptions,
) -> tuple[PreparedLogs, list[PreparedLogs]]:
    """The training and held-out logs read and prepared onto the robot."""
    reader = inputs.reader
    train = prepare_with([as_log(i, reader) for i in train_items], robot, inputs)
    held = [prepare_with([as_log(i, reader)], robot, inputs, dt=train.dt) for i in held_items]
    return train, held


def _pool(parts: Sequence[_Along]) -> _Along:
    """The samples of several held-out logs, stacked."""
    fields = ("q", "dq", "ddq", "tau", "segment", "t")
    samples = Samples(*(np.concatenate([getattr(p.samples, f) for p in parts]) for f in fields))
    truths = [p.truth for p in parts]
    return _Along(
        y=np.concatenate([p.y for p in parts]),
        rigid=np.concatenate([p.rigid for p in parts]),
        samples=samples,
        truth=None if any(t is None for t in truths) else np.concatenate(truths),  # type: ignore[arg-type]
    )
