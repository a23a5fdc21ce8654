r"""Physically consistent standard parameters by log-Cholesky parametrization.

See Rucker & Wensing 2022.

Each body's 10 standard parameters are written as :math:`\pi_i = f(\theta_i)` with
:math:`\theta_i = [\alpha, d_1, d_2, d_3, s_{12}, s_{23}, s_{13}, t_1, t_2, t_3]` (Pinocchio's
``LogCholeskyParameters`` order): the pseudo-inertia :math:`J = U U^T` with
:math:`U = e^\alpha [[e^{d_1}, s_{12}, s_{13}, t_1], [0, e^{d_2}, s_{23}, t_2], [0, 0, e^{d_3},
t_3],
[0, 0, 0, 1]]` is positive definite for every real :math:`\theta_i`, so every estimate is a physical
rigid body (positive mass, inertia satisfying the triangle inequalities). Armature and friction are
bounded below by zero.

The estimate minimises

.. math:: \|W(\tau - Y\pi(\theta))\|^2 + \sum_j \lambda_j (\pi_j(\theta) - \pi_{0,j})^2,

the second term a weak prior that pulls the directions the data do not identify toward the starting
model :math:`\pi_0` (the input URDF): :math:`\lambda_j = \epsilon^2 (\|Y_j\|^2 +
10^{-6}\max_k\|Y_k\|^2)`
with :math:`\epsilon` = ``prior_weight`` (default 1e-3), so identified directions move by a relative
:math:`O(\epsilon^2)` only. The data term is reduced once by a QR factorisation of the weighted
regressor (p rows instead of K·n), so each iteration costs O(p²).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
import pinocchio as pin
import scipy.optimize

from dynid.identification.reduced import ReducedData

__all__ = [
    "ConsistentFit",
    "ConsistentSolver",
    "fit_consistent",
    "fit_consistent_reduced",
    "log_cholesky_from_standard",
    "nearest_consistent",
    "standard_from_log_cholesky",
    "standard_from_log_cholesky_batch",
]

_FLIP = np.eye(4)[::-1]
# Smallest pseudo-inertia eigenvalue kept in results, relative to the largest.
CONSISTENCY_MARGIN = 1e-9
# By default starting points are moved this far (relative smallest pseudo-inertia eigenvalue)
# inside the PD cone: from a projected unconstrained estimate on its boundary the log-Cholesky map
# is flat and Levenberg-Marquardt stops at once (UR5: 13 evaluations at 40x the optimal residual
# from a 1e-6 floor; from 1e-2, the optimum). The engine's retry from a prior of point masses
# uses 1e-6 instead: from there trust-region reflective reaches the boundary optimum, from 1e-2
# it stalls (arm4: 0.017 % against 0.4 % relative RMS).
START_FLOOR = 1e-2


def standard_from_log_cholesky(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """π (10,) and dπ/dθ (10, 10) of one body from its log-Cholesky parameters."""
    pi, jac = standard_from_log_cholesky_batch(np.asarray(theta, dtype=float)[None, :])
    return pi[0], jac[0]


# U's entries moved by each log-Cholesky parameter after α: (row, col) in U.
_U_ENTRIES = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))


def _standard_from_pseudo(j: np.ndarray) -> np.ndarray:
    """Standard parameters (..., 10) of pseudo-inertias ``j`` (..., 4, 4) (a linear map)."""
    s = j[..., :3, :3]
    trace = s[..., 0, 0] + s[..., 1, 1] + s[..., 2, 2]
    return np.stack(
        [
            j[..., 3, 3],
            j[..., 0, 3],
            j[..., 1, 3],
            j[..., 2, 3],
            trace - s[..., 0, 0],
            -s[..., 0, 1],
            trace - s[..., 1, 1],
            -s[..., 0, 2],
            -s[..., 1, 2],
            trace - s[..., 2, 2],
        ],
        axis=-1,
    )


def standard_from_log_cholesky_batch(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""π (B, 10) and dπ/dθ (B, 10, 10) of B bodies from their log-Cholesky parameters (B, 10).

    The map of Rucker & Wensing (Pinocchio's ``LogCholeskyParameters``, same order): J = U Uᵀ
    with U of the module docstring, then m = J₃₃, m c = J₀:₃,₃ and the rotational inertia about
    the origin tr(Σ)·1 − Σ, Σ = J₀:₃,₀:₃. Vectorised over bodies: the consistent fit evaluates
    it at every solver step, and one Pinocchio call per body was most of that step's cost.
    """
    th = np.asarray(theta, dtype=float)
    b = th.shape[0]
    ea = np.exp(th[:, 0])
    u = np.zeros((b, 4, 4))
    u[:, 0, 0], u[:, 1, 1], u[:, 2, 2] = np.exp(th[:, 1]), np.exp(th[:, 2]), np.exp(th[:, 3])
    u[:, 0, 1], u[:, 1, 2], u[:, 0, 2] = th[:, 4], th[:, 5], th[:, 6]
    u[:, 0, 3], u[:, 1, 3], u[:, 2, 3] = th[:, 7], th[:, 8], th[:, 9]
    u[:, 3, 3] = 1.0
    u *= ea[:, None, None]
    pseudo = u @ np.swapaxes(u, 1, 2)
    du = np.zeros((b, 10, 4, 4))
    du[:, 0] = u  # ∂U/∂α = U
    for k, (r, c) in enumerate(_U_ENTRIES, start=1):
        # Diagonal entries are e^α e^{d}: their derivative is the entry itself; the others e^α.
        du[:, k, r, c] = u[:, r, c] if k <= 3 else ea
    half = du @ np.swapaxes(u, 1, 2)[:, None]
    djac = half + np.swapaxes(half, 2, 3)
    return _standard_from_pseudo(pseudo), np.swapaxes(_standard_from_pseudo(djac), 1, 2)


