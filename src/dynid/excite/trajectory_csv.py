"""The designed trajectory as CSV: a set-point for ``dynid simulate`` and a valid dynid log."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dynid._util.io import atomic_path
from dynid.dynamics.rigid import inverse_dynamics

if TYPE_CHECKING:
    from dynid.excite.result import ExcitationResult
    from dynid.model.robot import Robot

__all__ = ["write_trajectory"]


def write_trajectory(
    result: ExcitationResult,
    path: str | Path,
    robot: Robot | None = None,
    *,
    dt: float | None = None,
) -> Path:
    """Write the trajectory as CSV ``t, q_<joint>, dq_<joint>, ddq_<joint>[, tau_<joint>]``.

    Samples every ``dt`` (default the design's; ``1 / rate`` for a controller's rate) from 0 to
    the end inclusive; with a start pose (``result.transitions``) the moves from and back to it
    come first and last (:meth:`~dynid.excite.result.ExcitationResult.execution`); 12
    significant digits. With ``robot``, ``tau_<joint>`` holds the torque that follows the
    trajectory exactly (RNEA with friction, the torque the limits were checked against), which
    makes the file a valid dynid log as well, so ``dynid view`` and ``dynid plot`` read it.
    ``dynid simulate --setpoint`` reads ``t``, ``q_``, ``dq_``, ``ddq_`` (quintic Hermite
    interpolation, exact at the samples) and ignores ``tau_``. Written atomically.
    """
    path = Path(path)
    t, q, dq, ddq = result.execution(dt)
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
