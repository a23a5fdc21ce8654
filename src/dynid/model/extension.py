r"""The dynid extension of a model file: the whole identified model beside its standard part.

A URDF holds rigid bodies plus viscous and Coulomb friction (``<dynamics damping friction>``),
an MJCF also the armature. dynid's full model has more: any joint term of
:data:`~dynid.dynamics.terms.TERM_TABLE`, the settings their columns need (ε of the smooth sign,
the Stribeck velocity) and, where they differ from the standard part (the part refit with the
format's own terms, issue 21), its own inertials. The extension stores that full model in the
same file, the way each format's ecosystem extends it: a standard consumer reads the standard
part and nothing else, :func:`dynid.load_robot` reads the full model (``extensions=False``: what
a standard consumer reads).

**URDF**: namespaced elements, which standard URDF parsers ignore, as Drake does with its
``drake:`` tags (Pinocchio 4.1 builds the same model with or without them)::

    <robot name="ur5" xmlns:dynid="urn:dynid:model:1">
      <dynid:model eps="0.02" stribeck_velocity="0.1" filter="harris:40:4" dynid="0.1.0"/>
      <joint name="elbow_joint" type="revolute">
        ...
        <dynamics damping="1.23" friction="2.5"/>
        <dynid:terms armature="0.12" fv="1.1" fc="2.7" offset="-0.31" fs="0.4"/>
      </joint>
      <link name="forearm_link">
        <inertial>...</inertial>
        <dynid:inertial>
          <origin xyz="0.0012 0 0.19" rpy="0 0 0"/>
          <mass value="2.31"/>
          <inertia ixx="0.031" ixy="0" ixz="0" iyy="0.031" iyz="0" izz="0.0041"/>
        </dynid:inertial>
      </link>

* ``<dynid:model>`` (at most one, in ``<robot>``): ``eps`` and ``stribeck_velocity`` [rad/s]
  (absent: :data:`~dynid.dynamics.terms.COULOMB_EPS`,
  :data:`~dynid.dynamics.terms.DEFAULT_STRIBECK_VELOCITY`); every other attribute is a
  provenance string (``filter``: the derivative filter, ``dynid``: the version that wrote it).
* ``<dynid:terms>`` (at most one per moving ``<joint>``): each term of the full model for that
  joint, attribute = the term's parameter suffix (:attr:`~dynid.dynamics.terms.Term.suffix`),
  value in the term's unit with full double precision. A joint with one has exactly these terms
  (``<dynid:terms/>``: none); a joint without one has those of its ``<dynamics>``.
* ``<dynid:inertial>`` (at most one per ``<link>``): the link's own inertial in the full model,
  in the syntax of ``<inertial>`` (mass, centre of mass, inertia about it in the ``origin``
  frame), used instead of the link's ``<inertial>``.

**MJCF**: MuJoCo refuses unknown elements, so the extension uses MJCF's own mechanism,
``<custom>`` (MuJoCo and Pinocchio both read a file with it); the standard part stays native
(``armature``, ``damping``, ``frictionloss``)::

    <custom>
      <text name="dynid/model" data="eps=0.02;stribeck_velocity=0.1;filter=harris:40:4"/>
      <numeric name="dynid/elbow/armature" data="0.12"/>
      <numeric name="dynid/elbow/fv" data="1.1"/>
      <numeric name="dynid/link3/inertial" data="2.31 0.69 0 0.01 0.02 0 0.26 0 0 0.25"/>
    </custom>

* ``dynid/model``: settings and provenance as ``key=value`` pairs separated by ``;``.
* ``dynid/<joint>/<suffix>``: the value of one term (one number). A joint with one such entry
  has exactly these terms in the full model; a joint without has its native attributes. (So a
  joint whose full model has no term but whose native attributes are non-zero is written with
  zero entries for those: the same torque, with zero-valued terms.)
* ``dynid/<body>/inertial``: the body's own inertial in the full model (used instead of its
  ``<inertial>``), as the 10 standard parameters :math:`[m, mc_x, mc_y, mc_z, I_{xx}, I_{xy},
  I_{yy}, I_{xz}, I_{yz}, I_{zz}]` (``pinocchio.Inertia.toDynamicParameters()`` order) about
  the body frame's origin, in the body frame (the frame of MJCF's ``<inertial>``).

Both formats store each link's (body's) *own* inertial, as the standard part does: the
Pinocchio body of a joint is then made of the same links in the standard and the full model,
with any lock (:func:`dynid.load_robot`). :class:`ModelExtension`, what the writers take, holds
the full model's *bodies* instead, as a :class:`~dynid.Robot` has them; the writers convert.
Names of the dynid namespace and of the ``dynid/`` entries that are not described here are
refused, as are values that no model has (:class:`~dynid.exceptions.ModelError`, one line).
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import pinocchio as pin
from lxml import etree

from dynid._util.io import number_text
from dynid.dynamics.terms import COULOMB_EPS, DEFAULT_STRIBECK_VELOCITY, TERM_TABLE, JointTerms
from dynid.exceptions import InputError, ModelError
from dynid.model.mjcf_reader import MjcfDocument
from dynid.model.urdf_reader import (
    INERTIA_KEYS,
    UrdfDocument,
    attributes,
    check_physical_inertia,
    inertial_element_values,
    parent_of,
)

__all__ = [
    "MJCF_PREFIX",
    "NAMESPACE",
    "PREFIX",
    "SETTINGS",
    "ModelExtension",
    "StoredExtension",
    "body_links",
    "check_extension_joints",
    "check_rigid_body",
    "check_round_trip",
    "full_mjcf_tree",
    "full_urdf_model",
    "mjcf_entries",
    "mjcf_extension_elements",
    "parse_mjcf_extension",
    "parse_urdf_extension",
    "urdf_extension_elements",
    "urdf_inertial_element",
    "urdf_model_element",
    "urdf_terms_element",
]

#: The XML namespace of dynid's URDF elements.
NAMESPACE = "urn:dynid:model:1"
#: The prefix dynid writes for :data:`NAMESPACE`.
PREFIX = "dynid"
#: The start of the names of dynid's MJCF ``<custom>`` entries.
MJCF_PREFIX = "dynid/"
#: Keys of ``<dynid:model>`` (``dynid/model``) that are settings of the joint terms [rad/s].
SETTINGS = ("eps", "stribeck_velocity")

_NS = f"{{{NAMESPACE}}}"
_TERM_OF_SUFFIX = {t.suffix: name for name, t in TERM_TABLE.items()}
_KNOWN_SUFFIXES = ", ".join(_TERM_OF_SUFFIX)
_PROVENANCE_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*\Z")
_URDF_PLACES = "dynid:model in <robot>, dynid:terms in <joint>, dynid:inertial in <link>"


def _exact(value: float) -> str:
    """A float as text that reads back bitwise (the shortest repr; ``-0`` keeps its sign)."""
    value = float(value)
    if value == 0 and math.copysign(1.0, value) < 0:
        return "-0"
    return number_text(value)


def _attr(text: str) -> str:
    """``text`` escaped for a double-quoted XML attribute."""
    return (
        text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
    )


# --------------------------------------------------------------------------------------------
# The records.


@dataclass(frozen=True, eq=False)
class ModelExtension:
    """The full model, as the writers store it beside a file's standard part.

    Attributes:
        terms: every joint term of the full model with its value, for the robot's joints (not
            the locked ones), with the settings ε and Stribeck velocity.
        inertials: the full model's bodies where they differ from the standard part: the link
            (URDF) or body (MJCF) a joint moves → the 10 standard parameters of the joint's
            whole body, as :attr:`dynid.Robot.model` lumps it (links fixed to it, locked
            subtrees), about the joint frame (``Inertia.toDynamicParameters()`` order)
            [kg, kg·m, kg·m²].
        provenance: how the model was made, ``key → text`` (``"filter"``: the derivative
            filter, ``"dynid"``: the version); keys are XML names other than :data:`SETTINGS`,
            texts hold no ``;`` (the MJCF separator) and no control characters.

    Raises:
        InputError: terms without values, a value that is not finite or negative for a term
            that must be ≥ 0, an inertial that is not 10 finite numbers with a positive mass,
            a provenance key or text that a file cannot hold.
    """

    terms: JointTerms
    inertials: Mapping[str, np.ndarray] = field(default_factory=dict)
    provenance: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.terms.values is None:
            raise InputError("a model extension needs the joint terms' values (with_values)")
        for value, (j, term) in zip(self.terms.values, self.terms.columns_of, strict=True):
            _check_value(float(value), term, f"joint {self.terms.joints[j]}", InputError)
        inertials = {}
        for link, values in self.inertials.items():
            pi = np.array(values, dtype=float).reshape(-1)
            if pi.shape != (10,) or not np.all(np.isfinite(pi)) or not pi[0] > 0:
                raise InputError(
                    f"link {link}: a full inertial is 10 finite standard parameters with a "
                    f"positive mass, not {np.asarray(values).tolist()}"
                )
            pi.flags.writeable = False
            inertials[str(link)] = pi
        for key, text in self.provenance.items():
            if not _PROVENANCE_KEY.match(key) or key in SETTINGS:
                raise InputError(
                    f"provenance key {key!r} must be a name of letters, digits, _ . - "
                    f"(not {' or '.join(SETTINGS)})"
                )
            if not isinstance(text, str) or ";" in text or any(ord(c) < 32 for c in text):
                raise InputError(f"provenance {key}={text!r} must be text without ';' or newlines")
        object.__setattr__(self, "inertials", MappingProxyType(inertials))
        object.__setattr__(self, "provenance", MappingProxyType(dict(self.provenance)))

    @property
    def eps(self) -> float:
        """Velocity scale ε of the smooth sign [rad/s]."""
        return self.terms.eps

    @property
    def stribeck_velocity(self) -> float:
        """Stribeck velocity v_s [rad/s]."""
        return self.terms.stribeck_velocity

    @classmethod
    def from_models(
        cls,
        terms: JointTerms,
        full: pin.Model,
        standard: pin.Model | None = None,
        provenance: Mapping[str, str] | None = None,
    ) -> ModelExtension:
        """The extension of a full model over a standard part.

        Args:
            terms: the full model's joint terms with values (``Robot.terms``).
            full: the full model's Pinocchio model (``Robot.model``).
            standard: the standard part's model (same joints); ``None``: every body is stored.
            provenance: as :attr:`provenance`.
        """
        links = body_links(full)
        inertials = {}
        for j, link in enumerate(links, start=1):
            pi = np.asarray(full.inertias[j].toDynamicParameters(), dtype=float)
            own = None if standard is None else standard.inertias[j].toDynamicParameters()
            if own is None or not np.array_equal(pi, np.asarray(own, dtype=float)):
                inertials[link] = pi
        return cls(terms, inertials, dict(provenance or {}))


@dataclass(frozen=True, eq=False)
class StoredExtension:
    """The dynid extension as a model file holds it (parsed, before the model is built).

    Attributes:
        source: the file, for messages.
        terms: ``{joint: {term: value}}`` of the joints that have dynid terms.
        eps: velocity scale ε of the smooth sign [rad/s].
        stribeck_velocity: v_s [rad/s].
        provenance: the other keys of ``<dynid:model>`` / ``dynid/model``.
        inertials: link (URDF) or body (MJCF) → its own full inertial, 10 standard parameters
            about the link (body) frame's origin, in that frame.
    """

    source: str
    terms: Mapping[str, Mapping[str, float]]
    eps: float = COULOMB_EPS
    stribeck_velocity: float = DEFAULT_STRIBECK_VELOCITY
    provenance: Mapping[str, str] = field(default_factory=dict)
    inertials: Mapping[str, np.ndarray] = field(default_factory=dict)

    def joint_terms(
        self,
        joints: Sequence[str],
        model_joints: Sequence[str],
        native: Mapping[str, Mapping[str, float]],
    ) -> JointTerms:
        """The full model's joint terms: the file's dynid terms where a joint has them.

        Args:
            joints: the robot's joints (the model's minus the locked ones: their terms are
                ignored).
            model_joints: every moving joint of the model file.
            native: ``{joint: {term: value}}`` of the standard part (``Robot.terms``), for the
                joints without dynid terms.

        Raises:
            ModelError: dynid terms for a joint the model does not have.
        """
        unknown = [j for j in self.terms if j not in model_joints]
        if unknown:
            raise ModelError(
                f"{self.source}: joint {unknown[0]}: dynid terms for a joint the model does not "
                f"have (joints: {', '.join(model_joints)}); rename or remove them",
                file=self.source,
                joint=unknown[0],
            )
        values = {j: dict(self.terms[j] if j in self.terms else native.get(j, {})) for j in joints}
        return JointTerms.from_values(
            tuple(joints), values, eps=self.eps, stribeck_velocity=self.stribeck_velocity
        )


def check_round_trip(
    extension: ModelExtension,
    stored: StoredExtension | None,
    full: pin.Model,
    model_joints: Sequence[str],
    native: Mapping[str, Mapping[str, float]],
) -> None:
    """Check that a written file's extension reads back as ``extension`` (the writers' check).

    Args:
        extension: what was written.
        stored: the extension parsed from the written file.
        full: Pinocchio's full model of the written file (with the writer's lock).
        model_joints: every moving joint of the written file.
        native: the joint terms of its standard part, as for :meth:`StoredExtension.joint_terms`.

    Raises:
        ModelError: a value that does not read back (a dynid bug: please report it).
    """
    where = f"{stored.source if stored else 'the written model'}: the written extension"
    if stored is None:
        raise ModelError(f"{where} is missing; please report this")  # pragma: no cover
    terms = stored.joint_terms(extension.terms.joints, model_joints, native)
    want, got = extension.terms.value_of(), terms.value_of()
    same = all(
        (want[j].keys() == got[j].keys() or (not want[j] and not any(got[j].values())))
        and all(
            np.float64(want[j][t]).tobytes() == np.float64(got[j][t]).tobytes() for t in want[j]
        )
        for j in want
    )
    if not same or (terms.eps, terms.stribeck_velocity) != (
        extension.eps,
        extension.stribeck_velocity,
    ):
        raise ModelError(f"{where} does not read back the joint terms; please report this")
    if dict(stored.provenance) != dict(extension.provenance):
        raise ModelError(f"{where} does not read back the provenance; please report this")
    links = body_links(full)
    for link, pi in extension.inertials.items():
        have = np.asarray(full.inertias[links.index(link) + 1].toDynamicParameters())
        if np.max(np.abs(have - pi)) > 1e-12 * float(np.max(np.abs(pi))):
            raise ModelError(f"{where} does not read back the body of {link}; please report this")


def check_extension_joints(
    extension: ModelExtension, joints: Sequence[str], links: Sequence[str]
) -> None:
    """Refuse an extension for other joints or bodies than a robot's.

    Args:
        extension: the extension to write.
        joints: the robot's joints.
        links: the link (body) each joint moves.

    Raises:
        InputError: naming the first joint or link that does not match.
    """
    if tuple(extension.terms.joints) != tuple(joints):
        raise InputError(
            f"the model extension's terms are for joints {', '.join(extension.terms.joints)}; the "
            f"robot has {', '.join(joints)}"
        )
    unknown = [link for link in extension.inertials if link not in links]
    if unknown:
        raise InputError(
            f"the model extension has an inertial for {unknown[0]!r}, which no joint of the "
            f"robot moves (links of its joints: {', '.join(links)})"
        )


def body_links(model: pin.Model) -> tuple[str, ...]:
    """The link (URDF) or body (MJCF) each joint of a Pinocchio model moves, in joint order.

    Raises:
        ModelError: a joint without a body frame (not a model built from a file).
    """
    frames = model.frames
    out = []
    for j in range(1, model.njoints):
        names = [
            f.name
            for f in frames
            if f.type == pin.FrameType.BODY
            and f.parentJoint == j
            and frames[f.parentFrame].type == pin.FrameType.JOINT
        ]
        if not names:
            raise ModelError(f"joint {model.names[j]} has no body frame: no link to name it by")
        out.append(names[0])
    return tuple(out)


def _check_value(value: float, term: str, where: str, error: type[InputError]) -> None:
    if not math.isfinite(value):
        raise error(f"{where}: {TERM_TABLE[term].suffix}={value!r} is not a finite number")
    if TERM_TABLE[term].nonnegative and value < 0:
        raise error(
            f"{where}: {TERM_TABLE[term].suffix}={value!r} is negative; the {term} term must be "
            ">= 0"
        )


def _term_value(text: str | None, term: str, where: str) -> float:
    try:
        value = float(text or "")
    except ValueError:
        raise ModelError(
            f"{where}: {TERM_TABLE[term].suffix}={text!r} is not a finite number"
        ) from None
    _check_value(value, term, where, ModelError)
    return value


def _setting(key: str, text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    low_ok = value >= 0 if key == "eps" else value > 0
    if not (math.isfinite(value) and low_ok):
        bound = ">= 0" if key == "eps" else "> 0"
        raise ModelError(f"{where}: {key}={text!r} must be a finite number {bound} [rad/s]")
    return value


def _settings(pairs: Mapping[str, str], where: str) -> dict[str, object]:
    """eps, stribeck_velocity and provenance from a model element's key → text."""
    out: dict[str, object] = {"provenance": {}}
    for key, text in pairs.items():
        if key in SETTINGS:
            out[key] = _setting(key, text, where)
        else:
            out["provenance"][key] = text  # type: ignore[index]
    return out