def _pseudo_inertia(pi: np.ndarray) -> np.ndarray:

    return np.asarray(pin.PseudoInertia.FromDynamicParameters(np.asarray(pi, float)).toMatrix())


def nearest_consistent(pi: np.ndarray, *, rel_floor: float = 1e-6) -> np.ndarray:
    """Standard parameters of one body made strictly physical.

    The pseudo-inertia's eigenvalues are raised to at least ``rel_floor`` times the largest (a zero
    mass becomes a tiny one), which turns point masses and massless links into valid starting
    points.
    """
    j = _pseudo_inertia(pi)
    vals, vecs = np.linalg.eigh(j)
    top = max(float(vals.max()), 1e-12)
    if vals.min() >= rel_floor * top:
        return np.asarray(pi, dtype=float).copy()
    vals = np.maximum(vals, rel_floor * top)
    j = (vecs * vals) @ vecs.T
    return np.asarray(pin.PseudoInertia.FromMatrix(0.5 * (j + j.T)).toDynamicParameters())


def _physical(pi: np.ndarray, n_bodies: int) -> bool:
    """Whether every body's pseudo-inertia is positive definite with :data:`CONSISTENCY_MARGIN`."""
    for b in range(n_bodies):
        vals = np.linalg.eigvalsh(_pseudo_inertia(pi[10 * b : 10 * b + 10]))
        if vals.min() < CONSISTENCY_MARGIN * max(float(vals.max()), 1e-12):
            return False
    return True


def log_cholesky_from_standard(pi: np.ndarray) -> np.ndarray:
    """Inverse of :func:`standard_from_log_cholesky` for a physical body (positive-definite J).

    Raises:
        ValueError: if the pseudo-inertia is not positive definite.
    """
    j = _pseudo_inertia(pi)
    try:
        low = np.linalg.cholesky(_FLIP @ j @ _FLIP)
    except np.linalg.LinAlgError as err:
        raise ValueError("pseudo-inertia is not positive definite") from err
    u = _FLIP @ low @ _FLIP
    ea = u[3, 3]
    u = u / ea
    return np.array(
        [
            np.log(ea),
            np.log(u[0, 0]),
            np.log(u[1, 1]),
            np.log(u[2, 2]),
            u[0, 1],
            u[1, 2],
            u[0, 2],
            u[0, 3],
            u[1, 3],
            u[2, 3],
        ]
    )


@dataclass(frozen=True)
class ConsistentFit:
    """Result of :func:`fit_consistent`.

    Attributes:
        pi: physically consistent parameters (p,) (10 per body, then the extra columns).
        residual_rms: RMS of τ − Y π per joint, unweighted (n,) [N·m].
        iterations: function evaluations of the solver.
        success: whether the solver reported convergence.
        weighted_cost: Σ_j w_j² ‖τ_j − Y_j π‖² of the data term.
        residual: τ − Y π, unweighted (K, n) [N·m], when fitted from whole arrays.
    """

    pi: np.ndarray
    residual_rms: np.ndarray
    iterations: int
    success: bool
    weighted_cost: float
    residual: np.ndarray | None = None


