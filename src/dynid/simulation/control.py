r"""The joint PD controller of the paper's eq. (24): its gains and its rest pose.

.. math:: Mzr_j = K_{pj}(\varphi_{rj} - \varphi_j) - K_{dj}\dot\varphi_j\ [+\ g_j(\varphi)]

:class:`PD` describes the controller a simulation runs (gains, feed-forward, continuous or
held torque). The gains are scaled to the robot (:func:`default_gains`): a closed-loop natural
frequency ω_n and damping ratio ζ per joint, with the static sag under gravity bounded.
:func:`static_equilibrium` is the pose the loop rests in for a constant set-point. The simulator
(:mod:`dynid.simulation.simulator`) and the default excitations (:mod:`dynid.simulation.setpoints`)
both use them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from dynid.dynamics.rigid import gravity_torque, mass_matrix
from dynid.exceptions import InputError, SimulationError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from dynid.model.robot import JointValues, Robot

__all__ = [
    "CONTROLLERS",
    "DEFAULT_DAMPING_RATIO",
    "DEFAULT_MAX_SAG",
    "DEFAULT_NATURAL_FREQUENCY",
    "PD",
    "check_gains",
    "default_gains",
    "fastest_mode",
    "static_equilibrium",
]

#: Controller modes (a log's ``meta["controller"]``, ``dynid simulate --controller``): the PD law
#: acting continuously, or the torque computed at each sample and held (``PD(held=True)``).
CONTROLLERS = ("continuous", "discrete")

#: Closed-loop natural frequency ω_n of the default gains [rad/s]: a step settles in about
#: 4/(ζω_n) ≈ 1.6 s, within the default step period (4 s), while the torques of the default
#: excitations stay inside the effort limits of arm4 and UR5 (PD torque ≈ ω_n² M_jj × step).
DEFAULT_NATURAL_FREQUENCY = 5.0

#: Damping ratio ζ of the default gains: under-damped, so that the steps excite visible
#: oscillations (information on the inertias), but well damped.
DEFAULT_DAMPING_RATIO = 0.5

#: Largest static sag under gravity that the default gains allow [rad] (see default_gains).
DEFAULT_MAX_SAG = 0.2

# Rest pose: a residual below this position error [rad] is converged (far below any sensor's LSB).
_REST_TOL = 1e-9


@dataclass(frozen=True)
class PD:
    r"""The joint PD law of eq. (24) that a simulation runs.

    Attributes:
        kp: proportional gains K_p, scalar, (n,) or {joint: value} [N·m/rad]; ``None``:
            :func:`default_gains` at the set-point's start pose (also for the joints a mapping
            leaves out).
        kd: derivative gains K_d, scalar, (n,) or {joint: value} [N·m·s/rad]; ``None``:
            :func:`default_gains`.
        gravity_feedforward: add g(q) to the PD torque.
        held: the torque is computed from the noise-free state sampled at t_k and held over
            [t_k, t_k + Δ) (zero-order hold, as on a real robot; the ``"discrete"`` mode); by
            default the law acts continuously.
        natural_frequency: closed-loop ω_n of the default gains [rad/s].
        damping_ratio: ζ of the default gains.
    """

    kp: JointValues | None = None
    kd: JointValues | None = None
    gravity_feedforward: bool = False
    held: bool = False
    natural_frequency: float = DEFAULT_NATURAL_FREQUENCY
    damping_ratio: float = DEFAULT_DAMPING_RATIO

    @property
    def mode(self) -> str:
        """``"discrete"`` (held torque) or ``"continuous"``: one of :data:`CONTROLLERS`."""
        return CONTROLLERS[1] if self.held else CONTROLLERS[0]

    def gains(self, robot: Robot, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """K_p (n,) [N·m/rad] and K_d (n,) [N·m·s/rad] for ``robot``, defaults at pose ``q``.

        Raises:
            InputError: a shape other than a scalar or (n,), a negative or non-finite gain; ω_n
                ≤ 0 or ζ < 0 where default gains are needed.
        """
        kp, kd = self.kp, self.kd
        if kp is None or kd is None or isinstance(kp, Mapping) or isinstance(kd, Mapping):
            kp_def, kd_def = default_gains(
                robot,
                q,
                self.natural_frequency,
                self.damping_ratio,
                max_sag=None if self.gravity_feedforward else DEFAULT_MAX_SAG,
            )
            kp = kp_def if kp is None else _override(robot, kp, "kp", kp_def)
            kd = kd_def if kd is None else _override(robot, kd, "kd", kd_def)
        return check_gains("kp", kp, robot.nq), check_gains("kd", kd, robot.nq)


def _override(robot: Robot, value: JointValues, name: str, default: np.ndarray) -> ArrayLike:
    """``value``, or for a mapping joint → value the defaults with those joints replaced."""
    return robot.joint_vector(value, name, default) if isinstance(value, Mapping) else value


def default_gains(
    robot: Robot,
    q: ArrayLike | None = None,
    natural_frequency: float = DEFAULT_NATURAL_FREQUENCY,
    damping_ratio: float = DEFAULT_DAMPING_RATIO,
    *,
    max_sag: float | None = DEFAULT_MAX_SAG,
) -> tuple[np.ndarray, np.ndarray]:
    r"""PD gains scaled to the robot from its joint-space inertia and its gravity load.

    Each joint is treated as a decoupled second-order system with the diagonal inertia
    :math:`M_{jj}(q)` at the start pose:

    .. math:: K_{pj} = \omega_n^2 M_{jj} + \hat g_j / \delta, \qquad
        K_{dj} = 2\zeta\sqrt{K_{pj} M_{jj}}

    The first term of :math:`K_p` sets the bandwidth ω_n; the second keeps the static sag
    :math:`|g_j|/K_{pj}` of eq. (24) (no gravity compensation) below δ = ``max_sag``, with
    :math:`\hat g_j` the largest |g_j| over the start pose and 64 poses drawn (fixed seed) within
    the joint limits. Without it a light distal joint, whose inertia is small but whose gravity
    load is not, would hang far below its set-point. ``K_d`` gives the damping ratio ζ with the
    full ``K_p``.

    Args:
        robot: the :class:`~dynid.model.robot.Robot`.
        q: pose at which M is evaluated, (n,) [rad] (default: Pinocchio's neutral pose).
        natural_frequency: ω_n [rad/s].
        damping_ratio: ζ (dimensionless).
        max_sag: δ [rad]; ``None`` drops the gravity term (e.g. with gravity feed-forward).

    Returns:
        K_p (n,) [N·m/rad] and K_d (n,) [N·m·s/rad].

    Raises:
        InputError: ω_n ≤ 0, ζ < 0 or δ ≤ 0.
    """
    if not (natural_frequency > 0 and damping_ratio >= 0):
        raise InputError(
            f"natural frequency must be > 0 and damping ratio >= 0, got "
            f"{natural_frequency}, {damping_ratio}"
        )
    model, data = robot.model, robot.data
    q = pin.neutral(model) if q is None else np.asarray(q, dtype=float)
    mjj = np.diag(mass_matrix(model, data, q)).copy()
    kp = natural_frequency**2 * mjj
    if max_sag is not None:
        if not max_sag > 0:
            raise InputError(f"max_sag must be > 0 [rad], got {max_sag}")
        lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
        hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
        poses = np.random.default_rng(0).uniform(lo, hi, size=(64, robot.nq))
        load = np.abs(gravity_torque(model, data, np.vstack([q, poses]))).max(axis=0)
        kp = kp + load / max_sag
    return kp, 2.0 * damping_ratio * np.sqrt(kp * mjj)


def check_gains(name: str, value: ArrayLike, n: int) -> np.ndarray:
    """Gains as a vector (n,): a scalar is broadcast to every joint.

    Raises:
        InputError: a shape other than () or (n,); a value that is negative or not finite.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise InputError(f"{name} has shape {np.shape(value)}, expected a scalar or ({n},)")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError(f"{name} must be finite and >= 0, got {arr.tolist()}")
    return arr


def fastest_mode(robot: Robot, q: ArrayLike, kp: ArrayLike, kd: ArrayLike) -> float:
    r"""The largest |λ| of the closed loop linearised at rest at pose ``q`` [rad/s].

    Near rest at ``q`` the loop of eq. (24) with the joints' viscous friction F_v is
    :math:`M\ddot{\delta} + (K_d + F_v)\dot{\delta} + (K_p + \partial g/\partial q)\delta = 0`;
    λ are the eigenvalues of

    .. math:: A = \begin{bmatrix} 0 & I \\ -M^{-1}(K_p + \partial g/\partial q)
        & -M^{-1}(K_d + F_v) \end{bmatrix}.

    The product of |λ|max and an RK4 step length says how accurate and how stable the step is on
    the stiffest mode (stable below 2.78); :func:`dynid.simulation.simulator.simulate` chooses its
    default step length from it. Velocity terms are left out: they vanish at rest.

    Args:
        robot: the :class:`~dynid.model.robot.Robot` (armature included in M).
        q: pose (n,) [rad].
        kp: proportional gains (n,) [N·m/rad].
        kd: derivative gains (n,) [N·m·s/rad].
    """
    n = robot.nq
    q = np.asarray(q, dtype=float)
    mass = mass_matrix(robot.model, robot.data, q)
    gravity = pin.computeGeneralizedGravityDerivatives(robot.model, robot.data, q)
    stiffness = np.diag(np.asarray(kp, dtype=float)) + gravity
    damping = np.diag(np.asarray(kd, dtype=float) + np.asarray(robot.model.damping, dtype=float))
    lower = -np.linalg.solve(mass, np.hstack([stiffness, damping]))
    a = np.block([[np.zeros((n, n)), np.eye(n)], [lower]])
    return float(np.abs(np.linalg.eigvals(a)).max())


def static_equilibrium(
    robot: Robot, setpoint_q: ArrayLike, kp: ArrayLike, *, gravity_feedforward: bool = False
) -> np.ndarray:
    r"""Rest pose of the PD loop for a constant set-point: :math:`K_p(\varphi_r - q) = g(q)`.

    With gravity feed-forward the rest pose is the set-point itself. Otherwise Newton's method
    from the set-point, on :math:`F(q) = K_p(\varphi_r - q) - g(q)` with the analytic Jacobian
    :math:`-K_p - \partial g/\partial q` (Pinocchio's
    ``computeGeneralizedGravityDerivatives``) and a backtracking line search on
    :math:`\|F\|`; should it stall (gains barely able to hold the arm), scipy's ``root``
    (Powell's hybrid method) takes over.

    Args:
        robot: the :class:`~dynid.model.robot.Robot`.
        setpoint_q: constant set-point (n,) [rad].
        kp: proportional gains (n,) [N·m/rad].
        gravity_feedforward: whether the controller adds g(q).

    Raises:
        SimulationError: if no rest pose is found (gains too weak to hold the arm).
    """
    r = np.asarray(setpoint_q, dtype=float)
    if gravity_feedforward:
        return r.copy()
    kp = np.asarray(kp, dtype=float)
    model, data = robot.model, robot.data
    # Residual expressed as a position error [rad].
    scale = np.maximum(np.abs(kp), 1e-12)

    def residual(q: np.ndarray) -> np.ndarray:
        return kp * (r - q) - gravity_torque(model, data, q)

    q = _newton(robot, r, kp, residual, scale)
    if q is not None:
        return q
    # Imported here, on the rare fallback: at module top scipy.optimize would add about a third
    # of a second to every `dynid simulate` (its ≥ 20× real time is for the whole command).
    from scipy.optimize import root

    sol = root(residual, r, method="hybr", options={"xtol": 1e-13})
    if not sol.success or np.max(np.abs(residual(sol.x)) / scale) > _REST_TOL:
        raise SimulationError(
            f"no rest pose of the PD loop near the set-point {r.round(4).tolist()} "
            f"({sol.message}); raise kp or enable gravity feed-forward, or pass q0"
        )
    return np.asarray(sol.x, dtype=float)


def _newton(
    robot: Robot,
    r: np.ndarray,
    kp: np.ndarray,
    residual: Callable[[np.ndarray], np.ndarray],
    scale: np.ndarray,
    max_iter: int = 50,
) -> np.ndarray | None:
    """Damped Newton iteration for the rest pose; ``None`` if it does not converge."""
    model, data = robot.model, robot.data
    q = r.copy()
    f = residual(q)
    for _ in range(max_iter):
        err = float(np.max(np.abs(f) / scale))
        jac = -np.diag(kp) - pin.computeGeneralizedGravityDerivatives(model, data, q)
        try:
            step = np.linalg.solve(jac, -f)
        except np.linalg.LinAlgError:
            return None
        norm = float(f @ f)
        alpha = 1.0
        while True:
            q_new = q + alpha * step
            f_new = residual(q_new)
            if float(f_new @ f_new) < norm or alpha < 1e-4:
                break
            alpha *= 0.5
        if not np.all(np.isfinite(f_new)) or float(f_new @ f_new) >= norm:
            # No decrease: at the root to rounding (done) or stalled (let the caller fall back).
            return q if err <= _REST_TOL else None
        q, f = q_new, f_new
        if np.max(np.abs(step)) * alpha <= 1e-13 * max(1.0, float(np.max(np.abs(q)))):
            break
    return q if float(np.max(np.abs(f) / scale)) <= _REST_TOL else None
