r"""Base parameters: the identifiable linear combinations of the standard parameters.

The regressor :math:`Y` (stacked over samples) of the standard parameters :math:`\pi` has linearly
dependent columns: some parameters never affect the torques, others only in fixed combinations. A QR
decomposition :math:`Y = Q R` separates them (Gautier 1990): column i is independent when
:math:`|R_{ii}|` is not negligible, and with :math:`Y_d = Y_b K`,

.. math:: \beta = \pi_b + K \pi_d, \qquad K = R_{11}^{-1} R_{12},

so that :math:`Y \pi = Y_b \beta` for every :math:`\pi`. The rank :math:`r` counts the diagonal
entries
of :math:`R` with :math:`|R_{ii}| > \text{tol}\,\max_j |R_{jj}|` (``RANK_TOL`` = 1e-8 by default)
on a
regressor built from random configurations, velocities and accelerations of the model (structural
identifiability, independent of any log), after scaling every column to unit norm; columns whose
norm is below ``ZERO_COLUMN`` = 1e-12 of the largest are rounding noise and count as zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.linalg

from dynid.identification.regressor import joint_torque_regressor

if TYPE_CHECKING:
    from dynid.dynamics.terms import JointTerms

__all__ = ["RANK_TOL", "BaseParameters", "base_parameters", "structural_regressor"]

RANK_TOL = 1e-8
# Columns whose norm is below this fraction of the largest are structurally zero.
ZERO_COLUMN = 1e-12
# Coefficients of K smaller than this (relative) are rounding noise of exact zeros.
_K_ZERO = 1e-9


@dataclass(frozen=True)
class BaseParameters:
    """The map from standard parameters π (p,) to base parameters β (r,).

    β = π[independent] + K π[dependent].

    Attributes:
        independent: indices into π of the r independent columns (pivot order).
        dependent: indices into π of the p - r dependent columns.
        K: (r, p - r) combination matrix.
        names: names of the standard parameters (p,).
    """

    independent: np.ndarray
    dependent: np.ndarray
    K: np.ndarray
    names: tuple[str, ...]

    @property
    def rank(self) -> int:
        """Number of base parameters r."""
        return int(self.independent.size)

    @property
    def matrix(self) -> np.ndarray:
        """The (r, p) matrix B with β = B π."""
        b = np.zeros((self.rank, len(self.names)))
        b[np.arange(self.rank), self.independent] = 1.0
        b[:, self.dependent] = self.K
        return b

    def from_standard(self, pi: np.ndarray) -> np.ndarray:
        """β = B π."""
        pi = np.asarray(pi, dtype=float)
        return pi[self.independent] + self.K @ pi[self.dependent]

    def columns(self, y: np.ndarray) -> np.ndarray:
        """The base regressor Y_b: the independent columns of a regressor ``y`` (..., p)."""
        return y[..., self.independent]

    def torque_error(self, y: np.ndarray, beta: np.ndarray, pi_true: np.ndarray) -> float:
        """Relative torque error ‖Y_b (β − β_true)‖ / ‖Y_b β_true‖ of base parameters ``beta``.

        ``y`` is a regressor of the standard parameters (..., p), e.g. of random motions; the
        true base parameters are those of the standard ones ``pi_true``. A fraction, not %.
        """
        yb = self.columns(y).reshape(-1, self.rank)
        truth = self.from_standard(pi_true)
        return float(np.linalg.norm(yb @ (beta - truth)) / np.linalg.norm(yb @ truth))

    def expressions(self, digits: int = 4) -> list[str]:
        """Each base parameter as a readable combination, e.g. ``"link2.mx + 0.8*link3.m"``."""
        out = []
        for row, i in enumerate(self.independent):
            terms = [self.names[i]]
            for coef, j in zip(self.K[row], self.dependent, strict=True):
                if coef != 0.0:
                    sign = "-" if coef < 0 else "+"
                    mag = abs(coef)
                    terms.append(
                        f"{sign} {self.names[j]}"
                        if np.isclose(mag, 1.0)
                        else f"{sign} {mag:.{digits}g}*{self.names[j]}"
                    )
            out.append(" ".join(terms))
        return out


def structural_regressor(
    model: Any,
    *,
    armature: bool = False,
    friction: str = "none",
    terms: JointTerms | None = None,
    n_samples: int = 200,
    seed: int = 0,
) -> np.ndarray:
    """Regressor (n_samples * n, p) at random positions, velocities and accelerations."""
    rng = np.random.default_rng(seed)
    n = model.nv
    lower = np.asarray(model.lowerPositionLimit, dtype=float)
    upper = np.asarray(model.upperPositionLimit, dtype=float)
    finite = np.isfinite(lower) & np.isfinite(upper) & (upper > lower)
    lo = np.where(finite, lower, -np.pi)
    hi = np.where(finite, upper, np.pi)
    q = lo + (hi - lo) * rng.random((n_samples, n))
    dq = rng.standard_normal((n_samples, n))
    ddq = rng.standard_normal((n_samples, n))
    data = model.createData()
    y = joint_torque_regressor(
        model, data, q, dq, ddq, armature=armature, friction=friction, terms=terms
    )
    return y.reshape(-1, y.shape[-1])


def base_parameters(
    y: np.ndarray, names: Sequence[str], *, tol: float = RANK_TOL
) -> BaseParameters:
    """Base parameters of a stacked regressor ``y`` (N, p) by QR decomposition.

    Args:
        y: stacked regressor, rich enough to reveal structural dependencies (see
            :func:`structural_regressor`).
        names: the p standard-parameter names.
        tol: rank tolerance relative to the largest diagonal entry of R (columns scaled to unit
        norm).
    """
    y = np.asarray(y, dtype=float)
    p = y.shape[1]
    if len(names) != p:
        raise ValueError(f"{len(names)} names for {p} regressor columns")
    norms = np.linalg.norm(y, axis=0)
    # A column that is rounding noise (a parameter that never acts, computed through cancelling
    # terms) must not be scaled up to unit norm, or it would look independent.
    zero = norms <= ZERO_COLUMN * (norms.max() if norms.size else 0.0)
    scale = np.where(zero, 1.0, norms)
    ys = np.where(zero, 0.0, y / scale)
    # QR without pivoting, columns in the order of π (bodies from the base outwards): a column is
    # dependent when it adds nothing to the span of the columns before it. This keeps the proximal
    # parameters and regroups the distal ones onto them (Khalil's convention), which gives
    # readable combinations, e.g. "link2.Izz + link3.Iyy + 0.18*link3.m".
    _, r = scipy.linalg.qr(ys, mode="economic")
    diag = np.abs(np.diag(r))
    top = diag.max() if diag.size else 0.0
    keep = diag > tol * top if top > 0 else np.zeros(p, dtype=bool)
    independent = np.flatnonzero(keep)
    dependent = np.flatnonzero(~keep)
    k_scaled = np.zeros((independent.size, dependent.size))
    if independent.size and dependent.size:
        k_scaled = np.linalg.lstsq(ys[:, independent], ys[:, dependent], rcond=None)[0]
    k = k_scaled * scale[dependent][None, :] / scale[independent][:, None]
    k[np.abs(k_scaled) < _K_ZERO] = 0.0
    return BaseParameters(independent=independent, dependent=dependent, K=k, names=tuple(names))
