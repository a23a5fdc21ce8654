r"""Parametrizations: a parameter vector θ (names, units, bounds) written into a Pinocchio model.

Identification evaluates the torques for thousands of candidate θ, so a parametrization writes θ
into the model *in place* — ``model.inertias``, ``model.jointPlacements``, ``model.armature``,
``model.damping`` (viscous friction) and ``model.friction`` (Coulomb friction) — instead of
rebuilding it from a URDF. :meth:`Parametrization.from_model` reads θ back, and
``from_model(apply(θ)) == θ`` (exactly for axis-aligned chains, to rounding otherwise).

Two parametrizations:

- :class:`PointMassChain`: the paper's physical parameters θ = [m1..mN, l1..lN] of a chain of
  massless links carrying point masses (section "Identification of the Manipulator Model");
  nonlinear in θ (the lengths move the masses and the next joints).
- :class:`StandardInertial`: the 10 standard inertial parameters per body in Pinocchio's
  ``Inertia.toDynamicParameters()`` order (the columns of ``computeJointTorqueRegressor``), plus
  optional armature and viscous/Coulomb friction per joint; the torques are linear in θ.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from dynid.dynamics.terms import COULOMB_EPS, FRICTION_MODELS, JointTerms, terms_from_flags
from dynid.exceptions import InputError, ModelError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from dynid.model.robot import Robot

__all__ = [
    "FRICTION_MODELS",
    "Parametrization",
    "PointMassChain",
    "StandardInertial",
    "perturb_bodies",
]

#: Order of :meth:`pinocchio.Inertia.toDynamicParameters` (inertia about the joint frame origin).
DYNAMIC_PARAMETER_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


#: Smallest link length of :class:`PointMassChain` [m] (lengths must stay > 0: a zero length puts
#: the point mass on its joint axis, where the joint-space inertia becomes singular).
MIN_LENGTH = 1e-6


class Parametrization(abc.ABC):
    """A map between a parameter vector θ and a Pinocchio model.

    Attributes:
        names: one name per parameter.
        units: one unit string per parameter (``"kg"``, ``"m"``, ``"kg·m²"``, ...).
        lower: lower bounds for optimisation, shape (size,) (``-inf`` allowed).
        upper: upper bounds for optimisation, shape (size,) (``+inf`` allowed).
        linear: whether the joint torques are linear in θ for a fixed motion.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    linear: bool

    @property
    def size(self) -> int:
        """Number of parameters."""
        return len(self.names)

    @abc.abstractmethod
    def from_model(self, model: pin.Model) -> np.ndarray:
        """Read θ from ``model``, shape (size,)."""

    @abc.abstractmethod
    def apply(self, model: pin.Model, theta: np.ndarray) -> None:
        """Write θ into ``model`` in place (no URDF rebuild)."""

    def check(self, theta: ArrayLike) -> np.ndarray:
        """Return θ as a float array of shape (size,).

        Raises:
            InputError: wrong shape or non-finite values.
        """
        arr = np.asarray(theta, dtype=float)
        if arr.shape != (self.size,):
            more = ", ..." if self.size > 4 else ""
            raise InputError(
                f"theta has shape {arr.shape}, expected ({self.size},) for "
                f"{type(self).__name__} ({', '.join(self.names[:4])}{more})"
            )
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise InputError(f"theta[{self.names[bad[0]]}] = {arr[bad[0]]} is not finite")
        return arr

    def as_dict(self, theta: ArrayLike) -> dict[str, float]:
        """θ as ``{name: value}``."""
        return dict(zip(self.names, self.check(theta).tolist(), strict=True))


def _joint_ids(model: pin.Model, joints: Sequence[str | int] | None) -> list[int]:
    """Pinocchio joint ids (1..njoints-1) of ``joints`` (names or ids); all joints if None."""
    if joints is None:
        return list(range(1, model.njoints))
    names = [model.names[i] for i in range(1, model.njoints)]
    ids = []
    for j in joints:
        if isinstance(j, (int, np.integer)) and not isinstance(j, bool):
            if not 1 <= int(j) < model.njoints:
                raise ModelError(f"joint id {j} out of range 1..{model.njoints - 1}")
            ids.append(int(j))
        elif str(j) in names:
            ids.append(names.index(str(j)) + 1)
        else:
            raise ModelError(f"model has no joint {j!r} (joints: {', '.join(names)})", joint=str(j))
    if len(set(ids)) != len(ids):
        raise ModelError(f"joints given twice: {list(joints)}")
    return ids


