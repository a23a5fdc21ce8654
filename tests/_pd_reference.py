"""The arm4 PD loop of the simulator tests, and scipy's DOP853 solution of it (the reference)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from dynid.simulation.setpoints import StepSetpoint

KP = np.array([3000.0, 4000, 900, 60])  # [N·m/rad], arm4
KD = np.array([400.0, 500, 60, 4])  # [N·m·s/rad]


def steps4() -> StepSetpoint:
    """Steps of the four arm4 joints at 0.1-0.4 s."""
    return StepSetpoint(np.zeros(4), [0.1, 0.2, 0.3, 0.4], [0.3, -0.2, 0.2, 0.4])


def dop853_reference(robot, setpoint, duration: float = 1.0) -> np.ndarray:
    """States [q, q̇] (K, 8) at 1 ms from rest at zero, the set-point evaluated at every time."""

    def rhs(t, x):
        q, v = x[:4], x[4:]
        tau = KP * (setpoint.position([t])[0] - q) - KD * v
        return np.concatenate([v, pin.aba(robot.model, robot.data, q, v, tau)])

    t = np.arange(round(duration * 1000) + 1) * 1e-3
    return solve_ivp(
        rhs, (0, duration), np.zeros(8), "DOP853", t_eval=t, rtol=1e-12, atol=1e-13, max_step=5e-3
    ).y.T