class _Reached(Exception):
    """Raised by the residual function once the cost target is met (see ``fit_consistent``)."""

    def __init__(self, x: np.ndarray, evaluations: int) -> None:
        super().__init__("target reached")
        self.x = x
        self.evaluations = evaluations


#: The solver stops once the best cost has improved by less than this (relative) over the last
#: PLATEAU_EVALUATIONS evaluations: creeping toward a singular body or a zero friction term
#: (a UR10e fit crept 2.6e-4 of its cost in 400 evaluations, 1.3e-4 of its torque error).
PLATEAU_GAIN = 1e-4
PLATEAU_EVALUATIONS = 40
#: The plateau of a fit with a prior metric, in its cost's own units (see fit_consistent_reduced).
PLATEAU_COST = 0.1
#: Evaluations a fit with a prior metric may take at least.
METRIC_NFEV = 3000


def _stopping(
    fun: Callable[[np.ndarray], np.ndarray],
    rows: int,
    threshold: float | None,
    plateau: float | None = None,
) -> Callable[[np.ndarray], np.ndarray]:
    """``fun``, raising :class:`_Reached` when the fit is good enough.

    That is: once its first ``rows`` squares sum to ``threshold``, or once its best total cost
    has stopped improving (see :data:`PLATEAU_GAIN`; ``plateau``: by less than this absolute
    amount instead).
    """
    calls = 0
    best = np.inf
    best_x: np.ndarray | None = None
    history: list[float] = []

    def wrapped(x: np.ndarray) -> np.ndarray:
        nonlocal calls, best, best_x
        calls += 1
        out = fun(x)
        if threshold is not None and float(np.sum(out[:rows] ** 2)) <= threshold:
            raise _Reached(np.array(x, dtype=float), calls)
        cost = float(np.sum(out**2))
        if cost < best:
            best, best_x = cost, np.array(x, dtype=float)
        history.append(best)
        if len(history) > PLATEAU_EVALUATIONS:
            before = history[-PLATEAU_EVALUATIONS - 1]
            enough = PLATEAU_GAIN * before if plateau is None else plateau
            if before - best <= enough and best_x is not None:
                raise _Reached(best_x, calls)
        return out

    return wrapped


def fit_consistent(
    y: np.ndarray,
    tau: np.ndarray,
    n_bodies: int,
    prior: np.ndarray,
    **options: Any,
) -> ConsistentFit:
    """Physically consistent least squares from whole arrays (see the module docstring).

    Args:
        y: standard regressor (K, n, p) with 10 columns per body first, then extras (armature,
            friction), which are constrained to be non-negative.
        tau: torques (K, n) [N·m].
        n_bodies: number of bodies (10 columns each).
        prior: the starting model's parameters π0 (p,).
        **options: those of :func:`fit_consistent_reduced`.
    """
    fit = fit_consistent_reduced(ReducedData.from_arrays(y, tau), n_bodies, prior, **options)
    return replace(fit, residual=np.asarray(tau) - np.einsum("knp,p->kn", y, fit.pi))


@dataclass(frozen=True)
class ConsistentSolver:
    """Settings of the solver of :func:`fit_consistent_reduced`.

    Attributes:
        prior_weight: ε of the weak prior term (without a ``metric``).
        max_nfev: cap on solver evaluations. Bodies whose true pseudo-inertia is singular (point
            masses, or URDF inertias on the triangle-inequality boundary, as in UR5's wrist) are
            approached only asymptotically by the log-Cholesky map; the cap stops that creep once
            the torque residual has converged (measured on UR5: 400 evaluations leave the residual
            within 1e-5 relative of the unconstrained one).
        method: ``scipy.optimize.least_squares`` method (default ``"lm"``, ``"trf"`` with bounds).
        x_scale: its ``x_scale``.
        tol: its ``xtol``, ``ftol`` and ``gtol``.
        start_floor: smallest pseudo-inertia eigenvalue of the start, relative to the largest.
        target: a lower bound of the weighted data term (the unconstrained least-squares
            optimum): without a ``metric`` the solver stops once it is within ``target_gap``
            (relative) of it.
        target_gap: see ``target``.
    """

    prior_weight: float = 1e-3
    max_nfev: int = 500
    method: Literal["trf", "dogbox", "lm"] | None = None
    x_scale: Literal["jac"] | float = "jac"
    tol: float = 1e-10
    start_floor: float = START_FLOOR
    target: float | None = None
    target_gap: float = 1e-6


