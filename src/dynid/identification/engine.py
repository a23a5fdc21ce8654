r"""Inverse-model identification (the paper's eq. 25 in discrete form): the front door.

:func:`identify` checks the logs against the robot, resolves the derivative filter once — an
filter object, a spec string (``"harris:80:4"``, :mod:`dynid.filters.spec`) or ``"auto"``,
the automatic choice of :mod:`dynid.identification.autofilter` — and hands everything to
:func:`dynid.identification.fitting.fit`, which knows nothing of how the filter was chosen.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from dynid._util.threads import serial_blas
from dynid.dynamics.terms import JointTerms
from dynid.exceptions import InputError
from dynid.filters.base import DerivativeFilter
from dynid.filters.regression import RegressionFilter
from dynid.filters.spec import is_auto, parse_filter
from dynid.identification.autofilter import PILOT_SECONDS, choose_filter, smallest_half_width
from dynid.identification.fitting import LINEAR_METHODS, MAX_SAMPLES, FitOptions, fit
from dynid.identification.predict import predict_at, predict_torques
from dynid.identification.result import FilterSelection, IdentificationResult
from dynid.identification.select import TermSelection, select_joint_terms
from dynid.identification.structure import LinearStructure
from dynid.logs.base import Log
from dynid.model.parametrization import Parametrization, StandardInertial
from dynid.model.robot import Robot

__all__ = [
    "LINEAR_METHODS",
    "MAX_SAMPLES",
    "identify",
    "predict_at",
    "predict_torques",
    "resolve_filter",
]


def _as_logs(robot: Robot, logs: Log | Sequence[Log]) -> list[Log]:
    """The logs with the robot's joints, in its order (``Log.select`` names missing joints)."""
    items = [logs] if isinstance(logs, Log) else list(logs)
    if not items:
        raise InputError("no logs given")
    return [log.select(robot.joint_names) for log in items]


def resolve_filter(filter: str | DerivativeFilter, dt: float) -> DerivativeFilter | None:
    """The derivative filter ``filter`` names at period ``dt`` [s]; ``None`` for ``"auto"``.

    Spec strings follow :func:`dynid.filters.spec.parse_filter` (case and surrounding blanks do
    not matter, ``" Auto "`` is ``"auto"``).

    Raises:
        FilterConfigError: a malformed spec.
        InputError: something that is neither a spec nor a derivative filter.
    """
    if isinstance(filter, str):
        return None if is_auto(filter) else parse_filter(filter, dt=dt)
    if isinstance(filter, DerivativeFilter):
        return filter
    raise InputError(
        f"filter must be a filter spec, 'auto' or a derivative filter, not {type(filter).__name__}"
    )


def _parametrization(
    robot: Robot,
    segments: Sequence[Log],
    terms: str | JointTerms | None,
    parametrization: Parametrization | None,
    prior: np.ndarray | None,
    options: FitOptions,
) -> tuple[Parametrization, TermSelection | None]:
    """The parametrization of ``identify``: given, or standard inertial with the joint terms."""
    if terms is not None and parametrization is not None:
        raise InputError("give a parametrization or joint terms, not both")
    if isinstance(terms, str):
        if terms != "auto":
            raise InputError(
                f"terms must be 'auto' or dynid.dynamics.terms.JointTerms, not {terms!r}"
            )
        dt = segments[0].dt
        pilot = RegressionFilter(max(round(PILOT_SECONDS / dt), smallest_half_width(4)), 4, dt=dt)
        rigid = StandardInertial(robot).from_model(robot.model)
        chosen = select_joint_terms(
            robot,
            segments,
            pilot,
            trim_edges=options.trim_edges,
            prior=rigid if prior is None else prior,
        )
        return StandardInertial(robot, terms=chosen.terms), chosen
    if terms is not None:
        if terms.needs_load and terms.load_reference is None:
            # The load terms' first reference is the input model's rigid body (refitted later).
            terms = terms.with_load_reference(StandardInertial(robot).from_model(robot.model))
        return StandardInertial(robot, terms=terms), None
    return (parametrization if parametrization is not None else StandardInertial(robot)), None


@serial_blas
def identify(
    robot: Robot,
    logs: Log | Sequence[Log],
    *,
    filter: str | DerivativeFilter = "auto",
    method: str | None = None,
    terms: str | JointTerms | None = None,
    parametrization: Parametrization | None = None,
    prior: np.ndarray | None = None,
    options: FitOptions = FitOptions(),  # noqa: B008 - frozen
) -> IdentificationResult:
    """Identify the parameters of ``robot`` from ``logs``.

    Args:
        robot: the robot; its current model is the prior / starting point and is not modified.
        logs: one or more logs (segments) at uniform sampling periods, joints named as the robot's.
        filter: a derivative filter (``RegressionFilter`` or a baseline), a spec string
            (``"harris:80:4"``, ``"finite"``, ...), or ``"auto"`` to choose the regressive filter's
            half-width and order from the data
            (:func:`dynid.identification.autofilter.choose_filter`).
        method: ``"consistent"`` (default), ``"ols"`` or ``"wls"`` for linear parametrizations;
            nonlinear ones always use bounded nonlinear least squares (``"nls"``).
        terms: joint terms of the default parametrization (standard inertial parameters):
            ``"auto"`` chooses each joint's terms from the data
            (:func:`dynid.identification.select.select_joint_terms`, with a pilot filter), a
            :class:`dynid.dynamics.terms.JointTerms` fixes them; ``None`` (default): the rigid body
            only. Not with ``parametrization``.
        parametrization: a :class:`dynid.model.parametrization.Parametrization`; default standard
            inertial parameters of every body
            (:class:`~dynid.model.parametrization.StandardInertial`).
        prior: the input model's parameters (default: read from ``robot.model``).
        options: sampling and solver settings (:class:`~dynid.identification.fitting.FitOptions`).
    """
    trim_edges, start, truth = options.trim_edges, options.start, options.truth
    t0 = time.perf_counter()
    segments = _as_logs(robot, logs)
    param, chosen_terms = _parametrization(robot, segments, terms, parametrization, prior, options)
    pi0 = np.asarray(param.from_model(robot.model) if prior is None else prior, dtype=float)
    structure = LinearStructure.of(robot.model, param) if param.linear else None
    selection: FilterSelection | None = None
    est: DerivativeFilter | None = None
    if not truth:
        est = resolve_filter(filter, segments[0].dt)
        if est is None:
            est, selection = choose_filter(
                robot,
                segments,
                param,
                start=np.asarray(pi0 if start is None else start, dtype=float),
                trim_edges=trim_edges,
                structure=structure,
            )
    result = fit(
        robot,
        segments,
        param,
        est,
        method=method,
        prior=pi0,
        options=options,
        structure=structure,
        selection=selection,
        started=t0,
    )
    if isinstance(param, StandardInertial) and param.terms.needs_load:
        # The load of the load-dependent friction is the rigid-body torque: refit once with
        # the identified rigid body as its reference instead of the input model's.
        nb10 = 10 * param.nbodies
        param = StandardInertial(robot, terms=param.terms.with_load_reference(result.theta[:nb10]))
        result = fit(
            robot,
            segments,
            param,
            est,
            method=method,
            prior=pi0,
            options=options,
            selection=selection,
            started=t0,
        )
    return replace(result, term_selection=chosen_terms)
