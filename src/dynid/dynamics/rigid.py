r"""Joint-space dynamics with friction: inverse (RNEA) and forward (ABA), batched over samples.

Pinocchio's ``rnea`` already adds the rotor inertia ``model.armature · q̈`` but, like ``aba``, it
ignores ``model.damping`` and ``model.friction``. dynid stores joint friction in those two fields
(viscous coefficient f_v [N·m·s/rad] in ``model.damping``, Coulomb level f_c [N·m] in
``model.friction``), so that a parametrization writes every parameter into the model, and the
functions here add the friction torque

.. math:: \tau_f = f_v \dot q + f_c \, \mathrm{sgn}_\varepsilon(\dot q),
   \qquad \mathrm{sgn}_\varepsilon(\dot q) = \tanh(\dot q / \varepsilon)

to the rigid-body torque of eq. (23): :math:`\tau = M(q)\ddot q + C(q,\dot q)\dot q + g(q) +
\tau_f`. The simulator and the identification regressor use the same :func:`coulomb_sign`, so a
simulated log is consistent with the model that identification fits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dynid.exceptions import InputError

if TYPE_CHECKING:
    import pinocchio as pin
    from numpy.typing import ArrayLike

__all__ = [
    "COULOMB_EPS",
    "coulomb_sign",
    "forward_dynamics",
    "friction_torque",
    "gravity_torque",
    "inverse_dynamics",
    "mass_matrix",
]

#: Default velocity scale ε of the smooth Coulomb sign [rad/s]. A discontinuous sign would make
#: the closed-loop right-hand side discontinuous at q̇ = 0, where fixed-step RK4 chatters and loses
#: its order; tanh(q̇/ε) is smooth. 0.01 rad/s is below 1 % of the velocity limits of arm4 and
#: UR5 (so |q̇| > 0.03 rad/s already gives |sgn| > 0.995), while the slope f_c/ε it adds to the
#: dynamics stays integrable by RK4 at 1 ms when f_c/(ε·M_jj) < 2.8/Δ, i.e. f_c < 28 N·m per
#: kg·m² of joint inertia (use ``substeps`` in :func:`dynid.simulation.simulator.simulate` beyond
#: that).
COULOMB_EPS = 1e-2


def coulomb_sign(dq: np.ndarray, eps: float = COULOMB_EPS) -> np.ndarray:
    r"""Smooth sign of the joint velocity used for Coulomb friction.

    .. math:: \mathrm{sgn}_\varepsilon(\dot q) = \tanh(\dot q / \varepsilon)

    Args:
        dq: joint velocities, any shape [rad/s].
        eps: velocity scale ε [rad/s] (default :data:`COULOMB_EPS`, see its note); ``eps=0``
            gives the discontinuous ``np.sign``.

    Returns:
        Array of the shape of ``dq``, values in [-1, 1] (dimensionless).

    Raises:
        InputError: if ``eps`` is negative or not finite.
    """
    if not (np.isfinite(eps) and eps >= 0):
        raise InputError(f"Coulomb sign scale eps must be finite and >= 0 [rad/s], got {eps!r}")
    dq = np.asarray(dq, dtype=float)
    if eps == 0:
        return np.sign(dq)
    return np.tanh(dq / eps)


def friction_torque(model: pin.Model, dq: np.ndarray, eps: float = COULOMB_EPS) -> np.ndarray:
    r"""Joint friction torque :math:`f_v \dot q + f_c \tanh(\dot q/\varepsilon)` [N·m].

    Args:
        model: Pinocchio model; f_v from ``model.damping``, f_c from ``model.friction``.
        dq: joint velocities, shape (n,) or (K, n) [rad/s].
        eps: velocity scale of the Coulomb sign [rad/s].
    """
    dq = np.asarray(dq, dtype=float)
    fv = np.asarray(model.damping, dtype=float)
    fc = np.asarray(model.friction, dtype=float)
    out = fv * dq
    if np.any(fc):
        out = out + fc * coulomb_sign(dq, eps)
    return out


def _batch(model: pin.Model, **arrays: ArrayLike) -> tuple[list[np.ndarray], bool]:
    """Validate (n,) or (K, n) arrays of equal shape; return them as (K, n) and a 'was 1-D' flag."""
    n = int(model.nv)
    out = []
    shape = None
    single = False
    for name, value in arrays.items():
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 1:
            arr = arr[None, :]
            single = True
        if arr.ndim != 2 or arr.shape[1] != n:
            raise InputError(
                f"{name} has shape {np.shape(value)}, expected ({n},) or (K, {n}) "
                f"(samples x joints of the model)"
            )
        if shape is not None and arr.shape != shape:
            raise InputError(
                f"{name} has {arr.shape[0]} samples, expected {shape[0]} like the other inputs"
            )
        shape = arr.shape
        out.append(arr)
    if int(model.nq) != n:
        raise InputError(f"model has nq={model.nq} != nv={n}; only 1-DoF joints are supported")
    return out, single


def inverse_dynamics(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    *,
    eps: float = COULOMB_EPS,
) -> np.ndarray:
    r"""Joint torques that produce the motion (q, q̇, q̈), friction included (eq. 23).

    .. math:: \tau = \mathrm{RNEA}(q, \dot q, \ddot q) + f_v \dot q
        + f_c \tanh(\dot q / \varepsilon)

    RNEA includes ``model.armature · q̈``; f_v and f_c come from ``model.damping`` and
    ``model.friction``.

    Args:
        model: Pinocchio model (possibly modified in place by a parametrization).
        data: a ``Data`` of ``model``.
        q: joint positions, shape (n,) or (K, n) [rad].
        dq: joint velocities, same shape [rad/s].
        ddq: joint accelerations, same shape [rad/s²].
        eps: velocity scale of the Coulomb sign [rad/s] (see :func:`coulomb_sign`).

    Returns:
        Joint torques of the shape of ``q`` [N·m].

    Raises:
        InputError: on shapes that do not match the model or each other.
    """
    import pinocchio as pin

    (q2, dq2, ddq2), single = _batch(model, q=q, dq=dq, ddq=ddq)
    tau = np.empty_like(q2)
    rnea = pin.rnea
    for k in range(q2.shape[0]):
        tau[k] = rnea(model, data, q2[k], dq2[k], ddq2[k])
    tau += friction_torque(model, dq2, eps)
    return tau[0] if single else tau


def forward_dynamics(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    dq: np.ndarray,
    tau: np.ndarray,
    *,
    eps: float = COULOMB_EPS,
) -> np.ndarray:
    r"""Joint accelerations under the applied torques, friction included (inverse of eq. 23).

    .. math:: \ddot q = \mathrm{ABA}\big(q, \dot q, \tau - f_v \dot q
        - f_c \tanh(\dot q / \varepsilon)\big)

    Args:
        model: Pinocchio model.
        data: a ``Data`` of ``model``.
        q: joint positions, shape (n,) or (K, n) [rad].
        dq: joint velocities, same shape [rad/s].
        tau: applied (motor) joint torques, same shape [N·m].
        eps: velocity scale of the Coulomb sign [rad/s].

    Returns:
        Joint accelerations of the shape of ``q`` [rad/s²].

    Raises:
        InputError: on shapes that do not match the model or each other.
    """
    import pinocchio as pin

    (q2, dq2, tau2), single = _batch(model, q=q, dq=dq, tau=tau)
    net = tau2 - friction_torque(model, dq2, eps)
    ddq = np.empty_like(q2)
    aba = pin.aba
    for k in range(q2.shape[0]):
        ddq[k] = aba(model, data, q2[k], dq2[k], net[k])
    return ddq[0] if single else ddq


def mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """Joint-space inertia matrix M(q) (armature included), shape (n, n) [kg·m²].

    Pinocchio's ``crba`` fills only the upper triangle; this returns the full symmetric matrix.
    """
    import pinocchio as pin

    (q2,), _ = _batch(model, q=q)
    if q2.shape[0] != 1:
        raise InputError("mass_matrix takes one configuration q of shape (n,)")
    upper = np.array(pin.crba(model, data, q2[0]))
    return np.triu(upper) + np.triu(upper, 1).T


def gravity_torque(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """Gravity torques g(q), shape of ``q``: (n,) or (K, n) [N·m]."""
    import pinocchio as pin

    (q2,), single = _batch(model, q=q)
    out = np.empty_like(q2)
    for k in range(q2.shape[0]):
        out[k] = pin.computeGeneralizedGravity(model, data, q2[k])
    return out[0] if single else out
