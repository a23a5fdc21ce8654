r"""Joint terms: what a real drive adds to the rigid-body torque, each defined once.

The rigid-body model (RNEA, the joint-torque regressor) knows nothing of the motor and gearbox
behind each joint, and on real arms they carry most of the torque (the first joint and wrists of
a UR10e are almost pure friction). Each joint j may have any of these terms, with
:math:`s_j = \tanh(\dot q_j/\varepsilon)` the smooth sign (:func:`coulomb_sign`, ε =
:data:`COULOMB_EPS` = 0.01 rad/s unless a model says otherwise) and :math:`v_s` the Stribeck
velocity (:data:`DEFAULT_STRIBECK_VELOCITY` = 0.05 rad/s unless a model says otherwise):

=============  ====================================================  =====================  =====
term           torque                                                parameter (suffix)     bound
=============  ====================================================  =====================  =====
armature       :math:`I_a \ddot q_j` (rotor inertia through gear)    ``armature``           ≥ 0
viscous        :math:`f_v \dot q_j`                                  ``fv``                 ≥ 0
coulomb        :math:`f_c s_j`                                       ``fc``                 ≥ 0
offset         :math:`\tau_0` (a bias of the torque sensor/current)  ``offset``             free
coulomb_dir    :math:`f_d |s_j|`: Coulomb friction differing by      ``fc_dir``             free
               direction (:math:`f_c \pm f_d`), vanishing at rest
stribeck       :math:`f_s s_j e^{-(\dot q_j/v_s)^2}`: the excess of  ``fs``                 ≥ 0
               static friction at low speed
load_motoring  :math:`\mu_m s_j |\tau^{rb}_j|` where                 ``fc_load_motoring``   ≥ 0
               :math:`\tau^{rb}_j \dot q_j > 0` (the drive delivers
               power), else 0
load_braking   :math:`\mu_b s_j |\tau^{rb}_j|` where                 ``fc_load_braking``    ≥ 0
               :math:`\tau^{rb}_j \dot q_j \le 0` (the load drives
               the joint), else 0
=============  ====================================================  =====================  =====

:math:`\tau^{rb}` is the rigid-body torque of the model's own bodies: Pinocchio's RNEA of its
inertials, without armature and without any joint term (harmonic drives: Coulomb friction growing
with the torque the joint carries, different when motoring and braking). The joint torque of the
whole model is

.. math:: \tau = \mathrm{RNEA}(q, \dot q, \ddot q) + \sum_{\text{terms}} \text{torque}

(RNEA with the armature, which Pinocchio's algorithms apply themselves from ``model.armature``).

Every term is a column of the regressor, so the torques stay linear in the parameters and every
method of :mod:`dynid.identification` applies. Each term's :class:`Term` in :data:`TERM_TABLE`
holds its torque column, its derivatives, its bound, its units, its parameter name and where each
model format stores it: the simulator, the identification regressor, the excitation design's
gradient and the model readers and writers all read that one table, so adding a friction model
is one new entry.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from dynid.exceptions import InputError

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = [
    "COULOMB_EPS",
    "DEFAULT_STRIBECK_VELOCITY",
    "DRIVE_GAIN_TERMS",
    "FRICTION_MODELS",
    "LOAD_TERMS",
    "SUFFIX",
    "TERMS",
    "TERM_TABLE",
    "JointTerms",
    "StateTerms",
    "Term",
    "TermSignals",
    "coulomb_sign",
    "parse_terms",
    "terms_from_flags",
]

#: Default velocity scale ε of the smooth Coulomb sign [rad/s]. A discontinuous sign would make
#: the closed-loop right-hand side discontinuous at q̇ = 0, where fixed-step RK4 chatters and loses
#: its order; tanh(q̇/ε) is smooth. 0.01 rad/s is below 1 % of the velocity limits of arm4 and
#: UR5 (so |q̇| > 0.03 rad/s already gives |sgn| > 0.995), while the slope f_c/ε it adds to the
#: dynamics stays integrable by RK4 at 1 ms when f_c/(ε·M_jj) < 2.8/Δ, i.e. f_c < 28 N·m per
#: kg·m² of joint inertia (the simulator takes substeps beyond that).
COULOMB_EPS = 1e-2
#: Default Stribeck velocity v_s [rad/s].
DEFAULT_STRIBECK_VELOCITY = 0.05


def coulomb_sign(dq: np.ndarray, eps: float = COULOMB_EPS) -> np.ndarray:
    r"""Smooth sign of the joint velocity used for Coulomb friction.

    .. math:: \mathrm{sgn}_\varepsilon(\dot q) = \tanh(\dot q / \varepsilon)

    Args:
        dq: joint velocities, any shape [rad/s].
        eps: velocity scale ε [rad/s] (default :data:`COULOMB_EPS`, see its note); ``eps=0``
            gives the discontinuous ``np.sign``.

    Returns:
        Array of the shape of ``dq``, values in [-1, 1] (dimensionless).

    Raises:
        InputError: if ``eps`` is negative or not finite.
    """
    if not (np.isfinite(eps) and eps >= 0):
        raise InputError(f"Coulomb sign scale eps must be finite and >= 0 [rad/s], got {eps!r}")
    dq = np.asarray(dq, dtype=float)
    if eps == 0:
        return np.sign(dq)
    return np.tanh(dq / eps)


class TermSignals(NamedTuple):
    """What a term's column is a function of, for one joint over K samples.

    Attributes:
        dq: velocity (K,) [rad/s].
        ddq: acceleration (K,) [rad/s²].
        sign: :func:`coulomb_sign` of ``dq`` (K,).
        dsign: its derivative d sign / d q̇ (K,) [s/rad].
        load: the rigid-body torque of the joint (K,) [N·m], for the load terms (else ``None``).
        stribeck_velocity: v_s [rad/s].
    """

    dq: np.ndarray
    ddq: np.ndarray
    sign: np.ndarray
    dsign: np.ndarray
    load: np.ndarray | None
    stribeck_velocity: float


Column = Callable[[TermSignals], np.ndarray]


@dataclass(frozen=True)
class Term:
    """One joint term: its torque column, derivatives, bound, units, name and file storage.

    Attributes:
        name: the term's name (``"viscous"``).
        suffix: its parameter name after the joint's (``"<joint>.fv"``).
        units: unit of the parameter for a revolute joint and for a prismatic one.
        nonnegative: whether the parameter must be ≥ 0 (physical validity).
        formula: the torque, as text (the table of the module docstring).
        column: the column (K,) the parameter multiplies: torque = parameter × column.
        slope: ∂column/∂q̇ (K,), for the excitation gradient and the simulator's step length.
        dload: ∂column/∂τ^rb (K,) of the load terms (``None`` for the others).
        dacc: ∂column/∂q̈ (the armature's 1; 0 for the others).
        pinocchio: the ``pinocchio.Model`` field holding the parameter, if any.
        urdf: the attribute of a URDF ``<dynamics>`` element a standard consumer reads it from.
        mjcf: the MJCF ``<joint>`` attribute a standard consumer reads it from.
        in_rigid_algorithms: Pinocchio's own RNEA/ABA/CRBA apply it (from ``model.armature``).
    """

    name: str
    suffix: str
    units: tuple[str, str]
    nonnegative: bool
    formula: str
    column: Column
    slope: Column
    dload: Column | None = None
    dacc: float = 0.0
    pinocchio: str | None = None
    urdf: str | None = None
    mjcf: str | None = None
    in_rigid_algorithms: bool = False

    @property
    def needs_load(self) -> bool:
        """Whether the column needs the rigid-body torque τ^rb."""
        return self.dload is not None


def _zeros(s: TermSignals) -> np.ndarray:
    return np.zeros_like(s.dq)


def _ones(s: TermSignals) -> np.ndarray:
    return np.ones_like(s.dq)


def _stribeck(s: TermSignals) -> np.ndarray:
    return s.sign * np.exp(-((s.dq / s.stribeck_velocity) ** 2))


def _stribeck_slope(s: TermSignals) -> np.ndarray:
    decay = np.exp(-((s.dq / s.stribeck_velocity) ** 2))
    return decay * (s.dsign - 2.0 * s.sign * s.dq / s.stribeck_velocity**2)


def _load_term(motoring: bool) -> tuple[Column, Column, Column]:
    """The column of a load term, its q̇ slope and its τ^rb slope (τ^rb held / q̇ held)."""

    def mask(s: TermSignals) -> np.ndarray:
        assert s.load is not None
        drives = s.load * s.dq > 0
        return drives if motoring else ~drives

    def column(s: TermSignals) -> np.ndarray:
        assert s.load is not None
        return np.where(mask(s), s.sign * np.abs(s.load), 0.0)

    def slope(s: TermSignals) -> np.ndarray:
        assert s.load is not None
        return np.where(mask(s), s.dsign * np.abs(s.load), 0.0)

    def dload(s: TermSignals) -> np.ndarray:
        assert s.load is not None
        return np.where(mask(s), s.sign * np.sign(s.load), 0.0)

    return column, slope, dload


_MOTORING = _load_term(True)
_BRAKING = _load_term(False)

#: Every joint term, in column order: the one definition of each.
TERM_TABLE: dict[str, Term] = {
    t.name: t
    for t in (
        Term(
            "armature", "armature", ("kg·m²", "kg"), True, "I_a·q̈ (rotor inertia through gear)",
            column=lambda s: s.ddq, slope=_zeros, dacc=1.0,
            pinocchio="armature", mjcf="armature", in_rigid_algorithms=True,
        ),
        Term(
            "viscous", "fv", ("N·m·s/rad", "N·s/m"), True, "f_v·q̇",
            column=lambda s: s.dq, slope=_ones,
            pinocchio="damping", urdf="damping", mjcf="damping",
        ),
        Term(
            "coulomb", "fc", ("N·m", "N"), True, "f_c·s",
            column=lambda s: s.sign, slope=lambda s: s.dsign,
            pinocchio="friction", urdf="friction", mjcf="frictionloss",
        ),
        Term(
            "offset", "offset", ("N·m", "N"), False, "τ_0",
            column=_ones, slope=_zeros,
        ),
        Term(
            "coulomb_dir", "fc_dir", ("N·m", "N"), False, "f_d·|s|",
            column=lambda s: np.abs(s.sign), slope=lambda s: np.sign(s.sign) * s.dsign,
        ),
        Term(
            "stribeck", "fs", ("N·m", "N"), True, "f_s·s·exp(-(q̇/v_s)²)",
            column=_stribeck, slope=_stribeck_slope,
        ),
        Term(
            "load_motoring", "fc_load_motoring", ("1", "1"), True,
            "μ_m·s·|τ_rb| where τ_rb·q̇ > 0, else 0",
            column=_MOTORING[0], slope=_MOTORING[1], dload=_MOTORING[2],
        ),
        Term(
            "load_braking", "fc_load_braking", ("1", "1"), True,
            "μ_b·s·|τ_rb| where τ_rb·q̇ ≤ 0, else 0",
            column=_BRAKING[0], slope=_BRAKING[1], dload=_BRAKING[2],
        ),
    )
}  # fmt: skip

#: Every joint term's name, in column order.
TERMS = tuple(TERM_TABLE)
#: Parameter suffix of each term (``"<joint>.<suffix>"``).
SUFFIX = {name: t.suffix for name, t in TERM_TABLE.items()}
#: The terms whose column needs the rigid-body torque.
LOAD_TERMS = tuple(name for name, t in TERM_TABLE.items() if t.needs_load)
#: The joint terms the drive-gain fit gives every joint by default.
DRIVE_GAIN_TERMS = ("viscous", "coulomb", "offset")
#: The friction models of the ``friction`` flag (``--friction``).
FRICTION_MODELS = ("none", "viscous", "coulomb", "viscous+coulomb")


@dataclass(frozen=True)
class JointTerms:
    """Which terms each joint has, the settings the columns need, and optionally their values.

    With :attr:`values` this is the joint part of a model (:meth:`torque`); without, the
    structure of a regressor (:meth:`columns`).

    Attributes:
        joints: the model's joints, in order.
        terms: per joint, its terms (a subset of :data:`TERMS`, kept in that order).
        eps: velocity scale ε of the smooth sign [rad/s].
        stribeck_velocity: v_s of the Stribeck term [rad/s].
        load_reference: standard rigid-body parameters (10 per body) whose torques are the load
            of the load terms in :meth:`columns` (the regressor's); required when a joint has one.
            A model's torque (:meth:`torque`) takes the load from its caller instead.
        prismatic: per joint, whether it is prismatic (units only).
        values: the parameter of every column, in column order (:attr:`columns_of`).
    """

    joints: tuple[str, ...]
    terms: tuple[tuple[str, ...], ...]
    eps: float = COULOMB_EPS
    stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY
    load_reference: np.ndarray | None = field(default=None, compare=False)
    prismatic: tuple[bool, ...] = ()
    values: np.ndarray | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if len(self.terms) != len(self.joints):
            raise InputError(f"{len(self.terms)} term sets for {len(self.joints)} joints")
        ordered = []
        for joint, given in zip(self.joints, self.terms, strict=True):
            unknown = [t for t in given if t not in TERM_TABLE]
            if unknown:
                raise InputError(
                    f"joint {joint}: unknown joint term {unknown[0]!r} (terms: {', '.join(TERMS)})",
                    joint=joint,
                )
            ordered.append(tuple(t for t in TERMS if t in given))
        object.__setattr__(self, "terms", tuple(ordered))
        if not self.prismatic:
            object.__setattr__(self, "prismatic", (False,) * len(self.joints))
        if not (np.isfinite(self.stribeck_velocity) and self.stribeck_velocity > 0):
            raise InputError(f"Stribeck velocity must be > 0 [rad/s], got {self.stribeck_velocity}")
        coulomb_sign(np.zeros(1), self.eps)  # checks eps
        if self.values is not None:
            values = np.asarray(self.values, dtype=float).reshape(-1)
            if values.shape != (self.width,):
                raise InputError(f"{values.size} joint-term values for {self.width} columns")
            object.__setattr__(self, "values", values)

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

    @classmethod
    def from_values(
        cls,
        joints: Sequence[str],
        values: Mapping[str, Mapping[str, float]],
        **settings: object,
    ) -> JointTerms:
        """The joint part of a model from ``{joint: {term: value}}`` (joints left out: none)."""
        structure = cls.per_joint(joints, {j: tuple(v) for j, v in values.items()}, **settings)
        flat = [float(values[structure.joints[j]][t]) for j, t in structure.columns_of]
        return replace(structure, values=np.asarray(flat, dtype=float))

    @classmethod
    def from_model(cls, model: pin.Model, joints: Sequence[str] | None = None) -> JointTerms:
        """The terms a Pinocchio model's own fields hold (armature, damping, friction).

        A joint has a term where its field is non-zero.
        """
        names = (
            tuple(joints)
            if joints is not None
            else tuple(str(model.names[j]) for j in range(1, model.njoints))
        )
        fields = {
            t.name: np.asarray(getattr(model, t.pinocchio), dtype=float)
            for t in TERM_TABLE.values()
            if t.pinocchio is not None
        }
        values = {
            joint: {name: float(f[j]) for name, f in fields.items() if f[j] != 0.0}
            for j, joint in enumerate(names)
        }
        return cls.from_values(names, values)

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
        return tuple(TERM_TABLE[t].units[int(self.prismatic[j])] for j, t in self.columns_of)

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds in column order (0 for the terms that must be non-negative)."""
        return np.array([0.0 if TERM_TABLE[t].nonnegative else -np.inf for _, t in self.columns_of])

    def has(self, term: str) -> bool:
        """Whether any joint has ``term``."""
        return any(term in t for t in self.terms)

    @property
    def needs_load(self) -> bool:
        """Whether a load term needs the rigid-body torque."""
        return any(self.has(t) for t in LOAD_TERMS)

    def with_load_reference(self, reference: np.ndarray) -> JointTerms:
        """A copy whose regressor's load terms use the rigid-body parameters ``reference``."""
        return replace(self, load_reference=np.asarray(reference, dtype=float).copy())

    def with_values(self, values: np.ndarray) -> JointTerms:
        """A copy holding the parameter of every column (in column order)."""
        return replace(self, values=np.asarray(values, dtype=float).copy())

    def value_of(self) -> dict[str, dict[str, float]]:
        """``{joint: {term: value}}`` of every joint (requires :attr:`values`)."""
        values = self._require_values()
        out: dict[str, dict[str, float]] = {j: {} for j in self.joints}
        for v, (j, term) in zip(values, self.columns_of, strict=True):
            out[self.joints[j]][term] = float(v)
        return out

    def _require_values(self) -> np.ndarray:
        if self.values is None:
            raise InputError("these joint terms hold no values (a regressor's structure only)")
        return self.values

    def signals(
        self, dq: np.ndarray, ddq: np.ndarray, load: np.ndarray | None, j: int
    ) -> TermSignals:
        """The :class:`TermSignals` of joint ``j`` from (K, n) arrays."""
        sign = coulomb_sign(dq[:, j], self.eps)
        dsign = (1.0 - sign**2) / self.eps if self.eps > 0 else np.zeros_like(sign)
        return TermSignals(
            dq[:, j],
            ddq[:, j],
            sign,
            dsign,
            None if load is None else load[:, j],
            self.stribeck_velocity,
        )

    def columns(
        self, dq: np.ndarray, ddq: np.ndarray, rigid: np.ndarray | None = None
    ) -> np.ndarray:
        """The term columns (K, n, width) along velocities ``dq`` and accelerations ``ddq``.

        Args:
            dq: joint velocities (K, n) [rad/s].
            ddq: joint accelerations (K, n) [rad/s²].
            rigid: the rigid-body regressor (K, n, 10·nbodies), needed by the load terms (their
                load is ``rigid @ load_reference``).
        """
        k, n = dq.shape
        out = np.zeros((k, n, self.width))
        if self.width == 0:
            return out
        load = None
        if self.needs_load:
            if rigid is None or self.load_reference is None:
                raise InputError("the load terms need the rigid-body regressor and a reference")
            load = rigid @ self.load_reference[: rigid.shape[-1]]
        cache: dict[int, TermSignals] = {}
        for c, (j, term) in enumerate(self.columns_of):
            s = cache.get(j) or cache.setdefault(j, self.signals(dq, ddq, load, j))
            out[:, j, c] = TERM_TABLE[term].column(s)
        return out

    def _accumulate(
        self,
        dq: np.ndarray,
        ddq: np.ndarray,
        load: np.ndarray | None,
        part: Callable[[Term], Column | None],
        skip_rigid: bool,
    ) -> np.ndarray:
        dq = np.atleast_2d(np.asarray(dq, dtype=float))
        ddq = np.atleast_2d(np.asarray(ddq, dtype=float))
        values = self._require_values()
        out = np.zeros_like(dq)
        if self.needs_load and load is None:
            raise InputError("the load terms need the rigid-body torque (load=)")
        cache: dict[int, TermSignals] = {}
        for v, (j, term) in zip(values, self.columns_of, strict=True):
            t = TERM_TABLE[term]
            fn = part(t)
            if v == 0.0 or fn is None or (skip_rigid and t.in_rigid_algorithms):
                continue
            s = cache.get(j) or cache.setdefault(j, self.signals(dq, ddq, load, j))
            out[:, j] += v * fn(s)
        return out

    def torque(
        self,
        dq: np.ndarray,
        ddq: np.ndarray,
        load: np.ndarray | None = None,
        *,
        rigid_algorithms: bool = True,
    ) -> np.ndarray:
        """The joint terms' torque (K, n) [N·m] (requires :attr:`values`).

        Args:
            dq: joint velocities (K, n) [rad/s].
            ddq: joint accelerations (K, n) [rad/s²].
            load: the rigid-body torque τ^rb (K, n) [N·m], for the load terms.
            rigid_algorithms: leave out the terms Pinocchio's RNEA/ABA already apply
                (the armature, from ``model.armature``); ``False`` adds them too.
        """
        return self._accumulate(dq, ddq, load, lambda t: t.column, rigid_algorithms)

    def velocity_slope(
        self, dq: np.ndarray, ddq: np.ndarray, load: np.ndarray | None = None
    ) -> np.ndarray:
        """∂τ_terms/∂q̇_j (K, n) at fixed q̈ and τ^rb [N·m·s/rad] (requires :attr:`values`)."""
        return self._accumulate(dq, ddq, load, lambda t: t.slope, False)

    def load_slope(self, dq: np.ndarray, ddq: np.ndarray, load: np.ndarray) -> np.ndarray:
        """∂τ_terms,j/∂τ^rb_j (K, n) (requires :attr:`values`; zero without load terms)."""
        return self._accumulate(dq, ddq, load, lambda t: t.dload, False)

    def describe(self) -> dict[str, list[str]]:
        """JSON-able: each joint's terms."""
        return {j: list(t) for j, t in zip(self.joints, self.terms, strict=True)}


class StateTerms:
    """The joint terms' torque at one state (n,), compiled for a simulator's inner loop.

    The same torque as :meth:`JointTerms.torque` on one sample, with the per-call work (which
    joints have which term) done once: a few vector operations per term present.

    Args:
        terms: the joint terms with their values.
        exclude: terms left out (e.g. those a caller applies itself: the armature in ABA, the
            viscous friction folded into a linear update).
        only: if given, the only terms kept (before ``exclude``).
    """

    def __init__(
        self, terms: JointTerms, exclude: Iterable[str] = (), only: Iterable[str] | None = None
    ) -> None:
        values = terms._require_values()
        left_out = set(exclude)
        kept = set(TERMS if only is None else only)
        parts: dict[str, tuple[list[int], list[float]]] = {}
        for v, (j, term) in zip(values, terms.columns_of, strict=True):
            if v != 0.0 and term in kept and term not in left_out:
                idx, vals = parts.setdefault(term, ([], []))
                idx.append(j)
                vals.append(float(v))
        self.parts = [
            (TERM_TABLE[t], np.asarray(idx), np.asarray(vals)) for t, (idx, vals) in parts.items()
        ]
        self.n = len(terms.joints)
        self.eps = terms.eps
        self.stribeck_velocity = terms.stribeck_velocity
        self.needs_load = any(t.needs_load for t, _, _ in self.parts)

    def __bool__(self) -> bool:
        return bool(self.parts)

    def __call__(
        self, dq: np.ndarray, ddq: np.ndarray | None = None, load: np.ndarray | None = None
    ) -> np.ndarray:
        """Torque (n,) [N·m] at velocity ``dq``, acceleration ``ddq`` and rigid-body ``load``."""
        out = np.zeros(self.n)
        sign = np.tanh(dq / self.eps) if self.eps > 0 else np.sign(dq)
        dsign = (1.0 - sign**2) / self.eps if self.eps > 0 else np.zeros_like(sign)
        acc = np.zeros_like(dq) if ddq is None else ddq
        for term, idx, vals in self.parts:
            s = TermSignals(
                dq[idx],
                acc[idx],
                sign[idx],
                dsign[idx],
                None if load is None else load[idx],
                self.stribeck_velocity,
            )
            out[idx] += vals * term.column(s)
        return out


def parse_terms(spec: str | Iterable[str]) -> tuple[str, ...]:
    """The term names of ``spec``: ``"none"``, or names joined by ``+`` or ``,``.

    ``"viscous+coulomb"`` (a ``--friction`` model) and ``"armature,viscous,coulomb"`` both work;
    an iterable of names is checked as it is.

    Raises:
        InputError: an unknown term (the message lists the known ones).
    """
    if isinstance(spec, str):
        text = spec.strip().lower()
        names = (
            ()
            if text in ("", "none")
            else tuple(n.strip() for n in text.replace("+", ",").split(","))
        )
    else:
        names = tuple(spec)
    unknown = [n for n in names if n not in TERM_TABLE]
    if unknown:
        raise InputError(
            f"unknown joint term {unknown[0]!r}; use 'none' or some of: {', '.join(TERMS)}"
        )
    return tuple(t for t in TERMS if t in names)


def terms_from_flags(
    joints: Sequence[str], armature: bool, friction: str, prismatic: Sequence[bool] = ()
) -> JointTerms:
    """The terms of the ``--armature`` and ``--friction`` flags, the same for every joint.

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
