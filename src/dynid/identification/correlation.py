r"""Variance inflation for residuals correlated from one sample to the next.

Filtered, decimated samples (the filter's window spans several kept samples) and model errors
leave least-squares residuals correlated from one sample to the next, while the textbook
covariance :math:`\hat\sigma^2 (Y^T Y)^{-1}` treats them as independent and is too small: on
six 20 s UR5 logs of the same arm, consecutive identifications of its joint friction differed
by 2.9 of those standard errors (RMS), so a 3σ drift test flagged one pair in ten.

With an AR(1) residual of lag-1 correlation ρ, and regressors that change slowly from sample to
sample (as filtered signals at this stride do), the variance of a least-squares estimate grows
by :math:`(1 + \rho)/(1 - \rho)`: the effective number of samples shrinks by that factor. The
factor is applied per joint, never below 1 (ρ clipped to [0, 0.99]). On the six logs above the
corrected errors gave an RMS of 0.79 standard errors and no flag.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_CORRELATION", "inflation", "lag1_correlation"]

#: Largest lag-1 correlation used (a factor of 199 at most).
MAX_CORRELATION = 0.99


def inflation(rho: np.ndarray | float) -> np.ndarray:
    """The variance factor (1 + ρ)/(1 − ρ) of lag-1 correlations ρ, clipped to [0, 0.99]."""
    r = np.clip(np.nan_to_num(np.asarray(rho, dtype=float), nan=0.0), 0.0, MAX_CORRELATION)
    return (1.0 + r) / (1.0 - r)


def lag1_correlation(residual: np.ndarray) -> float:
    """Lag-1 autocorrelation of a residual sequence (its mean removed); 0 when undefined."""
    r = np.asarray(residual, dtype=float)
    r = r - r.mean()
    denom = float(r @ r)
    if r.size < 3 or denom == 0.0:
        return 0.0
    return float(r[1:] @ r[:-1] / denom)
