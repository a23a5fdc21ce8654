r"""Write identified inertial parameters (and joint friction) into a copy of a URDF.

Only the numbers that change are touched: the attribute values of each identified link's
``<inertial>`` (``origin xyz``, ``mass value``, ``inertia ixx..izz``) and of each joint's
``<dynamics damping friction>``. Everything else of the file stays byte for byte as it was:
comments, ``package://`` mesh paths, ``<transmission>``, ``<gazebo>`` and ``<ros2_control>`` tags,
attribute order and quoting, indentation, line endings. lxml parses the file and locates the
elements; because lxml's serializer would reorder namespace attributes, rewrite ``<x />`` and
drop the line breaks between top-level nodes, the edits are spliced into the original text at the
positions of those elements (:func:`dynid.model.urdf_reader.read_urdf` maps lxml's elements onto the
text), and the result is checked by parsing it again with lxml and Pinocchio.

Parameters per body follow ``pinocchio.Inertia.toDynamicParameters()`` (the columns of
``computeJointTorqueRegressor``): :math:`\pi = [m, mc_x, mc_y, mc_z, I_{xx}, I_{xy}, I_{yy},
I_{xz}, I_{yz}, I_{zz}]` [kg, kg·m, kg·m²], first moment and inertia about the joint frame's
origin, in the joint frame (= the frame of the link the joint moves). The URDF stores the mass,
the centre of mass :math:`c = h/m` and the inertia about the centre of mass,
:math:`I_C = I_O - m\,([c]_\times^\top [c]_\times) = I_O - m(\|c\|^2 E - c c^\top)`, expressed in
the frame of the ``<inertial><origin rpy>`` (kept as it was; :math:`I = R^\top I_C R`).

**Links merged through fixed joints.** Pinocchio lumps every link attached by fixed joints to a
moving link into that joint's body, and ``load_robot(lock=...)`` also lumps locked subtrees. The
identified parameters are those of the whole body, so they are written as follows:

* ``fixed_links="merge"`` (default): the moving link gets the whole body; links attached to it by
  fixed joints that carried mass have their ``<inertial>`` replaced by a comment
  ``<!-- dynid: inertial merged into <link> -->`` (zero-mass inertials are left alone).
* ``fixed_links="keep"``: fixed links keep their inertials; the moving link gets the body minus
  them (fails if the remainder is not physical, e.g. a tool heavier than the identified body).

Links of locked subtrees (e.g. gripper fingers) always keep their inertials and are subtracted,
since the full URDF still moves them. Either way, the written URDF loaded by Pinocchio (with the
same ``lock``) has exactly the identified bodies: ``model.inertias[i].toDynamicParameters()``
equals ``body_params[i - 1]``.
"""

from __future__ import annotations

import copy
import os
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal, Union

import numpy as np
import pinocchio as pin
from lxml import etree

from dynid._util.io import atomic_path, check_not_input, number_text
from dynid.dynamics.terms import JointTerms
from dynid.exceptions import InputError, ModelError
from dynid.model.extension import (
    NAMESPACE,
    PREFIX,
    ModelExtension,
    check_extension_joints,
    check_rigid_body,
    check_round_trip,
    full_urdf_model,
    parse_urdf_extension,
    urdf_extension_elements,
    urdf_inertial_element,
    urdf_model_element,
    urdf_terms_element,
)
from dynid.model.robot import Robot, robot_from_model
from dynid.model.urdf_reader import (
    INERTIA_KEYS,
    ElementSpan,
    UrdfDocument,
    check_physical_inertia,
    check_urdf,
    element_removal,
    inertial_values,
    parse_urdf,
    read_urdf,
    required_attr,
    required_child,
)

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = [
    "Friction",
    "body_parameters",
    "body_table",
    "check_urdf",
    "render_identified_urdf",
    "write_identified_urdf",
]

FixedLinks = Literal["merge", "keep"]

#: Joint friction to write: an array (n, 2) of (viscous [N·m·s/rad], Coulomb [N·m]) in the
#: robot's joint order, or a mapping joint → pair; NaN / None leaves a value as it is.
Friction = Union["ArrayLike", Mapping[str, Sequence[float | None]]]


