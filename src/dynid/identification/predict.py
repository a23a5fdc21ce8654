"""Torques a parameter vector predicts along a motion: one place for every prediction.

The training and validation figures of ``dynid identify``, the automatic filter choice's synthetic
logs and the library's :func:`predict_torques` all go through here. Linear parametrizations
evaluate the joint-torque regressor in chunks of samples (its (K, n, p) array for a long log would
not fit in memory) and contract it with every parameter vector asked for at once; nonlinear ones
write θ into a copy of the model and run the inverse dynamics.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from dynid.dynamics.rigid import inverse_dynamics
from dynid.exceptions import InputError
from dynid.identification.regressor import joint_torque_regressor, regressor_options

if TYPE_CHECKING:
    from dynid.identification.result import IdentificationResult
    from dynid.identification.samples import Samples
    from dynid.model.parametrization import Parametrization
    from dynid.model.robot import Robot

__all__ = ["CHUNK_SAMPLES", "predict_at", "predict_many", "predict_torques"]

#: Samples per regressor chunk: (CHUNK_SAMPLES, n, p) doubles, ~20 MB for a 6-joint arm with
#: friction and armature columns.
CHUNK_SAMPLES = 4096


def predict_many(
    robot: Robot,
    param: Parametrization,
    thetas: Sequence[np.ndarray],
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
) -> list[np.ndarray]:
    """Torques (K, n) [N·m] of each parameter vector in ``thetas`` along q, q̇, q̈ (K, n).

    For a linear parametrization the regressor is evaluated once (in chunks) for all of them.
    """
    thetas = [np.asarray(th, dtype=float) for th in thetas]
    k = np.asarray(q).shape[0]
    in_model = bool(getattr(param, "stored_in_model", True))
    if not param.linear or (len(thetas) == 1 and in_model):
        # One parameter vector: RNEA on a model holding it is ~2x cheaper than the regressor.
        try:
            return [_inverse_dynamics(robot, param, th, q, dq, ddq) for th in thetas]
        except InputError:
            if not param.linear:
                raise
            # Not representable in a model (a massless body with a first moment): regressor.
    model = robot.model
    data = model.createData()
    options = regressor_options(param)
    out = [np.empty((k, model.nv)) for _ in thetas]
    for a in range(0, k, CHUNK_SAMPLES):
        sl = slice(a, a + CHUNK_SAMPLES)
        y = joint_torque_regressor(model, data, q[sl], dq[sl], ddq[sl], **options)
        for th, dest in zip(thetas, out, strict=True):
            dest[sl] = y @ th
    return out


def _inverse_dynamics(
    robot: Robot,
    param: Parametrization,
    theta: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
) -> np.ndarray:
    model = robot.model.copy()
    param.apply(model, theta)
    return inverse_dynamics(model, model.createData(), q, dq, ddq)


def predict_at(
    robot: Robot,
    param: Parametrization,
    theta: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
) -> np.ndarray:
    """Torques (K, n) [N·m] of parametrization ``param`` at ``theta`` along q, q̇, q̈ (K, n)."""
    return predict_many(robot, param, [theta], q, dq, ddq)[0]


def predict_torques(robot: Robot, result: IdentificationResult, samples: Samples) -> np.ndarray:
    """Torques (K, n) [N·m] the identified model predicts at filtered ``samples``."""
    assert result.parametrization is not None  # every identification sets it
    return predict_at(
        robot, result.parametrization, result.theta, samples.q, samples.dq, samples.ddq
    )
