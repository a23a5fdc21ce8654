"""Condition number of the column-normalised base-parameter regressor along a motion."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dynid._util.threads import serial_blas
from dynid.excite.criterion import conditioning_figures, normalised_gram
from dynid.identification.base import BaseParameters, base_parameters, structural_regressor
from dynid.identification.regressor import joint_torque_regressor
from dynid.model.parametrization import StandardInertial

if TYPE_CHECKING:
    from dynid.dynamics.terms import JointTerms
    from dynid.model.robot import Robot

__all__ = ["base_parameters_for", "condition_number", "motion_figures"]


def base_parameters_for(
    robot: Robot, *, terms: JointTerms | None = None, columns: np.ndarray | None = None
) -> BaseParameters:
    """The base parameters whose regressor the design conditions.

    :func:`~dynid.identification.base.base_parameters` of the structural regressor of the standard
    inertial parameters (with the joint terms' columns).

    Args:
        robot: the :class:`~dynid.model.robot.Robot`.
        terms: the joint terms (default none).
        columns: only these standard columns are unknown (a payload's 10): the base of their
            regressor, with indices into the whole regressor.
    """
    param = StandardInertial(robot, terms=terms)
    y = structural_regressor(robot.model, terms=terms)
    if columns is None:
        return base_parameters(y, param.names)
    cols = np.asarray(columns, dtype=int)
    part = base_parameters(y[:, cols], [param.names[c] for c in cols])
    return BaseParameters(
        independent=cols[part.independent],
        dependent=cols[part.dependent],
        K=part.K,
        names=tuple(param.names),
    )


def motion_figures(
    robot: Robot,
    base: BaseParameters,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
    terms: JointTerms | None = None,
) -> tuple[float, float]:
    """(log condition number, log det / r) of the normalised base regressor along a motion.

    Args:
        robot: the :class:`~dynid.model.robot.Robot`.
        base: the base parameters (:func:`base_parameters_for` with the same columns).
        q: positions (K, n) [rad].
        dq: velocities (K, n) [rad/s].
        ddq: accelerations (K, n) [rad/s²].
        terms: the joint terms (default none).
    """
    y = joint_torque_regressor(robot.model, robot.data, q, dq, ddq, terms=terms)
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
    base: BaseParameters | None = None,
    terms: JointTerms | None = None,
) -> float:
    """Condition number of the column-normalised base-parameter regressor along a motion.

    The regressor of the standard parameters
    (:func:`~dynid.identification.regressor.joint_torque_regressor`) is stacked over the K
    samples, reduced to the base columns
    (:func:`~dynid.identification.base.base_parameters` of the structural regressor), every column
    is scaled to unit norm, and σ_max/σ_min is returned.

    Args:
        robot: the :class:`~dynid.model.robot.Robot`.
        q: positions (K, n) [rad].
        dq: velocities (K, n) [rad/s].
        ddq: accelerations (K, n) [rad/s²].
        base: precomputed :class:`~dynid.identification.base.BaseParameters` (must match the
            columns).
        terms: the joint terms (default none).
    """
    base = base_parameters_for(robot, terms=terms) if base is None else base
    log_cond, _ = motion_figures(robot, base, q, dq, ddq, terms)
    return float(np.exp(log_cond))