def fit_consistent_reduced(
    data: ReducedData,
    n_bodies: int,
    prior: np.ndarray,
    *,
    weights: np.ndarray | None = None,
    metric: np.ndarray | None = None,
    start: np.ndarray | None = None,
    extra_lower: np.ndarray | None = None,
    solver: ConsistentSolver = ConsistentSolver(),
) -> ConsistentFit:
    """Physically consistent least squares from QR-reduced data (see the module docstring).

    Args:
        data: the regressor (K, n, p) — 10 columns per body first, then extras (armature,
            friction), which are constrained to be non-negative — and torques, reduced by
            :class:`~dynid.identification.reduced.ReducedData`.
        n_bodies: number of bodies (10 columns each).
        prior: the starting model's parameters π0 (p,); also the default start, after
            :func:`nearest_consistent`.
        weights: per-joint weights (n,) of the data term.
        metric: rows G of the distance to the prior, ‖G(π − π0)‖
            (:func:`dynid.identification.prior.prior_metric`), with ``weights`` that normalise the
            data term by the residual's variance: the estimate closest to the prior among those
            the data cannot tell apart. Default: the weak ε prior of the module docstring.
        start: optional starting parameters (p,) (made consistent first), e.g. a projection of an
            unconstrained estimate.
        extra_lower: lower bounds of the columns after the bodies' (default 0: armature and
            friction are non-negative; -inf for a free term such as a torque offset).
        solver: the solver's settings.
    """
    max_nfev, target = solver.max_nfev, (None if metric is not None else solver.target)
    # With a metric the cost is in units of information (a χ²): a change of PLATEAU_COST over
    # PLATEAU_EVALUATIONS evaluations is no change; the prior's pull in the data's null space
    # is a small share of the whole cost and must not be stopped as a relative plateau.
    plateau = None if metric is None else PLATEAU_COST
    if metric is not None:
        max_nfev = max(max_nfev, METRIC_NFEV)
    n, p = data.n_joints, data.n_columns
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    # The data term, reduced: ‖W(τ − Y π)‖² = ‖R π − z‖² (R at most (p + 1) × p).
    r_pi, z = data.stacked(w)
    col2 = np.sum(r_pi**2, axis=0)
    if metric is None:
        metric = np.diag(solver.prior_weight * np.sqrt(col2 + 1e-6 * col2.max()))
    nb10 = 10 * n_bodies
    prior = np.asarray(prior, dtype=float)
    x0_pi = prior if start is None else np.asarray(start, dtype=float)
    lower_extra = np.zeros(p - nb10) if extra_lower is None else np.asarray(extra_lower, float)
    if plateau is not None:
        # The same cost without the physical constraints is a linear least-squares problem:
        # its optimum is the answer when every body is physical and every bound holds, and the
        # solver's start otherwise (it is then close by).
        x0_pi = _ridge(np.vstack([r_pi, metric]), np.concatenate([z, metric @ prior]))
        if _physical(x0_pi, n_bodies) and np.all(x0_pi[nb10:] >= lower_extra):
            return _finished(data, x0_pi, w, 0, True)
    chart = _Chart(n_bodies, p, lower_extra)
    x0 = chart.start(x0_pi, solver.start_floor, np.sqrt(col2), float(np.linalg.norm(z)))

    def fun(x: np.ndarray) -> np.ndarray:
        with np.errstate(over="ignore", invalid="ignore"):
            pi, _ = chart.unpack(x)
            out = np.concatenate([r_pi @ pi - z, metric @ (pi - prior)])
        # A trial step that overflows exp() gets a huge residual, so the solver backs off.
        # (Clipped at 1e50: products with the Jacobian, clipped alike, still fit in a double.)
        return np.clip(np.nan_to_num(out, nan=1e50), -1e50, 1e50)

    def jac(x: np.ndarray) -> np.ndarray:
        with np.errstate(over="ignore", invalid="ignore"):
            _, d = chart.unpack(x)
            out = np.vstack([r_pi @ d, metric @ d])
        return np.clip(np.nan_to_num(out, nan=0.0), -1e50, 1e50)

    # Stop as soon as the data term is within a relative ``target_gap`` of ``target`` (the
    # unconstrained optimum, a lower bound): on UR5 that is reached in ~100 evaluations, where
    # the solver itself creeps on toward singular bodies for hundreds more without changing the
    # torques. The check runs inside the residual function, so the solver is never restarted
    # (restarting Levenberg-Marquardt in stages lost its damping and, on a 525-sample UR5 log,
    # ended 4x further from the optimum).
    threshold = None if target is None else (1.0 + solver.target_gap) * target
    try:
        sol = scipy.optimize.least_squares(
            _stopping(fun, r_pi.shape[0], threshold, plateau),
            x0,
            jac=jac,
            method=solver.method or "lm",
            x_scale=solver.x_scale,
            max_nfev=max_nfev,
            xtol=solver.tol,
            ftol=solver.tol,
            gtol=solver.tol,
        )
        x, nfev, success = sol.x, int(sol.nfev), bool(sol.success)
    except _Reached as reached:
        x, nfev, success = reached.x, reached.evaluations, True
    pi, _ = chart.unpack(x)
    # Bodies whose best fit lies on the boundary of physical consistency (a point mass, an inertia
    # meeting the triangle inequality, as UR5's wrist links) are approached only asymptotically:
    # keep their pseudo-inertia a relative CONSISTENCY_MARGIN inside, so that the result stays
    # positive definite after rounding (and the URDF writer accepts it).
    for b in range(n_bodies):
        sl = slice(10 * b, 10 * b + 10)
        pi[sl] = nearest_consistent(pi[sl], rel_floor=CONSISTENCY_MARGIN)
    return _finished(data, pi, w, nfev, success)


