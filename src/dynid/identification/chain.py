r"""Torques of a point-mass chain on serial revolute joints in closed form, without Pinocchio.

For :class:`~dynid.model.parametrization.PointMassChain` on a serial chain of revolute joints with
fixed axes, every body of which carries one of the masses, the lengths only translate the joints and
the masses along the link axes: the rotations, hence the world-frame joint axes :math:`z_j` and
link axes :math:`u_k = R_k a` (a the link axis in the joint frame), do not depend on them. With
joints and bodies numbered 1…n from the base, the joint j sits at
:math:`p_j = p_1 + \sum_{k<j} l_k u_k` and the mass o at
:math:`c_o = p_1 + \sum_{k \le o} l_k u_k` (:math:`p_1` fixed), so

.. math::

    \tau_j = \sum_{o \ge j} m_o\, z_j \cdot \big((c_o - p_j) \times (\ddot c_o - g)\big)
           = \sum_o m_o \Big[\sum_{j \le k \le o}\ \sum_{k' \le o} l_k l_{k'}\,
             (z_j \times u_k) \cdot \ddot u_{k'}
             - \sum_{j \le k \le o} l_k\, (z_j \times u_k) \cdot g\Big]

with :math:`\ddot u_k = \alpha_k \times u_k + \omega_k \times (\omega_k \times u_k)` from the
angular velocities and accelerations of the bodies. One kinematics pass per sample set gives
the products :math:`D_{jkk'} = (z_j \times u_k) \cdot \ddot u_{k'}` and
:math:`G_{jk} = (z_j \times u_k) \cdot g` (zero unless j ≤ k); the mass columns of the regressor
at any lengths are then one small matrix product (exactly Pinocchio's
``computeJointTorqueRegressor`` times the standard parameters per unit mass, up to rounding),
and every residual lies in the span of the :math:`n(n+1)/2 + n` columns of D (symmetrised in
k, k') and G, plus the measured torques: one QR of those reduces the least-squares problem of
the lengths to that many rows (:meth:`PointMassColumns.reduce`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

from dynid.model.parametrization import PointMassChain

if TYPE_CHECKING:
    import pinocchio as pin

    from dynid.identification.samples import Samples

__all__ = ["PointMassColumns", "chain_basis", "chain_kinematics", "revolute_axes"]

# Samples per block of the kinematics and the basis: temporaries of a few tens of MB at most.
_BLOCK_SAMPLES = 1 << 15

# Pinocchio's revolute joints about a frame axis.
_FRAME_AXES = {
    "JointModelRX": (1.0, 0.0, 0.0),
    "JointModelRY": (0.0, 1.0, 0.0),
    "JointModelRZ": (0.0, 0.0, 1.0),
}


def revolute_axes(model: pin.Model) -> np.ndarray | None:
    """The joint axes (n, 3) in the joint frames of a serial chain of revolute joints.

    Args:
        model: a Pinocchio model.

    Returns:
        The unit axes, row j-1 for joint j, or None unless joint j's parent is joint j-1 for every
        joint and every joint is a one-degree-of-freedom revolute joint with a fixed axis
        (``RX``, ``RY``, ``RZ`` or ``RevoluteUnaligned`` with a unit axis; not the unbounded
        ones).
    """
    n = int(model.njoints) - 1
    if n < 1 or int(model.nq) != n or int(model.nv) != n:
        return None
    axes = []
    for j in range(1, n + 1):
        joint = model.joints[j]
        kind = joint.shortname()
        if int(model.parents[j]) != j - 1 or int(joint.nq) != 1 or int(joint.nv) != 1:
            return None
        if kind in _FRAME_AXES:
            axes.append(np.array(_FRAME_AXES[kind]))
        elif kind == "JointModelRevoluteUnaligned":
            axis = np.asarray(joint.extract().axis, dtype=float)
            if abs(np.linalg.norm(axis) - 1.0) > 1e-12:
                return None  # Pinocchio does not normalise it: not a rotation then
            axes.append(axis)
        else:
            return None
    return np.array(axes)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The cross product a × b over the first axis (of length 3), broadcast over the rest."""
    out = np.empty((3, *np.broadcast_shapes(a.shape[1:], b.shape[1:])))
    # Into one preallocated array: np.stack of the components was 6x slower on large arrays.
    np.subtract(a[1] * b[2], a[2] * b[1], out=out[0])
    np.subtract(a[2] * b[0], a[0] * b[2], out=out[1])
    np.subtract(a[0] * b[1], a[1] * b[0], out=out[2])
    return out


