r"""The finite Fourier basis of the design, with the rest conditions eliminated.

Per joint,

.. math:: q_j(t) = c_j + \sum_{k=1}^{H} a_{jk}\sin(k\omega_f t) + b_{jk}\cos(k\omega_f t),

so that q, q̇ and q̈ are analytic and periodic and the spectrum holds only the harmonics kω_f.
A trajectory that **starts and ends at rest** (q̇ = q̈ = 0 at t = 0, hence at every multiple of
the period) has its first harmonic's coefficients fixed by the others:
:math:`a_{j1} = -\sum_{k\ge2} k a_{jk}`, :math:`b_{j1} = -\sum_{k\ge2} k^2 b_{jk}`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dynid.simulation.setpoints import FourierSetpoint

__all__ = ["FourierBasis", "period_grid"]


def period_grid(period: float, points: int) -> np.ndarray:
    """``points`` sample times evenly spread over one period [s], from 0, the end excluded."""
    return period * np.arange(points) / points


class FourierBasis:
    """Map from the free variables x_j (m,) of a joint to its Fourier series and samples.

    Full coefficients per joint: [c, a_1..a_H, b_1..b_H]; with the box centre μ_j and half-width
    s_j, full_j = μ_j e_0 + s_j T x_j. Sine and cosine coefficients are divided by k, so a unit
    variable moves the velocity by about s_j ω_f whatever the harmonic.

    Args:
        harmonics: number of harmonics H.
        omega: base frequency ω_f [rad/s].
        rest: eliminate a_1 and b_1 so that q̇ = q̈ = 0 at t = 0 (needs H ≥ 2).

    Attributes:
        harmonics: H.
        omega: ω_f [rad/s].
        rest: whether the rest conditions are imposed.
        T: (2H + 1, m) map from the variables to the full coefficients.
        m: number of variables per joint (the offset, then the free sine and cosine ones).
    """

    def __init__(self, harmonics: int, omega: float, rest: bool) -> None:
        h = harmonics
        self.harmonics, self.omega, self.rest = h, omega, rest
        k = np.arange(1, h + 1, dtype=float)
        first = 2 if rest else 1
        free = np.arange(first, h + 1)
        m = 1 + 2 * free.size
        t = np.zeros((2 * h + 1, m))
        t[0, 0] = 1.0
        for col, kk in enumerate(free):
            t[kk, 1 + col] = 1.0 / kk  # a_k
            t[h + kk, 1 + free.size + col] = 1.0 / kk  # b_k
        if rest:
            # q̇(0) = ω Σ k a_k = 0 and q̈(0) = -ω² Σ k² b_k = 0 fix a_1 and b_1.
            t[1, :] = -(k[:, None] * t[1 : h + 1, :]).sum(0)
            t[h + 1, :] = -((k**2)[:, None] * t[h + 1 :, :]).sum(0)
        self.T = t
        self.m = m

    def matrices(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(P0, P1, P2): samples of q, q̇, q̈ per unit variable at times ``t`` (K,), each (K, m)."""
        h, w = self.harmonics, self.omega
        kw = w * np.arange(1, h + 1)
        ph = np.outer(t, kw)
        s, c = np.sin(ph), np.cos(ph)
        ones = np.ones((t.size, 1))
        zeros = np.zeros((t.size, 1))
        f0 = np.hstack([ones, s, c])
        f1 = np.hstack([zeros, c * kw, -s * kw])
        f2 = np.hstack([zeros, -s * kw**2, -c * kw**2])
        return f0 @ self.T, f1 @ self.T, f2 @ self.T

    def setpoint(
        self, x: np.ndarray, mid: np.ndarray, half: np.ndarray, names: Sequence[str]
    ) -> FourierSetpoint:
        """The :class:`~dynid.simulation.setpoints.FourierSetpoint` of variables x (n, m).

        Args:
            x: the variables of every joint (n, m).
            mid: centre μ of every joint's box (n,) [rad].
            half: half-width s of every joint's box (n,) [rad].
            names: the joint names.
        """
        full = (x @ self.T.T) * half[:, None]
        h = self.harmonics
        return FourierSetpoint(
            mid + full[:, 0], full[:, 1 : h + 1], full[:, h + 1 :], self.omega, joint_names=names
        )
