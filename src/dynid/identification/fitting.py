r"""One identification with a given derivative filter: filter, reduce, solve (eq. 25).

.. math:: \hat\theta = \arg\min_\theta \sum_k \|\tau^f_k - \hat\tau(\theta; q^f_k, \dot q^f_k,
   \ddot q^f_k)\|^2

where :math:`q^f, \dot q^f, \ddot q^f` are the derivative filter's outputs on the measured
positions and :math:`\tau^f` is the measured torque through the same filter's output 0. No
differential equation is solved: each evaluation is one inverse-dynamics (or regressor) pass.

:func:`fit` knows nothing of how the filter was chosen; :func:`dynid.identification.identify`
resolves the filter (a spec, an object or the automatic choice) and calls it, and so do the
automatic choice's rehearsals. Linear parametrizations (standard inertial parameters, armature,
friction) are solved through the base parameters by OLS, WLS, or physically consistent least
squares, on data reduced by QR (:mod:`dynid.identification.reduced`), so the regressor of a long log
is never held in memory; nonlinear ones (the paper's masses and lengths) by bounded nonlinear least
squares (:mod:`dynid.identification.nonlinear`).
"""

from __future__ import annotations

import time
import warnings as _warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from dynid.exceptions import IdentifiabilityWarning, InputError
from dynid.filters.base import DerivativeFilter
from dynid.identification.base import BaseParameters
from dynid.identification.consistent import (
    ConsistentFit,
    ConsistentSolver,
    fit_consistent_reduced,
)
from dynid.identification.correlation import inflation
from dynid.identification.linear import LinearFit, fit_reduced, joint_weights
from dynid.identification.nonlinear import identify_nonlinear
from dynid.identification.predict import CHUNK_SAMPLES
from dynid.identification.prior import data_share, prior_metric
from dynid.identification.reduced import ReducedData
from dynid.identification.regressor import joint_torque_regressor
from dynid.identification.result import FilterSelection, IdentificationResult
from dynid.identification.samples import Samples, auto_stride, filter_logs, usable_segments
from dynid.identification.structure import LinearStructure
from dynid.logs.base import Log
from dynid.model.parametrization import Parametrization
from dynid.model.robot import Robot

__all__ = ["LINEAR_METHODS", "MAX_SAMPLES", "FitOptions", "fit", "reduce_samples"]

#: Estimators of linear parametrizations; the first is the default.
LINEAR_METHODS = ("consistent", "ols", "wls")
# Relative standard deviation above which a base parameter is reported as poorly identified [%].
WARN_REL_STD = 25.0
# ... and whose uncertainty moves the torques by more than this share of their RMS.
WARN_TORQUE_SHARE = 1e-3
# Weighted residual ratio (consistent / unconstrained) above which a second start is tried.
CONSISTENT_RETRY = 1.01
#: Default cap on the samples used after decimation (see :func:`fit`'s ``max_samples``).
MAX_SAMPLES = 8000
#: The prior's data term counts no joint's residual as smaller than this share of its torque
#: (exact derivatives leave ~1e-13: the data would weigh 1e13 and the solve lose its digits).
NOISE_FLOOR = 1e-6
# A data column whose RMS is below this fraction of its RMS under random excitation is unexcited.
UNEXCITED = 1e-6


def reduce_samples(robot: Robot, samples: Samples, structure: LinearStructure) -> ReducedData:
    """The regressor of ``samples`` and their torques, QR-reduced chunk by chunk."""
    model = robot.model
    data = model.createData()

    def blocks() -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        for a in range(0, samples.n_samples, CHUNK_SAMPLES):
            sl = slice(a, a + CHUNK_SAMPLES)
            y = joint_torque_regressor(
                model, data, samples.q[sl], samples.dq[sl], samples.ddq[sl], **structure.options
            )
            yield y, samples.tau[sl], samples.segment[sl]

    return ReducedData.from_blocks(blocks())