def _skew(v: np.ndarray) -> np.ndarray:
    """The matrix of v × (3, 3)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def chain_kinematics(
    model: pin.Model,
    joint_axes: np.ndarray,
    link_axis: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""World-frame joint axes, link axes and link-axis accelerations of a serial revolute chain.

    The rotation of body j is :math:`R_j = R_{j-1} P_j \exp(q_j [z^0_j]_\times)` (P_j the
    rotation of its joint placement, :math:`z^0_j` the joint axis in the joint frame), its joint
    axis :math:`z_j = R_{j-1} P_j z^0_j`, and :math:`\omega_j = \omega_{j-1} + \dot q_j z_j`,
    :math:`\alpha_j = \alpha_{j-1} + \ddot q_j z_j + \dot q_j\, \omega_{j-1} \times z_j`.

    Args:
        model: the model (placement rotations ``jointPlacements[j].rotation``; translations are
            not used).
        joint_axes: the joint axes in the joint frames (n, 3), from :func:`revolute_axes`.
        link_axis: the link axis a in every joint frame (3,).
        q: positions (K, n) [rad].
        dq: velocities (K, n) [rad/s].
        ddq: accelerations (K, n) [rad/s²].

    Returns:
        Each (3, n, K), component first and samples last (numpy's fast layout here): z, the joint
        axes; u, the link axes :math:`R_k a`; and
        :math:`\ddot u = \alpha_k \times u_k + \omega_k \times (\omega_k \times u_k)` [1/s²].
    """
    k, n = q.shape
    link_axis = np.asarray(link_axis, dtype=float)
    q, dq, ddq = (np.ascontiguousarray(np.asarray(v, dtype=float).T) for v in (q, dq, ddq))
    # rot[i, l] (K,): row i, column l of each sample's rotation; rot @ M is M.T @ rot[i] for
    # every row i, and rot @ v is v @ rot.
    rot = np.repeat(np.eye(3)[:, :, None], k, axis=2)
    omega = np.zeros((3, k))
    alpha = np.zeros((3, k))
    z = np.empty((3, n, k))
    u = np.empty((3, n, k))
    ddu = np.empty((3, n, k))
    for j in range(n):
        axis = np.asarray(joint_axes[j], dtype=float)
        placement = np.asarray(model.jointPlacements[j + 1].rotation, dtype=float)
        parent = np.matmul(placement.T, rot)
        zj = axis @ parent
        # ż_j = ω_{j-1} × z_j: the axis is fixed in the parent body.
        alpha = alpha + ddq[j] * zj + dq[j] * _cross(omega, zj)
        omega = omega + dq[j] * zj
        # Rodrigues: exp(θ S) = 1 + sin θ S + (1 − cos θ) S², S = [axis]×.
        skew = _skew(axis)
        rot = (
            parent
            + np.sin(q[j]) * np.matmul(skew.T, parent)
            + (1.0 - np.cos(q[j])) * np.matmul((skew @ skew).T, parent)
        )
        uj = link_axis @ rot
        z[:, j] = zj
        u[:, j] = uj
        ddu[:, j] = _cross(alpha, uj) + _cross(omega, _cross(omega, uj))
    return z, u, ddu


