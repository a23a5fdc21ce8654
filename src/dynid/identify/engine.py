r"""Inverse-model identification (the paper's eq. 25 in discrete form).

.. math:: \hat\theta = \arg\min_\theta \sum_k \|\tau^f_k - \hat\tau(\theta; q^f_k, \dot q^f_k,
   \ddot q^f_k)\|^2

where :math:`q^f, \dot q^f, \ddot q^f` are the derivative filter's outputs on the measured
positions and
:math:`\tau^f` is the measured torque through the same filter's output 0. No differential equation
is
solved: each evaluation is one inverse-dynamics (or regressor) pass over the samples.

Linear parametrizations (standard inertial parameters, armature, friction) are solved through the
base
parameters by OLS, WLS, or physically consistent least squares; nonlinear ones (the paper's masses
and
lengths) by bounded nonlinear least squares (see :mod:`dynid.identify.nonlinear`).
"""

from __future__ import annotations

import time
import warnings as _warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from dynid._threads import serial_blas
from dynid.exceptions import IdentifiabilityWarning, IdentificationError, InputError
from dynid.identify.base import BaseParameters, base_parameters, structural_regressor
from dynid.identify.consistent import START_FLOOR, fit_consistent
from dynid.identify.linear import fit_linear, joint_weights
from dynid.identify.regressor import joint_torque_regressor, regressor_options
from dynid.identify.result import FilterSelection, IdentificationResult
from dynid.identify.samples import Samples, auto_stride, filter_logs
from dynid.logs.base import Log
from dynid.robot import Robot

__all__ = ["LINEAR_METHODS", "identify", "predict_at", "predict_torques"]

LINEAR_METHODS = ("ols", "wls", "consistent")
# Relative standard deviation above which a base parameter is reported as poorly identified [%].
WARN_REL_STD = 25.0
# ... and whose uncertainty moves the torques by more than this share of their RMS.
WARN_TORQUE_SHARE = 1e-3
# Weighted residual ratio (consistent / unconstrained) above which a second start is tried.
CONSISTENT_RETRY = 1.01
# Default cap on the samples used after decimation (see ``identify``'s ``max_samples``).
MAX_SAMPLES = 8000
# A data column whose RMS is below this fraction of its RMS under random excitation is unexcited.
UNEXCITED = 1e-6


def _as_logs(robot: Robot, logs: Log | Sequence[Log]) -> list[Log]:
    """The logs with the robot's joints, in its order (``Log.select`` names missing joints)."""
    items = [logs] if isinstance(logs, Log) else list(logs)
    if not items:
        raise InputError("no logs given")
    return [log.select(robot.joint_names) for log in items]


def _default_parametrization(robot: Robot) -> Any:
    from dynid.parametrization import StandardInertial

    return StandardInertial(robot)


def _make_estimator(estimator: Any, dt: float) -> Any:
    if isinstance(estimator, str):
        from dynid.filters.spec import parse_filter

        return parse_filter(estimator, dt=dt)
    return estimator


