r"""The excitation criteria: one table, :data:`CRITERIA`, of objectives and their exact gradients.

Every criterion is a function of the base regressors Y (K samples, n joints, r base parameters)
stacked over one period:

- ``"dopt"`` (the default): D-optimality, :math:`-\frac1r\log\det(Y^T W^2 Y / K)` with the rows
  of joint j weighted by its torque noise (W = diag(1/σ_j)). A change of base multiplies every
  determinant by one constant, so it does not depend on which base parameters are chosen
  (:mod:`dynid.excite.information`).
- ``"iopt"``: I-optimality, the log of the mean torque-prediction variance
  :math:`\operatorname{tr}(Y_t M^{-1} Y_t^T)/N_t` over test states of the working region,
  :math:`M = Y^T W^2 Y / K`: invariant to the base outright.
- ``"cond"``: the condition number of the base regressor, every column scaled to unit norm (so
  that it does not depend on the units of the parameters). σ_max/σ_min is not differentiable
  where the extreme singular values are multiple, and its optimum is exactly such a point (the
  smallest ones coalesce), so the optimiser minimises the smooth upper bound
  :math:`\frac{1}{2p}[\log\sum\lambda_i^p + \log\sum\lambda_i^{-p}]` of the eigenvalues
  λ = σ² of the normalised information matrix (:func:`soft_log_cond`), which exceeds
  log σ_max/σ_min by at most (log r)/p. It depends on the base chosen, and column
  normalisation makes it blind to how *much* a column is excited, hence its motion floor.
- ``"logdet"``: D-optimality with the rows in units of the effort limits (W = diag(1/τ_max)),
  which rewards large torques as well as independent columns.

A criterion is one :class:`Objective` in :data:`CRITERIA`: its value, its gradient ∂f/∂Y, how
its rows are weighted, its default motion floor and how its starts are ranked. Adding a
criterion is adding one entry. :class:`Criterion` is the option object a design takes.

Pure array code: the regressors come from :mod:`dynid.excite.conditioning` and
:class:`~dynid.excite.problem.DesignProblem`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg
from scipy.special import logsumexp, softmax

from dynid.exceptions import InputError
from dynid.excite.information import DEFAULT_TEST_STATES

if TYPE_CHECKING:
    from dynid.excite.limits import PerJoint

__all__ = [
    "CRITERIA",
    "DEFAULT_CRITERION",
    "DEFAULT_MIN_MOTION",
    "DEFAULT_TORQUE_NOISE",
    "SOFT_POWER",
    "SOFT_POWERS",
    "Criterion",
    "Objective",
    "ObjectiveGradient",
    "ObjectiveValue",
    "conditioning_figures",
    "criteria_help",
    "log_singular_values",
    "normalised_gram",
    "prediction_variance",
    "soft_log_cond",
]

#: Powers p of the smooth condition number the optimiser minimises (see :func:`soft_log_cond`),
#: in turn for every start (continuation): within (log r)/p of log σ_max/σ_min, a factor ≤ 1.2
#: for r = 36 base parameters at p = 20, ≤ 1.04 at p = 100.
SOFT_POWERS = (20.0, 100.0)
#: The first of them: the power of the criterion outside the continuation.
SOFT_POWER = SOFT_POWERS[0]
#: σ of the torque noise the D- and I-criteria weight each joint's rows with [N·m].
DEFAULT_TORQUE_NOISE = 0.05
#: Floor on every joint's motion of the criteria that need one (``"cond"``, ``"logdet"``): RMS
#: deviation from its mean ≥ 0.2 × half its span. The column-normalised condition number does
#: not see how *much* a column is excited, only how independent it is: without a floor a joint
#: may stay almost still, and its torque then drowns in the sensor noise.
DEFAULT_MIN_MOTION = 0.2

#: f(yb, weight, power, test): the objective of base regressors ``yb`` (..., K, n, r), with the
#: row weight of every joint (n,) [1/(N·m)], the power p of the smooth condition number and the
#: weighted test regressor (N_t, r) of the I-criterion (``None`` for the others).
ObjectiveValue = Callable[[np.ndarray, np.ndarray, float, np.ndarray | None], np.ndarray]
#: The same arguments, one trajectory (K, n, r) → (objective, ∂f/∂Y of the shape of ``yb``).
ObjectiveGradient = Callable[
    [np.ndarray, np.ndarray, float, np.ndarray | None], tuple[float | np.ndarray, np.ndarray]
]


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
    ll = np.log(lam)
    value = 0.5 * (logsumexp(power * ll, axis=-1) + logsumexp(-power * ll, axis=-1)) / power
    slope = 0.5 * (softmax(power * ll, axis=-1) - softmax(-power * ll, axis=-1)) / lam
    return value, slope


def prediction_variance(
    yb: np.ndarray, weight: np.ndarray, test: np.ndarray
) -> tuple[float, np.ndarray]:
    r"""I-criterion f = log(tr(Y_t M⁻¹ Y_tᵀ)/N_t) of one trajectory (K, n, r), and ∂f/∂Y.

    M = Yᵀ W² Y / K (W = diag of ``weight`` per joint row); ``test`` (N_t, r) is weighted
    already. With g = tr(A M⁻¹), A = Y_tᵀ Y_t / N_t: dg = −tr(M⁻¹ A M⁻¹ dM), so
    :math:`\partial g/\partial Y = -\frac{2}{K} W^2 Y M^{-1} A M^{-1}`; computed with the
    columns scaled to unit norm (D) and a Cholesky factor of the scaled M.
    """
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


# -- the spectral criteria: functions of the eigenvalues of the normalised information matrix --

#: (λ (..., r), squared column norms (..., r), samples K, power p) → (f, ∂f/∂λ).
Spectrum = Callable[[np.ndarray, np.ndarray, int, float], tuple[np.ndarray, np.ndarray]]


def _soft_cond_spectrum(
    lam: np.ndarray, d2: np.ndarray, k: int, power: float
) -> tuple[np.ndarray, np.ndarray]:
    return soft_log_cond(lam, power)


def _log_det_spectrum(
    lam: np.ndarray, d2: np.ndarray, k: int, power: float
) -> tuple[np.ndarray, np.ndarray]:
    r = lam.shape[-1]
    # -(1/r) log det(S / K) = -(1/r) [Σ log d² - r log K + Σ log λ].
    value = -(np.log(d2).sum(-1) - r * np.log(k) + np.log(lam).sum(-1)) / r
    return value, -1.0 / (r * lam)


class _Eigen:
    """The normalised Gram matrix A = D⁻¹ S D⁻¹ (S = YᵀY) of stacked regressors, and a spectrum.

    ``weight`` (n,) scales each joint's rows first (``None``: the regressor as it is).
    """

    def __init__(
        self, yb: np.ndarray, weight: np.ndarray | None, spectrum: Spectrum, power: float
    ) -> None:
        k, n, r = yb.shape[-3:]
        lead = yb.shape[:-3]
        rows = yb if weight is None else yb * weight[:, None]
        y = rows.reshape(*lead, k * n, r)
        gram = np.swapaxes(y, -1, -2) @ y
        d2 = np.maximum(np.einsum("...ii->...i", gram), np.finfo(float).tiny)
        d = np.sqrt(d2)
        a = gram / (d[..., :, None] * d[..., None, :])
        lam, vec = np.linalg.eigh(a)
        lam = np.maximum(lam, np.finfo(float).tiny)
        self.y, self.d, self.d2, self.a, self.vec = y, d, d2, a, vec
        self.value, self.slope = spectrum(lam, d2, k, power)


@dataclass(frozen=True)
class _Spectral:
    r"""A criterion f = Σ φ(λ_i) [+ the log column norms] of the normalised information matrix.

    Its gradient, from the eigen-decomposition of A = D⁻¹ S D⁻¹ (S = YᵀY, D² = diag S): for
    f = Σ φ(λ_i), df = tr(Φ dA) with Φ = V diag(φ') Vᵀ, and dA's dependence on D gives
    ∂f/∂Y = 2 Y (D⁻¹ Φ D⁻¹ − diag((ΦA)_cc / S_cc)).

    Attributes:
        spectrum: φ and φ' (a :data:`Spectrum`).
        weighted: whether each joint's rows are weighted.
        column_norms: whether f holds −(1/r) Σ log S_cc as well (the log-determinant).
    """

    spectrum: Spectrum
    weighted: bool
    column_norms: bool

    def value(
        self, yb: np.ndarray, weight: np.ndarray, power: float, test: np.ndarray | None
    ) -> np.ndarray:
        """The objective of stacked base regressors (..., K, n, r)."""
        return _Eigen(yb, weight if self.weighted else None, self.spectrum, power).value

    def gradient(
        self, yb: np.ndarray, weight: np.ndarray, power: float, test: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The objective and ∂f/∂Y (the shape of ``yb``)."""
        s = _Eigen(yb, weight if self.weighted else None, self.spectrum, power)
        d, d2, r = s.d, s.d2, s.a.shape[-1]
        phi = (s.vec * s.slope[..., None, :]) @ np.swapaxes(s.vec, -1, -2)
        psi = phi / (d[..., :, None] * d[..., None, :])
        diag = np.einsum("...ij,...ji->...i", phi, s.a) / d2
        if self.column_norms:
            # ∂(-(1/r) Σ log S_cc)/∂S_cc = -1/(r S_cc).
            diag = diag + 1.0 / (r * d2)
        psi = psi - diag[..., :, None] * np.eye(r)
        grad = 2.0 * (s.y @ psi).reshape(yb.shape)
        if self.weighted:
            grad = grad * weight[:, None]
        return s.value, grad


def _need(test: np.ndarray | None) -> np.ndarray:
    if test is None:
        raise ValueError("the I-criterion needs the test regressor")
    return test


def _variance_value(
    yb: np.ndarray, weight: np.ndarray, power: float, test: np.ndarray | None
) -> np.ndarray:
    if yb.ndim == 3:
        return np.asarray(prediction_variance(yb, weight, _need(test))[0])
    return np.array([prediction_variance(y, weight, _need(test))[0] for y in yb])


def _variance_gradient(
    yb: np.ndarray, weight: np.ndarray, power: float, test: np.ndarray | None
) -> tuple[float, np.ndarray]:
    return prediction_variance(yb, weight, _need(test))


_SOFT_COND = _Spectral(_soft_cond_spectrum, weighted=False, column_norms=False)
_LOG_DET = _Spectral(_log_det_spectrum, weighted=True, column_norms=True)


@dataclass(frozen=True)
class Objective:
    """One excitation criterion: what the optimiser minimises, and how.

    Attributes:
        name: its name (``Criterion(kind=...)``, ``--criterion``).
        summary: what it measures, in a few words (``dynid excite --help``).
        value: its value on stacked base regressors (an :data:`ObjectiveValue`).
        gradient: its value and exact gradient ∂f/∂Y on one trajectory (an
            :data:`ObjectiveGradient`).
        effort_rows: rows of joint j in units of its effort limit (W = diag(1/τ_max)) instead
            of its torque noise (W = diag(1/σ_j)).
        min_motion: its default floor on every joint's RMS motion, as a share of half its span.
        powers: powers p of the smooth condition number, one SLSQP stage each (continuation).
        ranked_by_condition: starts are ranked by the condition number itself (the smooth
            bound is only the optimiser's means), not by the objective.
    """

    name: str
    summary: str
    value: ObjectiveValue
    gradient: ObjectiveGradient
    effort_rows: bool = False
    min_motion: float = 0.0
    powers: tuple[float, ...] = (SOFT_POWER,)
    ranked_by_condition: bool = False


#: The excitation criteria by name, the default first (see the module's docstring).
CRITERIA: dict[str, Objective] = {
    c.name: c
    for c in (
        Objective(
            "dopt",
            "D-optimality, log-det of the information with each joint's rows weighted by its "
            "torque noise",
            _LOG_DET.value,
            _LOG_DET.gradient,
        ),
        Objective(
            "iopt",
            "mean torque-prediction variance over the working region",
            _variance_value,
            _variance_gradient,
        ),
        Objective(
            "cond",
            "condition number of the column-normalised base regressor (depends on the base chosen)",
            _SOFT_COND.value,
            _SOFT_COND.gradient,
            min_motion=DEFAULT_MIN_MOTION,
            powers=SOFT_POWERS,
            ranked_by_condition=True,
        ),
        Objective(
            "logdet",
            "D-optimality with rows in units of the effort limits",
            _LOG_DET.value,
            _LOG_DET.gradient,
            effort_rows=True,
            min_motion=DEFAULT_MIN_MOTION,
        ),
    )
}
#: The criterion of a design by default.
DEFAULT_CRITERION = next(iter(CRITERIA))


def criteria_help() -> str:
    """One line per criterion, joined: ``"dopt (default): ...; iopt: ..."``."""
    return "; ".join(
        f"{name}{' (default)' if name == DEFAULT_CRITERION else ''}: {c.summary}"
        for name, c in CRITERIA.items()
    )


@dataclass(frozen=True)
class Criterion:
    """What a design maximises: the criterion, and what it is measured with.

    Attributes:
        kind: a name in :data:`CRITERIA` (default ``"dopt"``).
        torque_noise: σ of the torque noise per joint [N·m] (scalar, (n,) or {joint: value}):
            the rows of joint j weigh 1/σ_j in the D- and I-criteria and in the reported
            information figures.
        min_motion: every joint's RMS deviation from its mean position must be at least this
            share of half its span (a sinusoid over the whole span has 0.71); 0 lets joints stay
            almost still. ``None``: the criterion's own (:attr:`Objective.min_motion`):
            :data:`DEFAULT_MIN_MOTION` for ``"cond"`` and ``"logdet"``, none for ``"dopt"`` and
            ``"iopt"``, whose unnormalised information already rewards every joint's motion
            (and the floor, a non-convex constraint, keeps the collision retreat from finding
            feasible points).
        test_states: test states of the working region the prediction variance is averaged
            over (:mod:`dynid.excite.information`).

    Raises:
        InputError: an unknown criterion, a motion floor outside [0, 0.7), fewer than one
            test state.
    """

    kind: str = DEFAULT_CRITERION
    torque_noise: PerJoint = DEFAULT_TORQUE_NOISE
    min_motion: float | None = None
    test_states: int = DEFAULT_TEST_STATES

    def __post_init__(self) -> None:
        if self.kind not in CRITERIA:
            raise InputError(f"unknown criterion {self.kind!r}; use one of: {', '.join(CRITERIA)}")
        floor = self.motion_floor
        if not (np.isfinite(floor) and 0 <= floor < 0.7):
            # A sinusoid over the whole span has an RMS of 0.71 × half the span: nothing more.
            raise InputError(f"min_motion must be in [0, 0.7), got {floor}")
        if not (isinstance(self.test_states, (int, np.integer)) and self.test_states >= 1):
            raise InputError(f"test_states must be an integer >= 1, got {self.test_states!r}")

    @property
    def objective(self) -> Objective:
        """The criterion's entry in :data:`CRITERIA`."""
        return CRITERIA[self.kind]

    @property
    def motion_floor(self) -> float:
        """The floor on every joint's RMS motion: ``min_motion``, or the criterion's own."""
        return self.objective.min_motion if self.min_motion is None else float(self.min_motion)
