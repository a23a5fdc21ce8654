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

The same pass keeps, per joint, the sum :math:`\sum_k z_k` and the lag-1 products
:math:`\sum_k z_k z_{k+1}^T` of the rows :math:`z_k = [Y_{kj}\ \tau_{kj}]` of consecutive
samples of one log, so that the lag-1 correlation of the residual of any θ is known too
(:meth:`ReducedData.residual_correlation`), for standard errors that do not treat correlated
samples as independent (:mod:`dynid.identification.correlation`).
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
        sums: per joint, the sum of the rows z_k = [Y_kj, τ_kj] (p + 1,); empty if not kept.
        lag_products: per joint, Σ z_k z_{k+1}ᵀ over consecutive samples of one log
            (p + 1, p + 1); empty if not kept.
        pairs: the number of those consecutive pairs.
    """

    factors: tuple[np.ndarray, ...]
    n_samples: int
    sums: tuple[np.ndarray, ...] = ()
    lag_products: tuple[np.ndarray, ...] = ()
    pairs: int = 0

    @classmethod
    def from_blocks(
        cls,
        blocks: Iterable[tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, np.ndarray]],
    ) -> ReducedData:
        """Reduce chunks ``(y (k, n, p), tau (k, n)[, log (k,)])`` of samples, in sample order.

        ``log`` labels the log each sample comes from: consecutive samples of one log, within a
        chunk and across two chunks, make the lag-1 products (default: all samples of one log).
        """
        factors: list[np.ndarray] | None = None
        sums: list[np.ndarray] = []
        lags: list[np.ndarray] = []
        count = pairs = 0
        last_log: object = None  # the log of the previous chunk's last sample
        last_rows: list[np.ndarray] = []  # and its row z per joint
        for block in blocks:
            y = np.asarray(block[0], dtype=float)
            tau = np.asarray(block[1], dtype=float)
            if y.ndim != 3 or tau.shape != y.shape[:2]:
                raise ValueError(f"regressor {y.shape} and torques {tau.shape} do not match")
            k, n, p = y.shape
            log = np.zeros(k, dtype=int) if len(block) < 3 else np.asarray(block[2])
            if factors is None:
                factors = [np.zeros((0, p + 1)) for _ in range(n)]
                sums = [np.zeros(p + 1) for _ in range(n)]
                lags = [np.zeros((p + 1, p + 1)) for _ in range(n)]
            if k == 0:
                continue
            same = log[1:] == log[:-1]
            whole = bool(same.all())
            joined = bool(last_rows) and last_log == log[0]
            pairs += int(same.sum()) + int(joined)
            for j in range(n):
                m = factors[j].shape[0]
                rows = np.empty((m + k, p + 1))
                rows[:m] = factors[j]
                rows[m:, :p] = y[:, j, :]
                rows[m:, p] = tau[:, j]
                new = rows[m:]
                sums[j] += new.sum(axis=0)
                # Lag-1 products over the columns this chunk uses (the others are zero here:
                # joint j's rows are zero for the bodies before j).
                active = np.flatnonzero(np.any(new != 0.0, axis=0))
                a, b = (new[:-1], new[1:]) if whole else (new[:-1][same], new[1:][same])
                lags[j][np.ix_(active, active)] += a[:, active].T @ b[:, active]
                if joined:
                    lags[j] += np.outer(last_rows[j], new[0])
                if len(last_rows) < n:
                    last_rows.append(new[-1].copy())
                else:
                    last_rows[j] = new[-1].copy()
                factors[j] = _r_factor(rows)
            last_log = log[-1]
            count += k
        if factors is None:
            raise ValueError("no samples to reduce")
        return cls(
            factors=tuple(factors),
            n_samples=count,
            sums=tuple(sums),
            lag_products=tuple(lags),
            pairs=pairs,
        )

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
        return ReducedData(
            tuple(f[:, idx] for f in self.factors),
            self.n_samples,
            tuple(s[idx] for s in self.sums),
            tuple(g[np.ix_(idx, idx)] for g in self.lag_products),
            self.pairs,
        )

    def residual_correlation(self, theta: np.ndarray) -> np.ndarray:
        """Lag-1 correlation of τ − Y θ per joint (n,); zeros if the products were not kept.

        ρ = (mean of e_k e_{k+1} over the P consecutive pairs − ē²) / (mean of e_k² − ē²), from
        the kept sums: the residual of sample k is e_k = −z_k·x with x = [θ, −1], so
        Σ e_k e_{k+1} = xᵀ (Σ z_k z_{k+1}ᵀ) x and Σ e_k = −(Σ z_k)·x.
        """
        if not self.lag_products or self.pairs == 0 or self.n_samples < 3:
            return np.zeros(self.n_joints)
        x = np.r_[np.asarray(theta, dtype=float), -1.0]
        k = self.n_samples
        out = np.zeros(self.n_joints)
        for j, (f, s, g) in enumerate(zip(self.factors, self.sums, self.lag_products, strict=True)):
            mean = float(s @ x) / k
            var = float(np.sum((f @ x) ** 2)) / k - mean**2
            if var > 0:
                out[j] = (float(x @ g @ x) / self.pairs - mean**2) / var
        return out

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
