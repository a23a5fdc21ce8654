r"""The design's objective on stacked base regressors, its exact gradient, and its figures.

``"cond"``: the condition number of the base-parameter regressor stacked over one period, every
column scaled to unit norm (so that it does not depend on the units of the parameters).
σ_max/σ_min is not differentiable where the extreme singular values are multiple, and its optimum
is exactly such a point (the smallest ones coalesce): SLSQP on log σ_max/σ_min stalled there,
every start ending at its iteration limit. The optimiser minimises instead the smooth upper bound
:math:`\frac{1}{2p}[\log\sum\lambda_i^p + \log\sum\lambda_i^{-p}]` of the eigenvalues λ = σ² of
the normalised information matrix (:func:`soft_log_cond`), which exceeds log σ_max/σ_min by at
most (log r)/p. ``"dopt"``: D-optimality, :math:`-\log\det(Y^T W^2 Y / K)/r` with the rows of
joint j weighted by its torque noise (W = diag(1/σ_j)); ``"logdet"`` (the older variant): the same
with the rows in units of the effort limits (W = diag(1/τ_max)). ``"iopt"``: I-optimality, the log
of the mean torque-prediction variance :math:`\operatorname{tr}(Y_t M^{-1} Y_t^T)/N_t` over test
states of the working region, :math:`M = Y^T W^2 Y / K`. ``dopt`` and ``iopt`` do not depend on
which base parameters are chosen (:mod:`dynid.excite.information`): D up to a constant, I
outright.

Pure array code: the regressors come from :mod:`dynid.excite.conditioning` and
:class:`~dynid.excite.problem.DesignProblem`.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "SOFT_POWER",
    "SOFT_POWERS",
    "conditioning_figures",
    "criterion_gradient",
    "criterion_value",
    "log_singular_values",
    "normalised_gram",
    "prediction_variance",
    "soft_log_cond",
]

#: Criteria whose rows are weighted and whose value is -(1/r) log det of the information.
_LOGDET = ("dopt", "logdet")

#: Powers p of the smooth condition number the optimiser minimises (see :func:`soft_log_cond`),
#: in turn for every start (continuation): within (log r)/p of log σ_max/σ_min, a factor ≤ 1.2
#: for r = 36 base parameters at p = 20, ≤ 1.04 at p = 100 (a further stage at p = 400 changed
#: the UR5 designs by < 0.5 %).
SOFT_POWERS = (20.0, 100.0)
#: The first of them: the power of the criterion outside the continuation.
SOFT_POWER = SOFT_POWERS[0]


def normalised_gram(yb: np.ndarray) -> np.ndarray:
    """Ŷᵀ Ŷ of stacked base regressors (..., N, r) with unit-norm columns."""
    gram = np.swapaxes(yb, -1, -2) @ yb
    d = np.sqrt(np.einsum("...ii->...i", gram))
    d = np.where(d > 0, d, 1.0)
    return gram / (d[..., :, None] * d[..., None, :])


def log_singular_values(gram: np.ndarray) -> np.ndarray:
    """Log σ_i (ascending) of the regressors whose normalised Gram matrices are ``gram``."""
    lam = np.linalg.eigvalsh(gram)
    # Eigenvalues of the Gram matrix are σ²; rounding can push the smallest below zero.
    return 0.5 * np.log(np.maximum(lam, np.finfo(float).tiny))


def conditioning_figures(gram: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(log condition number, log det / r) of normalised Gram matrices (..., r, r)."""
    ls = log_singular_values(gram)
    return ls[..., -1] - ls[..., 0], 2.0 * ls.mean(axis=-1)


