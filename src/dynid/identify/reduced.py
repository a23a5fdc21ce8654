r"""Least-squares data reduced by QR, one factor per joint: bounded memory for any log length.

Every linear estimator of dynid minimises a per-joint weighted sum of squares

.. math:: \sum_j w_j^2 \|\tau_j - Y_j \theta\|^2,

where :math:`Y_j` (K, p) holds the regressor rows of joint j over the K samples. The sum depends
on the data only through the Gram matrices of :math:`[Y_j\ \tau_j]`, and QR gives those without
squaring the condition number: a factor :math:`F_j` with :math:`F_j^T F_j = [Y_j\ \tau_j]^T
[Y_j\ \tau_j]` has at most p + 1 rows, and :math:`\|F_j [\theta; -1]\|^2` is joint j's residual
sum of squares *exactly*. Samples are added in chunks (each chunk's rows stacked under the
current factor and re-factorised), so the regressor of a long log is never held in memory, and
the weights can be changed afterwards (WLS after OLS) without another regressor pass.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["ReducedData"]


def _r_factor(x: np.ndarray) -> np.ndarray:
    """R of the QR decomposition of ``x`` (m, c): min(m, c) rows, upper trapezoidal.

    Columns that are zero throughout stay zero and are left out of the factorisation: joint j's
    regressor rows are zero for the bodies before j, which halves the work for a serial arm.
    """
    active = np.flatnonzero(np.any(x != 0.0, axis=0))
    out = np.zeros((min(x.shape[0], active.size), x.shape[1]))
    if active.size and x.shape[0]:
        out[:, active] = np.linalg.qr(x[:, active], mode="r")
    return out


@dataclass(frozen=True)
class ReducedData:
    """QR-reduced data of τ ≈ Y θ, per joint (see the module docstring).

    Attributes:
        factors: one factor per joint, each (m_j, p + 1) with m_j <= p + 1: the regressor
            columns, then the torque column.
        n_samples: samples K reduced into the factors.
    """

    factors: tuple[np.ndarray, ...]
    n_samples: int

    @classmethod
    def from_blocks(cls, blocks: Iterable[tuple[np.ndarray, np.ndarray]]) -> ReducedData:
        """Reduce chunks ``(y (k, n, p), tau (k, n))`` of samples, in any order."""
        factors: list[np.ndarray] | None = None
        count = 0
        for y, tau in blocks:
            y = np.asarray(y, dtype=float)
            tau = np.asarray(tau, dtype=float)
            if y.ndim != 3 or tau.shape != y.shape[:2]:
                raise ValueError(f"regressor {y.shape} and torques {tau.shape} do not match")
            k, n, p = y.shape
            if factors is None:
                factors = [np.zeros((0, p + 1)) for _ in range(n)]
            for j in range(n):
                rows = np.empty((factors[j].shape[0] + k, p + 1))
                rows[: factors[j].shape[0]] = factors[j]
                rows[factors[j].shape[0] :, :p] = y[:, j, :]
                rows[factors[j].shape[0] :, p] = tau[:, j]
                factors[j] = _r_factor(rows)
            count += k
        if factors is None:
            raise ValueError("no samples to reduce")
        return cls(factors=tuple(factors), n_samples=count)

    @classmethod
    def from_arrays(cls, y: np.ndarray, tau: np.ndarray) -> ReducedData:
        """Reduce a whole regressor ``y`` (K, n, p) and torques ``tau`` (K, n) [N·m]."""
        return cls.from_blocks([(y, tau)])

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.factors)

    @property
    def n_columns(self) -> int:
        """Number of regressor columns p."""
        return int(self.factors[0].shape[1]) - 1

    def columns(self, index: Sequence[int] | np.ndarray) -> ReducedData:
        """The data of the regressor columns ``index`` only (e.g. the base columns)."""
        idx = np.r_[np.asarray(index, dtype=int), self.n_columns]
        return ReducedData(tuple(f[:, idx] for f in self.factors), self.n_samples)

    def stacked(self, weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) with ‖A θ − b‖² = Σ_j w_j² ‖τ_j − Y_j θ‖², A at most (p + 1) × p.

        Args:
            weights: per-joint weights w (n,) [1/(N·m)], default ones.
        """
        w = np.ones(self.n_joints) if weights is None else np.asarray(weights, dtype=float)
        rows = np.vstack([wj * f for wj, f in zip(w, self.factors, strict=True)])
        r = _r_factor(rows)
        return r[:, :-1], r[:, -1]

    def residual_ss(self, theta: np.ndarray) -> np.ndarray:
        """Residual sum of squares Σ_k (τ_kj − Y_kj θ)² per joint (n,) [N²·m²]."""
        x = np.r_[np.asarray(theta, dtype=float), -1.0]
        return np.array([float(np.sum((f @ x) ** 2)) for f in self.factors])

    def residual_rms(self, theta: np.ndarray) -> np.ndarray:
        """RMS of τ − Y θ per joint (n,) [N·m]."""
        return np.sqrt(self.residual_ss(theta) / max(self.n_samples, 1))

    @property
    def torque_rms(self) -> np.ndarray:
        """RMS of the torques per joint (n,) [N·m]."""
        ss = np.array([float(np.sum(f[:, -1] ** 2)) for f in self.factors])
        return np.sqrt(ss / max(self.n_samples, 1))

    @property
    def column_rms(self) -> np.ndarray:
        """RMS of every regressor column over all K·n rows (p,)."""
        ss = sum(np.sum(f[:, :-1] ** 2, axis=0) for f in self.factors)
        return np.sqrt(np.asarray(ss) / max(self.n_samples * self.n_joints, 1))
