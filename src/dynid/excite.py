r"""Excitation design: optimised finite Fourier series within the robot's limits (Swevers et al.).

The set-point decides how well a log identifies the parameters. :func:`design_excitation` picks the
coefficients of a finite Fourier series per joint,

.. math:: q_j(t) = c_j + \sum_{k=1}^{H} a_{jk}\sin(k\omega_f t) + b_{jk}\cos(k\omega_f t),

so that q, q̇ and q̈ are analytic and periodic, the spectrum holds only the harmonics kω_f — the
paper insists that the set-point spectrum be limited for inverse-model identification — and the
base-parameter regressor along the trajectory is as well conditioned as the limits allow.

- **Period** T = 2π/ω_f equals the duration or one of its divisors, so a log of the whole duration
  holds whole periods. By default the trajectory **starts and ends at rest** (q̇ = q̈ = 0 at t = 0,
  hence at every multiple of T): the first harmonic's coefficients are eliminated,
  :math:`a_{j1} = -\sum_{k\ge2} k a_{jk}`, :math:`b_{j1} = -\sum_{k\ge2} k^2 b_{jk}`
  (``rest=False`` frees them; the trajectory then starts and ends in the same moving state).
- **Band limit tied to the derivative filter.** The highest harmonic Hω_f must lie in the accurate
  passband of the filter identification will use (default the Harris filter M = 80, n = 4 at
  Δ = 1 ms): :math:`\max_{i\le 2} |G_i(\omega) - (i\omega)^i| / \omega^i \le` 1 % for every
  ω ≤ Hω_f, with G_i the filter's transmittance (eq. (18)).
- **Constraints at every sample.** Position (within a margin of the limits), span (peak-to-peak
  motion at most ``span``, default π, in a window the optimiser places), velocity and, optionally,
  acceleration limits are linear in the coefficients and are imposed on a grid of
  ``grid_points`` samples per period of the highest harmonic, tightened by the factor
  :math:`1 - (\omega_H \delta)^2 / 8` (δ the grid step): by Bernstein's inequality a trigonometric
  polynomial of degree H cannot exceed its grid maximum by more between samples, so the limits hold
  at every instant. The torque limits are checked through RNEA (friction included,
  :func:`dynid.dynamics.inverse_dynamics`) on 8 samples per period of the highest harmonic, with
  the analytic Jacobian of Pinocchio's ``computeRNEADerivatives``, and verified on the output grid
  (every Δ); a violation there tightens the bound and re-polishes. Every joint must also move:
  its RMS deviation from its mean is at least ``min_motion`` × half its span (see
  :data:`DEFAULT_MIN_MOTION`).
- **Objective.** ``criterion="cond"`` (default): the condition number of the base-parameter
  regressor (:mod:`dynid.identify.base`) stacked over one period, every column scaled to unit norm
  (so that it does not depend on the units of the parameters). ``criterion="logdet"``:
  D-optimality, :math:`-\log\det(Y^T W^2 Y / K)/r` with the rows of joint j in units of its effort
  limit (W = diag(1/τ_max)), which rewards large torques as well as independent columns. The
  condition number is the default: it is the figure the design is judged by and the one that
  bounds the error amplification of least squares; on arm4 and UR5 it reached 3.0–3.5× lower
  condition numbers than log-det (which in turn gave lower errors when torque noise dominates;
  README, "Excitation design"). Column normalisation makes it blind to how *much* a column is
  excited, hence the motion floor.
- **A smooth condition number.** σ_max/σ_min is not differentiable where the extreme singular
  values are multiple, and its optimum is exactly such a point (the smallest ones coalesce):
  SLSQP on log σ_max/σ_min stalled there, every start ending at its iteration limit. The
  optimiser minimises instead the smooth upper bound
  :math:`\frac{1}{2p}[\log\sum\lambda_i^p + \log\sum\lambda_i^{-p}]` of the eigenvalues λ = σ²
  of the normalised information matrix, which exceeds log σ_max/σ_min by at most (log r)/p,
  first at p = 20 (it shapes the whole spectrum), then at p = 100 (its ends): see
  :data:`SOFT_POWERS`. Starts are ranked by the condition number itself. Column normalisation
  and the logarithm keep the figure below ~1e2 (other tools report their condition-number
  gradient breaking down above 1e8).
- **Gradient.** Exact, from the eigen-decomposition (:func:`_criterion`) and the derivatives of
  each sample's regressor along q_j, q̇_j, q̈_j (the regressor is linear in q̈ and quadratic in
  q̇), chained through the Fourier basis: K (3n + 1) regressor rows per gradient instead of the
  K (nH + 1) of finite differences along every coefficient (verified against central
  differences in the tests).
- **Optimiser.** scipy's SLSQP from the best ``starts`` of ``screen × starts`` seeded random
  trajectories scaled into the limits (the criterion has many local optima). SLSQP's cost grows
  with the number of constraint rows, so redundant ones are left out: a joint whose span window
  is free gets the bound of its window's centre instead of position rows.

BLAS threads are limited to one during the design (``dynid._threads.serial_blas``): on small
matrices a shared machine's threaded BLAS was measured 30–200× slower than one thread.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dynid._threads import serial_blas
from dynid.exceptions import ConstraintError, InputError
from dynid.setpoints import FourierSetpoint

__all__ = [
    "CRITERIA",
    "DEFAULT_FILTER",
    "DEFAULT_MARGIN",
    "DEFAULT_MIN_MOTION",
    "DEFAULT_SPAN",
    "PASSBAND_TOLERANCE",
    "ExcitationResult",
    "StartResult",
    "condition_number",
    "design_excitation",
    "passband_edge",
    "random_fourier",
    "write_trajectory",
]

CRITERIA = ("cond", "logdet")
#: Powers p of the smooth condition number the optimiser minimises (see :func:`_soft_log_cond`),
#: in turn for every start (continuation): within (log r)/p of log σ_max/σ_min, a factor ≤ 1.2
#: for r = 36 base parameters at p = 20, ≤ 1.04 at p = 100 (a further stage at p = 400 changed
#: the UR5 designs by < 0.5 %).
SOFT_POWERS = (20.0, 100.0)
#: The first of them: the power of the criterion outside the continuation.
SOFT_POWER = SOFT_POWERS[0]
#: The filter the passband criterion assumes by default: the Harris filter M = 80, n = 4 (at
#: Δ = 1 ms, 80 ms of half-width: the pilot filter of the automatic filter choice).
DEFAULT_FILTER = "harris:80:4"
#: Largest relative error of G_0, G_1, G_2 accepted up to the highest harmonic.
PASSBAND_TOLERANCE = 0.01
#: Default distance kept from the position limits [rad].
DEFAULT_MARGIN = 0.1
#: Default largest peak-to-peak motion of a joint [rad]: half a turn. URDF limits are often those
#: of a joint that may turn freely (UR5: ±2π), and nothing here knows the floor or the robot's own
#: links; a wider motion is asked for with ``span`` (``inf``: the whole range).
DEFAULT_SPAN = np.pi
#: Default floor on every joint's motion: RMS deviation from its mean ≥ 0.2 × half its span. The
#: column-normalised condition number does not see how *much* a column is excited, only how
#: independent it is: without a floor the optimiser left arm4's joint 1 within 0.1 rad, and its
#: torque then drowned in the sensor noise.
DEFAULT_MIN_MOTION = 0.2
#: Default number of harmonics H. With the rest conditions the first harmonic's coefficients
#: are fixed by the others, so H = 6 leaves five free sine/cosine pairs per joint: the freedom of
#: Swevers' five-harmonic design. With H = 5 (four free pairs) the UR5 designs reached condition
#: numbers 2.80-2.88, 3.8-4.9x below random trajectories (seeds 0-2); with H = 6, 2.52-2.63 and
#: 5.3-5.7x for four seeds in five (README).
DEFAULT_HARMONICS = 6
#: Longest default period [s] (Swevers' 0.1 Hz base frequency).
DEFAULT_LONGEST_PERIOD = 10.0
# Forward-difference step of the objective's gradient (variables are O(1)).
_FD_STEP = 1e-6


# ---------------------------------------------------------------------------------------------
# Passband of a derivative filter
# ---------------------------------------------------------------------------------------------


def _response(estimator: Any) -> Any:
    """ω ↦ G_i(ω), i = 0..order, of a linear estimator: its own formula, or its impulse response."""
    if hasattr(estimator, "frequency_response"):
        return lambda omega: np.asarray(estimator.frequency_response(omega))
    # Any linear, time-invariant estimator: the middle output sample of a signal far longer than
    # the edges is Σ_p h_i[p] x[p]; filtering the unit impulses gives h_i, hence
    # G_i(ω) = Σ_p h_i[p] e^{iωΔ(p - mid)}.
    half = int(getattr(estimator, "edge_samples", 0)) + 64
    impulses = np.eye(2 * half + 1)
    taps = np.asarray(estimator.apply(impulses, axis=0))[:, half, :]  # (order + 1, 2 half + 1)
    offsets = float(estimator.dt) * (np.arange(2 * half + 1) - half)
    return lambda omega: taps @ np.exp(1j * np.outer(offsets, omega))


def passband_edge(
    estimator: Any, tolerance: float = PASSBAND_TOLERANCE, *, orders: int = 2
) -> float:
    r"""Edge of the accurate passband of a derivative estimator [rad/s].

    The largest ω such that for every ω' ≤ ω and every derivative i = 0..``orders``,

    .. math:: |G_i(\omega') - (i\omega')^i| \,/\, \omega'^i \le \text{tolerance},

    with :math:`G_i` the estimator's transmittance (eq. (18)); scanned on a grid of 4000
    frequencies up to the Nyquist frequency π/Δ, then refined by bisection.

    Args:
        estimator: a :class:`~dynid.filters.base.DerivativeEstimator` of order ≥ ``orders``.
        tolerance: largest relative error (default 1 %).
        orders: highest derivative checked (2: q̈, the one identification needs).

    Raises:
        InputError: if the estimator's order is below ``orders``.
    """
    if int(estimator.order) < orders:
        raise InputError(
            f"filter {estimator.name} estimates derivatives up to order {estimator.order}; "
            f"excitation design needs order {orders} (q̈)"
        )
    nyquist = np.pi / float(estimator.dt)
    response = _response(estimator)

    def error(w: np.ndarray) -> np.ndarray:
        g = response(w)[: orders + 1]
        ideal = (1j * w)[None, :] ** np.arange(orders + 1)[:, None]
        return (np.abs(g - ideal) / np.abs(w)[None, :] ** np.arange(orders + 1)[:, None]).max(0)

    # A geometric grid: the error is a power of ω at low frequencies, where it is far below any
    # tolerance; the low end must not be 0 (division by ω^i).
    grid = np.geomspace(nyquist * 1e-5, nyquist, 4000)
    bad = np.flatnonzero(error(grid) > tolerance)
    if bad.size == 0:
        return float(nyquist)
    if bad[0] == 0:
        return 0.0
    lo, hi = grid[bad[0] - 1], grid[bad[0]]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if error(np.array([mid]))[0] > tolerance:
            hi = mid
        else:
            lo = mid
    return float(lo)


# ---------------------------------------------------------------------------------------------
# Condition number of the base regressor
# ---------------------------------------------------------------------------------------------


def _base(robot: Any, armature: bool, friction: str) -> Any:
    from dynid.identify.base import base_parameters, structural_regressor
    from dynid.parametrization import StandardInertial

    param = StandardInertial(robot, armature=armature, friction=friction)
    y = structural_regressor(robot.model, armature=armature, friction=friction)
    return base_parameters(y, param.names)


def _normalised_gram(yb: np.ndarray) -> np.ndarray:
    """Ŷᵀ Ŷ of stacked base regressors (..., N, r) with unit-norm columns."""
    gram = np.swapaxes(yb, -1, -2) @ yb
    d = np.sqrt(np.einsum("...ii->...i", gram))
    d = np.where(d > 0, d, 1.0)
    return gram / (d[..., :, None] * d[..., None, :])


def _log_sigma(gram: np.ndarray) -> np.ndarray:
    """Log σ_i (ascending) of the regressors whose normalised Gram matrices are ``gram``."""
    lam = np.linalg.eigvalsh(gram)
    # Eigenvalues of the Gram matrix are σ²; rounding can push the smallest below zero.
    return 0.5 * np.log(np.maximum(lam, np.finfo(float).tiny))


def _soft_log_cond(lam: np.ndarray, power: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Smooth upper bound of log σ_max/σ_min from Gram eigenvalues λ (..., r), and ∂/∂λ.

    :math:`\frac{1}{2p}\left[\log\sum_i \lambda_i^{p} + \log\sum_i \lambda_i^{-p}\right]`:
    the log of the ratio of the p-th power means of σ² and σ⁻², halved. It is at least
    log σ_max/σ_min and exceeds it by at most (log r)/p.
    """
    from scipy.special import logsumexp, softmax

    ll = np.log(lam)
    value = 0.5 * (logsumexp(power * ll, axis=-1) + logsumexp(-power * ll, axis=-1)) / power
    slope = 0.5 * (softmax(power * ll, axis=-1) - softmax(-power * ll, axis=-1)) / lam
    return value, slope


