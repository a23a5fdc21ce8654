"""Shared fixtures: analytic joint trajectories with exact derivatives."""

from __future__ import annotations

import numpy as np
import pytest


def sine_trajectory(n: int, duration: float = 4.0, dt: float = 1e-3, seed: int = 0):
    """A sum of sines per joint: (t, q, dq, ddq) with exact derivatives [rad, rad/s, rad/s²]."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, dt)
    q = np.zeros((t.size, n))
    dq = np.zeros_like(q)
    ddq = np.zeros_like(q)
    for j in range(n):
        for _ in range(3):
            a = rng.uniform(0.1, 0.4)
            w = rng.uniform(1.0, 6.0)
            ph = rng.uniform(0, 2 * np.pi)
            q[:, j] += a * np.sin(w * t + ph)
            dq[:, j] += a * w * np.cos(w * t + ph)
            ddq[:, j] -= a * w**2 * np.sin(w * t + ph)
    return t, q, dq, ddq


@pytest.fixture
def sines():
    return sine_trajectory
