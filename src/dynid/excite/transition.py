r"""Moves at rest from a given pose to the excitation's first pose and back, for execution.

The excitation starts and ends at rest at its own pose q(0). A trajectory controller is handed
one file that starts and ends at the robot's pose: a quintic rest-to-rest move in joint space,

.. math:: q(t) = q_a + (q_b - q_a)\, s(t/T), \quad s(u) = 10u^3 - 15u^4 + 6u^5,

(zero velocity and acceleration at both ends; peaks 1.875 |Δ|/T and 5.77 |Δ|/T²), its duration
T the shortest that keeps half the velocity and acceleration limits and the torque limits
(RNEA) at every sample, at least :data:`MIN_TRANSITION` and rounded up to whole samples.
:class:`Execution` holds the options: the start pose and the sampling period.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dynid.dynamics.rigid import inverse_dynamics
from dynid.exceptions import ConstraintError, InputError
from dynid.excite.limits import PerJoint, per_joint_values
from dynid.excite.passband import DEFAULT_DT

if TYPE_CHECKING:
    from dynid.excite.limits import JointLimits
    from dynid.model.robot import Robot

__all__ = ["MIN_TRANSITION", "Execution", "Transition", "plan_transition"]

#: Shortest move [s].
MIN_TRANSITION = 1.0
# Peak of s' and s'' of the quintic over [0, 1].
_PEAK_V = 1.875
_PEAK_A = 10.0 / np.sqrt(3.0)


@dataclass(frozen=True)
class Execution:
    """How the trajectory is run and logged.

    Attributes:
        dt: sampling period of the logs and of the output grid [s]: a filter spec is built at
            it (the passband), and the torques are verified and the moves planned every ``dt``.
        start: the pose the executed trajectory starts and ends at, at rest, every joint given
            [rad] ((n,) or {joint: value}): quintic moves to the excitation's first pose and
            back are added (``ExcitationResult.execution``). ``None``: the excitation alone.

    Raises:
        InputError: a sampling period that is not a positive number.
    """

    dt: float = DEFAULT_DT
    start: PerJoint = None

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise InputError(f"dt must be > 0 [s], got {self.dt}")

    def start_pose(self, robot: Robot) -> np.ndarray | None:
        """The start pose (n,) [rad], every joint given and within its limits, or None.

        Raises:
            InputError: a joint missing, unknown joints.
            ConstraintError: a joint outside its limits.
        """
        if self.start is None:
            return None
        pose = per_joint_values("start pose", self.start, robot, np.nan)
        missing = [j for j, v in zip(robot.joint_names, pose, strict=True) if not np.isfinite(v)]
        if missing:
            raise InputError(
                f"start pose: give every joint (missing: {', '.join(missing)}), e.g. --start "
                + ",".join("0" for _ in robot.joint_names)
            )
        for j, joint in enumerate(robot.joint_names):
            if not robot.lower[j] <= pose[j] <= robot.upper[j]:
                raise ConstraintError(
                    f"start pose {pose[j]:.4g} rad of joint {joint} is outside its limits "
                    f"[{robot.lower[j]:.4g}, {robot.upper[j]:.4g}]",
                    joint=joint,
                )
        return pose


@dataclass(frozen=True)
class Transition:
    """A quintic rest-to-rest move from ``start`` to ``target`` in ``duration`` seconds.

    Attributes:
        start: first pose (n,) [rad].
        target: last pose (n,) [rad].
        duration: T [s].
    """

    start: np.ndarray
    target: np.ndarray
    duration: float

    def states(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈) at times t (K,) in [0, T] [s], each (K, n)."""
        u = np.clip(np.asarray(t, dtype=float) / self.duration, 0.0, 1.0)[:, None]
        d = (self.target - self.start)[None, :]
        s = 10 * u**3 - 15 * u**4 + 6 * u**5
        s1 = (30 * u**2 - 60 * u**3 + 30 * u**4) / self.duration
        s2 = (60 * u - 180 * u**2 + 120 * u**3) / self.duration**2
        return self.start + d * s, d * s1, d * s2

    def reversed(self) -> Transition:
        """The move back."""
        return Transition(self.target, self.start, self.duration)


def plan_transition(
    robot: Robot, start: np.ndarray, target: np.ndarray, limits: JointLimits, dt: float
) -> Transition:
    """The shortest quintic move from ``start`` to ``target`` within the limits.

    Half the velocity limits and of the acceleration limits (where given), and the allowed
    torque at every sample ``dt``; lengthened by 25 % until the torques hold.

    Raises:
        ConstraintError: if gravity alone at some pose of the move needs more than the allowed
            torque (no duration helps).
    """
    d = np.abs(np.asarray(target, dtype=float) - np.asarray(start, dtype=float))
    need = [MIN_TRANSITION, float(np.max(_PEAK_V * d / (0.5 * limits.velocity)))]
    fin = np.isfinite(limits.acceleration)
    if np.any(fin):
        need.append(float(np.max(np.sqrt(_PEAK_A * d[fin] / (0.5 * limits.acceleration[fin])))))
    duration = max(need)
    torque = np.isfinite(limits.torque)
    for _ in range(12):
        duration = dt * np.ceil(duration / dt - 1e-9)
        move = Transition(np.asarray(start, float), np.asarray(target, float), duration)
        t = dt * np.arange(round(duration / dt) + 1)
        q, dq, ddq = move.states(t)
        if not np.any(torque):
            return move
        tau = inverse_dynamics(robot.model, robot.data, q, dq, ddq)
        usage = np.abs(tau[:, torque]) / limits.torque[torque]
        if usage.max() <= 1.0:
            return move
        duration *= 1.25
    j = int(np.flatnonzero(torque)[np.argmax(usage.max(0))])
    raise ConstraintError(
        f"the move from the start pose to the excitation needs more than the allowed torque of "
        f"joint {robot.joint_names[j]} however slow; choose another --start or raise "
        "--torque-fraction",
        joint=robot.joint_names[j],
    )