def check_rigid_body(pi: np.ndarray, where: str, hint: str = "") -> np.ndarray:
    """Check that 10 standard parameters (about any frame) are those of a rigid body.

    Returns:
        ``pi``.

    Raises:
        ModelError: not finite, a mass ≤ 0, an inertia about the centre of mass no body has
            (``where``: what is not physical, then ``hint``).
    """
    if not np.all(np.isfinite(pi)):
        raise ModelError(f"{where}: values that are not finite numbers ({pi.tolist()}){hint}")
    if not pi[0] > 0:
        raise ModelError(f"{where}: mass {pi[0]:.6g} kg is not positive{hint}")
    inertia = pin.Inertia.FromDynamicParameters(pi)
    c = np.asarray(inertia.lever)
    scale = max(float(np.max(np.abs(pi[4:]))), float(pi[0] * (c @ c)), 1e-300)
    check_physical_inertia(np.asarray(inertia.inertia), scale, where, hint)
    return pi


def _com_form(pi: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass [kg], centre of mass [m], inertia about it [kg·m²]) of 10 standard parameters."""
    inertia = pin.Inertia.FromDynamicParameters(np.asarray(pi, dtype=float))
    return float(inertia.mass), np.asarray(inertia.lever), np.asarray(inertia.inertia)


def _nums(values: Iterable[float]) -> str:
    return " ".join(_exact(v) for v in values)


# --------------------------------------------------------------------------------------------
# URDF.


def urdf_model_element(extension: ModelExtension) -> str:
    """``<dynid:model .../>``: settings and provenance."""
    attrs = {"eps": _exact(extension.eps), "stribeck_velocity": _exact(extension.stribeck_velocity)}
    attrs.update(extension.provenance)
    text = " ".join(f'{k}="{_attr(v)}"' for k, v in attrs.items())
    return f"<{PREFIX}:model {text}/>"


def urdf_terms_element(values: Mapping[str, float]) -> str:
    """``<dynid:terms .../>`` of one joint's ``{term: value}``, in the table's order."""
    attrs = [
        f'{t.suffix}="{_exact(values[name])}"' for name, t in TERM_TABLE.items() if name in values
    ]
    return f"<{PREFIX}:terms{''.join(' ' + a for a in attrs)}/>"


def urdf_inertial_element(pi: np.ndarray, indent: str, unit: str, newline: str) -> str:
    """``<dynid:inertial>`` of a link's own inertial (10 standard parameters about its frame).

    Args:
        pi: the parameters [kg, kg·m, kg·m²].
        indent: the indentation of the element's line; ``unit`` is added for its children.
        unit: one level of indentation.
        newline: the file's line ending.
    """
    mass, com, inertia = _com_form(pi)
    cells = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2)}
    cells["izz"] = (2, 2)
    moments = " ".join(f'{k}="{_exact(inertia[cells[k]])}"' for k in INERTIA_KEYS)
    inner = indent + unit
    return (
        f"<{PREFIX}:inertial>{newline}"
        f'{inner}<origin xyz="{_nums(com)}" rpy="0 0 0"/>{newline}'
        f'{inner}<mass value="{_exact(mass)}"/>{newline}'
        f"{inner}<inertia {moments}/>{newline}"
        f"{indent}</{PREFIX}:inertial>"
    )


def urdf_extension_elements(doc: UrdfDocument) -> list[etree._Element]:
    """The outermost elements of the dynid namespace in a URDF (what a writer replaces)."""
    return [
        el
        for el in doc.tree.getroot().iter(f"{_NS}*")
        if not ((parent := el.getparent()) is not None and parent.tag.startswith(_NS))
    ]


def parse_urdf_extension(doc: UrdfDocument) -> StoredExtension | None:
    """The dynid extension of a URDF, or ``None`` if it has none.

    Raises:
        ModelError: an unknown or misplaced dynid element, an unknown term, a value that is not
            a finite number or is negative where the term must be ≥ 0, dynid terms on a fixed
            joint, a ``<dynid:inertial>`` that is no rigid body, a repeated element.
    """
    root = doc.tree.getroot()
    found = urdf_extension_elements(doc)
    if not found:
        return None
    source = str(doc.path)
    model: dict[str, str] | None = None
    terms: dict[str, dict[str, float]] = {}
    inertials: dict[str, np.ndarray] = {}
    for el in found:
        # The root is <robot>, not a dynid element: every element found has a parent.
        parent = parent_of(el)
        kind = etree.QName(el).localname
        owner = parent.get("name")
        if kind == "model" and parent is root:
            if model is not None:
                raise ModelError(f"{source}: line {el.sourceline}: a second <dynid:model>")
            model = attributes(el)
        elif kind == "terms" and parent.tag == "joint" and parent.getparent() is root:
            where = f"{source}: joint {owner}"
            if owner in terms:
                raise ModelError(f"{where}: a second <dynid:terms>", file=source, joint=owner)
            terms[str(owner)] = _urdf_terms(el, parent, where)
        elif kind == "inertial" and parent.tag == "link" and parent.getparent() is root:
            where = f"{source}: link {owner}: <dynid:inertial>"
            if owner in inertials:
                raise ModelError(f"{source}: link {owner}: a second <dynid:inertial>", file=source)
            inertials[str(owner)] = _urdf_inertial(el, where)
        else:
            raise ModelError(
                f"{source}: line {el.sourceline}: <{el.prefix or PREFIX}:{kind}> in "
                f"<{parent.tag}> is not a dynid extension element (known: {_URDF_PLACES})",
                file=source,
            )
    settings = _settings(model or {}, f"{source}: <dynid:model>")
    return StoredExtension(source, terms, inertials=inertials, **settings)  # type: ignore[arg-type]


def _urdf_terms(el: etree._Element, joint: etree._Element, where: str) -> dict[str, float]:
    if joint.get("type") == "fixed":
        raise ModelError(
            f"{where} is fixed: <dynid:terms> belongs to a moving joint; remove it",
            joint=joint.get("name"),
        )
    values = {}
    for key, text in attributes(el).items():
        term = _TERM_OF_SUFFIX.get(key)
        if term is None:
            raise ModelError(
                f"{where}: <dynid:terms> attribute {key!r} is not a joint term (terms: "
                f"{_KNOWN_SUFFIXES})",
                joint=joint.get("name"),
            )
        values[term] = _term_value(text, term, f"{where}: <dynid:terms>")
    return values


def _urdf_inertial(el: etree._Element, where: str) -> np.ndarray:
    tags = [c.tag for c in el if isinstance(c.tag, str)]
    unknown = [t for t in tags if t not in ("origin", "mass", "inertia")]
    if unknown or tags.count("mass") != 1 or tags.count("inertia") != 1 or len(tags) > 3:
        raise ModelError(
            f"{where}: holds {', '.join(f'<{t}>' for t in tags) or 'nothing'}; it takes one "
            "<mass>, one <inertia> and an <origin>, as <inertial> does"
        )
    mass, xyz, rpy, inertia = inertial_element_values(el, where)
    if not np.all(np.isfinite(np.r_[mass, xyz, rpy, inertia.ravel()])):
        raise ModelError(f"{where}: values that are not finite numbers")
    if not mass > 0:
        raise ModelError(f"{where}: mass {mass:.6g} kg is not positive")
    rot = np.asarray(pin.rpy.rpyToMatrix(*map(float, rpy)))
    pi = np.asarray(pin.Inertia(mass, xyz, rot @ inertia @ rot.T).toDynamicParameters())
    return check_rigid_body(pi, where)


def full_urdf_model(doc: UrdfDocument, stored: StoredExtension) -> pin.Model:
    """Pinocchio's model of a URDF with each ``<dynid:inertial>`` instead of its ``<inertial>``.

    Raises:
        ModelError: Pinocchio cannot read the result.
    """
    root = copy.deepcopy(doc.tree.getroot())
    for link in root.findall("link"):
        name = link.get("name")
        pi = stored.inertials.get(name) if name is not None else None
        if pi is None:
            continue
        for old in link.findall("inertial"):
            link.remove(old)
        mass, com, inertia = _com_form(pi)
        inertial = etree.Element("inertial")
        etree.SubElement(inertial, "origin", xyz=_nums(com), rpy="0 0 0")
        etree.SubElement(inertial, "mass", value=_exact(mass))
        cells = dict(
            zip(INERTIA_KEYS, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), strict=True)
        )
        etree.SubElement(inertial, "inertia", {k: _exact(inertia[cells[k]]) for k in INERTIA_KEYS})
        link.insert(0, inertial)
    try:
        return pin.buildModelFromXML(etree.tostring(root, encoding="unicode"))
    except (RuntimeError, ValueError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ModelError(
            f"{doc.path}: not a valid URDF with its dynid inertials ({first})"
        ) from err


# --------------------------------------------------------------------------------------------
# MJCF.


def mjcf_entries(
    extension: ModelExtension,
    own: Mapping[str, np.ndarray],
    native: Mapping[str, Mapping[str, float]],
) -> list[str]:
    """The ``<custom>`` entries of an extension: model text, then terms, then inertials.

    A joint without terms in the full model gets a zero entry for each term its native
    attributes give it (``native``), since an MJCF joint without entries has those.

    Args:
        extension: the full model (its terms, settings and provenance are written).
        own: body → its own full inertial about the body frame (10 standard parameters).
        native: ``{joint: {term: value}}`` of the written standard part.
    """
    pairs = {"eps": _exact(extension.eps), "stribeck_velocity": _exact(extension.stribeck_velocity)}
    pairs.update(extension.provenance)
    text = ";".join(f"{k}={v}" for k, v in pairs.items())
    out = [f'<text name="{MJCF_PREFIX}model" data="{_attr(text)}"/>']
    for joint, values in extension.terms.value_of().items():
        if not values:
            values = {t: 0.0 for t, v in native.get(joint, {}).items() if v != 0}
        for name, t in TERM_TABLE.items():
            if name in values:
                entry = _attr(f"{MJCF_PREFIX}{joint}/{t.suffix}")
                out.append(f'<numeric name="{entry}" data="{_exact(values[name])}"/>')
    for body, pi in own.items():
        entry = _attr(f"{MJCF_PREFIX}{body}/inertial")
        out.append(f'<numeric name="{entry}" data="{_nums(pi)}"/>')
    return out


def mjcf_extension_elements(doc: MjcfDocument) -> list[etree._Element]:
    """The dynid entries of the ``<custom>`` sections of a model (includes inlined)."""
    return [
        el
        for custom in doc.expanded.iter("custom")
        for el in custom
        if isinstance(el.tag, str) and (el.get("name") or "").startswith(MJCF_PREFIX)
    ]


def _mjcf_numbers(el: etree._Element, count: int, where: str) -> np.ndarray:
    try:
        data = np.array([float(v) for v in (el.get("data") or "").split()])
    except ValueError:
        raise ModelError(f"{where}: data={el.get('data')!r} is not numbers") from None
    size = el.get("size")
    if data.size != count or (size is not None and size.strip() != str(count)):
        raise ModelError(
            f"{where}: {data.size} values{f' (size={size})' if size else ''}, it takes {count}"
        )
    return data


def parse_mjcf_extension(doc: MjcfDocument) -> StoredExtension | None:
    """The dynid extension of an MJCF model (its ``<custom>`` entries), or ``None``.

    Raises:
        ModelError: an unknown ``dynid/`` name, the wrong element or number of values, a value
            that is not a finite number or negative where the term must be ≥ 0, a body inertial
            that is no rigid body, a repeated entry.
    """
    entries = mjcf_extension_elements(doc)
    if not entries:
        return None
    source = str(doc.path)
    model: dict[str, str] = {}
    terms: dict[str, dict[str, float]] = {}
    inertials: dict[str, np.ndarray] = {}
    seen = set()
    for el in entries:
        name = el.get("name")
        assert name is not None  # mjcf_extension_elements: a name that starts with MJCF_PREFIX
        where = f"{source}: <{el.tag} name={name!r}>"
        if name in seen:
            raise ModelError(f"{where}: a second entry of that name", file=source)
        seen.add(name)
        owner, _, key = name[len(MJCF_PREFIX) :].rpartition("/")
        if not owner and key == "model" and el.tag == "text":
            model = _mjcf_pairs(el.get("data") or "", where)
        elif owner and el.tag == "numeric" and key == "inertial":
            inertials[owner] = check_rigid_body(_mjcf_numbers(el, 10, where), where)
        elif owner and el.tag == "numeric" and key in _TERM_OF_SUFFIX:
            term = _TERM_OF_SUFFIX[key]
            value = float(_mjcf_numbers(el, 1, where)[0])
            _check_value(value, term, where, ModelError)
            terms.setdefault(owner, {})[term] = value
        else:
            raise ModelError(
                f"{where} is not a dynid entry (known: <text name='dynid/model'>, <numeric> "
                f"'dynid/<joint>/<term>' with a term of {_KNOWN_SUFFIXES}, "
                "'dynid/<body>/inertial')",
                file=source,
            )
    if inertials and doc.compiler("inertiafromgeom") == "true":
        raise ModelError(
            f'{source}: <compiler inertiafromgeom="true"> ignores every inertial, dynid\'s too; '
            "remove it",
            file=source,
        )
    settings = _settings(model, f"{source}: <text name='dynid/model'>")
    return StoredExtension(source, terms, inertials=inertials, **settings)  # type: ignore[arg-type]


def _mjcf_pairs(text: str, where: str) -> dict[str, str]:
    pairs = {}
    for part in filter(None, (p.strip() for p in text.split(";"))):
        key, sep, value = part.partition("=")
        if not sep or not key.strip():
            raise ModelError(f"{where}: {part!r} is not key=value (pairs are separated by ';')")
        pairs[key.strip()] = value.strip()
    return pairs


def full_mjcf_tree(doc: MjcfDocument, stored: StoredExtension) -> etree._Element | None:
    """A copy of ``doc.expanded`` with each body's full inertial (``None``: no inertial given).

    For :func:`dynid.model.mjcf_reader.build_mjcf_model`.

    Raises:
        ModelError: an inertial for a body the model does not have.
    """
    if not stored.inertials:
        return None
    variant = copy.deepcopy(doc.expanded)
    bodies = {name: b for b in variant.iter("body") if (name := b.get("name"))}
    for name, pi in stored.inertials.items():
        body = bodies.get(name)
        if body is None:
            raise ModelError(
                f"{stored.source}: <numeric name='{MJCF_PREFIX}{name}/inertial'>: the model has no "
                f"body {name!r} (bodies: {', '.join(bodies)})",
                file=stored.source,
            )
        mass, com, inertia = _com_form(pi)
        full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2]]
        full.append(inertia[1, 2])
        for old in body.findall("inertial"):
            body.remove(old)
        attrs = {"mass": _exact(mass), "pos": _nums(com), "fullinertia": _nums(full)}
        body.insert(0, etree.Element("inertial", attrs))
    return variant