def _criterion(
    yb: np.ndarray,
    criterion: str,
    weight: np.ndarray,
    *,
    gradient: bool = False,
    power: float = SOFT_POWER,
) -> Any:
    r"""The objective of stacked base regressors ``yb`` (..., K, n, r) [and its gradient].

    ``"cond"``: the smooth upper bound (:func:`_soft_log_cond`, p = :data:`SOFT_POWER`) of
    log σ_max/σ_min of the column-normalised regressor. ``"logdet"``:
    :math:`-\frac1r \log\det(Y^T W^2 Y / K)`, rows weighted by ``weight`` (n,) [1/N·m],
    computed as the log column norms plus the log-determinant of the normalised matrix, which
    keeps it accurate whatever the units of the columns.

    With ``gradient``, also ∂f/∂Y (same shape as ``yb``), from the eigen-decomposition of the
    normalised Gram matrix A = D⁻¹ S D⁻¹ (S = YᵀY, D² = diag S): for f = Σ φ(λ_i),
    df = tr(Φ dA) with Φ = V diag(φ') Vᵀ, and dA's dependence on D gives
    ∂f/∂Y = 2 Y (D⁻¹ Φ D⁻¹ − diag((ΦA)_cc / S_cc)).
    """
    k, n, r = yb.shape[-3:]
    lead = yb.shape[:-3]
    if criterion == "cond":
        y = yb.reshape(*lead, k * n, r)
    else:
        y = (yb * weight[:, None]).reshape(*lead, k * n, r)
    gram = np.swapaxes(y, -1, -2) @ y
    d2 = np.maximum(np.einsum("...ii->...i", gram), np.finfo(float).tiny)
    d = np.sqrt(d2)
    a = gram / (d[..., :, None] * d[..., None, :])
    lam, vec = np.linalg.eigh(a)
    lam = np.maximum(lam, np.finfo(float).tiny)
    if criterion == "cond":
        value, slope = _soft_log_cond(lam, power)
    else:
        # -(1/r) log det(S / K) = -(1/r) [Σ log d² - r log K + Σ log λ].
        value = -(np.log(d2).sum(-1) - r * np.log(k) + np.log(lam).sum(-1)) / r
        slope = -1.0 / (r * lam)
    if not gradient:
        return value
    phi = (vec * slope[..., None, :]) @ np.swapaxes(vec, -1, -2)
    psi = phi / (d[..., :, None] * d[..., None, :])
    diag = np.einsum("...ij,...ji->...i", phi, a) / d2
    if criterion == "logdet":
        # The column norms enter f directly as well: ∂(-(1/r) Σ log S_cc)/∂S_cc = -1/(r S_cc).
        diag = diag + 1.0 / (r * d2)
    psi = psi - diag[..., :, None] * np.eye(r)
    grad = 2.0 * (y @ psi).reshape(*lead, k, n, r)
    if criterion != "cond":
        grad = grad * weight[:, None]
    return value, grad


