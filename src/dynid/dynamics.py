"""Placeholder until the simulation branch (issue 3) lands with the full module."""

from __future__ import annotations

import numpy as np

COULOMB_EPS = 1e-2  # [rad/s]


def coulomb_sign(dq: np.ndarray, eps: float = COULOMB_EPS) -> np.ndarray:
    """Smooth sign of the velocity, tanh(dq/eps)."""
    return np.tanh(np.asarray(dq, dtype=float) / eps)