def soft_log_cond(lam: np.ndarray, power: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Smooth upper bound of log σ_max/σ_min from Gram eigenvalues λ (..., r), and ∂/∂λ.

    :math:`\frac{1}{2p}\left[\log\sum_i \lambda_i^{p} + \log\sum_i \lambda_i^{-p}\right]`:
    the log of the ratio of the p-th power means of σ² and σ⁻², halved. It is at least
    log σ_max/σ_min and exceeds it by at most (log r)/p.
    """
    from scipy.special import logsumexp, softmax

    ll = np.log(lam)
    value = 0.5 * (logsumexp(power * ll, axis=-1) + logsumexp(-power * ll, axis=-1)) / power
    slope = 0.5 * (softmax(power * ll, axis=-1) - softmax(-power * ll, axis=-1)) / lam
    return value, slope


def criterion_value(
    yb: np.ndarray,
    criterion: str,
    weight: np.ndarray,
    *,
    power: float = SOFT_POWER,
    test: np.ndarray | None = None,
) -> np.ndarray:
    r"""The objective of stacked base regressors ``yb`` (..., K, n, r).

    Args:
        yb: base regressors, K samples of n joints and r base parameters per trajectory.
        criterion: ``"cond"``: the smooth upper bound (:func:`soft_log_cond` at ``power``) of
            log σ_max/σ_min of the column-normalised regressor. ``"logdet"``:
            :math:`-\frac1r \log\det(Y^T W^2 Y / K)`, rows weighted by ``weight``, computed as
            the log column norms plus the log-determinant of the normalised matrix, which keeps
            it accurate whatever the units of the columns.
            ``"dopt"``: the same, rows weighted by 1/σ_j. ``"iopt"``: log of the mean
            prediction variance (:func:`prediction_variance`) at the rows of ``test``.
        weight: row weight of every joint (n,) [1/(N·m)] (not ``"cond"``).
        power: p of the smooth condition number.
        test: weighted test regressor (N_t, r) in the base of ``yb`` (``"iopt"`` only).

    Returns:
        The objective of every trajectory, shape ``yb.shape[:-3]``.
    """
    if criterion == "iopt":
        if yb.ndim == 3:
            return np.asarray(prediction_variance(yb, weight, _need(test))[0])
        return np.array([prediction_variance(y, weight, _need(test))[0] for y in yb])
    return _Spectrum(yb, criterion, weight, power).value


def criterion_gradient(
    yb: np.ndarray,
    criterion: str,
    weight: np.ndarray,
    *,
    power: float = SOFT_POWER,
    test: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    r"""The objective of :func:`criterion_value` and its gradient ∂f/∂Y (same shape as ``yb``).

    From the eigen-decomposition of the normalised Gram matrix A = D⁻¹ S D⁻¹ (S = YᵀY,
    D² = diag S): for f = Σ φ(λ_i), df = tr(Φ dA) with Φ = V diag(φ') Vᵀ, and dA's dependence on
    D gives ∂f/∂Y = 2 Y (D⁻¹ Φ D⁻¹ − diag((ΦA)_cc / S_cc)). ``"iopt"``: see
    :func:`prediction_variance` (``yb`` one trajectory, (K, n, r)).
    """
    if criterion == "iopt":
        return prediction_variance(yb, weight, _need(test))
    s = _Spectrum(yb, criterion, weight, power)
    d, d2, r = s.d, s.d2, s.a.shape[-1]
    phi = (s.vec * s.slope[..., None, :]) @ np.swapaxes(s.vec, -1, -2)
    psi = phi / (d[..., :, None] * d[..., None, :])
    diag = np.einsum("...ij,...ji->...i", phi, s.a) / d2
    if criterion in _LOGDET:
        # The column norms enter f directly as well: ∂(-(1/r) Σ log S_cc)/∂S_cc = -1/(r S_cc).
        diag = diag + 1.0 / (r * d2)
    psi = psi - diag[..., :, None] * np.eye(r)
    grad = 2.0 * (s.y @ psi).reshape(yb.shape)
    if criterion != "cond":
        grad = grad * weight[:, None]
    return s.value, grad


def _need(test: np.ndarray | None) -> np.ndarray:
    if test is None:
        raise ValueError("the I-criterion needs the test regressor")
    return test


def prediction_variance(
    yb: np.ndarray, weight: np.ndarray, test: np.ndarray
) -> tuple[float, np.ndarray]:
    r"""I-criterion f = log(tr(Y_t M⁻¹ Y_tᵀ)/N_t) of one trajectory (K, n, r), and ∂f/∂Y.

    M = Yᵀ W² Y / K (W = diag of ``weight`` per joint row); ``test`` (N_t, r) is weighted
    already. With g = tr(A M⁻¹), A = Y_tᵀ Y_t / N_t: dg = −tr(M⁻¹ A M⁻¹ dM), so
    :math:`\partial g/\partial Y = -rac{2}{K} W^2 Y M^{-1} A M^{-1}`; computed with the
    columns scaled to unit norm (D) and a Cholesky factor of the scaled M.
    """
    import scipy.linalg

    k, n, r = yb.shape
    y = (yb * weight[:, None]).reshape(k * n, r)
    m = y.T @ y / k
    d = np.sqrt(np.maximum(np.diag(m), np.finfo(float).tiny))
    a = m / np.outer(d, d)
    ts = test / d
    try:
        factor = scipy.linalg.cho_factor(a)
    except np.linalg.LinAlgError:
        return float("inf"), np.zeros_like(yb)
    x = scipy.linalg.cho_solve(factor, ts.T)  # a⁻¹ tsᵀ (r, N_t)
    nt = test.shape[0]
    g = float(np.sum(ts.T * x) / nt)
    b = (x @ x.T / nt) / np.outer(d, d)  # M⁻¹ A M⁻¹
    grad = (-(2.0 / k) * (y @ b)).reshape(k, n, r) * weight[:, None]
    return float(np.log(g)), grad / g


class _Spectrum:
    """The criterion's value and its slope along the eigenvalues of the normalised Gram matrix."""

    def __init__(self, yb: np.ndarray, criterion: str, weight: np.ndarray, power: float) -> None:
        k, n, r = yb.shape[-3:]
        lead = yb.shape[:-3]
        if criterion == "cond":
            y = yb.reshape(*lead, k * n, r)
        else:
            y = (yb * weight[:, None]).reshape(*lead, k * n, r)
        gram = np.swapaxes(y, -1, -2) @ y
        d2 = np.maximum(np.einsum("...ii->...i", gram), np.finfo(float).tiny)
        d = np.sqrt(d2)
        a = gram / (d[..., :, None] * d[..., None, :])
        lam, vec = np.linalg.eigh(a)
        lam = np.maximum(lam, np.finfo(float).tiny)
        if criterion == "cond":
            value, slope = soft_log_cond(lam, power)
        else:
            # -(1/r) log det(S / K) = -(1/r) [Σ log d² - r log K + Σ log λ].
            value = -(np.log(d2).sum(-1) - r * np.log(k) + np.log(lam).sum(-1)) / r
            slope = -1.0 / (r * lam)
        self.y, self.d, self.d2, self.a, self.vec = y, d, d2, a, vec
        self.value, self.slope = value, slope