@serial_blas
def identify(
    robot: Robot,
    logs: Log | Sequence[Log],
    *,
    parametrization: Any = None,
    estimator: Any = "auto",
    method: str | None = None,
    stride: int | None = None,
    max_samples: int | None = MAX_SAMPLES,
    trim_edges: bool = True,
    prior: np.ndarray | None = None,
    start: np.ndarray | None = None,
    truth: bool = False,
    prior_weight: float = 1e-3,
    max_evaluations: int | None = None,
) -> IdentificationResult:
    """Identify the parameters of ``robot`` from ``logs``.

    Args:
        robot: the robot; its current model is the prior / starting point and is not modified.
        logs: one or more logs (segments) at uniform sampling periods, joints named as the robot's.
        parametrization: a :class:`dynid.parametrization.Parametrization`; default standard inertial
            parameters of every body (:class:`~dynid.parametrization.StandardInertial`).
        estimator: a derivative estimator (``RegressionFilter`` or a baseline), a spec string
            (``"harris:80:4"``, ``"finite"``, ...), or ``"auto"`` to choose the regressive filter's
            half-width and order from the data (:func:`dynid.identify.autofilter.choose_filter`).
        method: ``"ols"``, ``"wls"`` or ``"consistent"`` (default) for linear parametrizations;
            nonlinear ones always use bounded nonlinear least squares (``"nls"``).
        stride: decimation after filtering (default: about M/8, raised so that at most
            ``max_samples`` samples are used).
        max_samples: cap on the samples used by the default stride (``None``: no cap). Filtered
            signals are smooth over the window, so a long log carries no more information per
            sample than this many; the cap bounds the regressor cost of long logs.
        trim_edges: drop the filter's one-sided edge samples of every log (default).
        prior: starting-model parameters (default: read from ``robot.model``).
        start: initial guess for nonlinear parametrizations (default: the prior).
        truth: use the simulated logs' ground truth instead of filtering (sanity checks).
        prior_weight: ε of the consistent estimator's prior term.
        max_evaluations: cap on the nonlinear solver's function evaluations (default: its own).
    """
    t0 = time.perf_counter()
    segments = _as_logs(robot, logs)
    param = parametrization if parametrization is not None else _default_parametrization(robot)
    selection: FilterSelection | None = None
    if truth:
        est = None
    elif isinstance(estimator, str) and estimator == "auto":
        from dynid.identify.autofilter import choose_filter

        pi_start = param.from_model(robot.model) if prior is None else prior
        est, selection = choose_filter(
            robot,
            segments,
            param,
            start=np.asarray(pi_start if start is None else start, dtype=float),
            trim_edges=trim_edges,
        )
    else:
        est = _make_estimator(estimator, segments[0].dt)
    if stride is None and max_samples is not None:
        total = sum(log.n_samples for log in segments)
        stride = max(1 if est is None else auto_stride(est), -(-total // max_samples))
    samples = filter_logs(segments, est, stride=stride, trim_edges=trim_edges, truth=truth)
    if samples.n_samples < 2:
        raise InputError("too few samples left after trimming the filter's edges")
    pi0 = np.asarray(param.from_model(robot.model) if prior is None else prior, dtype=float)
    if param.linear:
        method = method or "consistent"
        if method not in LINEAR_METHODS:
            raise InputError(f"method must be one of {', '.join(LINEAR_METHODS)}, got {method!r}")
        fields = _identify_linear(robot, samples, param, pi0, method, prior_weight)
    else:
        from dynid.identify.nonlinear import identify_nonlinear

        method = "nls"
        fields = identify_nonlinear(
            robot, samples, param, pi0 if start is None else start, max_nfev=max_evaluations
        )
    warnings = list(fields.pop("warnings")) + _excitation_warnings(robot, samples)
    for text in warnings:
        _warnings.warn(text, IdentifiabilityWarning, stacklevel=3)
    return IdentificationResult(
        names=tuple(param.names),
        units=tuple(param.units),
        joint_names=robot.joint_names,
        torque_rms=np.sqrt(np.mean(samples.tau**2, axis=0)),
        n_samples=samples.n_samples,
        estimator="ground truth" if est is None else est.name,
        estimator_info={"name": "ground truth"} if est is None else est.describe(),
        method=method,
        seconds=time.perf_counter() - t0,
        warnings=tuple(warnings),
        filter_selection=selection,
        prior=pi0,
        extra={"filter": est, "parametrization": param, "stride": stride, **fields.pop("extra")},
        **fields,
    )


def _unexcited_columns(y: np.ndarray, reference: np.ndarray) -> np.ndarray:
    rms = np.sqrt(np.mean(y.reshape(-1, y.shape[-1]) ** 2, axis=0))
    ref = np.sqrt(np.mean(reference**2, axis=0))
    return rms < UNEXCITED * np.where(ref > 0, ref, 1.0)


def _identify_linear(
    robot: Robot,
    samples: Samples,
    param: Any,
    pi0: np.ndarray,
    method: str,
    prior_weight: float,
) -> dict[str, Any]:
    model = robot.model
    data = model.createData()
    options = regressor_options(param)
    y = joint_torque_regressor(model, data, samples.q, samples.dq, samples.ddq, **options)
    if y.shape[-1] != param.size:
        raise IdentificationError(
            f"regressor has {y.shape[-1]} columns but the parametrization {param.size} parameters"
        )
    ref = structural_regressor(model, **options)
    base = base_parameters(ref, param.names)
    yb = base.columns(y)
    beta0 = base.from_standard(pi0)
    unexcited = _unexcited_columns(yb, base.columns(ref))
    fixed = unexcited if unexcited.any() else None
    fit = fit_linear(yb, samples.tau, fixed=fixed, fixed_values=beta0)
    weights = None
    if method in ("wls", "consistent"):
        weights = joint_weights(fit.residual)
        fit = fit_linear(yb, samples.tau, weights=weights, fixed=fixed, fixed_values=beta0)
    warnings: list[str] = []
    not_identified = set(np.flatnonzero(unexcited)) | set(fit.unidentified.tolist())
    # Unidentified directions keep the prior's values.
    beta = np.where(np.isin(np.arange(base.rank), sorted(not_identified)), beta0, fit.beta)
    pi = _standard_from_base(base, beta, pi0)
    extra: dict[str, Any] = {"weights": fit.weights}
    if method == "consistent":
        n_bodies = robot.model.njoints - 1

        def consistent(
            start_pi: np.ndarray | None, how: str | None = None, floor: float = START_FLOOR
        ) -> Any:
            return fit_consistent(
                y,
                samples.tau,
                n_bodies,
                pi0,
                weights=weights,
                prior_weight=prior_weight,
                start=start_pi,
                method=how,
                start_floor=floor,
            )

        def cost(f: Any) -> float:
            return float(np.sum((f.residual * weights) ** 2))

        # Levenberg-Marquardt from the projected unconstrained estimate reaches the optimum when
        # it lies inside the cone of physical bodies (UR5: 8903.6279 against 8903.6275 for the
        # unconstrained fit). When the optimum is on its boundary (arm4's point masses) the
        # log-Cholesky map flattens and LM stalls (0.4 % relative RMS against 0.017 %); then the
        # trust-region reflective method from the prior gets there (0.06 %), at ~20x the cost
        # per evaluation, so it runs only when the first fit is clearly worse than the
        # unconstrained one.
        fits = [consistent(pi)]
        if cost(fits[0]) > CONSISTENT_RETRY * float(np.sum((fit.residual * weights) ** 2)):
            fits.append(consistent(None, "trf", 1e-6))
        cf = min(fits, key=cost)
        pi = cf.pi
        beta = base.from_standard(pi)
        extra["solver_evaluations"] = sum(f.iterations for f in fits)
    residual = samples.tau - np.einsum("knp,p->kn", y, pi)
    beta_std = np.sqrt(np.clip(np.diag(fit.cov), 0.0, np.inf))
    for i in sorted(not_identified):
        beta_std[i] = np.inf
    names = base.expressions()
    for i in sorted(not_identified):
        warnings.append(f"base parameter {names[i]!r} is not excited by the data: kept from prior")
    rel = 100.0 * beta_std / np.maximum(np.abs(beta), 1e-300)
    # A large relative std of a parameter that hardly acts (a near-zero product of inertia) does
    # not matter; warn when the uncertainty shows in the torques.
    col_rms = np.sqrt(np.mean(yb.reshape(-1, base.rank) ** 2, axis=0))
    tau_rms = float(np.sqrt(np.mean(samples.tau**2)))
    visible = beta_std * col_rms > WARN_TORQUE_SHARE * tau_rms
    for i in np.flatnonzero(np.isfinite(rel) & (rel > WARN_REL_STD) & visible):
        warnings.append(
            f"base parameter {names[i]!r} is poorly identified (rel. std {rel[i]:.3g} %)"
        )
    std = np.full(param.size, np.inf)
    std[base.independent] = beta_std
    return {
        "theta": pi,
        "std": std,
        "residual_rms": np.sqrt(np.mean(residual**2, axis=0)),
        "condition_number": fit.condition_number,
        "rank": base.rank,
        "base_names": tuple(names),
        "beta": beta,
        "beta_std": beta_std,
        "warnings": warnings,
        "extra": {**extra, "base": base},
    }


def _standard_from_base(base: BaseParameters, beta: np.ndarray, pi0: np.ndarray) -> np.ndarray:
    """Standard parameters reproducing ``beta``: dependent ones kept at the prior."""
    pi = np.array(pi0, dtype=float)
    pi[base.independent] = beta - base.K @ pi0[base.dependent]
    return pi


def _excitation_warnings(robot: Robot, samples: Samples) -> list[str]:
    out = []
    span = samples.q.max(axis=0) - samples.q.min(axis=0)
    for j, name in enumerate(robot.joint_names):
        if span[j] < 1e-2:
            out.append(
                f"joint {name} barely moves (range {span[j]:.3g} rad): the parameters it alone "
                "excites are poorly identified"
            )
    return out


def predict_at(
    robot: Robot, param: Any, theta: np.ndarray, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray
) -> np.ndarray:
    """Torques (K, n) [N·m] of parametrization ``param`` at ``theta`` along q, q̇, q̈ (K, n)."""
    if param.linear:
        model = robot.model
        y = joint_torque_regressor(
            model, model.createData(), q, dq, ddq, **regressor_options(param)
        )
        return np.einsum("knp,p->kn", y, theta)
    from dynid.dynamics import inverse_dynamics

    model = robot.model.copy()
    param.apply(model, theta)
    return inverse_dynamics(model, model.createData(), q, dq, ddq)


def predict_torques(robot: Robot, result: IdentificationResult, samples: Samples) -> np.ndarray:
    """Torques (K, n) [N·m] the identified model predicts at filtered ``samples``."""
    param = result.extra["parametrization"]
    return predict_at(robot, param, result.theta, samples.q, samples.dq, samples.ddq)
