r"""Linear least-squares estimators of base parameters: ordinary and weighted (Gautier).

Both solve :math:`\min_\beta \sum_k \|W (\tau^f_k - Y_{b,k} \beta)\|^2` with the columns of
:math:`Y_b` scaled to unit norm (which only improves the numerics) by an SVD-based solver.
Ordinary least squares uses :math:`W = I`. Weighted least squares (Gautier & Poignet) uses
:math:`W = \mathrm{diag}(1/\hat\sigma_j)`, where :math:`\hat\sigma_j` is the RMS of joint j's
residual
from a first OLS fit, so that every joint contributes according to its own noise level instead of
its torque magnitude. Covariance: :math:`\hat\sigma^2 (Y_b^T W^2 Y_b)^{-1}` with
:math:`\hat\sigma^2 = \|W r\|^2 / (N - r)`; with per-joint variance factors :math:`f_j` for
residuals correlated from sample to sample (:mod:`dynid.identification.correlation`), the sandwich
:math:`\hat\sigma^2 A^{-1} (\sum_j f_j w_j^2 Y_j^T Y_j) A^{-1}`, :math:`A = Y_b^T W^2 Y_b`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from dynid.identification.reduced import ReducedData

__all__ = ["LinearFit", "fit_linear", "fit_reduced", "joint_weights"]

# Singular values of the column-scaled regressor below this fraction of the largest are treated as
# zero (directions the data do not identify).
DATA_RANK_TOL = 1e-10


@dataclass(frozen=True)
class LinearFit:
    """A (weighted) least-squares fit of τ ≈ Y β.

    Attributes:
        beta: estimate (r,).
        cov: covariance of the estimate (r, r); infinite variance where the data do not identify.
        residual_rms: RMS of τ − Y β per joint, unweighted (n,) [N·m].
        weights: per-joint weights used (n,) [1/(N·m)].
        condition_number: of the column-scaled, weighted regressor.
        data_rank: numerical rank of that regressor.
        unidentified: indices of parameters in directions the data do not determine.
        residual: τ − Y β, unweighted (K, n) [N·m], when fitted from whole arrays
            (:func:`fit_linear`); ``None`` from reduced data (:func:`fit_reduced`).
    """

    beta: np.ndarray
    cov: np.ndarray
    residual_rms: np.ndarray
    weights: np.ndarray
    condition_number: float
    data_rank: int
    unidentified: np.ndarray
    residual: np.ndarray | None = None


def joint_weights(
    residual: np.ndarray | None = None, *, rms: np.ndarray | None = None
) -> np.ndarray:
    """Gautier's per-joint weights 1/σ_j; joints with no residual weigh 1.

    Args:
        residual: a residual (K, n) [N·m], or
        rms: its RMS per joint (n,) [N·m].
    """
    if rms is None:
        if residual is None:
            raise ValueError("joint_weights needs a residual or its RMS")
        rms = np.sqrt(np.mean(np.asarray(residual) ** 2, axis=0))
    sigma = np.asarray(rms, dtype=float)
    positive = sigma[sigma > 0]
    floor = positive.max() * 1e-12 if positive.size else 1.0
    return 1.0 / np.maximum(sigma, floor)


def fit_linear(
    y: np.ndarray,
    tau: np.ndarray,
    *,
    weights: np.ndarray | None = None,
    fixed: np.ndarray | None = None,
    fixed_values: np.ndarray | None = None,
) -> LinearFit:
    """Solve τ ≈ Y β in the weighted least-squares sense, from whole arrays.

    Args:
        y: regressor (K, n, r).
        tau: torques (K, n) [N·m].
        weights: per-joint weights (n,), default ones (OLS).
        fixed: optional boolean mask (r,) of parameters held at ``fixed_values`` (e.g. the ones
            the data do not identify, kept at their prior).
        fixed_values: values of the fixed parameters (r,) (only the masked entries are used).
    """
    fit = fit_reduced(
        ReducedData.from_arrays(y, tau), weights=weights, fixed=fixed, fixed_values=fixed_values
    )
    residual = np.asarray(tau, dtype=float) - np.einsum("knr,r->kn", y, fit.beta)
    return replace(fit, residual=residual)


def fit_reduced(
    data: ReducedData,
    *,
    weights: np.ndarray | None = None,
    fixed: np.ndarray | None = None,
    fixed_values: np.ndarray | None = None,
    inflation: np.ndarray | None = None,
) -> LinearFit:
    """Solve τ ≈ Y β in the weighted least-squares sense from QR-reduced data.

    Same arguments as :func:`fit_linear`, with the data of Y (K, n, r) and τ reduced by
    :class:`~dynid.identification.reduced.ReducedData`; the result is the same to rounding.
    ``inflation`` (n,): per-joint variance factors of correlated residuals for the covariance
    (default none: independent samples); the estimate does not depend on them.
    """
    n, r = data.n_joints, data.n_columns
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    a_all, b = data.stacked(w)
    free = np.ones(r, dtype=bool) if fixed is None else ~np.asarray(fixed, dtype=bool)
    beta = np.zeros(r)
    if fixed is not None and fixed_values is not None:
        beta[~free] = np.asarray(fixed_values, dtype=float)[~free]
        b = b - a_all[:, ~free] @ beta[~free]
    a = a_all[:, free]
    norms = np.linalg.norm(a, axis=0)
    scale = np.where(norms > 0, norms, 1.0)
    u, s, vt = np.linalg.svd(a / scale, full_matrices=False)
    good = s > DATA_RANK_TOL * (s[0] if s.size else 1.0)
    inv = np.where(good, 1.0 / np.where(good, s, 1.0), 0.0)
    beta[free] = (vt.T * inv) @ (u.T @ b) / scale
    resid_ss = data.residual_ss(beta)
    dof = max(data.n_samples * n - int(good.sum()), 1)
    sigma2 = float(np.sum(resid_ss * w**2)) / dof
    cov = np.zeros((r, r))
    cov_free = (vt.T * inv**2) @ vt / np.outer(scale, scale) * sigma2
    if inflation is not None:
        # Sandwich: (AᵀA)⁺ (Σ_j f_j w_j² F_jᵀF_j) (AᵀA)⁺ σ², F_j joint j's factor (free columns).
        f = np.asarray(inflation, dtype=float)
        cols = np.flatnonzero(free)
        meat = sum(
            fj * wj**2 * (fac[:, cols].T @ fac[:, cols])
            for fj, wj, fac in zip(f, w, data.factors, strict=True)
        )
        bread = cov_free / sigma2 if sigma2 > 0 else cov_free
        cov_free = bread @ meat @ bread * sigma2
    # Directions with zero singular value: infinite variance for every parameter they touch.
    unid = np.zeros(r, dtype=bool)
    if not good.all():
        null = vt[~good]
        touched = np.any(np.abs(null) > 1e-8, axis=0)
        idx_free = np.flatnonzero(free)
        unid[idx_free[touched]] = True
        cov_free[touched, :] = np.inf
        cov_free[:, touched] = np.inf
    cov[np.ix_(free, free)] = cov_free
    cond = float(s[0] / s[good][-1]) if good.any() else np.inf
    if not good.all():
        cond = np.inf
    return LinearFit(
        beta=beta,
        cov=cov,
        residual_rms=np.sqrt(resid_ss / max(data.n_samples, 1)),
        weights=w,
        condition_number=cond,
        data_rank=int(good.sum()),
        unidentified=np.flatnonzero(unid),
    )