def _ridge(stacked: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """The least-squares solution of ``stacked @ x ≈ rhs``, columns scaled to unit norm."""
    norms = np.linalg.norm(stacked, axis=0)
    scale = np.where(norms > 0, norms, 1.0)
    return np.linalg.lstsq(stacked / scale, rhs, rcond=None)[0] / scale


def _finished(
    data: ReducedData, pi: np.ndarray, w: np.ndarray, evaluations: int, success: bool
) -> ConsistentFit:
    resid_ss = data.residual_ss(pi)
    return ConsistentFit(
        pi=pi,
        residual_rms=np.sqrt(resid_ss / max(data.n_samples, 1)),
        iterations=evaluations,
        success=success,
        weighted_cost=float(np.sum(resid_ss * w**2)),
    )


class _Chart:
    """The unconstrained coordinates x of the consistent fit and their map to π (and dπ/dx).

    Each body's 10 log-Cholesky parameters; a bounded extra (armature, friction: v ≥ L) is
    v = L + e^u, so that the problem has no bounds and Levenberg-Marquardt applies (trust-region
    reflective with bounds was ~10x slower per step); a free extra is itself.
    """

    def __init__(self, n_bodies: int, p: int, lower_extra: np.ndarray) -> None:
        self.n_bodies, self.p, self.nb10 = n_bodies, p, 10 * n_bodies
        self.pos = self.nb10 + np.flatnonzero(np.isfinite(lower_extra))
        self.low = lower_extra[self.pos - self.nb10]
        self.blocks = np.arange(self.nb10).reshape(n_bodies, 10)

    def start(
        self, pi: np.ndarray, start_floor: float, column_norm: np.ndarray, data_norm: float
    ) -> np.ndarray:
        """The coordinates of ``pi``, each body made strictly physical first.

        A bounded extra at its bound starts where it would move the torques by 1e-6 of the data.
        """
        x0 = np.empty(self.p)
        for b in range(self.n_bodies):
            sl = slice(10 * b, 10 * b + 10)
            x0[sl] = log_cholesky_from_standard(nearest_consistent(pi[sl], rel_floor=start_floor))
        col = np.maximum(column_norm[self.pos], 1e-300)
        floor = 1e-6 * max(data_norm, 1e-300) / col
        x0[self.nb10 :] = pi[self.nb10 :]
        x0[self.pos] = np.log(np.maximum(pi[self.pos] - self.low, floor))
        return x0

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """π (p,) and dπ/dx (p, p) at ``x``."""
        nb10, blocks, pos = self.nb10, self.blocks, self.pos
        pi = np.empty(self.p)
        jac = np.zeros((self.p, self.p))
        body_pi, body_jac = standard_from_log_cholesky_batch(x[:nb10].reshape(self.n_bodies, 10))
        pi[:nb10] = body_pi.reshape(-1)
        jac[blocks[:, :, None], blocks[:, None, :]] = body_jac
        pi[nb10:] = x[nb10:]
        jac[nb10:, nb10:] = np.eye(self.p - nb10)
        grown = np.exp(x[pos])
        pi[pos] = self.low + grown
        jac[pos, pos] = grown
        return pi, jac
