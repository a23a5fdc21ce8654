r"""Figures of a motion that do not depend on which base parameters are chosen.

A base of the identifiable parameters is any r independent combinations of the standard ones:
two choices give regressors :math:`Y_b' = Y_b T` with T invertible (r × r). The condition number
of the column-normalised :math:`Y_b` changes with T (the same UR5 trajectory: 2.64 in dynid's
base, 56 in another); these figures do not:

- **information** :math:`\det(M)^{1/r}`, :math:`M = Y_b^T \Sigma^{-1} Y_b / K` (rows of joint j
  weighted by its torque noise σ_j): a change of base multiplies every trajectory's determinant
  by :math:`\det(T)^2`, so ratios between trajectories are invariant. The figure is reported in
  the orthonormal basis V (p × r) of the row space of a reference regressor (its SVD), which
  makes it a property of the motion alone;
- **prediction variance** :math:`\operatorname{tr}(Y_t M^{-1} Y_t^T)/N_t` over fixed test
  states of the working region: the mean variance (in units of σ², for a log of one sample per
  row of M) of the torque predicted by the identified model at states that were not in the log.
  It is invariant outright (:math:`Y_t' = Y_t T`).

:class:`InformationReference` holds V, the row weights and the test regressor; its
:meth:`~InformationReference.figures` gives both figures of any regressor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dynid.identification.base import structural_regressor
from dynid.identification.regressor import joint_torque_regressor

if TYPE_CHECKING:
    from dynid.dynamics.terms import JointTerms
    from dynid.model.robot import Robot

__all__ = [
    "InformationReference",
    "identifiable_basis",
    "information_figures",
    "working_states",
]

#: Test states of the working region (of the prediction variance).
DEFAULT_TEST_STATES = 400


def identifiable_basis(y: np.ndarray, rank: int) -> np.ndarray:
    """Orthonormal basis V (p, r) of the row space of a reference regressor ``y`` (N, p).

    The right singular vectors of the ``rank`` largest singular values: the directions of the
    parameter space that torques can reveal, whatever base is chosen among them.
    """
    y = np.asarray(y, dtype=float).reshape(-1, np.shape(y)[-1])
    _, _, vt = np.linalg.svd(y, full_matrices=False)
    return vt[:rank].T.copy()


def working_states(
    lower: np.ndarray,
    upper: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    *,
    count: int = DEFAULT_TEST_STATES,
    seed: int = 12345,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random states (q, q̇, q̈), each (count, n), uniform in the working region.

    Positions in [lower, upper] [rad], velocities in ±velocity [rad/s], accelerations in
    ±acceleration [rad/s²]. Seeded: the same states for every trajectory compared.
    """
    rng = np.random.default_rng(seed)
    n = np.size(lower)
    q = lower + (upper - lower) * rng.random((count, n))
    dq = velocity * rng.uniform(-1.0, 1.0, (count, n))
    ddq = acceleration * rng.uniform(-1.0, 1.0, (count, n))
    return q, dq, ddq


def information_figures(
    y: np.ndarray, weight: np.ndarray, test: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    r"""(log det(M)/r, prediction variance) of regressors in some base.

    Args:
        y: regressors (..., K, n, r), K samples of n joints, r base columns.
        weight: row weight of every joint, 1/σ_j (n,) [1/(N·m)].
        test: test regressor (N_t, r) in the same base, rows already weighted.

    Returns:
        :math:`\frac1r\log\det(Y^T W^2 Y / K)` and :math:`\operatorname{tr}(Y_t M^{-1} Y_t^T)/N_t`,
        each of shape ``y.shape[:-3]`` (inf / nan when M is singular).
    """
    k, n, r = y.shape[-3:]
    lead = y.shape[:-3]
    yw = (y * weight[:, None]).reshape(*lead, k * n, r)
    gram = np.swapaxes(yw, -1, -2) @ yw / k
    # Scale the columns so that the Cholesky factor is accurate whatever their units.
    d = np.sqrt(np.maximum(np.einsum("...ii->...i", gram), np.finfo(float).tiny))
    a = gram / (d[..., :, None] * d[..., None, :])
    lam = np.linalg.eigvalsh(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        log_det = (2 * np.log(d).sum(-1) + np.log(np.maximum(lam, 0.0)).sum(-1)) / r
        # tr(Y_t M⁻¹ Y_tᵀ)/N_t = tr(M⁻¹ A), A = Y_tᵀ Y_t / N_t: one r × r solve per motion.
        gram_t = test.T @ test / test.shape[0]
        ts = gram_t / (d[..., :, None] * d[..., None, :])
        var = np.einsum("...ii->...", np.linalg.solve(a, ts))
    var = np.where(lam[..., 0] > 0, var, np.inf)
    return log_det, var


@dataclass(frozen=True)
class InformationReference:
    """What the invariant figures of any motion are measured with.

    Attributes:
        basis: orthonormal basis V (p, r) of the identifiable parameters
            (:func:`identifiable_basis`).
        weight: row weight 1/σ_j of every joint (n,) [1/(N·m)].
        test: weighted test regressor in the basis V, (N_t, r).
        standard_test: the weighted test regressor of the standard columns (N_t, p), from which
            the test regressor of any base follows.
    """

    basis: np.ndarray
    weight: np.ndarray
    test: np.ndarray
    standard_test: np.ndarray

    @classmethod
    def build(
        cls,
        robot: Robot,
        rank: int,
        weight: np.ndarray,
        region: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        *,
        terms: JointTerms | None = None,
        columns: np.ndarray | None = None,
        count: int = DEFAULT_TEST_STATES,
        seed: int = 12345,
    ) -> InformationReference:
        """The reference of a robot: basis from a structural regressor, test states of a region.

        Args:
            robot: the :class:`~dynid.model.robot.Robot`.
            rank: number of identifiable parameters r (of the base parameters).
            weight: 1/σ_j per joint (n,) [1/(N·m)].
            region: (lower, upper, velocity, acceleration) of :func:`working_states`.
            terms: joint terms of the regressor.
            columns: the standard columns the design is for (default all).
            count: number of test states.
            seed: seed of the test states.
        """
        y = structural_regressor(robot.model, terms=terms, seed=7)
        if columns is not None:
            y = y[:, columns]
        basis = identifiable_basis(y, rank)
        q, dq, ddq = working_states(*region, count=count, seed=seed)
        yt = joint_torque_regressor(robot.model, robot.data, q, dq, ddq, terms=terms)
        if columns is not None:
            yt = yt[..., columns]
        standard = (yt * weight[:, None]).reshape(-1, yt.shape[-1])
        return cls(
            basis=basis,
            weight=np.asarray(weight, dtype=float),
            test=standard @ basis,
            standard_test=standard,
        )

    def figures(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(det(M)^{1/r}, prediction variance) of standard regressors ``y`` (..., K, n, p).

        ``p`` the columns the reference was built for.
        """
        log_det, var = information_figures(y @ self.basis, self.weight, self.test)
        return np.exp(log_det), var
