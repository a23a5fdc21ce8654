r"""The input model as a prior: where the data are silent, the estimate stays at the input model.

Many parameter sets fit a log equally well: the regressor's null space (link 1's mass of an arm
whose first axis is vertical moves no torque at all), and the directions the data leave wide.
The physically consistent estimate (:mod:`dynid.identification.consistent`) picks the one closest
to the input model among them, by minimising

.. math:: \sum_j w_j^2 \|\tau_j - Y_j\pi\|^2 + \|G(\pi - \pi_0)\|^2

over physical π: the first term is the data's (per joint, the residual's variance of the
unconstrained fit times the factor of its sample-to-sample correlation, so that it counts the
data's real information); the second is a distance to the input model :math:`\pi_0`. With both
terms normalised this way the estimate is a maximum a posteriori one: directions the data
determine far better than the prior's scale follow the data (a bias of order
(σ_data/σ_prior)², 1e-7 on a simulated UR5), the null space and the wide directions stay at the
input model.

The distance (:func:`prior_metric`), body by body, is built on the second-order form of the
log-det (entropic) divergence of the pseudo-inertias (Lee, Wensing & Park, *Geometric robot
dynamic identification: a convex programming approach*, IEEE T-RO 2020):
:math:`\|P_0^{-1/2}(P - P_0)P_0^{-1/2}\|_F`, the Riemannian metric of positive-definite matrices
at the input body, evaluated in the frame of the input body's centre of mass. It measures every
change relative to the body itself — a shift of the centre of mass relative to the body's radius
of gyration, its second moments relative to their own size, its mass relative to its mass — and
does not depend on units or on the frame of the link. Two scales set how sure the input is:

- the body's centre of mass and second moments have a prior standard deviation of
  :data:`SHAPE_SCALE` times that size: a CAD inertia tensor and centre of mass are where a model
  misses cables, motors and gearboxes, often by multiples, so any information the data hold on
  them wins;
- its mass has :data:`MASS_SCALE` (5 %): a link's mass is the best-known number of a model
  (weighed parts; FIGAROH likewise bounds the masses by the CAD's), and the mass is what a user
  reads first in a URDF.

On the public UR10e logs this keeps every mass within 2.5 % of the URDF's (a physically
consistent set with the input's masses reproduces the data as well as any other) at the same
held-out torque error as an estimate without the distance. A body whose input has no
rotational inertia (a point mass) has its second moments floored at :data:`SECOND_MOMENT_FLOOR`
of its largest, so that the distance stays finite.

Joint terms get :math:`(\theta_c - \theta_{0,c})/s_c`, :math:`s_c` the size of a term that would
explain its joint's whole torque (RMS of the joint's torque over RMS of the column): a weak prior
that only decides where the data say nothing.

:func:`data_share` tells, for every parameter, how much of its information comes from the data
(1: all, 0: none) at the estimate, from the curvature of both terms; the report marks a parameter
as determined by the data where that share is at least one half.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "DETERMINED",
    "MASS_SCALE",
    "SECOND_MOMENT_FLOOR",
    "SHAPE_SCALE",
    "body_metric",
    "data_share",
    "prior_metric",
]

#: Prior standard deviation of a body's centre of mass and second moments, in units of the body's
#: own size (the whitened pseudo-inertia).
SHAPE_SCALE = 10.0
#: Prior standard deviation of a body's mass, relative to the input's.
MASS_SCALE = 0.05
#: Smallest second moment of an input body about its centre of mass, relative to its largest (or
#: to m·(1 cm)² for a point mass), in the metric only.
SECOND_MOMENT_FLOOR = 1e-2
#: A parameter is determined by the data where at least this share of its information is theirs.
DETERMINED = 0.5

# Pseudo-inertia P (4x4, symmetric) of the standard parameters [m, mx, my, mz, Ixx, Ixy, Iyy,
# Ixz, Iyz, Izz] about the joint frame: Σ = tr(I)/2·1 − I, h = m c, P = [[Σ, h], [hᵀ, m]].
_UPPER = [(i, j) for i in range(4) for j in range(i, 4)]


def _pseudo(pi: np.ndarray) -> np.ndarray:
    m, mx, my, mz, ixx, ixy, iyy, ixz, iyz, izz = pi
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    out = np.zeros((4, 4))
    out[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    out[:3, 3] = out[3, :3] = (mx, my, mz)
    out[3, 3] = m
    return out


def body_metric(
    pi0: np.ndarray, shape: float = SHAPE_SCALE, mass: float = MASS_SCALE
) -> np.ndarray:
    """The rows G (11, 10) of one body's distance: ‖G(π − π₀)‖ (module docstring).

    Args:
        pi0: the input body's standard parameters (10,) about the joint frame.
        shape: prior standard deviation of the whitened pseudo-inertia (:data:`SHAPE_SCALE`).
        mass: prior relative standard deviation of the mass (:data:`MASS_SCALE`).
    """
    pi0 = np.asarray(pi0, dtype=float)
    m0 = max(float(pi0[0]), 1e-12)
    c0 = pi0[1:4] / m0
    # The input body in the frame of its centre of mass: P' = T P Tᵀ, T = [[1, −c0], [0, 1]].
    t = np.eye(4)
    t[:3, 3] = -c0
    sigma0 = (t @ _pseudo(pi0) @ t.T)[:3, :3]
    values, vectors = np.linalg.eigh(0.5 * (sigma0 + sigma0.T))
    floor = SECOND_MOMENT_FLOOR * max(float(values.max()), m0 * 1e-4)
    inv_sqrt = (vectors / np.sqrt(np.maximum(values, floor))) @ vectors.T
    w = np.zeros((4, 4))
    w[:3, :3] = inv_sqrt
    w[3, 3] = 1.0 / np.sqrt(m0)
    rows = []
    for k in range(10):
        unit = np.zeros(10)
        unit[k] = 1.0
        white = w @ (t @ _pseudo(unit) @ t.T) @ w
        rows.append([white[i, j] * (1.0 if i == j else np.sqrt(2.0)) for i, j in _UPPER])
    # The upper triangle of the whitened change, Frobenius-weighted, over its scale (10, 10);
    # its mass entry is Δm/m0/shape, and one more row brings the mass's to Δm/m0/mass.
    g = np.array(rows).T / shape
    extra = np.zeros((1, 10))
    extra[0, 0] = np.sqrt(max(1.0 / mass**2 - 1.0 / shape**2, 0.0)) / m0
    return np.vstack([g, extra])


def prior_metric(
    pi0: np.ndarray,
    n_bodies: int,
    term_scale: np.ndarray,
    shape: float = SHAPE_SCALE,
    mass: float = MASS_SCALE,
) -> np.ndarray:
    """The rows G of the whole distance (bodies, then one row per joint-term column).

    Args:
        pi0: the input model's parameters (10 per body, then the joint terms).
        n_bodies: number of bodies.
        term_scale: s_c of every joint-term column (module docstring) [the parameter's unit].
        shape: see :func:`body_metric`.
        mass: see :func:`body_metric`.

    Returns:
        G of shape (11·n_bodies + n_terms, p).
    """
    pi0 = np.asarray(pi0, dtype=float)
    p = pi0.size
    nb10 = 10 * n_bodies
    blocks = []
    for b in range(n_bodies):
        rows = np.zeros((11, p))
        rows[:, 10 * b : 10 * b + 10] = body_metric(pi0[10 * b : 10 * b + 10], shape, mass)
        blocks.append(rows)
    terms = np.zeros((p - nb10, p))
    scale = np.asarray(term_scale, dtype=float)
    terms[:, nb10:] = np.diag(1.0 / np.where(scale > 0, scale, 1.0))
    return np.vstack([*blocks, terms])


def data_share(data_rows: np.ndarray, metric: np.ndarray) -> np.ndarray:
    """Each parameter's share of information from the data, in [0, 1] (module docstring).

    1 − C_ii / C⁰_ii with C = (AᵀA + GᵀG)⁻¹ the estimate's covariance and C⁰ = (GᵀG)⁻¹ the
    prior's: how much the data narrow each parameter's uncertainty.

    Args:
        data_rows: the data term's rows A (whitened, QR-reduced), (·, p).
        metric: the prior's rows G, (·, p).
    """
    prior = metric.T @ metric
    post = np.linalg.pinv(data_rows.T @ data_rows + prior, hermitian=True)
    alone = np.linalg.pinv(prior, hermitian=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = 1.0 - np.diag(post) / np.diag(alone)
    return np.clip(np.nan_to_num(share, nan=0.0), 0.0, 1.0)
