r"""Joint terms: what a real drive adds to the rigid-body torque, linear in its parameters.

The rigid-body model (RNEA, the joint-torque regressor) knows nothing of the motor and gearbox
behind each joint, and on real arms they carry most of the torque (the first joint and wrists of
a UR10e are almost pure friction). Each joint j may have any of these terms, with
:math:`s_j = \tanh(\dot q_j/\varepsilon)` the smooth sign of
:func:`dynid.dynamics.rigid.coulomb_sign`:

============  ==================================================  ==========  ============
term          torque                                              parameter   bound
============  ==================================================  ==========  ============
armature      :math:`I_a \ddot q_j` (rotor inertia through gear)  ``armature``  ≥ 0
viscous       :math:`f_v \dot q_j`                                ``fv``        ≥ 0
coulomb       :math:`f_c s_j`                                     ``fc``        ≥ 0
offset        :math:`\tau_0` (a bias of the torque sensor/current)  ``offset``   free
coulomb_dir   :math:`f_d |s_j|`: Coulomb friction differing by     ``fc_dir``   free
              direction (:math:`f_c \pm f_d`), vanishing at rest
stribeck      :math:`f_s s_j e^{-(\dot q_j/v_s)^2}`: the excess    ``fs``        ≥ 0
              of static friction at low speed (:math:`v_s` fixed)
load_motoring :math:`\mu_m s_j |\tau^{ref}_j|` where the drive      ``fc_load_``  ≥ 0
              delivers power (:math:`\tau^{ref}_j \dot q_j > 0`):   ``motoring``
              Coulomb friction growing with the torque the joint
              carries (harmonic drives), :math:`\tau^{ref}` the
              rigid-body torque of a reference model
load_braking  the same where the load drives the joint             ``fc_load_``  ≥ 0
              (:math:`\tau^{ref}_j \dot q_j \le 0`): gear friction   ``braking``
              differs between the two (gear efficiency)
============  ==================================================  ==========  ============

Every term is a column of the regressor, so the torques stay linear in the parameters and every
estimator of :mod:`dynid.identification` applies. The load terms' reference model is part of the
terms (:attr:`JointTerms.load_reference`): the identification fits with the input model's rigid body
and refits once with the identified one.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from dynid.dynamics.rigid import COULOMB_EPS, coulomb_sign
from dynid.dynamics.term_names import LOAD_TERMS, TERMS
from dynid.exceptions import InputError

__all__ = [
    "DEFAULT_STRIBECK_VELOCITY",
    "FRICTION_MODELS",
    "LOAD_TERMS",
    "SUFFIX",
    "TERMS",
    "JointTerms",
    "terms_from_flags",
]

#: Parameter suffix of each term (``"<joint>.<suffix>"``).
SUFFIX = {
    "armature": "armature",
    "viscous": "fv",
    "coulomb": "fc",
    "offset": "offset",
    "coulomb_dir": "fc_dir",
    "stribeck": "fs",
    "load_motoring": "fc_load_motoring",
    "load_braking": "fc_load_braking",
}
#: Units per term for a revolute joint, and for a prismatic one.
UNITS = {
    "armature": ("kg·m²", "kg"),
    "viscous": ("N·m·s/rad", "N·s/m"),
    "coulomb": ("N·m", "N"),
    "offset": ("N·m", "N"),
    "coulomb_dir": ("N·m", "N"),
    "stribeck": ("N·m", "N"),
    "load_motoring": ("1", "1"),
    "load_braking": ("1", "1"),
}
#: Terms whose parameter must be non-negative (physical validity).
NONNEGATIVE = frozenset(
    {"armature", "viscous", "coulomb", "stribeck", "load_motoring", "load_braking"}
)
#: The friction models of the ``friction`` flag.
FRICTION_MODELS = ("none", "viscous", "coulomb", "viscous+coulomb")
#: Stribeck velocity v_s [rad/s].
DEFAULT_STRIBECK_VELOCITY = 0.05


@dataclass(frozen=True)
class JointTerms:
    """Which terms each joint has, and the settings the columns need.

    Attributes:
        joints: the model's joints, in order.
        terms: per joint, its terms (a subset of :data:`TERMS`, kept in that order).
        eps: velocity scale ε of the smooth sign [rad/s].
        stribeck_velocity: v_s of the Stribeck term [rad/s].
        load_reference: standard rigid-body parameters (10 per body) whose torques are the load
            of the ``load`` term; required when a joint has it.
        prismatic: per joint, whether it is prismatic (units only).
    """

    joints: tuple[str, ...]
    terms: tuple[tuple[str, ...], ...]
    eps: float = COULOMB_EPS
    stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY
    load_reference: np.ndarray | None = field(default=None, compare=False)
    prismatic: tuple[bool, ...] = ()

    def __post_init__(self) -> None:
        if len(self.terms) != len(self.joints):
            raise InputError(f"{len(self.terms)} term sets for {len(self.joints)} joints")
        ordered = []
        for joint, given in zip(self.joints, self.terms, strict=True):
            unknown = [t for t in given if t not in TERMS]
            if unknown:
                raise InputError(
                    f"joint {joint}: unknown joint term {unknown[0]!r} (terms: {', '.join(TERMS)})",
                    joint=joint,
                )
            ordered.append(tuple(t for t in TERMS if t in given))
        object.__setattr__(self, "terms", tuple(ordered))
        if not self.prismatic:
            object.__setattr__(self, "prismatic", (False,) * len(self.joints))

    @classmethod
    def uniform(cls, joints: Sequence[str], terms: Iterable[str], **settings: object) -> JointTerms:
        """Every joint with the same ``terms``."""
        chosen = tuple(terms)
        return cls(tuple(joints), tuple(chosen for _ in joints), **settings)  # type: ignore[arg-type]

    @classmethod
    def per_joint(
        cls, joints: Sequence[str], terms: Mapping[str, Iterable[str]], **settings: object
    ) -> JointTerms:
        """Terms given per joint name (joints left out have none)."""
        unknown = [j for j in terms if j not in joints]
        if unknown:
            raise InputError(f"no joint {unknown[0]!r} (joints: {', '.join(joints)})")
        return cls(
            tuple(joints),
            tuple(tuple(terms.get(j, ())) for j in joints),
            **settings,  # type: ignore[arg-type]
        )

    @property
    def columns_of(self) -> list[tuple[int, str]]:
        """(joint index, term) of every column, in column order: by term, then by joint."""
        return [
            (j, term) for term in TERMS for j in range(len(self.joints)) if term in self.terms[j]
        ]

    @property
    def width(self) -> int:
        """Number of columns."""
        return sum(len(t) for t in self.terms)

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names, ``"<joint>.<suffix>"`` in column order."""
        return tuple(f"{self.joints[j]}.{SUFFIX[t]}" for j, t in self.columns_of)

    @property
    def units(self) -> tuple[str, ...]:
        """Parameter units in column order."""
        return tuple(UNITS[t][int(self.prismatic[j])] for j, t in self.columns_of)

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds in column order (0 for the terms that must be non-negative)."""
        return np.array([0.0 if t in NONNEGATIVE else -np.inf for _, t in self.columns_of])

    def has(self, term: str) -> bool:
        """Whether any joint has ``term``."""
        return any(term in t for t in self.terms)

    @property
    def needs_load(self) -> bool:
        """Whether a load term needs the rigid-body torque of :attr:`load_reference`."""
        return any(self.has(t) for t in LOAD_TERMS)

    def with_load_reference(self, reference: np.ndarray) -> JointTerms:
        """A copy whose load term uses the rigid-body parameters ``reference`` (10 per body)."""
        return replace(self, load_reference=np.asarray(reference, dtype=float).copy())

    def columns(
        self, dq: np.ndarray, ddq: np.ndarray, rigid: np.ndarray | None = None
    ) -> np.ndarray:
        """The term columns (K, n, width) along velocities ``dq`` and accelerations ``ddq``.

        Args:
            dq: joint velocities (K, n) [rad/s].
            ddq: joint accelerations (K, n) [rad/s²].
            rigid: the rigid-body regressor (K, n, 10·nbodies), needed by the ``load`` term.
        """
        k, n = dq.shape
        out = np.zeros((k, n, self.width))
        if self.width == 0:
            return out
        sign = coulomb_sign(dq, self.eps)
        load = None
        if any(self.has(t) for t in LOAD_TERMS):
            if rigid is None or self.load_reference is None:
                raise InputError("the load terms need the rigid-body regressor and a reference")
            load = rigid @ self.load_reference[: rigid.shape[-1]]
        for c, (j, term) in enumerate(self.columns_of):
            if term == "armature":
                value = ddq[:, j]
            elif term == "viscous":
                value = dq[:, j]
            elif term == "coulomb":
                value = sign[:, j]
            elif term == "offset":
                value = np.ones(k)
            elif term == "coulomb_dir":
                value = np.abs(sign[:, j])
            elif term == "stribeck":
                value = sign[:, j] * np.exp(-((dq[:, j] / self.stribeck_velocity) ** 2))
            else:  # load_motoring, load_braking
                assert load is not None
                motoring = load[:, j] * dq[:, j] > 0
                value = sign[:, j] * np.abs(load[:, j])
                value = np.where(motoring if term == "load_motoring" else ~motoring, value, 0.0)
            out[:, j, c] = value
        return out

    def describe(self) -> dict[str, list[str]]:
        """JSON-able: each joint's terms."""
        return {j: list(t) for j, t in zip(self.joints, self.terms, strict=True)}


def terms_from_flags(
    joints: Sequence[str], armature: bool, friction: str, prismatic: Sequence[bool] = ()
) -> JointTerms:
    """The terms of the ``armature`` and ``friction`` flags, the same for every joint.

    Raises:
        InputError: an unknown friction model.
    """
    if friction not in FRICTION_MODELS:
        raise InputError(
            f"unknown friction model {friction!r}; use one of: {', '.join(FRICTION_MODELS)}"
        )
    terms = [t for t, on in (("armature", armature), ("viscous", "viscous" in friction),
                             ("coulomb", "coulomb" in friction)) if on]  # fmt: skip
    return JointTerms.uniform(joints, terms, prismatic=tuple(prismatic))