def body_parameters(model: pin.Model) -> np.ndarray:
    """Standard parameters of every body of a Pinocchio model, shape (nbodies, 10).

    Rows in joint order (body of joint 1 first), columns as ``Inertia.toDynamicParameters()``.
    """
    return np.array(
        [np.asarray(model.inertias[i].toDynamicParameters()) for i in range(1, model.njoints)]
    ).reshape(-1, 10)


# --------------------------------------------------------------------------------------------
# Number formatting and start-tag edits.

_ATTR = re.compile(r"""\s([^\s=/>]+)(\s*=\s*)("([^"]*)"|'([^']*)')""")


def _tokens(old: str | None, new: Sequence[float], tol: float = 0.0) -> str:
    """New attribute value; old numbers within ``tol`` of the new ones keep their spelling.

    ``tol`` covers the last-digit noise of recomputing a value (c = h/m, I_C from I_O), so that
    writing a URDF's own parameters back gives the same text.
    """
    parts = old.split() if old is not None else []
    out = []
    for i, value in enumerate(new):
        try:
            same = i < len(parts) and abs(float(parts[i]) - float(value)) <= tol
        except ValueError:
            same = False
        out.append(parts[i] if same else number_text(value))
    if old is not None and out == parts:
        return old
    return " ".join(out)


def _set_attrs(
    tag: str, values: Mapping[str, Sequence[float]], tols: Mapping[str, float] | None = None
) -> str:
    """Start tag ``tag`` with the given attributes set (added at the end if absent)."""
    tols = tols or {}
    found = {m.group(1): m for m in _ATTR.finditer(tag)}
    edits: list[tuple[int, int, str]] = []
    added = []
    for name, new in values.items():
        m = found.get(name)
        if m is None:
            added.append(f' {name}="{_tokens(None, new)}"')
            continue
        old = m.group(4) if m.group(4) is not None else m.group(5)
        group = 4 if m.group(4) is not None else 5
        edits.append((m.start(group), m.end(group), _tokens(old, new, tols.get(name, 0.0))))
    if added:
        last = max((m.end() for m in found.values()), default=None)
        if last is None:
            last = re.match(r"<[^\s/>]+", tag).end()  # type: ignore[union-attr]
        edits.append((last, last, "".join(added)))
    for a, b, s in sorted(edits, reverse=True):
        tag = tag[:a] + s + tag[b:]
    return tag


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    return np.asarray(pin.rpy.rpyToMatrix(float(rpy[0]), float(rpy[1]), float(rpy[2])))


# --------------------------------------------------------------------------------------------
# Physical consistency.