def chain_basis(z: np.ndarray, u: np.ndarray, ddu: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    r"""The basis [D symmetrised over the pairs k ≤ k', G] (K·n, n(n+1)/2 + n) of the columns.

    Rows are sample-major (sample s, joint j at row s·n + j, as ``tau.reshape(-1)``); the first
    n(n+1)/2 columns are :math:`D_{jkk'} + D_{jk'k}` for the pairs k < k' (:math:`D_{jkk}` for
    k = k'), in the order (0, 0), (0, 1), …, (n−1, n−1), the last n are :math:`G_{jk}`.

    Args:
        z: joint axes (3, n, K), from :func:`chain_kinematics`.
        u: link axes (3, n, K).
        ddu: their second derivatives (3, n, K) [1/s²].
        gravity: the gravity vector (3,) [m/s²].
    """
    _, n, k = z.shape
    # (z_j × u_k) · ü_k' = z_j · (u_k × ü_k') = D[j, k, k'] and (z_j × u_k) · g = G[j, k], both
    # zero unless j ≤ k; joint by joint (temporaries of n² K, not n³ K, values).
    w = _cross(u[:, :, None, :], ddu[:, None, :, :])  # u_k × ü_k' (3, k, k', K)
    ug = _cross(u, np.asarray(gravity, dtype=float)[:, None, None])  # u_k × g (3, k, K)
    a, b = _pairs(n).T
    off = np.where(a == b, 0.0, 1.0)[:, None]
    npairs = a.size
    basis = np.zeros((n, npairs + n, k))  # (j, basis, K)
    d = np.zeros((n, n, k))  # D[j] for the current j
    for j in range(n):
        zj = z[:, j]
        if j:
            d[j - 1] = 0.0
        d[j:] = zj[0] * w[0, j:] + zj[1] * w[1, j:] + zj[2] * w[2, j:]
        basis[j, :npairs] = d[a, b] + off * d[b, a]
        basis[j, npairs + j :] = zj[0] * ug[0, j:] + zj[1] * ug[1, j:] + zj[2] * ug[2, j:]
    return np.ascontiguousarray(basis.transpose(2, 0, 1)).reshape(k * n, -1)


def _pairs(n: int) -> np.ndarray:
    return np.array([(a, b) for a in range(n) for b in range(a, n)], dtype=int).reshape(-1, 2)


class PointMassColumns:
    r"""The mass columns of a point-mass chain's regressor, quadratic in the lengths.

    Build with :meth:`of` (None where the closed form does not apply). In the basis of
    :func:`chain_basis`, the column of mass o at lengths l has the coefficients
    :math:`[\lambda_k \lambda_{k'}]_{k \le k'}` and :math:`[-\lambda_k]_k` with
    :math:`\lambda_k = l_k` for k ≤ o, 0 otherwise.

    Args:
        basis: the basis (K·n, n(n+1)/2 + n) of :func:`chain_basis`.
        order: the chain position (0-based) of every mass in θ order (n,).
    """

    def __init__(self, basis: np.ndarray, order: np.ndarray) -> None:
        self.order = np.asarray(order, dtype=int)
        n = self.order.size
        self.basis = np.asarray(basis, dtype=float)
        self.shape = (self.basis.shape[0] // n, n)
        self.pairs = _pairs(n)
        # The basis coefficients of mass o are mask[o] ⊙ [l_a l_b (pairs), −l_k]: a product
        # l_a l_b (a ≤ b) belongs to the masses beyond b, a length l_k to those beyond k.
        ends = np.concatenate([self.pairs[:, 1], np.arange(n)])
        below = np.arange(n)[:, None] >= ends[None, :]
        self._mask = below[self.order].T.astype(float)  # (basis, masses in θ order)
        self.r_basis: np.ndarray | None = None
        self.r_target: np.ndarray | None = None

    @classmethod
    def of(
        cls, model: pin.Model, param: PointMassChain, samples: Samples
    ) -> PointMassColumns | None:
        """The closed form for ``param`` on ``model`` at ``samples`` (None where it does not apply).

        It does not apply to a model that is not a serial chain of revolute joints
        (:func:`revolute_axes`), nor to bodies outside the chain (their inertia would need the
        full dynamics). Long sample sets are processed in blocks (bounded temporaries).
        """
        axes = revolute_axes(model)
        ids = sorted(param.joint_ids)
        if axes is None or ids != list(range(1, int(model.njoints))):
            return None
        gravity = np.asarray(model.gravity.linear, dtype=float)
        q, dq, ddq = samples.q, samples.dq, samples.ddq
        blocks = []
        for a in range(0, max(q.shape[0], 1), _BLOCK_SAMPLES):
            sel = slice(a, a + _BLOCK_SAMPLES)
            kin = chain_kinematics(model, axes, param.axis, q[sel], dq[sel], ddq[sel])
            blocks.append(chain_basis(*kin, gravity))
        return cls(np.concatenate(blocks), np.array(param.joint_ids) - 1)

    def _chain_lengths(self, lengths: np.ndarray) -> np.ndarray:
        chain = np.empty(self.shape[1])
        chain[self.order] = lengths
        return chain

    def coefficients(self, lengths: np.ndarray) -> np.ndarray:
        """Coefficients (basis columns, masses) of the mass columns at ``lengths`` (θ order)."""
        c = self._chain_lengths(lengths)
        a, b = self.pairs.T
        return self._mask * np.concatenate([c[a] * c[b], -c])[:, None]

    def coefficient_derivatives(self, lengths: np.ndarray) -> np.ndarray:
        """∂ coefficients / ∂ lengths (basis columns, masses, lengths), θ order."""
        c = self._chain_lengths(lengths)
        n = c.size
        a, b = self.pairs.T
        eye = np.eye(n)
        dvec = np.concatenate([eye[a] * c[b, None] + eye[b] * c[a, None], -eye])  # (basis, chain)
        return self._mask[:, :, None] * dvec[:, None, self.order]

    def jacobian(self, lengths: np.ndarray, masses: np.ndarray) -> np.ndarray:
        """∂τ̂/∂lengths (K·n, lengths) of the torques ``columns(lengths) @ masses``."""
        dcoef = self.coefficient_derivatives(lengths)
        return self.basis @ np.einsum("pml,m->pl", dcoef, np.asarray(masses, dtype=float))

    def columns(self, lengths: np.ndarray) -> np.ndarray:
        """Mass columns (K, n, masses) at ``lengths``.

        They are Pinocchio's regressor Y(l) times the standard parameters per unit mass of each
        body.
        """
        cols = self.basis @ self.coefficients(lengths)
        return cols.reshape(*self.shape, -1)

    def reduce(self, target: np.ndarray) -> None:
        """Precompute the reduction of the least-squares problem against ``target`` (K, n).

        Every residual ``columns(l) m − target`` lies in the span of the basis and the target:
        with R of the QR decomposition of [basis, target], ``reduced(l) m − r_target`` has
        the same norm, in n(n+1)/2 + n + 1 entries.
        """
        mat = np.column_stack([self.basis, np.asarray(target, dtype=float).reshape(-1)])
        # mode="r" returns R alone; numpy's stubs type every mode as the (Q, R) pair.
        r = cast(np.ndarray, np.linalg.qr(mat, mode="r"))
        self.r_basis = r[:, :-1]
        self.r_target = r[:, -1]

    def reduced(self, lengths: np.ndarray) -> np.ndarray:
        """The reduced mass columns (rows, masses) at ``lengths`` (after :meth:`reduce`)."""
        if self.r_basis is None:
            raise RuntimeError("call reduce() first")
        return self.r_basis @ self.coefficients(lengths)

    def reduced_derivatives(self, lengths: np.ndarray) -> np.ndarray:
        """∂ reduced(l) / ∂l (rows, masses, lengths) (after :meth:`reduce`)."""
        if self.r_basis is None:
            raise RuntimeError("call reduce() first")
        return np.einsum("rb,bml->rml", self.r_basis, self.coefficient_derivatives(lengths))
