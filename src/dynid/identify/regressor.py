r"""The joint-torque regressor: τ = Y(q, q̇, q̈) π, stacked over samples.

Columns, in this order (the order of :class:`dynid.parametrization.StandardInertial`):

1. 10 per body, Pinocchio's ``computeJointTorqueRegressor`` (``Inertia.toDynamicParameters()`` order
   ``[m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``, inertia about the joint frame origin);
2. armature, one per joint (column ``diag(q̈)``; Pinocchio's regressor omits it, ``rnea`` adds it);
3. viscous friction, one per joint (``diag(q̇)``);
4. Coulomb friction, one per joint (``diag(coulomb_sign(q̇))``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, TypedDict

import numpy as np

from dynid.dynamics import coulomb_sign
from dynid.parametrization import FRICTION_MODELS, Parametrization

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = [
    "FRICTION_MODELS",
    "RegressorOptions",
    "joint_torque_regressor",
    "regressor_options",
    "regressor_width",
]


class RegressorOptions(TypedDict):
    """The extra columns of the regressor: armature, and the friction model's columns."""

    armature: bool
    friction: str


def _friction_flags(friction: str) -> tuple[bool, bool]:
    if friction not in FRICTION_MODELS:
        raise ValueError(f"friction must be one of {', '.join(FRICTION_MODELS)}, got {friction!r}")
    return "viscous" in friction, "coulomb" in friction


def regressor_options(param: Parametrization) -> RegressorOptions:
    """The ``armature`` and ``friction`` arguments matching a parametrization's extra columns."""
    return {
        "armature": bool(getattr(param, "armature", False)),
        "friction": str(getattr(param, "friction", "none")),
    }


def regressor_width(model: pin.Model, *, armature: bool = False, friction: str = "none") -> int:
    """Number of regressor columns for ``model`` with the given extra columns."""
    viscous, coulomb = _friction_flags(friction)
    n = model.nv
    return 10 * (model.njoints - 1) + n * (int(armature) + int(viscous) + int(coulomb))


def joint_torque_regressor(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    *,
    armature: bool = False,
    friction: str = "none",
) -> np.ndarray:
    """Stack the joint-torque regressor over K samples.

    Args:
        model: Pinocchio model (only its kinematics matter; inertias are not used).
        data: a ``Data`` of ``model``.
        q: positions (K, n) [rad].
        dq: velocities (K, n) [rad/s].
        ddq: accelerations (K, n) [rad/s²].
        armature: add the armature columns.
        friction: ``"none"``, ``"viscous"``, ``"coulomb"`` or ``"viscous+coulomb"``.

    Returns:
        Y of shape (K, n, p) with τ_k = Y[k] @ π [N·m].
    """
    import pinocchio as pin

    viscous, coulomb = _friction_flags(friction)
    q = np.ascontiguousarray(q, dtype=float)
    dq = np.ascontiguousarray(dq, dtype=float)
    ddq = np.ascontiguousarray(ddq, dtype=float)
    k_samples, n = q.shape
    nb = 10 * (model.njoints - 1)
    width = regressor_width(model, armature=armature, friction=friction)
    regress = pin.computeJointTorqueRegressor
    out = np.zeros((k_samples, n, width))
    rigid = out[:, :, :nb] if width > nb else out
    # Copying each returned block into a preallocated array was measured the cheapest way to stack
    # (about 1.25x the bare calls; a list + np.stack was 1.6x).
    for k, (a, b, c) in enumerate(zip(q, dq, ddq, strict=True)):
        rigid[k] = regress(model, data, a, b, c)
    if width == nb:
        return out
    diag = np.arange(n)
    col = nb
    for flag, values in ((armature, ddq), (viscous, dq), (coulomb, None)):
        if not flag:
            continue
        out[:, diag, col + diag] = coulomb_sign(dq) if values is None else values
        col += n
    return out
