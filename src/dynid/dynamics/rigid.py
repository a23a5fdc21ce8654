r"""Joint-space dynamics, batched over samples: the rigid body (RNEA, ABA) plus the joint terms.

Pinocchio's ``rnea`` and ``aba`` apply the rotor inertia ``model.armature`` themselves; every
other joint term (:mod:`dynid.dynamics.terms`: friction, offsets, load-dependent friction, ...)
is added here, from the :class:`~dynid.dynamics.terms.JointTerms` given or, by default, from
the terms a Pinocchio model holds in its own fields (viscous f_v in ``model.damping``, Coulomb
f_c in ``model.friction``):

.. math:: \tau = \mathrm{RNEA}(q, \dot q, \ddot q) + \tau_{terms}(\dot q, \ddot q,
   \tau^{rb})

(eq. 23 of the paper with the drive's terms), :math:`\tau^{rb}` the rigid-body torque without
armature, which the load-dependent friction grows with. The simulator, the identification
regressor and the model files use the same term definitions, so a simulated log is consistent
with the model that identification fits.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from dynid.dynamics.terms import JointTerms
from dynid.exceptions import InputError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "forward_dynamics",
    "gravity_torque",
    "inverse_dynamics",
    "mass_matrix",
    "rnea",
]

#: Most fixed-point passes of :func:`forward_dynamics` when a load term makes the friction depend
#: on the acceleration; each contracts the error about tenfold on UR5 (μ ≈ 0.1), and the passes
#: stop once q̈ moves by less than :data:`LOAD_TOLERANCE` (relative).
LOAD_PASSES = 30
LOAD_TOLERANCE = 1e-10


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


def rnea(
    model: pin.Model, data: pin.Data, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike
) -> np.ndarray:
    """Pinocchio's RNEA (rigid body and ``model.armature``) over (n,) or (K, n) samples [N·m]."""
    (q2, dq2, ddq2), single = _batch(model, q=q, dq=dq, ddq=ddq)
    tau = np.empty_like(q2)
    call = pin.rnea
    for k in range(q2.shape[0]):
        tau[k] = call(model, data, q2[k], dq2[k], ddq2[k])
    return tau[0] if single else tau


def _terms_of(model: pin.Model, terms: JointTerms | None) -> JointTerms:
    if terms is None:
        return JointTerms.from_model(model)
    if len(terms.joints) != model.nv:
        raise InputError(f"joint terms for {len(terms.joints)} joints; the model has {model.nv}")
    return terms


def inverse_dynamics(
    model: pin.Model,
    data: pin.Data,
    q: ArrayLike,
    dq: ArrayLike,
    ddq: ArrayLike,
    *,
    terms: JointTerms | None = None,
) -> np.ndarray:
    r"""Joint torques that produce the motion (q, q̇, q̈), joint terms included (eq. 23).

    .. math:: \tau = \mathrm{RNEA}(q, \dot q, \ddot q) + \tau_{terms}

    Args:
        model: Pinocchio model (possibly modified in place by a parametrization).
        data: a ``Data`` of ``model``.
        q: joint positions, shape (n,) or (K, n) [rad].
        dq: joint velocities, same shape [rad/s].
        ddq: joint accelerations, same shape [rad/s²].
        terms: the joint terms with their values (default: those the model's fields hold,
            viscous ``model.damping`` and Coulomb ``model.friction``; the armature is always
            ``model.armature``, applied by RNEA).

    Returns:
        Joint torques of the shape of ``q`` [N·m].

    Raises:
        InputError: on shapes that do not match the model or each other.
    """
    jt = _terms_of(model, terms)
    (q2, dq2, ddq2), single = _batch(model, q=q, dq=dq, ddq=ddq)
    tau = rnea(model, data, q2, dq2, ddq2)
    load = None
    if jt.needs_load:
        load = tau - np.asarray(model.armature, dtype=float) * ddq2
    tau = tau + jt.torque(dq2, ddq2, load)
    return tau[0] if single else tau


def forward_dynamics(
    model: pin.Model,
    data: pin.Data,
    q: ArrayLike,
    dq: ArrayLike,
    tau: ArrayLike,
    *,
    terms: JointTerms | None = None,
) -> np.ndarray:
    r"""Joint accelerations under the applied torques, joint terms included (inverse of eq. 23).

    .. math:: \ddot q = \mathrm{ABA}\big(q, \dot q, \tau - \tau_{terms}\big)

    With load-dependent friction the terms depend on the acceleration through τ^rb: solved by
    fixed-point passes τ^rb ← τ − τ_terms(τ^rb) − armature·q̈ until q̈ changes by less than
    :data:`LOAD_TOLERANCE` relative (at most :data:`LOAD_PASSES`).

    Args:
        model: Pinocchio model.
        data: a ``Data`` of ``model``.
        q: joint positions, shape (n,) or (K, n) [rad].
        dq: joint velocities, same shape [rad/s].
        tau: applied (motor) joint torques, same shape [N·m].
        terms: the joint terms (default: those of the model's fields, see
            :func:`inverse_dynamics`).

    Returns:
        Joint accelerations of the shape of ``q`` [rad/s²].

    Raises:
        InputError: on shapes that do not match the model or each other.
    """
    jt = _terms_of(model, terms)
    (q2, dq2, tau2), single = _batch(model, q=q, dq=dq, tau=tau)
    armature = np.asarray(model.armature, dtype=float)
    ddq = np.zeros_like(q2)
    load = None
    if jt.needs_load:  # start from the torque net of every other term
        load = tau2 - jt.torque(dq2, ddq, np.zeros_like(q2), rigid_algorithms=False)
    for _ in range(LOAD_PASSES if jt.needs_load else 1):
        net = tau2 - jt.torque(dq2, ddq, load)
        before = ddq.copy()
        for k in range(q2.shape[0]):
            ddq[k] = pin.aba(model, data, q2[k], dq2[k], net[k])
        if load is None:
            break
        load = net - armature * ddq
        if np.max(np.abs(ddq - before)) <= LOAD_TOLERANCE * (1.0 + np.max(np.abs(ddq))):
            break
    return ddq[0] if single else ddq


def mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """Joint-space inertia matrix M(q) (armature included), shape (n, n) [kg·m²].

    Pinocchio's ``crba`` fills only the upper triangle; this returns the full symmetric matrix.
    """
    (q2,), _ = _batch(model, q=q)
    if q2.shape[0] != 1:
        raise InputError("mass_matrix takes one configuration q of shape (n,)")
    upper = np.array(pin.crba(model, data, q2[0]))
    return np.triu(upper) + np.triu(upper, 1).T


def gravity_torque(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """Gravity torques g(q), shape of ``q``: (n,) or (K, n) [N·m]."""
    (q2,), single = _batch(model, q=q)
    out = np.empty_like(q2)
    for k in range(q2.shape[0]):
        out[k] = pin.computeGeneralizedGravity(model, data, q2[k])
    return out[0] if single else out
