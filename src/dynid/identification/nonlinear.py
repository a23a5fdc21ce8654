r"""Nonlinear parametrizations: bounded nonlinear least squares on the filtered samples.

For the paper's point-mass chain (:class:`~dynid.model.parametrization.PointMassChain`) the torques
are linear in the masses once the lengths are fixed:
:math:`\hat\tau = Y(l; q, \dot q, \ddot q)\,(C(l)\,m + b(l))`, with Y Pinocchio's joint-torque
regressor of the model whose joints are placed by the lengths, C the standard parameters per unit
mass and b those of bodies outside the chain. Variable projection (Golub & Pereyra) eliminates the
masses: for each trial l they are the bounded linear least-squares solution (m ≥ 0), and
``scipy.optimize.least_squares`` (trust-region reflective, bounds l > 0) minimises the projected
residual over the lengths alone — 4 unknowns instead of 8 for arm4, and no starting guess is needed
for the masses. Its Jacobian is Golub & Pereyra's exact one of the projected residual where the
columns have a closed form (below), by finite differences otherwise.

The columns come, in order of preference, from the closed form of :mod:`dynid.identification.chain`
(serial chains of revolute joints whose every body carries one of the masses: one vectorised
kinematics pass per sample set, then a small product per trial length), from the exact length
polynomial of :class:`_LengthPolynomial` (fitted to 15 Pinocchio regressor passes for arm4; other
chains), or from a regressor pass per trial. Both known forms also reduce the least-squares
problem by one QR to a few dozen rows, on which the solver iterates.

Other nonlinear parametrizations fall back to ``least_squares`` over all of θ with finite-difference
Jacobians through :func:`dynid.dynamics.rigid.inverse_dynamics`.

Standard errors come from the full Jacobian at the solution,
:math:`\operatorname{cov} = \hat\sigma^2 (J^T J)^{-1}`; they treat the residuals as white, whereas
filtered residuals are correlated over about a window, so read them as relative indicators.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from dynid.dynamics.rigid import inverse_dynamics
from dynid.identification.chain import PointMassColumns
from dynid.identification.regressor import joint_torque_regressor
from dynid.identification.samples import Samples
from dynid.model.parametrization import Parametrization, PointMassChain
from dynid.model.robot import Robot

__all__ = ["NonlinearFit", "identify_nonlinear"]

# Relative standard deviation above which a parameter is reported as poorly identified [%].
WARN_REL_STD = 25.0
# Relative finite-difference step for length derivatives.
_STEP = 1e-6


class _LengthPolynomial:
    r"""Exact polynomial form of the mass columns in the lengths.

    When the torques are a polynomial of known degree in the lengths for fixed motion (a chain
    of point masses whose lengths only translate joints and masses along link axes: positions,
    velocities and accelerations are linear in the lengths, so the torques
    :math:`\sum_o m_o J_o^T (\ddot p_o - g)` are quadratic), its coefficients follow from the
    columns at as many length vectors as there are monomials. Every later evaluation is a
    contraction instead of a regressor pass over all samples: the solver's iterations and
    finite-difference Jacobians become almost free. Variables are scaled, u = (l − l0)/s, and
    the design points are 0, ±½ eᵢ and ½(eᵢ + eⱼ) for degree 2 (otherwise a seeded random
    design with twice as many points as monomials, solved by least squares).
    """

    def __init__(
        self,
        evaluate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
        center: np.ndarray,
        degree: int,
    ) -> None:

        self.center = np.asarray(center, dtype=float)
        self.scale = np.maximum(np.abs(self.center), 1e-2)
        n = self.center.size
        self.terms = [
            combo
            for k in range(degree + 1)
            for combo in itertools.combinations_with_replacement(range(n), k)
        ]
        if degree == 2:
            eye = np.eye(n)
            points = [np.zeros(n), *(0.5 * eye), *(-0.5 * eye)]
            points += [0.5 * (eye[i] + eye[j]) for i in range(n) for j in range(i + 1, n)]
            u = np.array(points)
        else:
            u = np.random.default_rng(0).uniform(-0.5, 0.5, (2 * len(self.terms), n))
        blocks = []
        for ui in u:
            ym, y0 = evaluate(self.center + self.scale * ui)
            blocks.append(np.concatenate([ym, y0[..., None]], axis=-1))
        shape = blocks[0].shape
        values = np.stack(blocks).reshape(len(blocks), -1)
        # pinv of the small design matrix once, then one product (lstsq with K·n·c right-hand
        # sides was 30x slower).
        coef = np.linalg.pinv(self._monomials(u)) @ values
        self.coef = coef.reshape(len(self.terms), *shape)

    def reduce(self, target: np.ndarray) -> None:
        """Precompute the QR reduction of the least-squares problem against ``target`` (K, n).

        Every residual Σₖ φₖ(l) Cₖ w − target lies in the span of the coefficient columns and
        the target, so one QR of [C₀ … C_T, target] gives an equivalent residual with as many
        rows as columns there (4 + 1 mass columns x 15 monomials + 1 for arm4, against K·n).
        """
        t = len(self.terms)
        c = self.coef.shape[-1]
        mat = np.moveaxis(self.coef.reshape(t, -1, c), 0, 1).reshape(-1, t * c)
        # R only (mode "r": the same R as "economic", without forming the unused Q).
        r = scipy.linalg.qr(np.column_stack([mat, target.reshape(-1)]), mode="r")[0][: t * c + 1]
        self.r_blocks = np.moveaxis(r[:, : t * c].reshape(-1, t, c), 1, 0)
        self.r_target = r[:, -1]

    def reduced(self, lengths: np.ndarray) -> np.ndarray:
        """The reduced columns (rows, c) at these lengths (after :meth:`reduce`)."""
        u = (np.asarray(lengths, dtype=float) - self.center) / self.scale
        phi = self._monomials(u[None, :])[0]
        return np.tensordot(phi, self.r_blocks, axes=1)

    def _monomials(self, u: np.ndarray) -> np.ndarray:
        return np.column_stack([np.prod(u[:, list(t)], axis=1) for t in self.terms])

    def __call__(self, lengths: np.ndarray) -> np.ndarray:
        u = (np.asarray(lengths, dtype=float) - self.center) / self.scale
        phi = self._monomials(u[None, :])[0]
        return np.tensordot(phi, self.coef, axes=1)


class _MassLengthModel:
    """τ̂(θ) = Y(l) (C m + b) for a parametrization linear in ``param.masses``."""

    def __init__(
        self, robot: Robot, samples: Samples, param: PointMassChain, theta0: np.ndarray
    ) -> None:
        self.param = param
        self.samples = samples
        self.model = robot.model.copy()
        self.data = self.model.createData()
        self.theta0 = np.array(theta0, dtype=float)
        self.im = np.arange(param.size)[param.masses]
        self.il = np.arange(param.size)[param.lengths]
        self._poly: _LengthPolynomial | None = None
        # The closed form of serial revolute chains whose bodies all carry the masses (one
        # kinematics pass here); None: Pinocchio regressor passes (or their length polynomial).
        self._chain = PointMassColumns.of(self.model, param, samples)

    def theta(self, lengths: np.ndarray, masses: np.ndarray) -> np.ndarray:
        th = self.theta0.copy()
        th[self.il] = lengths
        th[self.im] = masses
        return th

    def columns(self, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mass columns Y C (K, n, nm) and the constant part Y b (K, n) at these lengths."""
        if self._chain is not None:
            return self._chain.columns(lengths), np.zeros(self.samples.tau.shape)
        degree = getattr(self.param, "length_degree", None)
        if degree is None:
            return self._columns(lengths)
        if self._poly is None:
            self._poly = _LengthPolynomial(self._columns, self.theta0[self.il], int(degree))
        both = self._poly(lengths)
        return both[..., :-1], both[..., -1]

    def _columns(self, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        zero = self.theta(lengths, np.zeros(self.im.size))
        self.param.apply(self.model, zero)
        s = self.samples
        y = joint_torque_regressor(self.model, self.data, s.q, s.dq, s.ddq)
        b = self.param.standard_parameters(zero).reshape(-1)
        cols = []
        for i in range(self.im.size):
            unit = np.zeros(self.im.size)
            unit[i] = 1.0
            cols.append(self.param.standard_parameters(self.theta(lengths, unit)).reshape(-1) - b)
        c = np.column_stack(cols)
        return y @ c, y @ b

    def reduce(self, target: np.ndarray) -> bool:
        """Precompute the QR-reduced least-squares problem against ``target`` (K, n).

        Only where the torques have a known form in the lengths: the chain's closed form, or the
        length polynomial (built here at ``theta0``'s lengths). Returns False where they have
        none.
        """
        if self._chain is not None:
            self._chain.reduce(target)
            return True
        if getattr(self.param, "length_degree", None) is None:
            return False
        self.columns(self.theta0[self.il])  # builds the length polynomial
        assert self._poly is not None
        self._poly.reduce(target)
        return True

    def length_jacobian(self, lengths: np.ndarray, masses: np.ndarray) -> np.ndarray:
        """∂τ̂/∂l (K·n, lengths) at these lengths and masses.

        Exact for the chain's closed form, by central differences otherwise (exact up to rounding
        for a quadratic).
        """
        if self._chain is not None:
            return self._chain.jacobian(lengths, masses)
        jl = []
        for i in range(lengths.size):
            h = _STEP * max(abs(lengths[i]), 1e-3)
            up, dn = lengths.copy(), lengths.copy()
            up[i] += h
            dn[i] -= h
            jl.append(((self.predict(up, masses) - self.predict(dn, masses)) / (2 * h)).reshape(-1))
        return np.column_stack(jl)

    def predict(self, lengths: np.ndarray, masses: np.ndarray) -> np.ndarray:
        """τ̂ (K, n) at these lengths and masses."""
        ym, y0 = self.columns(lengths)
        return ym @ masses + y0

    def masses(
        self, lengths: np.ndarray, *, reduced: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Best masses for these lengths (bounded linear LS) and the residual vector.

        With ``reduced`` (after :meth:`reduce` returned True) the residual is the QR-reduced
        one (:meth:`PointMassColumns.reduce`, :meth:`_LengthPolynomial.reduce`): the same norm,
        a few dozen entries.
        """
        if reduced and self._chain is not None:
            a = self._chain.reduced(lengths)
            rhs = self._chain.r_target
            assert rhs is not None  # reduced: set by reduce()
        elif reduced and self._poly is not None:
            b = self._poly.reduced(lengths)
            a = b[:, :-1]
            rhs = self._poly.r_target - b[:, -1]
        else:
            ym, y0 = self.columns(lengths)
            a = ym.reshape(-1, self.im.size)
            rhs = (self.samples.tau - y0).reshape(-1)
        lo = self.param.lower[self.im]
        hi = self.param.upper[self.im]
        scale = np.linalg.norm(a, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        m = np.linalg.lstsq(a / scale, rhs, rcond=None)[0] / scale
        free = np.ones(m.size, dtype=bool)
        if np.any(m < lo) or np.any(m > hi):
            # Only when the unconstrained optimum leaves the bounds (e.g. m ≥ 0 violated).
            if np.all(lo == 0) and np.all(np.isinf(hi)):
                m = scipy.optimize.nnls(a / scale, rhs)[0] / scale
            else:
                with np.errstate(invalid="ignore", over="ignore"):
                    sol = scipy.optimize.lsq_linear(a / scale, rhs, bounds=(lo * scale, hi * scale))
                m = sol.x / scale
            free = (m > lo) & (m < hi)
        resid = a @ m - rhs
        if reduced:
            self._solved = (np.array(lengths, dtype=float), a, scale, m, free, resid)
        return m, resid

    def reduced_jacobian(self, lengths: np.ndarray) -> np.ndarray:
        r"""Exact Jacobian (rows, lengths) of the reduced residual of :meth:`masses` (chain form).

        Variable projection (Golub & Pereyra): with the masses at their bounds held there and
        :math:`A_F` the columns of the free ones,
        :math:`\partial r = P^\perp (\partial A\, m) - (A_F^+)^T (\partial A_F)^T r`,
        :math:`P^\perp = 1 - A_F A_F^+`, the pseudo-inverse truncated as ``lstsq`` truncates
        (column-scaled, relative cut-off ε · max(rows, columns)).
        """
        if self._chain is None:
            raise RuntimeError("the reduced Jacobian needs the chain's closed form")
        cached = getattr(self, "_solved", None)
        if cached is None or not np.array_equal(cached[0], lengths):
            self.masses(lengths, reduced=True)
            cached = self._solved
        _, a, scale, m, free, resid = cached
        da = self._chain.reduced_derivatives(lengths)  # (rows, masses, lengths)
        out = np.einsum("rml,m->rl", da, m)
        if np.any(free):
            u, sv, vt = np.linalg.svd(a[:, free] / scale[free], full_matrices=False)
            keep = sv > np.finfo(float).eps * max(a.shape[0], int(np.sum(free))) * sv[0]
            u, sv, vt = u[:, keep], sv[keep], vt[keep]
            out -= u @ (u.T @ out)
            back = np.einsum("rml,r->ml", da[:, free], resid)  # (∂A_F)^T r
            out -= u @ ((vt / sv[:, None]) @ (back / scale[free, None]))
        return out


def _covariance(jac: np.ndarray, resid: np.ndarray, p: int) -> tuple[np.ndarray, float]:
    norms = np.linalg.norm(jac, axis=0)
    scale = np.where(norms > 0, norms, 1.0)
    scaled = jac / scale
    if scaled.shape[0] > scaled.shape[1]:
        # R has the singular values and right singular vectors of the tall Jacobian.
        scaled = np.linalg.qr(scaled, mode="r")
    _u, s, vt = np.linalg.svd(scaled, full_matrices=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else np.inf
    dof = max(resid.size - p, 1)
    sigma2 = float(resid @ resid) / dof
    with np.errstate(divide="ignore"):
        inv2 = np.where(s > 0, 1.0 / s**2, np.inf)
    cov = (vt.T * inv2) @ vt / np.outer(scale, scale) * sigma2
    return cov, cond


def identify_nonlinear(
    robot: Robot,
    samples: Samples,
    param: Parametrization,
    start: np.ndarray,
    *,
    max_nfev: int | None = None,
) -> NonlinearFit:
    """Estimate a nonlinear parametrization's θ from filtered samples (see the module docstring).

    Args:
        robot: the robot (its model is copied, not modified).
        samples: filtered samples.
        param: the parametrization.
        start: initial guess (clipped into the bounds).
        max_nfev: cap on residual evaluations, Jacobians not counted (scipy's ``max_nfev``;
            default 200 for variable projection, 100 per parameter otherwise).
    """
    start = np.clip(np.asarray(start, dtype=float), param.lower, param.upper)
    if isinstance(param, PointMassChain):
        return _varpro(robot, samples, param, start, max_nfev or 200)
    return _generic(robot, samples, param, start, max_nfev or 100 * param.size)


def _varpro(
    robot: Robot, samples: Samples, param: PointMassChain, start: np.ndarray, max_nfev: int
) -> NonlinearFit:
    mm = _MassLengthModel(robot, samples, param, start)
    lo, hi = param.lower[mm.il], param.upper[mm.il]
    x0 = np.clip(start[mm.il], lo + 1e-12, hi)
    nfev = 0
    reduced = mm.reduce(samples.tau)

    def fun(x: np.ndarray) -> np.ndarray:
        nonlocal nfev
        nfev += 1
        return mm.masses(x, reduced=reduced)[1]

    def jac(x: np.ndarray) -> np.ndarray:
        nonlocal nfev
        nfev += 1
        return mm.reduced_jacobian(x)

    sol = scipy.optimize.least_squares(
        fun,
        x0,
        # Exact for the chain's closed form (one pass instead of one per length); finite
        # differences otherwise.
        jac=jac if mm._chain is not None else "2-point",
        bounds=(lo, hi),
        method="trf",
        x_scale=np.maximum(np.abs(x0), 1e-3),
        diff_step=_STEP,  # type: ignore[arg-type]  # scipy-stubs: 1-D only; scipy takes a scalar
        # Relative tolerances of 1e-10 on a physical parameter are far below any identification
        # error; tighter ones only add evaluations.
        xtol=1e-10,
        ftol=1e-10,
        gtol=1e-10,
        max_nfev=max_nfev,
    )
    lengths = sol.x
    # The masses of the (reduced) problem the solver saw; the residual on every sample.
    masses, _ = mm.masses(lengths, reduced=reduced)
    theta = mm.theta(lengths, masses)
    ym, y0 = mm.columns(lengths)
    resid = (ym @ masses + y0 - samples.tau).reshape(-1)
    # Full Jacobian [∂τ̂/∂m, ∂τ̂/∂l] at the solution for the covariance.
    jl = mm.length_jacobian(lengths, masses)
    jacobian = np.zeros((resid.size, param.size))
    jacobian[:, mm.im] = ym.reshape(resid.size, -1)
    jacobian[:, mm.il] = jl
    cov, cond = _covariance(jacobian, resid, param.size)
    notes = [] if sol.success else [f"nonlinear solver stopped: {sol.message}"]
    return _fields(param.names, theta, cov, cond, resid.reshape(samples.tau.shape), notes, nfev)


def _generic(
    robot: Robot, samples: Samples, param: Parametrization, start: np.ndarray, max_nfev: int
) -> NonlinearFit:

    model = robot.model.copy()
    data = model.createData()
    s = samples
    nfev = 0

    def fun(theta: np.ndarray) -> np.ndarray:
        nonlocal nfev
        nfev += 1
        param.apply(model, theta)
        return (inverse_dynamics(model, data, s.q, s.dq, s.ddq) - s.tau).reshape(-1)

    sol = scipy.optimize.least_squares(
        fun,
        start,
        bounds=(param.lower, param.upper),
        method="trf",
        x_scale=np.maximum(np.abs(start), 1e-3),
        diff_step=_STEP,  # type: ignore[arg-type]  # scipy-stubs: 1-D only; scipy takes a scalar
        max_nfev=max_nfev,
    )
    resid = fun(sol.x)
    assert isinstance(sol.jac, np.ndarray)  # finite differences of a dense residual
    cov, cond = _covariance(sol.jac, resid, param.size)
    notes = [] if sol.success else [f"nonlinear solver stopped: {sol.message}"]
    return _fields(param.names, sol.x, cov, cond, resid.reshape(s.tau.shape), notes, nfev)


@dataclass(frozen=True)
class NonlinearFit:
    """Result of :func:`identify_nonlinear`.

    Attributes:
        theta: estimate (p,).
        std: standard errors (p,) (white-residual approximation, see the module docstring).
        residual_rms: RMS of τ^f − τ̂ per joint (n,) [N·m].
        condition_number: of the column-scaled Jacobian at the solution.
        rank: parameters with a finite standard error.
        warnings: poorly identified parameters, solver notes.
        evaluations: residual passes of the solver, its Jacobians included (one pass each where
            exact, one per parameter by finite differences).
    """

    theta: np.ndarray
    std: np.ndarray
    residual_rms: np.ndarray
    condition_number: float
    rank: int
    warnings: tuple[str, ...]
    evaluations: int


def _fields(
    names: Sequence[str],
    theta: np.ndarray,
    cov: np.ndarray,
    cond: float,
    resid: np.ndarray,
    notes: list[str],
    nfev: int,
) -> NonlinearFit:
    std = np.sqrt(np.clip(np.diag(cov), 0.0, np.inf))
    with np.errstate(over="ignore", divide="ignore"):
        rel = 100.0 * std / np.maximum(np.abs(theta), 1e-300)
    for i in np.flatnonzero(~np.isfinite(rel) | (rel > WARN_REL_STD)):
        notes.append(f"parameter {names[int(i)]!r} is poorly identified (rel. std {rel[i]:.3g} %)")
    return NonlinearFit(
        theta=theta,
        std=std,
        residual_rms=np.sqrt(np.mean(resid**2, axis=0)),
        condition_number=cond,
        rank=int(np.sum(np.isfinite(std))),
        warnings=tuple(notes),
        evaluations=int(nfev),
    )
