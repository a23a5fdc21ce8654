r"""The joint-torque regressor: τ = Y(q, q̇, q̈) π, stacked over samples.

Columns, in this order (the order of :class:`dynid.model.parametrization.StandardInertial`):

1. 10 per body, Pinocchio's ``computeJointTorqueRegressor`` (``Inertia.toDynamicParameters()`` order
   ``[m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``, inertia about the joint frame origin);
2. the joint terms of :class:`dynid.dynamics.terms.JointTerms`, term by term (armature, viscous,
Coulomb,
   offset, ...), each for the joints that have it (Pinocchio's regressor omits them all; ``rnea``
   adds only the armature).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypedDict

import numpy as np
import pinocchio as pin

from dynid.dynamics.terms import FRICTION_MODELS, JointTerms, terms_from_flags
from dynid.model.parametrization import Parametrization

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = [
    "FRICTION_MODELS",
    "RegressorOptions",
    "joint_terms_of",
    "joint_torque_regressor",
    "regressor_options",
    "regressor_width",
]


class RegressorOptions(TypedDict, total=False):
    """The regressor's columns beyond the rigid body: joint terms, or the older flags."""

    armature: bool
    friction: str
    terms: JointTerms


def joint_terms_of(
    model: pin.Model,
    *,
    armature: bool = False,
    friction: str = "none",
    terms: JointTerms | None = None,
) -> JointTerms:
    """The joint terms of ``terms``, or of the ``armature``/``friction`` flags, for ``model``."""
    if terms is not None:
        if armature or friction != "none":
            raise ValueError("give joint terms or the armature/friction flags, not both")
        if len(terms.joints) != model.nv:
            raise ValueError(
                f"joint terms for {len(terms.joints)} joints, the model has {model.nv}"
            )
        return terms
    joints = [str(model.names[j]) for j in range(1, model.njoints)]
    return terms_from_flags(joints, armature, friction)


def regressor_options(param: Parametrization) -> RegressorOptions:
    """The regressor options matching a parametrization's columns beyond the rigid body."""
    terms = getattr(param, "terms", None)
    if isinstance(terms, JointTerms):
        return {"terms": terms}
    return {
        "armature": bool(getattr(param, "armature", False)),
        "friction": str(getattr(param, "friction", "none")),
    }


def regressor_width(
    model: pin.Model,
    *,
    armature: bool = False,
    friction: str = "none",
    terms: JointTerms | None = None,
) -> int:
    """Number of regressor columns for ``model`` with the given joint terms."""
    extra = joint_terms_of(model, armature=armature, friction=friction, terms=terms)
    return 10 * (model.njoints - 1) + extra.width


def joint_torque_regressor(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    *,
    armature: bool = False,
    friction: str = "none",
    terms: JointTerms | None = None,
) -> np.ndarray:
    """Stack the joint-torque regressor over K samples.

    Args:
        model: Pinocchio model (only its kinematics matter; inertias are not used).
        data: a ``Data`` of ``model``.
        q: positions (K, n) [rad].
        dq: velocities (K, n) [rad/s].
        ddq: accelerations (K, n) [rad/s²].
        armature: add the armature columns (the older flags; or give ``terms``).
        friction: ``"none"``, ``"viscous"``, ``"coulomb"`` or ``"viscous+coulomb"``.
        terms: the joint terms (:class:`dynid.dynamics.terms.JointTerms`).

    Returns:
        Y of shape (K, n, p) with τ_k = Y[k] @ π [N·m].
    """
    extra = joint_terms_of(model, armature=armature, friction=friction, terms=terms)
    q = np.ascontiguousarray(q, dtype=float)
    dq = np.ascontiguousarray(dq, dtype=float)
    ddq = np.ascontiguousarray(ddq, dtype=float)
    k_samples, n = q.shape
    nb = 10 * (model.njoints - 1)
    width = nb + extra.width
    regress = pin.computeJointTorqueRegressor
    out = np.zeros((k_samples, n, width))
    rigid = out[:, :, :nb] if width > nb else out
    # Copying each returned block into a preallocated array was measured the cheapest way to stack
    # (about 1.25x the bare calls; a list + np.stack was 1.6x).
    for k, (a, b, c) in enumerate(zip(q, dq, ddq, strict=True)):
        rigid[k] = regress(model, data, a, b, c)
    if width > nb:
        out[:, :, nb:] = extra.columns(dq, ddq, rigid=rigid)
    return out
