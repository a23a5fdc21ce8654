r"""The optimisation problem of the design: variables, objective, gradient, constraints, starts.

The variables z = [x (n·m), e (n_w)]: x the scaled Fourier variables of every joint
(:class:`~dynid.excite.basis.FourierBasis`), e the centres of the span windows. Position, span,
velocity and acceleration limits are linear in z and imposed on a grid of ``grid_points``
samples per period of the highest harmonic, tightened by the factor
:math:`1 - (\omega_H \delta)^2 / 8` (δ the grid step): by Bernstein's inequality a trigonometric
polynomial of degree H cannot exceed its grid maximum by more between samples, so the limits hold
at every instant. Torques (RNEA with friction) are constrained on ``torque_points`` samples per
period of the highest harmonic, with the analytic Jacobian of Pinocchio's
``computeRNEADerivatives``. SLSQP's cost grows with the number of constraint rows, so redundant
ones are left out: a joint whose span window is free gets the bound of its window's centre
instead of position rows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Literal, TypedDict

import numpy as np
import pinocchio as pin

from dynid.excite.basis import FourierBasis, period_grid
from dynid.excite.criterion import (
    CRITERIA,
    SOFT_POWER,
    Criterion,
    conditioning_figures,
    normalised_gram,
)
from dynid.identification.regressor import joint_terms_of, joint_torque_regressor

if TYPE_CHECKING:
    from dynid.dynamics.terms import JointTerms
    from dynid.excite.limits import JointLimits
    from dynid.identification.base import BaseParameters
    from dynid.model.robot import Robot
    from dynid.simulation.setpoints import FourierSetpoint

__all__ = ["Constraint", "DesignProblem"]


class Constraint(TypedDict):
    """One constraint in scipy's SLSQP format: ``{"type": "ineq", "fun": f, "jac": J}``, f ≥ 0."""

    type: Literal["ineq"]
    fun: Callable[[np.ndarray], np.ndarray]
    jac: Callable[[np.ndarray], np.ndarray]


# Forward-difference step of the objective's gradient along q and q̇ (variables are O(1)).
_FD_STEP = 1e-6