@dataclass(frozen=True)
class FitOptions:
    """How one identification samples the logs and solves; the defaults suit every robot.

    Attributes:
        stride: decimation after filtering (default: about M/8, raised so that at most
            ``max_samples`` samples are used).
        max_samples: cap on the samples used by the default stride (``None``: no cap). Filtered
            signals are smooth over the window, so a long log carries no more information per
            sample than this many; the cap bounds the regressor cost of long logs.
        trim_edges: drop the filter's one-sided edge samples of every segment (default).
        truth: use the simulated logs' ground truth instead of filtering (sanity checks).
        start: initial guess for nonlinear parametrizations (default: the prior).
        max_evaluations: cap on the nonlinear solver's function evaluations (default: its own).
    """

    stride: int | None = None
    max_samples: int | None = MAX_SAMPLES
    trim_edges: bool = True
    truth: bool = False
    start: np.ndarray | None = field(default=None, compare=False)
    max_evaluations: int | None = None


def fit(
    robot: Robot,
    logs: Sequence[Log],
    param: Parametrization,
    filter: DerivativeFilter | None,
    *,
    method: str | None = None,
    prior: np.ndarray | None = None,
    options: FitOptions = FitOptions(),
    structure: LinearStructure | None = None,
    selection: FilterSelection | None = None,
    started: float | None = None,
    warn: bool = True,
) -> IdentificationResult:
    """Identify ``param`` from ``logs`` with the derivative filter ``filter``.

    Args:
        robot: the robot; its current model is the prior / starting point and is not modified.
        logs: segments at uniform sampling periods, joints in the robot's order (see
            :func:`dynid.identification.identify`, which checks that).
        param: the parametrization.
        filter: the derivative filter; ``None`` uses the logs' ground-truth derivatives.
        method: ``"consistent"`` (default), ``"ols"`` or ``"wls"`` for linear parametrizations;
            nonlinear ones always use bounded nonlinear least squares (``"nls"``).
        prior: the input model's parameters (default: read from ``robot.model``).
        options: sampling and solver settings (:class:`FitOptions`).
        structure: the base parameters of a linear ``param`` (default: computed here).
        selection: how ``filter`` was chosen, recorded in the result.
        started: :func:`time.perf_counter` at the start of the whole identification (default:
            now), for the result's ``seconds``.
        warn: emit the identifiability warnings (they are in the result either way).

    Raises:
        InputError: an unknown method, or too few samples.
        SignalError: no segment long enough for the filter.
    """
    stride, max_samples, trim_edges = options.stride, options.max_samples, options.trim_edges
    start, max_evaluations = options.start, options.max_evaluations
    t0 = time.perf_counter() if started is None else started
    segments, notes = usable_segments(logs, filter, trim_edges=trim_edges)
    if stride is None and max_samples is not None:
        total = sum(log.n_samples for log in segments)
        stride = max(1 if filter is None else auto_stride(filter), -(-total // max_samples))
    samples = filter_logs(
        segments, filter, stride=stride, trim_edges=trim_edges, truth=filter is None
    )
    if stride is None:
        stride = 1 if filter is None else auto_stride(filter)
    if samples.n_samples < 2:
        raise InputError("too few samples left after trimming the filter's edges")
    pi0 = np.asarray(param.from_model(robot.model) if prior is None else prior, dtype=float)
    if param.linear:
        method = method or LINEAR_METHODS[0]
        if method not in LINEAR_METHODS:
            raise InputError(f"method must be one of {', '.join(LINEAR_METHODS)}, got {method!r}")
        if structure is None:
            structure = LinearStructure.of(robot.model, param)
        solved = _fit_linear(robot, samples, param, pi0, method, structure)
    else:
        method = "nls"
        solved = _fit_nonlinear(
            robot, samples, param, pi0 if start is None else start, max_evaluations
        )
    warnings = [*solved.warnings, *_excitation_warnings(robot, samples)]
    if warn:
        for text in warnings:
            _warnings.warn(text, IdentifiabilityWarning, stacklevel=3)
    return IdentificationResult(
        names=tuple(param.names),
        units=tuple(param.units),
        theta=solved.theta,
        std=solved.std,
        joint_names=robot.joint_names,
        residual_rms=solved.residual_rms,
        torque_rms=np.sqrt(np.mean(samples.tau**2, axis=0)),
        n_samples=samples.n_samples,
        filter_name="ground truth" if filter is None else filter.name,
        filter_info={"name": "ground truth"} if filter is None else filter.describe(),
        method=method,
        seconds=time.perf_counter() - t0,
        condition_number=solved.condition_number,
        rank=solved.rank,
        base_names=solved.base_names,
        beta=solved.beta,
        beta_std=solved.beta_std,
        warnings=tuple(warnings),
        filter_selection=selection,
        prior=pi0,
        parametrization=param,
        filter=filter,
        stride=int(stride),
        base=solved.base,
        weights=solved.weights,
        solver_evaluations=solved.evaluations,
        notes=tuple(notes),
        poorly_identified=solved.poorly,
        not_excited=solved.unexcited,
        data_share=solved.data_share,
    )


@dataclass(frozen=True)
class _Solved:
    """What a solver found (the fields of the result that depend on the parametrization)."""

    theta: np.ndarray
    std: np.ndarray
    residual_rms: np.ndarray
    condition_number: float
    rank: int
    warnings: tuple[str, ...]
    base_names: tuple[str, ...] = ()
    beta: np.ndarray | None = None
    beta_std: np.ndarray | None = None
    base: BaseParameters | None = None
    weights: np.ndarray | None = None
    evaluations: int | None = None
    poorly: tuple[int, ...] = ()
    unexcited: tuple[int, ...] = ()
    data_share: np.ndarray | None = None


def _fit_nonlinear(
    robot: Robot,
    samples: Samples,
    param: Parametrization,
    start: np.ndarray,
    max_evaluations: int | None,
) -> _Solved:
    out = identify_nonlinear(robot, samples, param, start, max_nfev=max_evaluations)
    return _Solved(
        theta=out.theta,
        std=out.std,
        residual_rms=out.residual_rms,
        condition_number=out.condition_number,
        rank=out.rank,
        warnings=tuple(out.warnings),
        evaluations=out.evaluations,
    )


def _fit_linear(
    robot: Robot,
    samples: Samples,
    param: Parametrization,
    pi0: np.ndarray,
    method: str,
    structure: LinearStructure,
) -> _Solved:
    base = structure.base
    data = reduce_samples(robot, samples, structure)
    based = data.columns(base.independent)
    beta0 = base.from_standard(pi0)
    ref_rms = structure.reference_rms
    unexcited = based.column_rms < UNEXCITED * np.where(ref_rms > 0, ref_rms, 1.0)
    fixed = unexcited if unexcited.any() else None
    lin = fit_reduced(based, fixed=fixed, fixed_values=beta0)
    weights = None
    if method in ("wls", "consistent"):
        weights = joint_weights(rms=lin.residual_rms)
        lin = fit_reduced(based, weights=weights, fixed=fixed, fixed_values=beta0)
    # The same estimate, with standard errors for residuals correlated from sample to sample.
    factors = inflation(based.residual_correlation(lin.beta))
    lin = fit_reduced(based, weights=weights, fixed=fixed, fixed_values=beta0, inflation=factors)
    not_identified = sorted(set(np.flatnonzero(unexcited)) | set(lin.unidentified.tolist()))
    # Unidentified directions keep the prior's values.
    beta = np.where(np.isin(np.arange(base.rank), not_identified), beta0, lin.beta)
    pi = _standard_from_base(base, beta, pi0)
    evaluations = None
    share = None
    if method == "consistent":
        assert weights is not None
        # The data term in units of its own information: each joint's residual variance, times
        # the factor of its correlation from sample to sample (dynid.identification.prior).
        sigma = np.maximum(lin.residual_rms, NOISE_FLOOR * data.torque_rms)
        informed = 1.0 / (np.where(sigma > 0, sigma, 1.0) * np.sqrt(factors))
        metric = prior_metric(pi0, robot.model.njoints - 1, _term_scale(data, param))
        cf = _consistent(robot, data, pi, pi0, informed, metric, lin, param.lower)
        pi = cf.pi
        beta = base.from_standard(pi)
        evaluations = cf.iterations
        share = data_share(data.stacked(informed)[0], metric)
    beta_std = np.sqrt(np.clip(np.diag(lin.cov), 0.0, np.inf))
    beta_std[not_identified] = np.inf
    names = structure.base_names
    warnings = [
        f"base parameter {names[i]!r} is not excited by the data: kept from prior"
        for i in not_identified
    ]
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = 100.0 * beta_std / np.maximum(np.abs(beta), 1e-300)
    # A large relative std of a parameter that hardly acts (a near-zero product of inertia) does
    # not matter; warn when the uncertainty shows in the torques.
    tau_rms = float(np.sqrt(np.mean(data.torque_rms**2)))
    visible = beta_std * based.column_rms > WARN_TORQUE_SHARE * tau_rms
    poorly = np.flatnonzero(np.isfinite(rel) & (rel > WARN_REL_STD) & visible)
    for i in poorly:
        warnings.append(
            f"base parameter {names[i]!r} is poorly identified (rel. std {rel[i]:.3g} %)"
        )
    std = np.full(param.size, np.inf)
    std[base.independent] = beta_std
    return _Solved(
        theta=pi,
        std=std,
        residual_rms=data.residual_rms(pi),
        condition_number=lin.condition_number,
        rank=base.rank,
        warnings=tuple(warnings),
        base_names=tuple(names),
        beta=beta,
        beta_std=beta_std,
        base=base,
        weights=lin.weights,
        evaluations=evaluations,
        poorly=tuple(int(i) for i in poorly),
        unexcited=tuple(int(i) for i in not_identified),
        data_share=share,
    )


def _term_scale(data: ReducedData, param: Parametrization) -> np.ndarray:
    """Per joint-term column, the parameter that would explain its joint's whole torque."""
    terms = getattr(param, "terms", None)
    if terms is None:
        return np.ones(0)
    nb10 = data.n_columns - terms.width
    column = data.column_rms[nb10:]
    torque = data.torque_rms[[j for j, _ in terms.columns_of]]
    return np.where(column > 0, torque / np.where(column > 0, column, 1.0), 1.0)


def _consistent(
    robot: Robot,
    data: ReducedData,
    pi: np.ndarray,
    pi0: np.ndarray,
    weights: np.ndarray,
    metric: np.ndarray,
    unconstrained: LinearFit,
    lower: np.ndarray,
) -> ConsistentFit:
    """The physically consistent estimate, from the projected unconstrained one (and a retry)."""
    n_bodies = robot.model.njoints - 1

    best_free = float(np.sum((unconstrained.residual_rms * weights) ** 2) * data.n_samples)
    extra_lower = lower[10 * n_bodies :]

    def run(
        start: np.ndarray | None,
        how: Literal["trf", "dogbox", "lm"] | None = None,
        floor: float | None = None,
    ) -> ConsistentFit:
        solver = ConsistentSolver(method=how, target=best_free)
        if floor is not None:
            solver = replace(solver, start_floor=floor)
        return fit_consistent_reduced(
            data,
            n_bodies,
            pi0,
            weights=weights,
            metric=metric,
            start=start,
            extra_lower=extra_lower,
            solver=solver,
        )

    # Levenberg-Marquardt from the projected unconstrained estimate reaches the optimum when it
    # lies inside the cone of physical bodies (UR5: 8903.6279 against 8903.6275 for the
    # unconstrained fit). When the optimum is on its boundary (arm4's point masses) the
    # log-Cholesky map flattens and LM stalls (0.4 % relative RMS against 0.017 %); then the
    # trust-region reflective method from the prior gets there (0.06 %), at ~20x the cost per
    # evaluation, so it runs only when the first fit is clearly worse than the unconstrained one.
    fits = [run(pi)]
    if fits[0].weighted_cost > CONSISTENT_RETRY * best_free:
        fits.append(run(None, "trf", 1e-6))
    best = min(fits, key=lambda f: f.weighted_cost)
    total = sum(f.iterations for f in fits)
    return ConsistentFit(
        pi=best.pi,
        residual_rms=best.residual_rms,
        iterations=total,
        success=best.success,
        weighted_cost=best.weighted_cost,
    )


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