def _split_params(pi: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """π → mass [kg], first moment h = m·c [kg·m], inertia about the origin I_O [kg·m²]."""
    m = float(pi[0])
    h = np.asarray(pi[1:4], dtype=float)
    ixx, ixy, iyy, ixz, iyz, izz = pi[4:10]
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
    return m, h, inertia


# --------------------------------------------------------------------------------------------


def _fixed_descendants(urdf: UrdfDocument, link: str) -> list[str | None]:
    # Keys and links are None where the URDF leaves the attribute out (Pinocchio refuses that).
    children: dict[str | None, list[tuple[str | None, str | None]]] = {}
    for j in urdf.joints.values():
        parent, child = j.find("parent"), j.find("child")
        if parent is not None and child is not None:
            children.setdefault(parent.get("link"), []).append((j.get("type"), child.get("link")))
    out: list[str | None] = []
    todo: list[str | None] = [link]
    while todo:
        for kind, name in children.get(todo.pop(), []):
            if kind == "fixed":
                out.append(name)
                todo.append(name)
    return out


def _merged_links(urdf: UrdfDocument, moving: Iterable[str]) -> dict[str, str]:
    """Links fixed to a moving link whose inertial carries mass: link → the moving link."""
    merged = {}
    for link in moving:
        for child in _fixed_descendants(urdf, link):
            el = urdf.links.get(child)
            if el is None or el.find("inertial") is None:
                continue
            # A link found by name has one (urdf.links' key None: a link without a name).
            assert child is not None
            mass, _, _, inertia = inertial_values(el, f"{urdf.path}: link {child}")
            if mass != 0 or np.any(inertia != 0):
                merged[child] = link
    return merged


def _link_values(
    pi: np.ndarray, rpy: np.ndarray, allow_nonphysical: bool, where: str, where_hint: str
) -> tuple[dict[str, list[float]], dict[str, float]]:
    r"""URDF numbers of a link's inertial from its parameters π about the link frame origin.

    :math:`c = h/m`, :math:`I_C = I_O - m(\|c\|^2 E - c c^\top)`, expressed in the inertial
    frame :math:`R` = rpy as :math:`R^\top I_C R`.

    Returns:
        Attribute values (``xyz``, ``value``, ``ixx``..``izz``) and, per attribute, the
        difference below which the file's own spelling is kept.

    Raises:
        ModelError: mass ≤ 0 (always); a non-physical inertia unless ``allow_nonphysical``.
    """
    m, h, inertia_o = _split_params(pi)
    if not m > 0:
        # Even with allow_nonphysical: Pinocchio's URDF parser turns a mass <= 0 into garbage
        # (a lever of 1e31 m), so no URDF can carry such a body.
        raise ModelError(
            f"{where}: mass {m:.6g} kg is not positive{where_hint}; a URDF cannot hold it"
        )
    c = h / m
    inertia_c = inertia_o - m * (float(c @ c) * np.eye(3) - np.outer(c, c))
    scale = max(float(np.max(np.abs(inertia_o))), m * float(c @ c), 1e-300)
    inertia_c[np.abs(inertia_c) < 1e-13 * scale] = 0.0  # rounding of the difference above
    if not allow_nonphysical:
        hint = f"{where_hint}; pass allow_nonphysical=True to write it anyway"
        check_physical_inertia(inertia_c, scale, where, hint)
    rot = _rpy_matrix(rpy)
    frame = rot.T @ inertia_c @ rot
    frame[np.abs(frame) < 1e-13 * scale] = 0.0
    cells = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
    values = {"xyz": list(c), "value": [m]}
    values.update({k: [frame[a, b]] for k, (a, b) in zip(INERTIA_KEYS, cells, strict=True)})
    # Recomputing c and I_C costs a few ulps: such differences keep the file's spelling.
    tols = {"xyz": 1e-12 * float(np.max(np.abs(c))), "value": 1e-12 * m}
    tols.update(dict.fromkeys(INERTIA_KEYS, 1e-12 * float(np.max(np.abs(frame)))))
    return values, tols


def _reduced(model: pin.Model, lock: Mapping[str, float]) -> pin.Model:
    return robot_from_model(model, lock=lock).model


def body_table(body_params: ArrayLike, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """The identified bodies as rows (n, 10), and the rows to leave as they are (all NaN).

    Args:
        body_params: (n, 10) or (10 n,), in the order of ``Inertia.toDynamicParameters()``.
        names: the bodies' joints, for messages.

    Raises:
        InputError: another shape, or a row with some NaN or Inf values.
    """
    nb = len(names)
    params = np.asarray(body_params, dtype=float)
    if params.shape == (10 * nb,):
        params = params.reshape(nb, 10)
    if params.shape != (nb, 10):
        raise InputError(
            f"body_params must have shape ({nb}, 10) (one row per body, in the order of "
            f"Inertia.toDynamicParameters()), not {params.shape}"
        )
    skip = np.all(np.isnan(params), axis=1)
    bad = ~skip & ~np.all(np.isfinite(params), axis=1)
    if np.any(bad):
        row = int(np.flatnonzero(bad)[0])
        raise InputError(f"body_params row {row} ({names[row]}) has NaN or Inf values", row=row)
    return params, skip


def _friction_table(
    friction: Friction | None, joint_names: Sequence[str]
) -> dict[str, tuple[float | None, float | None]]:
    """Normalize ``friction`` to {joint: (viscous or None, Coulomb or None)}."""
    if friction is None:
        return {}
    if isinstance(friction, Mapping):
        unknown = [k for k in friction if k not in joint_names]
        if unknown:
            raise InputError(
                f"friction given for unknown joints {', '.join(unknown)} (robot joints: "
                f"{', '.join(joint_names)})",
                joint=unknown[0],
            )
        table = {}
        for name, pair in friction.items():
            if len(pair) != 2:
                raise InputError(f"friction of {name} must be (viscous, coulomb)", joint=name)
            table[name] = tuple(None if v is None else float(v) for v in pair)
        return table  # type: ignore[return-value]
    arr = np.asarray(friction, dtype=float)
    if arr.shape != (len(joint_names), 2):
        raise InputError(
            f"friction must have shape ({len(joint_names)}, 2) (viscous [N·m·s/rad], Coulomb "
            f"[N·m] per joint), not {arr.shape}"
        )
    return {
        n: tuple(None if np.isnan(v) else float(v) for v in row)  # type: ignore[misc]
        for n, row in zip(joint_names, arr, strict=True)
    }


def render_identified_urdf(
    urdf_in: str | os.PathLike[str],
    robot: Robot,
    body_params: ArrayLike,
    *,
    friction: Friction | None = None,
    fixed_links: FixedLinks = "merge",
    allow_nonphysical: bool = False,
    extension: ModelExtension | None = None,
) -> str:
    """The text of the identified URDF (see :func:`write_identified_urdf`); nothing is written."""
    text, _ = _render(
        urdf_in, robot, body_params, friction, fixed_links, allow_nonphysical, extension
    )
    return text


def _render(
    urdf_in: str | os.PathLike[str],
    robot: Robot,
    body_params: ArrayLike,
    friction: Friction | None,
    fixed_links: FixedLinks,
    allow_nonphysical: bool,
    extension: ModelExtension | None = None,
) -> tuple[str, UrdfDocument]:
    path = Path(urdf_in)
    source = str(path)
    if fixed_links not in ("merge", "keep"):
        raise InputError(f"fixed_links must be 'merge' or 'keep', not {fixed_links!r}")
    urdf = _without_extension(read_urdf(path))
    lock = dict(robot.locked)
    names = tuple(robot.joint_names)
    params, skip = body_table(body_params, names)
    table = _friction_table(friction, names)

    def build(text: str) -> pin.Model:
        try:
            return _reduced(pin.buildModelFromXML(text), lock)
        except (RuntimeError, ValueError) as err:
            raise ModelError(f"{source}: Pinocchio cannot read it ({err})", file=source) from err

    model = build(urdf.text)
    model_names = tuple(model.names[i] for i in range(1, model.njoints))
    if model_names != names:
        raise ModelError(
            f"{source}: the robot's joints ({', '.join(names)}) are not those of this URDF with "
            f"lock={lock} ({', '.join(model_names)}); pass the URDF the robot was loaded from",
            file=source,
        )
    # Pinocchio has read the URDF (build above): every joint has a <child link>.
    moving = {
        i: required_attr(required_child(urdf.joints[name], "child"), "link")
        for i, name in enumerate(names)
        if not skip[i]
    }
    merged = _merged_links(urdf, moving.values()) if fixed_links == "merge" else {}
    # What each body holds besides its moving link, as Pinocchio lumps it: the model of the URDF
    # without the inertials that are about to be rewritten or merged.
    stripped = copy.deepcopy(urdf.tree.getroot())
    for link in (*moving.values(), *merged):
        el = stripped.find(f"link[@name='{link}']")
        if el is not None and (inertial := el.find("inertial")) is not None:
            el.remove(inertial)

    others = body_parameters(build(etree.tostring(stripped, encoding="unicode")))
    editor = _Editor(urdf)
    edits: list[Edit] = []
    for i, link in moving.items():
        where = f"{source}: link {link} (body of joint {names[i]})"
        if fixed_links == "keep" and not np.allclose(others[i], 0):
            where_hint = (
                " after subtracting the links fixed to it (fixed_links='merge' puts the whole "
                "body on it)"
            )
        else:
            where_hint = ""
        el = urdf.links[link]
        _, _, rpy, _ = inertial_values(el, where)
        values, tols = _link_values(
            params[i] - others[i], rpy, allow_nonphysical, where, where_hint
        )
        edits.extend(editor.inertial(el, values, tols))
    for child, link in merged.items():
        # A merged link has an inertial (_merged_links).
        inertial = required_child(urdf.links[child], "inertial")
        edits.append(editor.replace(inertial, f"<!-- dynid: inertial merged into {link} -->"))
    for name, (viscous, coulomb) in table.items():
        for label, v in (("viscous friction", viscous), ("Coulomb friction", coulomb)):
            if v is not None and (not np.isfinite(v) or (v < 0 and not allow_nonphysical)):
                raise InputError(
                    f"joint {name}: {label} {v:g} must be a non-negative finite number", joint=name
                )
        values = {}
        if viscous is not None:
            values["damping"] = [viscous]
        if coulomb is not None:
            values["friction"] = [coulomb]
        if values:
            tols = {k: 1e-12 * abs(v[0]) for k, v in values.items()}
            edits.append(editor.set_child(urdf.joints[name], "dynamics", values, tols))
    text = editor.apply(edits)
    _verify(text, urdf, build, params, skip, table, names)
    if extension is not None:
        text = _extend(text, urdf, build, robot, extension)
    return text, urdf


def _without_extension(urdf: UrdfDocument) -> UrdfDocument:
    """The document without its dynid elements (an identified model identified again)."""
    found = urdf_extension_elements(urdf)
    if not found:
        return urdf
    editor = _Editor(urdf)
    text = editor.apply([element_removal(urdf.text, editor.span(el)) for el in found])
    return parse_urdf(urdf.encode(text), urdf.path)


def _extend(
    text: str,
    urdf: UrdfDocument,
    build: Callable[[str], pin.Model],
    robot: Robot,
    extension: ModelExtension,
) -> str:
    """``text`` (the standard part) with the dynid extension of the full model added.

    Each full body becomes its link's ``<dynid:inertial>``: the body minus what the written
    standard part lumps into it besides the link (links fixed to it, locked subtrees).
    """
    source = str(urdf.path)
    doc = parse_urdf(urdf.encode(text), urdf.path)
    names = tuple(robot.joint_names)
    # Pinocchio has read the text (the robot's model): every joint has a <child link>.
    links = [required_attr(required_child(doc.joints[n], "child"), "link") for n in names]
    check_extension_joints(extension, names, links)
    standard = build(text)
    stripped = copy.deepcopy(doc.tree.getroot())
    for link in extension.inertials:
        el = stripped.find(f"link[@name='{link}']")
        # check_extension_joints: the link of one of the robot's joints, which the URDF has.
        assert el is not None
        for stale in el.findall("inertial"):
            el.remove(stale)
    others = body_parameters(build(etree.tostring(stripped, encoding="unicode")))
    editor = _Editor(doc)
    root = doc.tree.getroot()
    edits = []
    if root.nsmap.get(PREFIX) != NAMESPACE:
        if PREFIX in root.nsmap:
            raise ModelError(
                f"{source}: <robot> binds the prefix {PREFIX} to {root.nsmap[PREFIX]}, not "
                f"{NAMESPACE}; rename that prefix",
                file=source,
            )
        edits.append(editor.add_attribute(root, f'xmlns:{PREFIX}="{NAMESPACE}"'))
    edits.append(editor.insert_child(root, urdf_model_element(extension), first=True))
    values = extension.terms.value_of()
    for name in names:
        edits.append(editor.insert_child(doc.joints[name], urdf_terms_element(values[name]), False))
    for link, pi in extension.inertials.items():
        i = links.index(link)
        hint = "" if np.allclose(others[i], 0.0) else " after subtracting what is fixed to it"
        where = f"{source}: link {link} (body of joint {names[i]}), full model"
        own = check_rigid_body(np.asarray(pi) - others[i], where, hint)
        el = doc.links[link]
        inertial = el.find("inertial")
        indent = editor.child_indent(el)
        snippet = urdf_inertial_element(own, indent, editor.unit, editor.newline)
        if inertial is None:
            edits.append(editor.insert_child(el, snippet, first=False))
        else:
            edits.append(editor.insert_after(inertial, snippet))
    out = editor.apply(edits)
    _verify_extension(out, doc, build, standard, robot, extension)
    return out


def _same_model(a: pin.Model, b: pin.Model) -> bool:
    """Whether two models have bitwise the same bodies, joint placements and joint fields."""
    return (
        a.njoints == b.njoints
        and all(
            np.array_equal(a.inertias[j].toDynamicParameters(), b.inertias[j].toDynamicParameters())
            and np.array_equal(a.jointPlacements[j].homogeneous, b.jointPlacements[j].homogeneous)
            for j in range(a.njoints)
        )
        and all(
            np.array_equal(getattr(a, f), getattr(b, f))
            for f in ("armature", "damping", "friction", "lowerPositionLimit", "upperPositionLimit")
        )
    )


def _verify_extension(
    text: str,
    doc: UrdfDocument,
    build: Callable[[str], pin.Model],
    standard: pin.Model,
    robot: Robot,
    extension: ModelExtension,
) -> None:
    """The written text: the standard part as without the extension, the extension exact."""
    source = str(doc.path)
    plain = build(text)
    if not _same_model(plain, standard):  # pragma: no cover - a dynid bug
        raise ModelError(f"{source}: the dynid extension changes the standard model; please report")
    final = parse_urdf(doc.encode(text), doc.path)
    stored = parse_urdf_extension(final)
    full = plain
    if stored is not None and stored.inertials:
        full = _reduced(full_urdf_model(final, stored), robot.locked)
    model_joints = (*robot.joint_names, *robot.locked)
    native = JointTerms.from_model(plain, robot.joint_names).value_of()
    check_round_trip(extension, stored, full, model_joints, native)


def _indent_of(text: str, offset: int) -> str:
    line_start = text.rfind("\n", 0, offset) + 1
    prefix = text[line_start:offset]
    return prefix if not prefix.strip() else ""


Edit = tuple[int, int, str]  # replace text[a:b] by s


class _Editor:
    """Text edits of one URDF, in the file's own newline and indentation style."""

    def __init__(self, urdf: UrdfDocument) -> None:
        self.urdf = urdf
        self.text = urdf.text
        self.index = {id(e): k for k, e in enumerate(urdf.elements)}
        self.newline = "\r\n" if "\r\n" in urdf.text else "\n"
        self.unit = self._indent_unit()

    def span(self, element: etree._Element) -> ElementSpan:
        return self.urdf.spans[self.index[id(element)]]

    def _indent_unit(self) -> str:
        spans = self.urdf.spans
        outer = _indent_of(self.text, spans[0].start)
        for span in spans[1:]:
            inner = _indent_of(self.text, span.start)
            if inner.startswith(outer) and len(inner) > len(outer):
                return inner[len(outer) :]
        return "  "

    def child_indent(self, element: etree._Element) -> str:
        kids = [e for e in element if isinstance(e.tag, str)]
        if kids:
            indent = _indent_of(self.text, self.span(kids[0]).start)
            if indent:
                return indent
        return _indent_of(self.text, self.span(element).start) + self.unit

    def insert_child(self, parent: etree._Element, snippet: str, first: bool) -> Edit:
        """Insert ``snippet`` (its later lines already indented) as a child of ``parent``."""
        span = self.span(parent)
        indent = self.child_indent(parent)
        nl = self.newline
        if span.end == span.head_end:  # <parent .../> becomes <parent ...> snippet </parent>
            head = re.sub(r"\s*/>$", ">", self.text[span.start : span.end])
            outer = _indent_of(self.text, span.start)
            return (span.start, span.end, f"{head}{nl}{indent}{snippet}{nl}{outer}</{span.name}>")
        kids = [e for e in parent if isinstance(e.tag, str)]
        at = span.head_end if first or not kids else self.span(kids[-1]).end
        return (at, at, f"{nl}{indent}{snippet}")

    def set_child(
        self,
        parent: etree._Element,
        tag: str,
        values: Mapping[str, Sequence[float]],
        tols: Mapping[str, float],
        first: bool = False,
    ) -> Edit:
        """Set attributes of ``parent``'s ``tag`` child, creating the child if it is absent."""
        el = parent.find(tag)
        if el is not None:
            span = self.span(el)
            head = self.text[span.start : span.head_end]
            return (span.start, span.head_end, _set_attrs(head, values, tols))
        attrs = " ".join(f'{k}="{_tokens(None, v)}"' for k, v in values.items())
        return self.insert_child(parent, f"<{tag} {attrs}/>", first)

    def inertial(
        self, link: etree._Element, values: Mapping[str, Sequence[float]], tols: Mapping[str, float]
    ) -> list[Edit]:
        """Edits writing ``values`` (xyz, value, ixx..izz) into ``link``'s ``<inertial>``."""
        inertial = link.find("inertial")
        inertia = {k: values[k] for k in INERTIA_KEYS}
        empty = inertial is not None and not any(isinstance(e.tag, str) for e in inertial)
        if inertial is None or empty:
            indent = self.child_indent(link)
            inner, nl = indent + self.unit, self.newline
            attrs = " ".join(f'{k}="{_tokens(None, v)}"' for k, v in inertia.items())
            snippet = (
                f"<inertial>{nl}"
                f'{inner}<origin xyz="{_tokens(None, values["xyz"])}" rpy="0 0 0"/>{nl}'
                f'{inner}<mass value="{_tokens(None, values["value"])}"/>{nl}'
                f"{inner}<inertia {attrs}/>{nl}"
                f"{indent}</inertial>"
            )
            if inertial is not None:  # empty
                span = self.span(inertial)
                return [(span.start, span.end, snippet)]
            return [self.insert_child(link, snippet, first=True)]
        edits = [
            self.set_child(inertial, "origin", {"xyz": values["xyz"]}, tols, first=True),
            self.set_child(inertial, "mass", {"value": values["value"]}, tols),
            self.set_child(inertial, "inertia", inertia, tols),
        ]
        # Several new children at one offset: join them, in this order.
        joined: dict[tuple[int, int], str] = {}
        for a, b, text in edits:
            joined[(a, b)] = joined.get((a, b), "") + text if a == b else text
        return [(a, b, text) for (a, b), text in joined.items()]

    def insert_after(self, element: etree._Element, snippet: str) -> Edit:
        """Insert ``snippet`` on a line of its own after ``element``, at its indentation."""
        span = self.span(element)
        indent = _indent_of(self.text, span.start)
        return (span.end, span.end, f"{self.newline}{indent}{snippet}")

    def add_attribute(self, element: etree._Element, attribute: str) -> Edit:
        """Add ``attribute`` (``name="value"``) at the end of ``element``'s start tag."""
        span = self.span(element)
        head = self.text[span.start : span.head_end]
        end = len(head.rstrip("/>").rstrip()) if head.endswith("/>") else len(head) - 1
        end = len(head[:end].rstrip())
        return (span.start, span.head_end, f"{head[:end]} {attribute}{head[end:]}")

    def replace(self, element: etree._Element, text: str) -> Edit:
        span = self.span(element)
        return (span.start, span.end, text)

    def apply(self, edits: list[Edit]) -> str:
        text = self.text
        for a, b, new in sorted(edits, key=lambda e: (e[0], e[1]), reverse=True):
            text = text[:a] + new + text[b:]
        return text


def _verify(
    text: str,
    urdf: UrdfDocument,
    build: Callable[[str], pin.Model],
    params: np.ndarray,
    skip: np.ndarray,
    table: Mapping[str, tuple[float | None, float | None]],
    names: Sequence[str],
) -> None:
    """Parse the new text with lxml and Pinocchio: it must hold exactly the identified values."""
    source = str(urdf.path)
    try:
        etree.fromstring(urdf.encode(text), etree.XMLParser(resolve_entities=False))
    except etree.XMLSyntaxError as err:  # pragma: no cover - a dynid bug, not a user error
        raise ModelError(f"{source}: the edited URDF is not well-formed ({err})") from err
    model = build(text)
    got = body_parameters(model)
    scale = np.maximum(np.max(np.abs(params[~skip]), axis=1, initial=1.0), 1.0)
    rel_err = np.max(np.abs(got[~skip] - params[~skip]), axis=1, initial=0.0) / scale
    if np.any(rel_err > 1e-9):  # pragma: no cover - a dynid bug, not a user error
        i = int(np.flatnonzero(~skip)[np.argmax(rel_err)])
        raise ModelError(
            f"{source}: the edited URDF does not reproduce body {names[i]} (relative error "
            f"{rel_err.max():.2g}); please report this"
        )
    for name, (viscous, coulomb) in table.items():
        v = model.joints[model.getJointId(name)].idx_v
        for want, have in ((viscous, model.damping[v]), (coulomb, model.friction[v])):
            if want is not None and abs(have - want) > 1e-12 * max(1.0, abs(want)):
                raise ModelError(  # pragma: no cover - a dynid bug
                    f"{source}: the edited URDF does not reproduce the friction of {name}"
                )


def write_identified_urdf(
    urdf_in: str | os.PathLike[str] | None,
    out: str | os.PathLike[str],
    robot: Robot,
    body_params: ArrayLike,
    *,
    friction: Friction | None = None,
    fixed_links: FixedLinks = "merge",
    allow_nonphysical: bool = False,
    protect: Sequence[str | os.PathLike[str]] = (),
    extension: ModelExtension | None = None,
) -> Path:
    r"""Write a copy of ``urdf_in`` whose links carry the identified inertial parameters.

    Args:
        urdf_in: the URDF the robot was loaded from (default: ``robot.model_path``). Only read.
        out: the identified URDF to write (atomically: a temporary file, then a rename).
        robot: the :class:`dynid.Robot` identified (its joints and ``locked`` joints).
        body_params: identified standard parameters, shape (nbodies, 10) or (10·nbodies,), body
            ``i`` = the body of ``robot.joint_names[i]``, columns
            ``[m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` [kg, kg·m, kg·m²] about the joint
            frame origin (``Inertia.toDynamicParameters()``). A row of NaN leaves that body as it
            is.
        friction: per joint (viscous [N·m·s/rad], Coulomb [N·m]) → ``<dynamics damping friction>``:
            an array (n, 2) in ``robot.joint_names`` order or a mapping joint → pair; NaN or None
            leaves that attribute as it is.
        fixed_links: ``"merge"`` or ``"keep"``: what happens to links fixed to an identified link
            (module docstring).
        allow_nonphysical: write an inertia about the centre of mass that is not positive
            semi-definite or violates the triangle inequality, or negative friction, instead of
            raising. A mass ≤ 0 is always refused: Pinocchio cannot read it back.
        protect: other input files (the logs) that ``out`` must not overwrite.
        extension: the full model, written as dynid's URDF extension beside the standard part
            (:mod:`dynid.model.extension`): ``<dynid:terms>`` on every joint of the robot,
            ``<dynid:inertial>`` on the link of each of its bodies. The input's own dynid
            elements are replaced (those of locked joints too). ``None``: none is written, and
            the input's are dropped (they would not describe the new standard part).

    Returns:
        The path written.

    Raises:
        ModelError: missing, malformed or truncated URDF; a robot that does not come from it;
            non-physical values (unless allowed); a full body that is not physical after
            subtracting the links the file fixes to it.
        InputError: ``out`` equal to an input; wrong shapes; NaN values.
    """
    if urdf_in is None:
        urdf_in = robot.model_path
        if urdf_in is None:
            raise InputError("the robot has no URDF file; pass urdf_in")
    check_not_input(out, [urdf_in, *protect])
    text, urdf = _render(
        urdf_in, robot, body_params, friction, fixed_links, allow_nonphysical, extension
    )
    out_path = Path(out)
    with atomic_path(out_path) as tmp:
        tmp.write_bytes(urdf.encode(text))
    return out_path