def _figures(gram: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(log condition number, log det / r) of normalised Gram matrices (..., r, r)."""
    ls = _log_sigma(gram)
    return ls[..., -1] - ls[..., 0], 2.0 * ls.mean(axis=-1)


@serial_blas
def condition_number(
    robot: Any,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    *,
    armature: bool = False,
    friction: str = "none",
    base: Any = None,
) -> float:
    """Condition number of the column-normalised base-parameter regressor along a motion.

    The regressor of the standard parameters (:func:`~dynid.identify.regressor.
    joint_torque_regressor`) is stacked over the K samples, reduced to the base columns
    (:func:`~dynid.identify.base.base_parameters` of the structural regressor), every column is
    scaled to unit norm, and σ_max/σ_min is returned.

    Args:
        robot: the :class:`~dynid.robot.Robot`.
        q: positions (K, n) [rad].
        dq: velocities (K, n) [rad/s].
        ddq: accelerations (K, n) [rad/s²].
        armature: include the armature columns.
        friction: friction columns (``"none"``, ``"viscous"``, ``"coulomb"``,
            ``"viscous+coulomb"``).
        base: precomputed :class:`~dynid.identify.base.BaseParameters` (must match the columns).
    """
    base = _base(robot, armature, friction) if base is None else base
    log_cond, _ = _motion_figures(robot, base, q, dq, ddq, armature, friction)
    return float(np.exp(log_cond))


def _motion_figures(
    robot: Any,
    base: Any,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    armature: bool,
    friction: str,
) -> tuple[float, float]:
    """(log condition number, log det / r) of the normalised base regressor along a motion."""
    from dynid.identify.regressor import joint_torque_regressor

    y = joint_torque_regressor(
        robot.model, robot.data, q, dq, ddq, armature=armature, friction=friction
    )
    log_cond, mean_log = _figures(_normalised_gram(base.columns(y).reshape(-1, base.rank)))
    return float(log_cond), float(mean_log)


# ---------------------------------------------------------------------------------------------
# Limits
# ---------------------------------------------------------------------------------------------


def _per_joint(
    name: str, value: Any, robot: Any, default: np.ndarray, *, allow_none: bool = True
) -> np.ndarray:
    """A per-joint option: scalar, (n,) sequence or {joint: value} mapping (others: default)."""
    names = robot.joint_names
    n = len(names)
    out = np.array(default, dtype=float, copy=True)
    if value is None:
        return out
    if isinstance(value, Mapping):
        for joint, v in value.items():
            if joint not in names:
                raise InputError(
                    f"{name}: unknown joint {joint!r} (joints: {', '.join(names)})", joint=joint
                )
            out[names.index(joint)] = np.nan if (v is None and allow_none) else float(v)
        return out
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise InputError(f"{name} has {arr.size} values; give 1 or {n} (one per joint)")
    return arr.copy()


@dataclass(frozen=True)
class _Limits:
    lower: np.ndarray  # box the motion must stay in: range less margins, or the centred span [rad]
    upper: np.ndarray
    span: np.ndarray  # largest peak-to-peak motion [rad] (<= upper - lower)
    velocity: np.ndarray  # [rad/s]
    acceleration: np.ndarray  # [rad/s²] (inf: not constrained)
    torque: np.ndarray  # [N·m] (inf: not constrained)
    torque_range: np.ndarray  # effort limits [N·m] (weights of the D-criterion)
    joint_lower: np.ndarray  # the robot's own position limits [rad]
    joint_upper: np.ndarray


def _limits(
    robot: Any,
    *,
    margin: Any,
    span: Any,
    center: Any,
    position_limits: Any,
    velocity_limit: Any,
    acceleration_limit: Any,
    torque_limit: Any,
    velocity_fraction: float,
    torque_fraction: float | None,
) -> _Limits:
    names = robot.joint_names
    n = len(names)
    lower, upper = robot.lower.copy(), robot.upper.copy()
    if position_limits is not None:
        if isinstance(position_limits, Mapping):
            for joint, pair in position_limits.items():
                j = _joint(robot, joint, "position limits")
                lower[j], upper[j] = _pair(f"position limits of {joint}", pair)
        else:
            arr = np.asarray(position_limits, dtype=float)
            if arr.shape != (n, 2):
                raise InputError(f"position limits have shape {arr.shape}, expected ({n}, 2)")
            lower, upper = arr[:, 0].copy(), arr[:, 1].copy()
    for j, joint in enumerate(names):
        if not (np.isfinite(lower[j]) and np.isfinite(upper[j]) and upper[j] > lower[j]):
            raise ConstraintError(
                f"joint {joint} has no position limits (lower {lower[j]:.6g}, upper "
                f"{upper[j]:.6g}); give them, e.g. --position-limit {joint}=-1.5,1.5",
                joint=joint,
            )
    margin = _per_joint("margin", margin, robot, np.full(n, DEFAULT_MARGIN))
    vel = _per_joint("velocity limit", velocity_limit, robot, robot.velocity_limit)
    eff = _per_joint("torque limit", torque_limit, robot, robot.effort_limit)
    acc = _per_joint("acceleration limit", acceleration_limit, robot, np.full(n, np.inf))
    asked = _per_joint("span", span, robot, np.full(n, np.nan))
    center = _per_joint("center", center, robot, np.full(n, np.nan))
    for j, joint in enumerate(names):
        width = upper[j] - lower[j]
        if not (np.isfinite(margin[j]) and margin[j] >= 0):
            raise InputError(f"margin of joint {joint} must be >= 0 [rad], got {margin[j]}")
        room = width - 2 * margin[j]
        if room <= 0:
            raise ConstraintError(
                f"position margin {margin[j]:.4g} rad of joint {joint} leaves no room in its "
                f"range [{lower[j]:.4g}, {upper[j]:.4g}]; use a smaller --margin (e.g. "
                f"--margin {joint}={0.25 * width:.3g}), or keep the joint still with --lock "
                f"{joint}={0.5 * (lower[j] + upper[j]):.4g}",
                joint=joint,
            )
        if not (np.isfinite(vel[j]) and vel[j] > 0):
            raise ConstraintError(
                f"joint {joint} has no velocity limit ({vel[j]:.6g} rad/s); give one, e.g. "
                f"--velocity-limit {joint}=2",
                joint=joint,
            )
        if torque_fraction is not None and not (np.isfinite(eff[j]) and eff[j] > 0):
            raise ConstraintError(
                f"joint {joint} has no effort limit ({eff[j]:.6g} N·m); give one, e.g. "
                f"--torque-limit {joint}=50",
                joint=joint,
            )
        if not (acc[j] > 0):
            raise ConstraintError(
                f"acceleration limit of joint {joint} must be > 0 [rad/s²], got {acc[j]:.6g}",
                joint=joint,
            )
        if not np.isnan(asked[j]):
            if not asked[j] > 0:
                raise InputError(f"span of joint {joint} must be > 0 [rad], got {asked[j]}")
            if np.isfinite(asked[j]) and asked[j] > room * (1 + 1e-12):
                raise ConstraintError(
                    f"span {asked[j]:.4g} rad of joint {joint} is wider than its range "
                    f"[{lower[j]:.4g}, {upper[j]:.4g}] less the margins ({room:.4g} rad); "
                    f"use --span {joint}={room:.4g} or less",
                    joint=joint,
                )
        if not np.isnan(center[j]) and not (
            lower[j] + margin[j] < center[j] < upper[j] - margin[j]
        ):
            raise ConstraintError(
                f"centre {center[j]:.4g} rad of joint {joint} is outside its range "
                f"[{lower[j]:.4g}, {upper[j]:.4g}] less the margins",
                joint=joint,
            )
    box_lo, box_hi = lower + margin, upper - margin
    # A revolute joint's dynamics repeat every 2π: a range wider than that adds no configuration,
    # so the box is the turn centred on mid-range (±π for UR5's ±2π joints, also the default
    # range of the position A/D converter of dynid simulate).
    mid = 0.5 * (lower + upper)
    # An explicit wider span (inf: the whole range) keeps the whole range.
    turn = (
        np.array(
            [
                not str(robot.model.joints[j + 1].shortname()).startswith("JointModelP")
                for j in range(n)
            ]
        )
        & (box_hi - box_lo > 2 * np.pi)
        & ~(asked > 2 * np.pi - 2 * margin)
    )
    box_lo = np.where(turn, np.maximum(box_lo, mid - np.pi), box_lo)
    box_hi = np.where(turn, np.minimum(box_hi, mid + np.pi), box_hi)
    span = np.minimum(np.where(np.isnan(asked), DEFAULT_SPAN, asked), box_hi - box_lo)
    # With a centre the span is a fixed window (shifted inside the range if the centre is near
    # a limit); without one the window may lie anywhere in the range (the optimiser places it).
    fixed = ~np.isnan(center)
    lo_w = np.clip(center - span / 2, box_lo, box_hi - span)
    lo_s = np.where(fixed, lo_w, box_lo)
    hi_s = np.where(fixed, lo_w + span, box_hi)
    tq = np.full(n, np.inf) if torque_fraction is None else torque_fraction * eff
    return _Limits(
        lower=lo_s,
        upper=hi_s,
        span=span,
        velocity=velocity_fraction * vel,
        acceleration=acc,
        torque=tq,
        torque_range=eff,
        joint_lower=lower,
        joint_upper=upper,
    )


def _joint(robot: Any, joint: str, what: str) -> int:
    if joint not in robot.joint_names:
        raise InputError(
            f"{what}: unknown joint {joint!r} (joints: {', '.join(robot.joint_names)})",
            joint=joint,
        )
    return robot.joint_names.index(joint)


def _pair(what: str, pair: Any) -> tuple[float, float]:
    arr = np.asarray(pair, dtype=float).reshape(-1)
    if arr.size != 2 or not np.all(np.isfinite(arr)):
        raise InputError(f"{what} must be two finite numbers LO,HI, got {pair!r}")
    return float(arr[0]), float(arr[1])


# ---------------------------------------------------------------------------------------------
# Fourier basis with the rest conditions eliminated
# ---------------------------------------------------------------------------------------------


class _Basis:
    """Map from the free variables x_j (m,) of a joint to its Fourier series and samples.

    Full coefficients per joint: [c, a_1..a_H, b_1..b_H]; with the box centre μ_j and half-width
    s_j, full_j = μ_j e_0 + s_j T x_j. Sine and cosine coefficients are divided by k, so a unit
    variable moves the velocity by about s_j ω_f whatever the harmonic.
    """

    def __init__(self, harmonics: int, omega: float, rest: bool) -> None:
        h = harmonics
        self.harmonics, self.omega, self.rest = h, omega, rest
        k = np.arange(1, h + 1, dtype=float)
        first = 2 if rest else 1
        free = np.arange(first, h + 1)
        m = 1 + 2 * free.size
        t = np.zeros((2 * h + 1, m))
        t[0, 0] = 1.0
        for col, kk in enumerate(free):
            t[kk, 1 + col] = 1.0 / kk  # a_k
            t[h + kk, 1 + free.size + col] = 1.0 / kk  # b_k
        if rest:
            # q̇(0) = ω Σ k a_k = 0 and q̈(0) = -ω² Σ k² b_k = 0 fix a_1 and b_1.
            t[1, :] = -(k[:, None] * t[1 : h + 1, :]).sum(0)
            t[h + 1, :] = -((k**2)[:, None] * t[h + 1 :, :]).sum(0)
        self.T = t
        self.m = m

    def matrices(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P0, P1, P2): samples of q, q̇, q̈ per unit variable, each (K, m)."""
        h, w = self.harmonics, self.omega
        kw = w * np.arange(1, h + 1)
        ph = np.outer(t, kw)
        s, c = np.sin(ph), np.cos(ph)
        ones = np.ones((t.size, 1))
        zeros = np.zeros((t.size, 1))
        f0 = np.hstack([ones, s, c])
        f1 = np.hstack([zeros, c * kw, -s * kw])
        f2 = np.hstack([zeros, -s * kw**2, -c * kw**2])
        return f0 @ self.T, f1 @ self.T, f2 @ self.T

    def setpoint(
        self, x: np.ndarray, mid: np.ndarray, half: np.ndarray, names: Sequence[str]
    ) -> FourierSetpoint:
        """The :class:`FourierSetpoint` of variables x (n, m)."""
        full = (x @ self.T.T) * half[:, None]
        h = self.harmonics
        return FourierSetpoint(
            mid + full[:, 0], full[:, 1 : h + 1], full[:, h + 1 :], self.omega, joint_names=names
        )


def _grid(period: float, points: int) -> np.ndarray:
    return period * np.arange(points) / points


class _Problem:
    """Objective and constraints of the design in the variables z = [x (n·m), e (n_w)].

    x holds the scaled Fourier variables of every joint (:class:`_Basis`), e the centre of the
    span window of the joints whose span is narrower than their box (scaled like x): the window
    is free, so the constraint ``|q_j(t) - c_j| <= S_j / 2`` with c_j a variable bounds the
    peak-to-peak motion by S_j, linearly.
    """

    def __init__(
        self,
        robot: Any,
        basis: _Basis,
        limits: _Limits,
        base: Any,
        *,
        armature: bool,
        friction: str,
        criterion: str,
        objective_points: int,
        grid_points: int,
        torque_points: int = 8,
        min_motion: float = 0.0,
    ) -> None:
        self.robot, self.basis, self.limits, self.base = robot, basis, limits, base
        self.armature, self.friction, self.criterion = armature, friction, criterion
        self.n = robot.nq
        self.m = basis.m
        self.nx = self.n * self.m
        self.mid = 0.5 * (limits.lower + limits.upper)
        self.half = 0.5 * (limits.upper - limits.lower)
        self.windowed = np.flatnonzero(limits.span < (limits.upper - limits.lower) * (1 - 1e-9))
        self.size = self.nx + self.windowed.size
        period = 2 * np.pi / basis.omega
        h = basis.harmonics
        self.t_obj = _grid(period, objective_points)
        self.obj = basis.matrices(self.t_obj)
        self.t_con = _grid(period, grid_points * h)
        self.con = basis.matrices(self.t_con)
        # Torques are not band-limited (no Bernstein bound): a coarser grid, verified at every Δ
        # afterwards (:func:`_enforce_dense`).
        self.t_torque = _grid(period, torque_points * h)
        self.torque_grid = basis.matrices(self.t_torque)
        # Bernstein: |p(t)| <= max_grid |p| / (1 - (ω_H δ)²/8) for a degree-H trigonometric
        # polynomial p sampled every δ.
        step = period / (grid_points * h)
        self.rho = 1.0 - (h * basis.omega * step) ** 2 / 8.0
        self.torque_rho = 1.0
        self.min_motion = min_motion
        # Sine and cosine rows of T: 0.5 |T_osc x_j|² is the mean square of q_j - c_j over s_j².
        self._osc = basis.T[1:]
        # Rows of the D-criterion in units of each joint's torque range: the torque sensors'
        # resolution (and noise) scales with it.
        ref = limits.torque_range
        self.weight = 1.0 / np.where(np.isfinite(ref) & (ref > 0), ref, 1.0)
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
        """The :class:`FourierSetpoint` of variables z."""
        return self.basis.setpoint(z[: self.nx].reshape(self.n, self.m), self.mid, self.half, names)

    # -- objective --------------------------------------------------------------------------

    def set_power(self, power: float) -> None:
        """Use the smooth condition number of power p from now on."""
        if power != self.power:
            self.power = float(power)
            self._cache = None

    def _values(self, zs: np.ndarray, criterion: str | None = None) -> np.ndarray:
        """Objective of a batch of variable vectors (B, size) in one regressor call.

        ``criterion="exact"``: the log condition number itself (not its smooth bound).
        """
        from dynid.identify.regressor import joint_torque_regressor

        b = zs.shape[0]
        k = self.t_obj.size
        states = [self.states(z, self.obj) for z in zs]
        y = joint_torque_regressor(
            self.robot.model,
            self.robot.data,
            np.concatenate([s[0] for s in states]),
            np.concatenate([s[1] for s in states]),
            np.concatenate([s[2] for s in states]),
            armature=self.armature,
            friction=self.friction,
        )
        yb = self.base.columns(y).reshape(b, k, self.n, self.base.rank)
        self.evaluations += b
        if criterion == "exact":
            return _figures(_normalised_gram(yb.reshape(b, k * self.n, self.base.rank)))[0]
        return _criterion(yb, criterion or self.criterion, self.weight, power=self.power)

    def objective(self, z: np.ndarray) -> float:
        """The criterion at z (cached for the gradient call at the same point)."""
        key = z.tobytes()
        if self._cache is None or self._cache[0] != key:
            self._cache = (key, float(self._values(z[None])[0]))
        return self._cache[1]

    def gradient(self, z: np.ndarray) -> np.ndarray:
        """Exact gradient of the criterion (caches the value at z too).

        ∂f/∂Y from :func:`_criterion`, contracted with the derivatives of every sample's
        regressor along q_j, q̇_j and q̈_j: Y is linear in q̈ (a unit step is exact), quadratic
        in q̇ and smooth in q (forward differences of step :data:`_FD_STEP`), so one batch of
        K (3n + 1) regressors replaces the K (n m + 1) of differences along every variable;
        the chain rule through the Fourier basis does the rest.
        """
        from dynid.identify.regressor import joint_torque_regressor

        q, dq, ddq = self.states(z, self.obj)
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
            armature=self.armature,
            friction=self.friction,
        )
        yb = self.base.columns(y).reshape(k, 3 * n + 1, n, self.base.rank)
        y0 = yb[:, 0]
        value, dfdy = _criterion(y0, self.criterion, self.weight, gradient=True, power=self.power)
        self.evaluations += 1
        # ⟨∂f/∂Y_k, ∂Y_k/∂s⟩ for s = q_j, q̇_j, q̈_j: (K, 3n).
        diff = yb[:, 1:] - y0[:, None]
        scale = np.concatenate([np.full(2 * n, 1.0 / _FD_STEP), np.ones(n)])
        g = np.einsum("kir,ksir->ks", dfdy, diff) * scale
        p0, p1, p2 = self.obj
        gx = g[:, :n].T @ p0 + g[:, n : 2 * n].T @ p1 + g[:, 2 * n :].T @ p2  # (n, m)
        grad = np.zeros(z.size)
        grad[: self.nx] = (gx * self.half[:, None]).reshape(-1)
        self._cache = (z.tobytes(), float(value))
        return grad

    # -- constraints --------------------------------------------------------------------------

    def _linear_matrix(self) -> np.ndarray:
        """Rows A with A z ∈ [-ρ, ρ]: position box, span windows, velocity, acceleration."""
        p0, p1, p2 = self.con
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

    def _torque_terms(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scaled torques τ/τ_max (K, n) on the constraint grid and their Jacobian (K, n, nx)."""
        key = z.tobytes()
        if self._torque_cache is None or self._torque_cache[0] != key:
            self._torque_cache = (key, *self._torque_eval(z))
        return self._torque_cache[1], self._torque_cache[2]

    def _torque_eval(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        import pinocchio as pin

        from dynid.dynamics import COULOMB_EPS, friction_torque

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
        tau += friction_torque(model, dq)
        fc = np.asarray(model.friction, dtype=float)
        slope = np.asarray(model.damping, dtype=float) + fc / COULOMB_EPS * (
            1.0 - np.tanh(dq / COULOMB_EPS) ** 2
        )
        d_v[:, np.arange(n), np.arange(n)] += slope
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
        r, _ = self._torque_terms(z)
        r = r[:, np.isfinite(self.limits.torque)].reshape(-1)
        return np.concatenate([self.torque_rho - r, self.torque_rho + r])

    def torque_jac(self, z: np.ndarray) -> np.ndarray:
        """Jacobian of :meth:`torque`."""
        _, jac = self._torque_terms(z)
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

    def constraints(self) -> list[dict[str, Any]]:
        """The constraints in scipy's SLSQP format."""
        out = [{"type": "ineq", "fun": self.linear, "jac": self.linear_jac}]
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
                r, _ = self._torque_terms(z)
                worst = np.abs(r).max(axis=0)
                if np.all(worst <= fill):
                    break
                # The torque is not proportional to the amplitude (gravity): shrink and re-check.
                shrink = np.where(worst > fill, 0.9 * fill / worst, 1.0)
                xm = z[: self.nx].reshape(self.n, self.m).copy()
                xm[:, 1:] *= shrink[:, None]
                z[: self.nx] = xm.reshape(-1)
        return z


# ---------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StartResult:
    """One start of the optimiser.

    Attributes:
        candidate: index c of the screened random trajectory the start came from (drawn with
            the seed sequence [seed, c]).
        condition_number: condition number reached (objective grid).
        objective: the criterion's value reached.
        feasible: whether the limits hold on the constraint grid.
        iterations: SLSQP iterations.
        seconds: wall time [s].
        message: SLSQP's exit message.
    """

    candidate: int
    condition_number: float
    objective: float
    feasible: bool
    iterations: int
    seconds: float
    message: str


@dataclass(frozen=True)
class ExcitationResult:
    """A designed excitation trajectory and the figures that judge it.

    Attributes:
        setpoint: the trajectory, a :class:`~dynid.setpoints.FourierSetpoint` with the robot's
            joint names (``.position``, ``.velocity``, ``.acceleration`` at any time).
        duration: length of the excitation [s] (a whole number of periods).
        period: period T [s].
        harmonics: number of harmonics H.
        base_frequency: 1/T [Hz].
        bandwidth: limit on the highest harmonic used for the design [Hz].
        passband: edge of the filter's accurate passband [Hz] (see :func:`passband_edge`).
        filter_name: the filter the passband refers to.
        rest: whether the trajectory starts and ends at rest.
        criterion: ``"cond"`` or ``"logdet"``.
        condition_number: condition number of the column-normalised base regressor over one
            period (``evaluation_points`` samples).
        log_det: mean log eigenvalue of the normalised information matrix ŶᵀŶ (≤ 0).
        baseline_condition_numbers: the same figure for random Fourier trajectories with the
            same harmonics and per-joint span (see :func:`random_fourier`).
        base_names: names of the base parameters (their leading standard parameter).
        usage: peak share of each limit per joint on the output grid (every ``dt``):
            ``"position"`` (of the range within the margins, or of the fixed window around
            ``center``), ``"span"`` (peak-to-peak of the allowed span), ``"velocity"``,
            ``"acceleration"`` (of the given limits; 0 when none), ``"torque"`` (of the allowed
            torque, ``torque_fraction`` × effort limit).
        span: peak-to-peak motion of every joint [rad].
        center: middle of the motion of every joint [rad].
        starts: one :class:`StartResult` per start.
        seconds: wall time of the whole design [s].
        evaluations: objective evaluations (trajectories whose regressor was built).
        dt: sampling period of :meth:`sample` by default [s].
        joint_names: the robot's joints, in column order.
        passband_tolerance: relative error defining the passband.
    """

    setpoint: FourierSetpoint
    duration: float
    period: float
    harmonics: int
    base_frequency: float
    bandwidth: float
    passband: float
    filter_name: str
    rest: bool
    criterion: str
    condition_number: float
    log_det: float
    baseline_condition_numbers: np.ndarray
    base_names: tuple[str, ...]
    usage: dict[str, np.ndarray]
    span: np.ndarray
    center: np.ndarray
    starts: tuple[StartResult, ...]
    seconds: float
    evaluations: int
    dt: float
    joint_names: tuple[str, ...] = field(default=())
    passband_tolerance: float = PASSBAND_TOLERANCE

    @property
    def baseline_median(self) -> float:
        """Median condition number of the random trajectories (nan without any)."""
        b = self.baseline_condition_numbers
        return float(np.median(b)) if b.size else float("nan")

    @property
    def improvement(self) -> float:
        """Baseline median / achieved condition number (> 1: the design is better)."""
        return self.baseline_median / self.condition_number

    def sample(self, dt: float | None = None) -> tuple[np.ndarray, ...]:
        """(t, q, q̇, q̈) every ``dt`` [s] from 0 to the duration inclusive; arrays (K,), (K, n)."""
        dt = self.dt if dt is None else float(dt)
        t = dt * np.arange(round(self.duration / dt) + 1)
        sp = self.setpoint
        return t, sp.position(t), sp.velocity(t), sp.acceleration(t)

    def summary(self) -> str:
        """A few lines for the terminal."""
        best = min(self.starts, key=lambda s: s.objective) if self.starts else None
        lines = [
            f"{len(self.joint_names)} joints, {self.harmonics} harmonics of "
            f"{self.base_frequency:.4g} Hz (period {self.period:.4g} s, highest "
            f"{self.harmonics * self.base_frequency:.4g} Hz; {self.filter_name} accurate to "
            f"{self.passband_tolerance * 100:g} % up to {self.passband:.4g} Hz), "
            f"{self.duration:g} s" + (", starts and ends at rest" if self.rest else ""),
            f"condition number {self.condition_number:.4g} (column-normalised base regressor, "
            f"{len(self.base_names)} base parameters)"
            + (
                f"; random Fourier trajectories with the same harmonics and spans: median "
                f"{self.baseline_median:.4g} ({self.improvement:.1f}x higher)"
                if self.baseline_condition_numbers.size
                else ""
            ),
            f"optimised by {self.criterion} from {len(self.starts)} starts in "
            f"{self.seconds:.1f} s ({self.evaluations} trajectory evaluations)"
            + (f"; best start: candidate {best.candidate}" if best else ""),
            "peak use of the limits: "
            + ", ".join(
                f"{k} {float(np.max(v)):.0%}" for k, v in self.usage.items() if np.max(v) > 0
            ),
        ]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly figures."""
        return {
            "joint_names": list(self.joint_names),
            "duration": self.duration,
            "period": self.period,
            "harmonics": self.harmonics,
            "base_frequency": self.base_frequency,
            "bandwidth": self.bandwidth,
            "passband": self.passband,
            "filter": self.filter_name,
            "rest": self.rest,
            "criterion": self.criterion,
            "condition_number": self.condition_number,
            "log_det": self.log_det,
            "baseline_condition_numbers": self.baseline_condition_numbers.tolist(),
            "baseline_median": self.baseline_median,
            "improvement": self.improvement,
            "usage": {k: v.tolist() for k, v in self.usage.items()},
            "span": self.span.tolist(),
            "center": self.center.tolist(),
            "seconds": self.seconds,
            "setpoint": self.setpoint.describe(),
        }


# ---------------------------------------------------------------------------------------------
# Random baseline
# ---------------------------------------------------------------------------------------------


def random_fourier(
    like: FourierSetpoint,
    span: np.ndarray,
    center: np.ndarray,
    *,
    count: int,
    seed: int = 0,
    rest: bool = True,
    points: int = 400,
) -> list[FourierSetpoint]:
    """Random Fourier trajectories with the harmonics of ``like`` and given spans.

    Every coefficient of every free harmonic is drawn from N(0, 1/k²) (equal expected velocity
    per harmonic), the rest conditions are imposed as in the design, and every joint is then
    shifted and scaled so that its peak-to-peak motion over a period (``points`` samples) is
    ``span`` and its mid-range is ``center``.

    Args:
        like: the designed set-point (harmonics, base frequency, joint names).
        span: peak-to-peak motion per joint (n,) [rad].
        center: mid-range per joint (n,) [rad].
        count: number of trajectories.
        seed: seed of the draws.
        rest: start and end at rest.
        points: samples per period used to measure the span.
    """
    n, h, w = like.n_joints, like.harmonics, like.base_frequency
    basis = _Basis(h, w, rest)
    rng = np.random.default_rng(seed)
    t = _grid(2 * np.pi / w, points)
    p0 = basis.matrices(t)[0]
    out = []
    for _ in range(count):
        x = rng.standard_normal((n, basis.m))
        x[:, 0] = 0.0
        q = p0 @ x.T  # (K, n), unit half-width
        lo, hi = q.min(0), q.max(0)
        scale = np.where(hi > lo, span / np.where(hi > lo, hi - lo, 1.0), 0.0)
        sp = basis.setpoint(x, center - scale * 0.5 * (lo + hi), scale, like.joint_names or ())
        out.append(FourierSetpoint(sp.center, sp.sine, sp.cosine, w, joint_names=like.joint_names))
    return out


# ---------------------------------------------------------------------------------------------
# Design
# ---------------------------------------------------------------------------------------------


def _frequencies(
    duration: float,
    harmonics: int,
    base_frequency: float | None,
    bandwidth: float | None,
    passband: float,
    filter_name: str,
) -> tuple[float, float]:
    """(base frequency [Hz], bandwidth [Hz]) after checking the duration and the passband."""
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 [s], got {duration}")
    if not (isinstance(harmonics, (int, np.integer)) and harmonics >= 1):
        raise InputError(f"harmonics must be an integer >= 1, got {harmonics!r}")
    if bandwidth is None:
        bandwidth = passband
    elif not (np.isfinite(bandwidth) and bandwidth > 0):
        raise InputError(f"bandwidth must be > 0 [Hz], got {bandwidth}")
    elif bandwidth > passband * (1 + 1e-9):
        raise ConstraintError(
            f"bandwidth {bandwidth:.4g} Hz is beyond the accurate passband of {filter_name} "
            f"(1 % error of q̈ at {passband:.4g} Hz); lower --bandwidth or choose a filter with a "
            "wider passband (--filter, smaller M)"
        )
    lowest = 1.0 / duration
    if base_frequency is None:
        # The shortest whole number of periods no longer than DEFAULT_LONGEST_PERIOD each, within
        # the bandwidth.
        periods = max(1, int(np.ceil(duration / DEFAULT_LONGEST_PERIOD - 1e-9)))
        while periods > 1 and harmonics * periods / duration > bandwidth:
            periods -= 1
        base_frequency = periods / duration
    else:
        if not (np.isfinite(base_frequency) and base_frequency > 0):
            raise InputError(f"base frequency must be > 0 [Hz], got {base_frequency}")
        if base_frequency < lowest * (1 - 1e-9):
            raise ConstraintError(
                f"duration {duration:g} s is too short for the lowest harmonic: a base frequency "
                f"of {base_frequency:.4g} Hz has a period of {1 / base_frequency:.4g} s; use a "
                f"duration of at least {1 / base_frequency:.4g} s or a base frequency >= "
                f"{lowest:.4g} Hz"
            )
        periods = duration * base_frequency
        if abs(periods - round(periods)) > 1e-6 * max(1.0, periods):
            k = max(1, int(np.floor(periods)))
            raise ConstraintError(
                f"the period 1/{base_frequency:.6g} Hz does not divide the duration {duration:g} s "
                f"({periods:.4g} periods); use a base frequency of {k / duration:.6g} or "
                f"{(k + 1) / duration:.6g} Hz (whole periods)"
            )
        base_frequency = round(periods) / duration
    highest = harmonics * base_frequency
    if highest > bandwidth * (1 + 1e-9):
        if base_frequency <= lowest * (1 + 1e-9):
            raise ConstraintError(
                f"duration {duration:g} s is too short for {harmonics} harmonics within "
                f"{bandwidth:.4g} Hz: the lowest harmonic is 1/{duration:g} s = {lowest:.4g} Hz, "
                f"so harmonic {harmonics} is at {highest:.4g} Hz; use a duration of at least "
                f"{harmonics / bandwidth:.4g} s or fewer harmonics"
            )
        raise ConstraintError(
            f"harmonic {harmonics} of {base_frequency:.4g} Hz is at {highest:.4g} Hz, beyond the "
            f"bandwidth {bandwidth:.4g} Hz ({filter_name} is accurate to 1 % up to "
            f"{passband:.4g} Hz); lower the base frequency or the number of harmonics"
        )
    return float(base_frequency), float(bandwidth)


@serial_blas
def design_excitation(
    robot: Any,
    duration: float,
    *,
    base_frequency: float | None = None,
    harmonics: int = DEFAULT_HARMONICS,
    bandwidth: float | None = None,
    filter: Any = DEFAULT_FILTER,
    dt: float = 1e-3,
    passband_tolerance: float = PASSBAND_TOLERANCE,
    criterion: str = "cond",
    seed: int = 0,
    starts: int = 4,
    screen: int = 16,
    max_iterations: int = 200,
    rest: bool = True,
    margin: Any = DEFAULT_MARGIN,
    span: Any = None,
    center: Any = None,
    position_limits: Any = None,
    velocity_limit: Any = None,
    acceleration_limit: Any = None,
    torque_limit: Any = None,
    velocity_fraction: float = 1.0,
    torque_fraction: float | None = 0.8,
    armature: bool = False,
    friction: str = "none",
    objective_points: int | None = None,
    grid_points: int = 16,
    evaluation_points: int | None = None,
    baseline: int = 500,
    min_motion: float = DEFAULT_MIN_MOTION,
) -> ExcitationResult:
    r"""Design an excitation trajectory: an optimised finite Fourier series within the limits.

    See the module docstring for the criterion, the constraints and the optimiser.

    Args:
        robot: the :class:`~dynid.robot.Robot` (kinematics, inertias for the torque limits, joint
            limits from the URDF).
        duration: length of the excitation [s]; a whole number of periods.
        base_frequency: ω_f/2π [Hz]; its period must divide ``duration``. Default: the lowest
            whole number of periods of at most 10 s each (0.1 Hz for 20 s) whose H-th harmonic
            lies within the bandwidth.
        harmonics: number of harmonics H.
        bandwidth: highest frequency the harmonics may reach [Hz]; at most the filter's
            accurate passband, which is the default.
        filter: derivative estimator identification will use (an estimator or a
            :func:`~dynid.filters.spec.parse_filter` spec at ``dt``), for the passband.
        dt: sampling period of the logs and of the output grid [s].
        passband_tolerance: relative error defining the accurate passband (1 %).
        criterion: ``"cond"`` (condition number) or ``"logdet"`` (D-optimality).
        seed: seed of the random starts and of the random baseline.
        starts: number of optimiser starts: the best of ``screen × starts`` random
            trajectories within the limits.
        screen: random candidates screened per start.
        max_iterations: SLSQP iterations per start and per power of the smooth condition
            number (:data:`SOFT_POWERS`).
        rest: start and end at rest (q̇ = q̈ = 0); needs H >= 2.
        margin: distance kept from the position limits [rad], scalar, (n,) or {joint: value}.
        span: largest peak-to-peak motion per joint [rad] (scalar, (n,) or {joint: value});
            default π (:data:`DEFAULT_SPAN`) or the range within the margins if narrower;
            ``inf``: the whole range.
        center: centre of the span per joint [rad] (default: mid-range).
        position_limits: override of the URDF's position limits, (n, 2) or {joint: (lo, hi)}.
        velocity_limit: override of the velocity limits [rad/s].
        acceleration_limit: acceleration limits [rad/s²] (default none).
        torque_limit: override of the effort limits [N·m].
        velocity_fraction: share of the velocity limits the trajectory may use.
        torque_fraction: share of the effort limits the torque (RNEA along the trajectory) may
            use (default 0.8, leaving room for the tracking controller); ``None``: no torque
            constraint.
        armature: design for a model with armature columns.
        friction: design for a model with these friction columns.
        objective_points: samples per period of the objective's regressor (default 12·H, at
            least 48).
        grid_points: constraint samples per period of the highest harmonic (torques: 8).
        evaluation_points: samples per period of the reported condition numbers (default
            max(400, 50·H)).
        baseline: number of random trajectories for the comparison.
        min_motion: every joint's RMS deviation from its mean position must be at least this
            share of half its span (a sinusoid over the whole span has 0.71); 0 lets joints stay
            almost still (see :data:`DEFAULT_MIN_MOTION`).

    Returns:
        An :class:`ExcitationResult`.

    Raises:
        ConstraintError: limits that cannot be met (span wider than the range, no room left by
            the margin, duration too short for the lowest harmonic, a harmonic beyond the
            passband, gravity alone beyond an effort limit), a robot without limits (names the
            joint and the constraint).
        InputError: unknown joints in per-joint options, bad numbers, unknown criterion.
    """
    wall0 = time.perf_counter()
    if criterion not in CRITERIA:
        raise InputError(f"unknown criterion {criterion!r}; use one of: {', '.join(CRITERIA)}")
    if not (isinstance(starts, (int, np.integer)) and starts >= 1):
        raise InputError(f"starts must be an integer >= 1, got {starts!r}")
    if rest and harmonics < 2:
        raise ConstraintError(
            "a trajectory that starts and ends at rest needs at least 2 harmonics (the first "
            "one's coefficients are fixed by q̇(0) = q̈(0) = 0); use --harmonics 2 or more"
        )
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be > 0 [s], got {dt}")
    if not (np.isfinite(velocity_fraction) and velocity_fraction > 0):
        raise InputError(f"velocity fraction must be > 0, got {velocity_fraction}")
    if torque_fraction is not None and not (np.isfinite(torque_fraction) and torque_fraction > 0):
        raise InputError(f"torque fraction must be > 0, got {torque_fraction}")
    if not (np.isfinite(min_motion) and 0 <= min_motion < 0.7):
        # A sinusoid over the whole span has an RMS of 0.71 × half the span: nothing more exists.
        raise InputError(f"min_motion must be in [0, 0.7), got {min_motion}")
    for name, value, least in (
        ("grid_points", grid_points, 4),
        ("screen", screen, 1),
        ("max_iterations", max_iterations, 1),
        ("baseline", baseline, 0),
    ):
        if not (isinstance(value, (int, np.integer)) and value >= least):
            raise InputError(f"{name} must be an integer >= {least}, got {value!r}")
    if isinstance(filter, str):
        from dynid.filters.spec import parse_filter

        estimator = parse_filter(filter, dt=dt)
    else:
        estimator = filter
    passband = passband_edge(estimator, passband_tolerance) / (2 * np.pi)
    filter_name = str(getattr(estimator, "name", filter))
    f_b, bandwidth = _frequencies(
        duration, harmonics, base_frequency, bandwidth, passband, filter_name
    )
    limits = _limits(
        robot,
        margin=margin,
        span=span,
        center=center,
        position_limits=position_limits,
        velocity_limit=velocity_limit,
        acceleration_limit=acceleration_limit,
        torque_limit=torque_limit,
        velocity_fraction=velocity_fraction,
        torque_fraction=torque_fraction,
    )
    omega = 2 * np.pi * f_b
    period = 1.0 / f_b
    basis = _Basis(harmonics, omega, rest)
    base = _base(robot, armature, friction)
    if objective_points is None:
        objective_points = max(48, 12 * harmonics)
    if evaluation_points is None:
        evaluation_points = max(400, 50 * harmonics)
    problem = _Problem(
        robot,
        basis,
        limits,
        base,
        armature=armature,
        friction=friction,
        criterion=criterion,
        objective_points=objective_points,
        grid_points=grid_points,
        min_motion=min_motion,
    )
    _check_gravity(robot, problem)
    names = tuple(robot.joint_names)
    results: list[StartResult] = []
    best_x: np.ndarray | None = None
    best_f = np.inf
    constraints = problem.constraints()
    # Screening: the landscape has many local optima, so the optimiser starts from the best
    # of many random candidates (cheap: one batched regressor call for all of them).
    candidates = np.array(
        [problem.random_start(np.random.default_rng([seed, c])) for c in range(screen * starts)]
    )
    scores = problem._values(candidates)
    # The condition number is minimised through its smooth bound at increasing powers p
    # (continuation): a low p shapes the whole spectrum, a high one its ends.
    powers = SOFT_POWERS if criterion == "cond" else SOFT_POWERS[:1]
    for s in np.argsort(scores, kind="stable")[:starts].tolist():
        t0 = time.perf_counter()
        x = candidates[s]
        iterations, message = 0, ""
        for power in powers:
            problem.set_power(power)
            sol = _slsqp(problem, x, constraints, max_iterations)
            x = np.asarray(sol.x, dtype=float)
            iterations += int(sol.get("nit", 0))
            message = str(sol.get("message", ""))
        feasible = problem.violation(x) <= 1e-6
        f = problem.objective(x)
        log_cond = _log_cond(problem, x)
        results.append(
            StartResult(
                candidate=s,
                condition_number=float(np.exp(log_cond)),
                objective=f,
                feasible=feasible,
                iterations=iterations,
                seconds=time.perf_counter() - t0,
                message=message,
            )
        )
        # Starts are ranked by the figure the design is judged by: the condition number
        # itself for "cond" (the smooth bound is only the optimiser's means).
        rank = log_cond if criterion == "cond" else f
        if feasible and rank < best_f:
            best_x, best_f = x, rank
    if best_x is None:
        raise ConstraintError(
            "no start of the optimiser met the limits; relax the limits (--margin, "
            "--torque-fraction) or lower the base frequency"
        )
    best_x = _enforce_dense(problem, best_x, constraints, dt, max_iterations)
    sp = problem.setpoint(best_x, names)
    t_eval = _grid(period, evaluation_points)
    q, dq, ddq = sp.position(t_eval), sp.velocity(t_eval), sp.acceleration(t_eval)
    log_cond, mean_log = _motion_figures(robot, base, q, dq, ddq, armature, friction)
    cond = float(np.exp(log_cond))
    spans = q.max(0) - q.min(0)
    mids = 0.5 * (q.max(0) + q.min(0))
    randoms = random_fourier(
        sp, spans, mids, count=baseline, seed=seed, rest=rest, points=evaluation_points
    )
    base_conds = np.array(
        [
            condition_number(
                robot,
                r.position(t_eval),
                r.velocity(t_eval),
                r.acceleration(t_eval),
                armature=armature,
                friction=friction,
                base=base,
            )
            for r in randoms
        ]
    )
    usage = _usage(robot, sp, limits, period, dt)
    return ExcitationResult(
        setpoint=sp,
        duration=float(duration),
        period=float(period),
        harmonics=int(harmonics),
        base_frequency=f_b,
        bandwidth=bandwidth,
        passband=float(passband),
        filter_name=filter_name,
        rest=bool(rest),
        criterion=criterion,
        condition_number=cond,
        log_det=float(mean_log),
        baseline_condition_numbers=base_conds,
        base_names=tuple(base.names[i] for i in base.independent),
        usage=usage,
        span=spans,
        center=mids,
        starts=tuple(results),
        seconds=time.perf_counter() - wall0,
        evaluations=problem.evaluations,
        dt=float(dt),
        joint_names=names,
        passband_tolerance=float(passband_tolerance),
    )


def _slsqp(problem: _Problem, x: np.ndarray, constraints: list[dict[str, Any]], iters: int) -> Any:
    """One SLSQP run on the problem's objective from x (scipy's ``OptimizeResult``)."""
    import scipy.optimize

    return scipy.optimize.minimize(
        problem.objective,
        x,
        jac=problem.gradient,
        constraints=constraints,
        method="SLSQP",
        options={"maxiter": iters, "ftol": 1e-9},
    )


def _log_cond(problem: _Problem, x: np.ndarray) -> float:
    return float(problem._values(x[None], "exact")[0])


def _check_gravity(robot: Any, problem: _Problem) -> None:
    """Refuse a box whose centre already needs more torque than allowed to hold still."""
    from dynid.dynamics import gravity_torque

    if not problem.has_torque():
        return
    g = np.abs(gravity_torque(robot.model, robot.data, problem.mid)) / problem.limits.torque
    if np.any(g >= 1):
        j = int(np.argmax(g))
        raise ConstraintError(
            f"gravity alone needs {g[j]:.0%} of the allowed torque of joint "
            f"{robot.joint_names[j]} at the centre of its range; raise --torque-fraction or "
            "move the centre (--center)",
            joint=robot.joint_names[j],
        )


def _dense_torque_usage(problem: _Problem, x: np.ndarray, dt: float) -> float:
    from dynid.dynamics import inverse_dynamics

    robot = problem.robot
    period = 2 * np.pi / problem.basis.omega
    t = dt * np.arange(int(np.ceil(period / dt)))
    q, dq, ddq = problem.states(x, problem.basis.matrices(t))
    tau = inverse_dynamics(robot.model, robot.data, q, dq, ddq)
    fin = np.isfinite(problem.limits.torque)
    if not np.any(fin):
        return 0.0
    return float((np.abs(tau[:, fin]) / problem.limits.torque[fin]).max())


def _enforce_dense(
    problem: _Problem, x: np.ndarray, constraints: list[dict[str, Any]], dt: float, iters: int
) -> np.ndarray:
    """Re-polish with a tighter torque bound until the torque limits hold at every Δ."""
    if not problem.has_torque():
        return x
    for _ in range(4):
        peak = _dense_torque_usage(problem, x, dt)
        if peak <= 1.0:
            return x
        problem.torque_rho *= 0.998 / peak
        x = np.asarray(_slsqp(problem, x, constraints, iters).x, dtype=float)
    peak = _dense_torque_usage(problem, x, dt)
    if peak > 1.0:
        raise ConstraintError(
            f"the designed trajectory needs {peak:.1%} of the allowed torque between the "
            "constraint samples; raise grid_points (--grid-points)"
        )
    return x


def _usage(
    robot: Any, sp: FourierSetpoint, limits: _Limits, period: float, dt: float
) -> dict[str, np.ndarray]:
    from dynid.dynamics import inverse_dynamics

    t = dt * np.arange(int(np.ceil(period / dt)) + 1)
    q, dq, ddq = sp.position(t), sp.velocity(t), sp.acceleration(t)
    tau = inverse_dynamics(robot.model, robot.data, q, dq, ddq)
    mid = 0.5 * (limits.lower + limits.upper)
    half = 0.5 * (limits.upper - limits.lower)
    with np.errstate(divide="ignore", invalid="ignore"):
        acc = np.where(
            np.isfinite(limits.acceleration),
            np.abs(ddq).max(0) / limits.acceleration,
            0.0,
        )
        torque = np.where(np.isfinite(limits.torque), np.abs(tau).max(0) / limits.torque, 0.0)
    return {
        "position": np.abs(q - mid).max(0) / half,
        "span": (q.max(0) - q.min(0)) / limits.span,
        "velocity": np.abs(dq).max(0) / limits.velocity,
        "acceleration": acc,
        "torque": torque,
    }


# ---------------------------------------------------------------------------------------------
# Output
# ---------------------------------------------------------------------------------------------


def write_trajectory(
    result: ExcitationResult, path: str | Path, robot: Any = None, *, dt: float | None = None
) -> Path:
    """Write the trajectory as CSV ``t, q_<joint>, dq_<joint>, ddq_<joint>[, tau_<joint>]``.

    Samples every ``dt`` (default the design's) from 0 to the duration inclusive; 12 significant
    digits. With ``robot``, ``tau_<joint>`` holds the torque that follows the trajectory exactly
    (RNEA with friction, the torque the limits were checked against), which makes the file a
    valid dynid log as well, so ``dynid view`` and ``dynid plot`` read it. ``dynid simulate
    --setpoint`` reads ``t``, ``q_``, ``dq_``, ``ddq_`` (quintic Hermite interpolation, exact at
    the samples) and ignores ``tau_``. Written atomically.
    """
    from dynid._io import atomic_path
    from dynid.dynamics import inverse_dynamics

    path = Path(path)
    t, q, dq, ddq = result.sample(dt)
    names = result.joint_names
    header = ["t"] + [f"{p}{j}" for p in ("q_", "dq_", "ddq_") for j in names]
    blocks = [t[:, None], q, dq, ddq]
    if robot is not None:
        header += [f"tau_{j}" for j in names]
        blocks.append(inverse_dynamics(robot.model, robot.data, q, dq, ddq))
    with atomic_path(path) as tmp:
        np.savetxt(
            tmp, np.hstack(blocks), delimiter=",", header=",".join(header), comments="", fmt="%.12g"
        )
    return path