def _body_name(model: pin.Model, joint_id: int) -> str:
    """Name of the body moved by joint ``joint_id``: its URDF child link (first BODY frame)."""
    for frame in model.frames:
        if frame.parentJoint == joint_id and frame.type == pin.FrameType.BODY:
            return str(frame.name)
    return str(model.names[joint_id])


def _is_prismatic(model: pin.Model, joint_id: int) -> bool:
    # Pinocchio's 1-DoF prismatic joints: JointModelPX/PY/PZ and JointModelPrismaticUnaligned.
    return str(model.joints[joint_id].shortname()).startswith("JointModelP")


class PointMassChain(Parametrization):
    r"""The paper's masses and link lengths of a chain of point masses on massless links.

    Body o (moved by joint o) carries a point mass m_o, without rotational inertia, at distance
    l_o from its joint along the link axis ``axis`` (in the joint frame); the child joints of body
    o are placed at that same point (their orientation is kept). For arm4, θ = [m1, m2, m3, m4,
    l1, l2, l3, l4] (paper, section "Identification"). The torques are linear in the masses for
    fixed lengths: :meth:`standard_parameters` gives the standard inertial parameters per body,
    which multiply Pinocchio's joint-torque regressor.

    Args:
        robot: a :class:`~dynid.model.robot.Robot` (or anything with ``.model``), whose model
            already has this structure (checked: point masses on ``axis``, child joints at the
            masses).
        bodies: the joints whose bodies carry the masses, in θ order (names or Pinocchio ids);
            default all joints. Other bodies keep their inertia.
        axis: link axis in each joint frame (normalised), default x.

    Raises:
        ModelError: unknown joints, or a model that is not such a chain.
    """

    linear = False
    #: The torques are a polynomial of this degree in the lengths for a fixed motion (positions,
    #: velocities and accelerations of every point are linear in the lengths): the identification
    #: engine builds that polynomial once instead of a regressor pass per trial length.
    length_degree = 2

    def __init__(
        self,
        robot: Robot | pin.Model,
        bodies: Sequence[str | int] | None = None,
        axis: Sequence[float] = (1.0, 0.0, 0.0),
    ) -> None:
        model: pin.Model = getattr(robot, "model", robot)
        a = np.asarray(axis, dtype=float)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) == 0:
            raise InputError(f"axis must be a non-zero 3-vector, got {axis!r}")
        self.axis = a / np.linalg.norm(a)
        self.joint_ids = tuple(_joint_ids(model, bodies))
        self.joint_names = tuple(str(model.names[j]) for j in self.joint_ids)
        self.nbodies = int(model.njoints) - 1
        n = len(self.joint_ids)
        # Child joints of each chain body: their placement translation is l_o * axis.
        parents = list(model.parents)
        self._children = tuple(
            tuple(c for c in range(1, model.njoints) if parents[c] == j) for j in self.joint_ids
        )
        self.names = tuple(f"m{i + 1}" for i in range(n)) + tuple(f"l{i + 1}" for i in range(n))
        self.units = ("kg",) * n + ("m",) * n
        self.lower = np.concatenate([np.zeros(n), np.full(n, MIN_LENGTH)])
        self.upper = np.full(2 * n, np.inf)
        self._check_structure(model)
        # Template of the standard parameters: bodies outside the chain keep the model's values.
        self._base = np.array(
            [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
        )

    def _check_structure(self, model: pin.Model) -> None:
        for j, children in zip(self.joint_ids, self._children, strict=True):
            inertia = model.inertias[j]
            c = np.asarray(inertia.lever, dtype=float)
            length = float(c @ self.axis)
            scale = max(abs(length), 1e-3)
            problems = []
            if np.linalg.norm(c - length * self.axis) > 1e-9 * scale:
                problems.append(f"its centre of mass {c.round(6).tolist()} is off the link axis")
            if np.abs(np.asarray(inertia.inertia)).max() > 1e-9 * max(inertia.mass, 1.0):
                problems.append("it has rotational inertia (not a point mass)")
            for ch in children:
                p = np.asarray(model.jointPlacements[ch].translation, dtype=float)
                if np.linalg.norm(p - length * self.axis) > 1e-9 * scale:
                    problems.append(
                        f"its child joint {model.names[ch]!r} is at {p.round(6).tolist()}, not at "
                        f"the mass ({(length * self.axis).round(6).tolist()})"
                    )
            if problems:
                raise ModelError(
                    f"body of joint {model.names[j]!r} is not a point mass of a PointMassChain: "
                    f"{'; '.join(problems)} (use StandardInertial for general bodies)",
                    joint=str(model.names[j]),
                )

    @property
    def masses(self) -> slice:
        """Slice of θ holding the masses [kg]."""
        return slice(0, len(self.joint_ids))

    @property
    def lengths(self) -> slice:
        """Slice of θ holding the lengths [m]."""
        return slice(len(self.joint_ids), 2 * len(self.joint_ids))

    def from_model(self, model: pin.Model) -> np.ndarray:
        """Read θ = [masses [kg], lengths [m]] from ``model``."""
        masses = [model.inertias[j].mass for j in self.joint_ids]
        lengths = [float(np.asarray(model.inertias[j].lever) @ self.axis) for j in self.joint_ids]
        return np.array(masses + lengths, dtype=float)

    def apply(self, model: pin.Model, theta: ArrayLike) -> None:
        """Write masses and lengths into ``model`` in place (inertias and child placements)."""
        theta = self.check(theta)
        n = len(self.joint_ids)
        zero = np.zeros((3, 3))
        for o, (j, children) in enumerate(zip(self.joint_ids, self._children, strict=True)):
            lever = theta[n + o] * self.axis
            model.inertias[j] = pin.Inertia(theta[o], lever, zero)
            for ch in children:
                model.jointPlacements[ch].translation = lever

    def standard_parameters(self, theta: ArrayLike) -> np.ndarray:
        r"""Standard inertial parameters of every body of the model for this θ.

        For a point mass m at c = l·a (about the joint frame origin):
        :math:`[m, m c, m(|c|^2 1 - c c^T)]` in ``toDynamicParameters`` order
        ``[m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``: linear in the masses for fixed
        lengths. Bodies outside the chain keep the values of the model given at construction.

        Args:
            theta: θ = [masses [kg], lengths [m]].

        Returns:
            Array (nbodies, 10) (row j-1 for Pinocchio joint j), units kg, kg·m, kg·m².
        """
        theta = self.check(theta)
        n = len(self.joint_ids)
        m = theta[:n]
        c = theta[n:, None] * self.axis[None, :]  # (n, 3) [m]
        cx, cy, cz = c.T
        out = self._base.copy()
        rows = np.array(self.joint_ids) - 1
        out[rows] = m[:, None] * np.column_stack(
            [
                np.ones(n),
                cx,
                cy,
                cz,
                cy**2 + cz**2,
                -cx * cy,
                cx**2 + cz**2,
                -cx * cz,
                -cy * cz,
                cx**2 + cy**2,
            ]
        )
        return out


class StandardInertial(Parametrization):
    """Standard inertial parameters of every body, plus joint terms (armature, friction, ...).

    θ = [10 per body in ``Inertia.toDynamicParameters()`` order ``m, mx, my, mz, Ixx, Ixy, Iyy,
    Ixz, Iyz, Izz`` (first moments and inertia about the joint frame origin), then the joint
    terms of :class:`dynid.dynamics.terms.JointTerms` term by term (armature, viscous f_v, Coulomb
    f_c, offset, ...), each for the joints that have it]. Bodies are Pinocchio's (links fixed to
    each other are merged into one body), in joint order; each is named after its URDF child link
    (the first BODY frame of the joint), e.g. ``"link2.Ixx"``; joint parameters are named
    ``"<joint>.armature"``, ``"<joint>.fv"``, ``"<joint>.fc"``, ``"<joint>.offset"``, ... The
    armature is stored in ``model.armature``, f_v in ``model.damping`` and f_c in
    ``model.friction``, where :func:`dynid.dynamics.rigid.inverse_dynamics` reads them; the other
    terms have no field in a Pinocchio model (predict with :func:`dynid.identification.predict_at`).

    Args:
        robot: a :class:`~dynid.model.robot.Robot` (or anything with ``.model``).
        armature: include the rotor inertia of every joint (``model.armature``).
        friction: ``"none"``, ``"viscous"``, ``"coulomb"`` or ``"viscous+coulomb"`` per joint.
        terms: the joint terms instead of the two flags (per joint, any of
            :data:`dynid.dynamics.terms.TERMS`).

    Raises:
        InputError: an unknown friction model, terms for other joints, or both flags and terms.
    """

    linear = True

    def __init__(
        self,
        robot: Robot | pin.Model,
        armature: bool = False,
        friction: str = "none",
        *,
        terms: JointTerms | None = None,
    ) -> None:
        model: pin.Model = getattr(robot, "model", robot)
        self.nbodies = int(model.njoints) - 1
        self.body_names = tuple(_body_name(model, j) for j in range(1, model.njoints))
        self.joint_names = tuple(str(model.names[j]) for j in range(1, model.njoints))
        prismatic = tuple(_is_prismatic(model, j) for j in range(1, model.njoints))
        if terms is None:
            terms = terms_from_flags(self.joint_names, armature, friction, prismatic)
        elif armature or friction != "none":
            raise InputError("give the joint terms or the armature/friction flags, not both")
        elif terms.joints != self.joint_names:
            raise InputError(
                f"joint terms for joints {', '.join(terms.joints)}; the model has "
                f"{', '.join(self.joint_names)}"
            )
        else:
            terms = replace(terms, prismatic=prismatic)
        self.terms = terms
        self.armature = terms.has("armature")
        self.viscous = terms.has("viscous")
        self.coulomb = terms.has("coulomb")
        self.friction = (
            "viscous+coulomb"
            if self.viscous and self.coulomb
            else "viscous"
            if self.viscous
            else "coulomb"
            if self.coulomb
            else "none"
        )
        names: list[str] = []
        units: list[str] = []
        lower: list[float] = []
        body_units = ("kg", "kg·m", "kg·m", "kg·m") + ("kg·m²",) * 6
        for body in self.body_names:
            names += [f"{body}.{p}" for p in DYNAMIC_PARAMETER_NAMES]
            units += body_units
            lower += [0.0] + [-np.inf] * 9
        self.names = (*names, *terms.names)
        self.units = (*units, *terms.units)
        self.lower = np.concatenate([lower, terms.lower])
        self.upper = np.full(len(self.names), np.inf)

    #: Joint terms stored in a Pinocchio model field.
    _FIELDS = (("armature", "armature"), ("viscous", "damping"), ("coulomb", "friction"))

    def from_model(self, model: pin.Model) -> np.ndarray:
        """Read θ from ``model``: inertias, then the joint terms (0 for those without a field)."""
        rigid = np.concatenate(
            [model.inertias[j].toDynamicParameters() for j in range(1, self.nbodies + 1)]
        )
        fields = {
            term: np.asarray(getattr(model, name), dtype=float) for term, name in self._FIELDS
        }
        extra = [
            float(fields[term][j]) if term in fields else 0.0 for j, term in self.terms.columns_of
        ]
        return np.concatenate([rigid, np.asarray(extra, dtype=float)])

    def apply(self, model: pin.Model, theta: ArrayLike) -> None:
        """Write θ into ``model`` in place.

        The model's armature, damping and friction become exactly θ's (zero for a joint without
        that term), so that the model's inverse dynamics equal the regressor's torques for every
        term with a field; the terms without one (offset, ...) are not written.

        Raises:
            InputError: wrong shape, non-finite values, or a body with zero mass but a non-zero
                first moment (not representable as a Pinocchio ``Inertia``).
        """
        theta = self.check(theta)
        pi = theta[: 10 * self.nbodies].reshape(self.nbodies, 10)
        for j in range(1, self.nbodies + 1):
            p = pi[j - 1]
            if p[0] != 0.0:
                model.inertias[j] = pin.Inertia.FromDynamicParameters(p)
            elif np.any(p[1:4]):
                raise InputError(
                    f"body {self.body_names[j - 1]!r}: zero mass with a non-zero first moment "
                    f"{p[1:4].tolist()} cannot be written into a model (centre of mass at infinity)"
                )
            else:
                # FromDynamicParameters divides by the mass; a massless body keeps its inertia.
                inertia = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
                model.inertias[j] = pin.Inertia(0.0, np.zeros(3), inertia)
        values = {term: np.zeros(model.nv) for term, _ in self._FIELDS}
        for value, (j, term) in zip(theta[10 * self.nbodies :], self.terms.columns_of, strict=True):
            if term in values:
                values[term][j] = value
        for term, name in self._FIELDS:
            setattr(model, name, values[term])

    def to_robot(self, robot: Robot, theta: ArrayLike) -> Robot:
        """The whole model θ describes: a copy of ``robot`` with θ's bodies and joint terms.

        Every joint term of θ is kept with its value (:meth:`Robot.with_terms
        <dynid.model.robot.Robot.with_terms>`), with the settings of :attr:`terms` (ε, the
        Stribeck velocity); the load terms then use the model's own rigid-body torque.

        Raises:
            InputError: wrong shape, non-finite values, or a body that is not a rigid body a
                Pinocchio model can hold.
        """
        theta = self.check(theta)
        model = robot.model.copy()
        self.apply(model, theta)
        terms = replace(self.terms, load_reference=None).with_values(theta[10 * self.nbodies :])
        return replace(robot, model=model).with_terms(terms)

    @property
    def stored_in_model(self) -> bool:
        """Whether every joint term has a field in a Pinocchio model (armature, f_v, f_c)."""
        fields = {term for term, _ in self._FIELDS}
        same_sign = self.terms.eps == COULOMB_EPS  # inverse_dynamics' smooth sign
        return same_sign and all(term in fields for _, term in self.terms.columns_of)


def perturb_bodies(
    model: pin.Model,
    *,
    seed: int = 0,
    mass: float = 0.3,
    com: float = 0.02,
    inertia: float = 0.4,
) -> np.ndarray:
    """Physically valid random perturbation of every body, e.g. to make a wrong starting URDF.

    Each body's mass is scaled by 1 + U(−mass, mass), its centre of mass moved by U(−com, com) per
    axis [m], and each element of its rotational inertia about the centre of mass scaled by
    1 + U(−inertia, inertia) (symmetrised; redrawn until it is positive semidefinite and meets the
    triangle inequality).

    Args:
        model: Pinocchio model.
        seed: seed of the draws.
        mass: relative mass spread.
        com: centre-of-mass spread per axis [m].
        inertia: relative spread of the inertia elements.

    Returns:
        Standard parameters (nbodies, 10) in ``Inertia.toDynamicParameters()`` order.
    """
    rng = np.random.default_rng(seed)
    out = []
    for i in range(1, model.njoints):
        body = model.inertias[i]
        m = body.mass * (1 + rng.uniform(-mass, mass))
        c = np.asarray(body.lever) + rng.uniform(-com, com, 3)
        while True:
            inner = np.asarray(body.inertia) * (1 + rng.uniform(-inertia, inertia, (3, 3)))
            inner = 0.5 * (inner + inner.T)
            ev = np.linalg.eigvalsh(inner)
            if ev[0] >= 0 and ev[0] + ev[1] >= ev[2]:
                break
        out.append(np.asarray(pin.Inertia(m, c, inner).toDynamicParameters()))
    return np.array(out).reshape(-1, 10)