class DesignProblem:
    """Objective and constraints of the design in the variables z = [x (n·m), e (n_w)].

    x holds the scaled Fourier variables of every joint (:class:`FourierBasis`), e the centre of
    the span window of the joints whose span is narrower than their box (scaled like x): the
    window is free, so the constraint ``|q_j(t) - c_j| <= S_j / 2`` with c_j a variable bounds
    the peak-to-peak motion by S_j, linearly.

    Args:
        robot: the :class:`~dynid.model.robot.Robot`.
        basis: the Fourier basis (harmonics, ω_f, rest conditions).
        limits: the limits (:func:`~dynid.excite.limits.design_limits`).
        base: the base parameters (:func:`~dynid.excite.conditioning.base_parameters_for` with
            the same columns).
        criterion: the criterion (:class:`~dynid.excite.criterion.Criterion`: its objective
            and motion floor).
        objective_points: samples per period of the objective's regressor.
        grid_points: samples per period of the highest harmonic of the linear constraints.
        torque_points: samples per period of the highest harmonic of the torque constraints.
        terms: the joint terms of the regressor (default none).
        weight: row weight of every joint (n,) [1/(N·m)] (default: 1 / effort limit).
        test: weighted test regressor (N_t, r) in the base's columns (``"iopt"``).

    Attributes:
        n: number of joints.
        m: variables per joint.
        nx: Fourier variables n·m (the window centres follow them in z).
        size: length of z.
        mid: centre of every joint's box (n,) [rad].
        half: half-width of every joint's box (n,) [rad].
        windowed: joints whose span window is free (their centre is a variable).
        t_objective: sample times of the objective [s]; ``objective_grid``: their basis
            matrices (:meth:`FourierBasis.matrices`).
        t_constraint: sample times of the linear constraints [s]; ``constraint_grid``: theirs.
        t_torque: sample times of the torque constraints [s]; ``torque_grid``: theirs.
        rho: the Bernstein factor the linear constraints are tightened by.
        torque_rho: the bound of the scaled torques (lowered when the torque limits fail
            between the samples).
        criterion: the criterion (its entry in the table: ``criterion.objective``).
        min_motion: floor on every joint's RMS motion, as a share of half its span.
        weight: row weights of the criterion (n,) [1/(N·m)].
        power: current power p of the smooth condition number.
        evaluations: trajectories whose regressor was built so far.
    """

    def __init__(
        self,
        robot: Robot,
        basis: FourierBasis,
        limits: JointLimits,
        base: BaseParameters,
        *,
        criterion: Criterion,
        objective_points: int,
        grid_points: int,
        torque_points: int = 8,
        terms: JointTerms | None = None,
        weight: np.ndarray | None = None,
        test: np.ndarray | None = None,
    ) -> None:
        self.robot, self.basis, self.limits, self.base = robot, basis, limits, base
        self.criterion = criterion
        self.terms = joint_terms_of(robot.model, terms=terms)
        self.test = test
        self.n = robot.nq
        self.m = basis.m
        self.nx = self.n * self.m
        self.mid = 0.5 * (limits.lower + limits.upper)
        self.half = 0.5 * (limits.upper - limits.lower)
        self.windowed = np.flatnonzero(limits.span < (limits.upper - limits.lower) * (1 - 1e-9))
        self.size = self.nx + self.windowed.size
        period = 2 * np.pi / basis.omega
        h = basis.harmonics
        self.t_objective = period_grid(period, objective_points)
        self.objective_grid = basis.matrices(self.t_objective)
        self.t_constraint = period_grid(period, grid_points * h)
        self.constraint_grid = basis.matrices(self.t_constraint)
        # Torques are not band-limited (no Bernstein bound): a coarser grid, verified at every Δ
        # afterwards (:func:`dynid.excite.optimise.enforce_dense_torque`).
        self.t_torque = period_grid(period, torque_points * h)
        self.torque_grid = basis.matrices(self.t_torque)
        # Bernstein: |p(t)| <= max_grid |p| / (1 - (ω_H δ)²/8) for a degree-H trigonometric
        # polynomial p sampled every δ.
        step = period / (grid_points * h)
        self.rho = 1.0 - (h * basis.omega * step) ** 2 / 8.0
        self.torque_rho = 1.0
        self.min_motion = criterion.motion_floor
        # Sine and cosine rows of T: 0.5 |T_osc x_j|² is the mean square of q_j - c_j over s_j².
        self._osc = basis.T[1:]
        # Rows of the D-criterion in units of each joint's torque range: the torque sensors'
        # resolution (and noise) scales with it.
        ref = limits.torque_range
        self.weight = (
            1.0 / np.where(np.isfinite(ref) & (ref > 0), ref, 1.0)
            if weight is None
            else np.asarray(weight, dtype=float)
        )
        self._linear = self._linear_matrix()
        self._cache: tuple[bytes, float] | None = None
        self._torque_cache: tuple[bytes, np.ndarray, np.ndarray] | None = None
        self.evaluations = 0
        self.power = SOFT_POWER

    # -- trajectories ---------------------------------------------------------------------------

    def states(self, z: np.ndarray, mats: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
        """(q, q̇, q̈), each (K, n), of variables z on the grid of ``mats``."""
        xm = z[: self.nx].reshape(self.n, self.m)
        p0, p1, p2 = mats
        q = self.mid + (p0 @ xm.T) * self.half
        return q, (p1 @ xm.T) * self.half, (p2 @ xm.T) * self.half

    def setpoint(self, z: np.ndarray, names: Sequence[str]) -> FourierSetpoint:
        """The :class:`~dynid.simulation.setpoints.FourierSetpoint` of variables z."""
        return self.basis.setpoint(z[: self.nx].reshape(self.n, self.m), self.mid, self.half, names)

    # -- objective --------------------------------------------------------------------------

    def set_power(self, power: float) -> None:
        """Use the smooth condition number of power p from now on."""
        if power != self.power:
            self.power = float(power)
            self._cache = None

    def values(self, zs: np.ndarray, criterion: str | None = None) -> np.ndarray:
        """Objective of a batch of variable vectors (B, size) in one regressor call.

        Args:
            zs: the variables (B, size).
            criterion: ``None``: the problem's criterion; a name in
                :data:`~dynid.excite.criterion.CRITERIA`: that one.
        """
        objective = self.criterion.objective if criterion is None else CRITERIA[criterion]
        return objective.value(self._base_regressors(zs), self.weight, self.power, self.test)

    def log_condition_number(self, z: np.ndarray) -> float:
        """Log of the condition number itself at z (objective grid), not its smooth bound."""
        yb = self._base_regressors(z[None])
        flat = yb.reshape(1, -1, self.base.rank)
        return float(conditioning_figures(normalised_gram(flat))[0][0])

    def _base_regressors(self, zs: np.ndarray) -> np.ndarray:
        """Base regressors (B, K, n, r) of a batch of variable vectors on the objective grid."""
        b = zs.shape[0]
        k = self.t_objective.size
        states = [self.states(z, self.objective_grid) for z in zs]
        y = joint_torque_regressor(
            self.robot.model,
            self.robot.data,
            np.concatenate([s[0] for s in states]),
            np.concatenate([s[1] for s in states]),
            np.concatenate([s[2] for s in states]),
            terms=self.terms,
        )
        self.evaluations += b
        return self.base.columns(y).reshape(b, k, self.n, self.base.rank)

    def objective(self, z: np.ndarray) -> float:
        """The criterion at z (cached for the gradient call at the same point)."""
        key = z.tobytes()
        if self._cache is None or self._cache[0] != key:
            self._cache = (key, float(self.values(z[None])[0]))
        return self._cache[1]

    def gradient(self, z: np.ndarray) -> np.ndarray:
        """Exact gradient of the criterion (caches the value at z too).

        ∂f/∂Y from the criterion's :attr:`~dynid.excite.criterion.Objective.gradient`,
        contracted with the derivatives of every sample's regressor along q_j, q̇_j and q̈_j:
        Y is linear in q̈ (a unit step is exact), quadratic in q̇ and smooth in q (forward
        differences of step 1e-6), so one batch of K (3n + 1) regressors replaces the
        K (n m + 1) of differences along every variable; the chain rule through the Fourier
        basis does the rest.
        """
        q, dq, ddq = self.states(z, self.objective_grid)
        k, n = q.shape
        # Samples: the point, then +h e_j in q, q̇ and +e_j in q̈ for every joint j.
        eye = np.eye(n)
        qs = np.repeat(q[:, None, :], 3 * n + 1, axis=1)
        dqs = np.repeat(dq[:, None, :], 3 * n + 1, axis=1)
        ddqs = np.repeat(ddq[:, None, :], 3 * n + 1, axis=1)
        qs[:, 1 : n + 1] += _FD_STEP * eye
        dqs[:, n + 1 : 2 * n + 1] += _FD_STEP * eye
        ddqs[:, 2 * n + 1 :] += eye
        y = joint_torque_regressor(
            self.robot.model,
            self.robot.data,
            qs.reshape(-1, n),
            dqs.reshape(-1, n),
            ddqs.reshape(-1, n),
            terms=self.terms,
        )
        yb = self.base.columns(y).reshape(k, 3 * n + 1, n, self.base.rank)
        y0 = yb[:, 0]
        value, dfdy = self.criterion.objective.gradient(y0, self.weight, self.power, self.test)
        self.evaluations += 1
        # ⟨∂f/∂Y_k, ∂Y_k/∂s⟩ for s = q_j, q̇_j, q̈_j: (K, 3n).
        diff = yb[:, 1:] - y0[:, None]
        scale = np.concatenate([np.full(2 * n, 1.0 / _FD_STEP), np.ones(n)])
        g = np.einsum("kir,ksir->ks", dfdy, diff) * scale
        p0, p1, p2 = self.objective_grid
        gx = g[:, :n].T @ p0 + g[:, n : 2 * n].T @ p1 + g[:, 2 * n :].T @ p2  # (n, m)
        grad = np.zeros(z.size)
        grad[: self.nx] = (gx * self.half[:, None]).reshape(-1)
        self._cache = (z.tobytes(), float(value))
        return grad

    # -- constraints --------------------------------------------------------------------------

    def _linear_matrix(self) -> np.ndarray:
        """Rows A with A z ∈ [-ρ, ρ]: position box, span windows, velocity, acceleration."""
        p0, p1, p2 = self.constraint_grid
        lim = self.limits
        rows = []

        def block(p: np.ndarray, j: int, scale: float) -> np.ndarray:
            a = np.zeros((p.shape[0], self.size))
            a[:, j * self.m : (j + 1) * self.m] = p * scale
            return a

        windowed = set(self.windowed.tolist())
        for j in range(self.n):
            if j not in windowed:
                rows.append(block(p0, j, 1.0))
        for w, j in enumerate(self.windowed.tolist()):
            scale = self.half[j] / (0.5 * lim.span[j])
            a = block(p0, j, scale)
            a[:, self.nx + w] = -scale
            rows.append(a)
            # The window's centre e keeps the window inside the box, |e| <= 1 - S/(2 s), which
            # with |q - e| <= S/2 implies the position rows: they are left out (fewer rows make
            # SLSQP's subproblem cheaper).
            bound = np.zeros((1, self.size))
            bound[0, self.nx + w] = 1.0 / (1.0 - 0.5 * lim.span[j] / self.half[j])
            rows.append(bound)
        for j in range(self.n):
            rows.append(block(p1, j, self.half[j] / lim.velocity[j]))
        for j in np.flatnonzero(np.isfinite(lim.acceleration)).tolist():
            rows.append(block(p2, j, self.half[j] / lim.acceleration[j]))
        return np.vstack(rows)

    def linear(self, z: np.ndarray) -> np.ndarray:
        """Linear constraints, ≥ 0 when met."""
        az = self._linear @ z
        return np.concatenate([self.rho - az, self.rho + az])

    def linear_jac(self, z: np.ndarray) -> np.ndarray:
        """Jacobian of :meth:`linear` (constant)."""
        return np.vstack([-self._linear, self._linear])

    def torque_terms(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scaled torques τ/τ_max (K, n) on the torque grid and their Jacobian (K, n, nx)."""
        key = z.tobytes()
        if self._torque_cache is None or self._torque_cache[0] != key:
            self._torque_cache = (key, *self._torque_eval(z))
        return self._torque_cache[1], self._torque_cache[2]

    def _torque_eval(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        model, data = self.robot.model, self.robot.data
        q, dq, ddq = self.states(z, self.torque_grid)
        kk, n = q.shape
        tau = np.empty((kk, n))
        d_q = np.empty((kk, n, n))
        d_v = np.empty((kk, n, n))
        mass = np.empty((kk, n, n))
        for k in range(kk):
            tau[k] = pin.rnea(model, data, q[k], dq[k], ddq[k])
            pin.computeRNEADerivatives(model, data, q[k], dq[k], ddq[k])
            d_q[k] = data.dtau_dq
            d_v[k] = data.dtau_dv
            mass[k] = data.M
        # computeRNEADerivatives fills the upper triangle of M only.
        mass = np.triu(mass) + np.swapaxes(np.triu(mass, 1), 1, 2)
        # Every joint term of the model, and its derivatives (dynid.dynamics.terms): a load term
        # grows with the rigid-body torque τ_rb = RNEA − armature·q̈, so its row scales by
        # 1 + ∂τ_terms/∂τ_rb.
        terms = self.robot.terms
        armature = np.asarray(model.armature, dtype=float)
        load = tau - armature * ddq
        tau += terms.torque(dq, ddq, load)
        grow = 1.0 + terms.load_slope(dq, ddq, load) if terms.needs_load else np.ones((kk, n))
        rigid_mass = mass - np.diag(armature)
        d_q *= grow[:, :, None]
        d_v *= grow[:, :, None]
        mass = grow[:, :, None] * rigid_mass + np.diag(armature)
        d_v[:, np.arange(n), np.arange(n)] += terms.velocity_slope(dq, ddq, load)
        p0, p1, p2 = self.torque_grid
        jac = (
            np.einsum("kij,km->kijm", d_q, p0)
            + np.einsum("kij,km->kijm", d_v, p1)
            + np.einsum("kij,km->kijm", mass, p2)
        ) * self.half[None, None, :, None]
        scale = self.limits.torque
        return tau / scale, (jac / scale[None, :, None, None]).reshape(kk, n, self.nx)

    def has_torque(self) -> bool:
        """Whether any joint has a torque limit."""
        return bool(np.any(np.isfinite(self.limits.torque)))

    def torque(self, z: np.ndarray) -> np.ndarray:
        """Torque constraints, ≥ 0 when met."""
        r, _ = self.torque_terms(z)
        r = r[:, np.isfinite(self.limits.torque)].reshape(-1)
        return np.concatenate([self.torque_rho - r, self.torque_rho + r])

    def torque_jac(self, z: np.ndarray) -> np.ndarray:
        """Jacobian of :meth:`torque`."""
        _, jac = self.torque_terms(z)
        jac = jac[:, np.isfinite(self.limits.torque)].reshape(-1, self.nx)
        full = np.zeros((jac.shape[0], self.size))
        full[:, : self.nx] = jac
        return np.vstack([-full, full])

    def _motion_floor(self) -> np.ndarray:
        # rms(q_j - mean) >= γ S_j / 2, in units of s_j.
        return self.min_motion * 0.5 * self.limits.span / self.half

    def motion(self, z: np.ndarray) -> np.ndarray:
        """Excitation constraints, ≥ 0 when met: rms(q_j - mean) ≥ γ S_j / 2 for every joint."""
        c = z[: self.nx].reshape(self.n, self.m) @ self._osc.T
        return 0.5 * (c**2).sum(1) - self._motion_floor() ** 2

    def motion_jac(self, z: np.ndarray) -> np.ndarray:
        """Jacobian of :meth:`motion`."""
        xm = z[: self.nx].reshape(self.n, self.m)
        g = (xm @ self._osc.T) @ self._osc  # (n, m)
        jac = np.zeros((self.n, self.size))
        for j in range(self.n):
            jac[j, j * self.m : (j + 1) * self.m] = g[j]
        return jac

    def constraints(self) -> list[Constraint]:
        """The constraints in scipy's SLSQP format."""
        out: list[Constraint] = [{"type": "ineq", "fun": self.linear, "jac": self.linear_jac}]
        if self.min_motion > 0:
            out.append({"type": "ineq", "fun": self.motion, "jac": self.motion_jac})
        if self.has_torque():
            out.append({"type": "ineq", "fun": self.torque, "jac": self.torque_jac})
        return out

    def violation(self, z: np.ndarray) -> float:
        """Largest constraint violation (0 when feasible), in units of the limits."""
        worst = -float(self.linear(z).min())
        if self.min_motion > 0:
            worst = max(worst, -float(self.motion(z).min()))
        if self.has_torque():
            worst = max(worst, -float(self.torque(z).min()))
        return max(worst, 0.0)

    # -- starts ---------------------------------------------------------------------------

    def resting_at(self, pose: np.ndarray) -> np.ndarray:
        """Variables of the trajectory that stays at ``pose`` (n,) [rad] (windows centred on it)."""
        z = np.zeros(self.size)
        x0 = (np.asarray(pose, dtype=float) - self.mid) / self.half
        z[: self.nx].reshape(self.n, self.m)[:, 0] = x0
        room = np.clip(1.0 - 0.5 * self.limits.span / self.half, 0.0, 1.0)
        for w, j in enumerate(self.windowed.tolist()):
            z[self.nx + w] = np.clip(x0[j], -room[j] * self.rho, room[j] * self.rho)
        return z

    def random_start(self, rng: np.random.Generator, fill: float = 0.9) -> np.ndarray:
        """Random coefficients, every joint scaled to use its limits up to ``fill``.

        Coefficients are N(0, 1) in the scaled variables (sine and cosine amplitudes ∝ 1/k);
        the centre of a windowed joint is drawn uniformly where its window fits. Each joint's
        oscillation is scaled so that its position, span, velocity and acceleration reach
        ``fill`` of their limits, then joints whose torque exceeds ``fill`` of its limit are
        shrunk until none does.
        """
        z = np.zeros(self.size)
        xm = rng.standard_normal((self.n, self.m))
        xm[:, 0] = 0.0
        room = np.clip(1.0 - 0.5 * self.limits.span / self.half, 0.0, 1.0)
        for w, j in enumerate(self.windowed.tolist()):
            xm[j, 0] = fill * room[j] * rng.uniform(-1.0, 1.0)
            z[self.nx + w] = xm[j, 0]
        z[: self.nx] = xm.reshape(-1)
        for j in range(self.n):
            cols = np.zeros(self.size, dtype=bool)
            cols[j * self.m + 1 : (j + 1) * self.m] = True
            rows = np.any(self._linear[:, cols] != 0, axis=1)
            a = self._linear[rows]
            v = a[:, cols] @ z[cols]
            c = a[:, ~cols] @ z[~cols]
            keep = np.abs(v) > 0
            alpha = np.min((fill * self.rho - c[keep] * np.sign(v[keep])) / np.abs(v[keep]))
            z[cols] *= max(alpha, 0.0)
        if self.has_torque():
            for _ in range(30):
                r, _ = self.torque_terms(z)
                worst = np.abs(r).max(axis=0)
                if np.all(worst <= fill):
                    break
                # The torque is not proportional to the amplitude (gravity): shrink and re-check.
                shrink = np.where(worst > fill, 0.9 * fill / worst, 1.0)
                xm = z[: self.nx].reshape(self.n, self.m).copy()
                xm[:, 1:] *= shrink[:, None]
                z[: self.nx] = xm.reshape(-1)
        return z
