"""Condition number of the column-normalised base-parameter regressor along a motion."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dynid._threads import serial_blas
from dynid.excite.criterion import conditioning_figures, normalised_gram
from dynid.identify.base import base_parameters, structural_regressor
from dynid.identify.regressor import joint_torque_regressor
from dynid.parametrization import StandardInertial

if TYPE_CHECKING:
    from dynid.identify.base import BaseParameters
    from dynid.robot import Robot

__all__ = ["base_parameters_for", "condition_number", "motion_figures"]


def base_parameters_for(
    robot: Robot, armature: bool = False, friction: str = "none"
) -> BaseParameters:
    """The base parameters whose regressor the design conditions.

    :func:`~dynid.identify.base.base_parameters` of the structural regressor of the standard
    inertial parameters (with the armature and friction columns asked for).

    Args:
        robot: the :class:`~dynid.robot.Robot`.
        armature: include the armature columns.
        friction: friction columns (``"none"``, ``"viscous"``, ``"coulomb"``,
            ``"viscous+coulomb"``).
    """
    param = StandardInertial(robot, armature=armature, friction=friction)
    y = structural_regressor(robot.model, armature=armature, friction=friction)
    return base_parameters(y, param.names)


def motion_figures(
    robot: Robot,
    base: BaseParameters,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    armature: bool,
    friction: str,
) -> tuple[float, float]:
    """(log condition number, log det / r) of the normalised base regressor along a motion.

    Args:
        robot: the :class:`~dynid.robot.Robot`.
        base: the base parameters (:func:`base_parameters_for` with the same columns).
        q: positions (K, n) [rad].
        dq: velocities (K, n) [rad/s].
        ddq: accelerations (K, n) [rad/s²].
        armature: include the armature columns.
        friction: friction columns.
    """
    y = joint_torque_regressor(
        robot.model, robot.data, q, dq, ddq, armature=armature, friction=friction
    )
    log_cond, mean_log = conditioning_figures(
        normalised_gram(base.columns(y).reshape(-1, base.rank))
    )
    return float(log_cond), float(mean_log)


@serial_blas
def condition_number(
    robot: Robot,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    *,
    armature: bool = False,
    friction: str = "none",
    base: BaseParameters | None = None,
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
    base = base_parameters_for(robot, armature, friction) if base is None else base
    log_cond, _ = motion_figures(robot, base, q, dq, ddq, armature, friction)
    return float(np.exp(log_cond))
