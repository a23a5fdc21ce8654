r"""Write identified parameters into a copy of an MJCF model: inertials and joint drive terms.

Only what changes is touched, spliced into the original text (lxml locates the elements, see
:func:`dynid.model.mjcf_reader.read_mjcf`); comments, default classes, includes, assets, actuators,
attribute order and quoting, indentation and line endings stay as they were:

* the ``<inertial>`` of the body of each identified joint: ``mass``, ``pos`` (the centre of
  mass) and ``fullinertia`` (about the centre of mass, in the body frame), its ``diaginertia``
  and orientation (``quat``, ``euler``, ...) removed; a body without ``<inertial>`` (inertia
  from its geoms) gets one as its first child, which MuJoCo and Pinocchio then use instead of
  the geoms;
* the ``armature``, ``damping`` and ``frictionloss`` attributes of the joints, written on each
  ``<joint>`` itself so that they override what a default class gives;
* relative file references, when the output goes to another directory than the input: the
  ``file`` of ``<include>``\s and the ``<compiler>``'s ``meshdir``, ``texturedir`` and ``assetdir``
  (added when the model relies on its own directory), so that the copy finds the same files.

Parameters per body follow ``pinocchio.Inertia.toDynamicParameters()``: :math:`\pi = [m, mc_x,
mc_y, mc_z, I_{xx}, I_{xy}, I_{yy}, I_{xz}, I_{yz}, I_{zz}]` about the origin of the joint frame,
which is the MJCF body frame moved to the joint's ``pos``. Pinocchio lumps the bodies welded to
a moving body (no joint of their own) into its body, and ``load_robot(lock=...)`` lumps locked
subtrees too. By default (``welded="merge"``, as the URDF writer's ``fixed_links="merge"``) the
jointed body gets the whole identified body and the welded bodies that carried mass a zero
``<inertial>`` with a comment ``<!-- dynid: inertial merged into body ... -->``; with
``welded="keep"`` they keep their inertials and are subtracted. Locked subtrees always keep
theirs (the full model moves them) and are subtracted, which fails if the remainder is no rigid
body (a gripper heavier than the identified whole). Values equal to those of the input keep
its text.

The text is checked before it is written: Pinocchio reads it back with the identified bodies,
armatures, damping and frictionloss, and, when ``mujoco`` is installed, MuJoCo compiles it with
the same values and its ``mj_inverse`` (constraints, springs and gravity compensation off) equals
Pinocchio's inverse dynamics plus damping.
"""

from __future__ import annotations

import copy
import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal, Union

import numpy as np
import pinocchio as pin
from lxml import etree

from dynid._util.io import atomic_path, check_not_input, number_text
from dynid.dynamics.terms import JointTerms
from dynid.exceptions import InputError, ModelError
from dynid.model.extension import (
    ModelExtension,
    check_extension_joints,
    check_round_trip,
    full_mjcf_tree,
    mjcf_entries,
    mjcf_extension_elements,
    parse_mjcf_extension,
)
from dynid.model.mjcf_reader import (
    MjcfDocument,
    MjcfJoint,
    build_mjcf_model,
    number,
    parse_mjcf,
    read_mjcf,
)
from dynid.model.robot import Robot, robot_from_model
from dynid.model.urdf_reader import element_removal, parent_of
from dynid.model.urdf_writer import body_parameters, body_table

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["JointParameter", "Welded", "render_identified_mjcf", "write_identified_mjcf"]

#: A per-joint value to write: an array (n,) in the robot's joint order (NaN leaves a joint as
#: it is) or a mapping joint → value (None leaves it).
JointParameter = Union["ArrayLike", Mapping[str, float | None]]

#: What happens to the bodies welded to an identified body (see the module docstring).
Welded = Literal["merge", "keep"]

#: Joint attributes written, with what they are for messages.
_JOINT_ATTRS = {
    "armature": "armature [kg·m²]",
    "damping": "damping [N·m·s/rad]",
    "frictionloss": "frictionloss [N·m]",
}

_ORIENTATIONS = ("quat", "axisangle", "euler", "xyaxes", "zaxis")

#: Asset elements whose relative ``file`` attributes MuJoCo looks for in meshdir / texturedir.
_MESH_FILES = {"mesh": ("file",), "hfield": ("file",), "skin": ("file",)}
_TEXTURE_FILES = {
    "texture": ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback")
}

Edit = tuple[int, int, str]  # replace text[a:b] by s


# --------------------------------------------------------------------------------------------
# Text edits.

_ATTR = re.compile(r"""(\s+)([^\s=/>]+)(\s*=\s*)("([^"]*)"|'([^']*)')""")


def _nums(values: Iterable[float]) -> str:
    return " ".join(number_text(v) for v in values)


def _edit_tag(
    tag: str,
    values: Mapping[str, str],
    remove: Sequence[str] = (),
    rename: Mapping[str, str] | None = None,
) -> str:
    """Start tag ``tag`` with ``values`` set and ``remove`` dropped.

    An attribute to set that is absent takes the place of the attribute ``rename[name]`` if
    that one is there (``fullinertia`` where ``diaginertia`` was), else goes after the last one.
    """
    rename = rename or {}
    found = {m.group(2): m for m in _ATTR.finditer(tag)}
    edits: list[Edit] = []
    added = []
    replaced = set()
    for name, value in values.items():
        m = found.get(name)
        if m is None and rename.get(name) in found:
            old = found[rename[name]]
            replaced.add(rename[name])
            quote = old.group(4)[0]
            edits.append((old.start(2), old.end(), f"{name}{old.group(3)}{quote}{value}{quote}"))
        elif m is None:
            added.append(f' {name}="{value}"')
        else:
            group = 5 if m.group(5) is not None else 6
            edits.append((m.start(group), m.end(group), value))
    for name in remove:
        if name in found and name not in replaced and name not in values:
            m = found[name]
            edits.append((m.start(), m.end(), ""))
    if added:
        last = max((m.end() for m in found.values()), default=None)
        if last is None:
            last = re.match(r"<[^\s/>]+", tag).end()  # type: ignore[union-attr]
        edits.append((last, last, "".join(added)))
    for a, b, s in sorted(edits, reverse=True):
        tag = tag[:a] + s + tag[b:]
    return tag


def _indent_of(text: str, offset: int) -> str:
    line_start = text.rfind("\n", 0, offset) + 1
    prefix = text[line_start:offset]
    return prefix if not prefix.strip() else ""


class _Editor:
    """Text edits of one MJCF file, in the file's own newline and indentation style."""

    def __init__(self, doc: MjcfDocument) -> None:
        self.doc = doc
        self.text = doc.text
        self.newline = "\r\n" if "\r\n" in doc.text else "\n"

    def set_attrs(
        self,
        element: etree._Element,
        values: Mapping[str, str],
        remove: Sequence[str] = (),
        rename: Mapping[str, str] | None = None,
    ) -> Edit:
        span = self.doc.span(element)
        head = self.text[span.start : span.head_end]
        return (span.start, span.head_end, _edit_tag(head, values, remove, rename))

    def insert_first_child(self, parent: etree._Element, snippet: str) -> Edit:
        span = self.doc.span(parent)
        kids = [e for e in parent if isinstance(e.tag, str)]
        indent = _indent_of(self.text, self.doc.span(kids[0]).start) if kids else ""
        if not indent:
            indent = _indent_of(self.text, span.start) + "  "
        return (span.head_end, span.head_end, f"{self.newline}{indent}{snippet}")

    def append_children(self, parent: etree._Element, snippets: Sequence[str]) -> Edit:
        """Insert ``snippets``, one a line, after the last child of ``parent`` (not ``<x/>``)."""
        span = self.doc.span(parent)
        kids = [e for e in parent if isinstance(e.tag, str)]
        indent = _indent_of(self.text, self.doc.span(kids[0]).start) if kids else ""
        if not indent:
            indent = _indent_of(self.text, span.start) + "  "
        at = self.doc.span(kids[-1]).end if kids else span.head_end
        return (at, at, "".join(f"{self.newline}{indent}{s}" for s in snippets))

    def apply(self, edits: list[Edit]) -> str:
        text = self.text
        for a, b, new in sorted(edits, key=lambda e: (e[0], e[1]), reverse=True):
            text = text[:a] + new + text[b:]
        return text


# --------------------------------------------------------------------------------------------
# Inputs.


def _joint_table(
    values: JointParameter | None, names: Sequence[str], what: str
) -> dict[str, float]:
    """{joint: value} of the joints to write (NaN and None left out)."""
    if values is None:
        return {}
    if isinstance(values, Mapping):
        unknown = [k for k in values if k not in names]
        if unknown:
            raise InputError(
                f"{what} given for unknown joints {', '.join(unknown)} (robot joints: "
                f"{', '.join(names)})",
                joint=unknown[0],
            )
        pairs = [(k, v) for k, v in values.items() if v is not None]
    else:
        arr = np.asarray(values, dtype=float)
        if arr.shape != (len(names),):
            raise InputError(
                f"{what} must have shape ({len(names)},) (one value per joint, in the order "
                f"{', '.join(names)}) or be a mapping joint -> value, not {arr.shape}"
            )
        pairs = list(zip(names, arr.tolist(), strict=True))
    table = {}
    for name, v in pairs:
        v = float(v)
        if math.isnan(v):
            continue
        if not math.isfinite(v) or v < 0:
            raise InputError(
                f"joint {name}: {_JOINT_ATTRS[what]} {v:g} must be a non-negative finite number",
                joint=name,
            )
        table[name] = v
    return table


# --------------------------------------------------------------------------------------------
# Inertia algebra.


def _about_com(pi: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    r"""π about a frame's origin → (m, c, :math:`I_C = I_O - m(\|c\|^2 E - c c^\top)`)."""
    m = float(pi[0])
    c = np.asarray(pi[1:4], dtype=float) / m
    ixx, ixy, iyy, ixz, iyz, izz = pi[4:10]
    inertia_o = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)
    return m, c, inertia_o - m * (float(c @ c) * np.eye(3) - np.outer(c, c))


def _inertial_values(
    pi_joint: np.ndarray, body_in_joint: pin.SE3, where: str, hint: str
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], centre of mass [m] and inertia about it [kg·m²] in the MJCF body frame.

    Raises:
        ModelError: a mass ≤ 0 or an inertia that no rigid body has (MuJoCo refuses both).
    """
    if not pi_joint[0] > 0:
        raise ModelError(
            f"{where}: mass {pi_joint[0]:.6g} kg is not positive{hint}; MuJoCo cannot hold it"
        )
    m, c, inertia_c = _about_com(pi_joint)
    rot = np.asarray(body_in_joint.rotation)
    pos = np.asarray(body_in_joint.translation)
    com = rot.T @ (c - pos)
    frame = rot.T @ inertia_c @ rot
    scale = max(float(np.max(np.abs(pi_joint[4:]))), m * float(c @ c), 1e-300)
    frame[np.abs(frame) < 1e-13 * scale] = 0.0  # rounding of the difference I_O - m(...)
    frame = 0.5 * (frame + frame.T)
    eig = np.linalg.eigvalsh(frame)
    tol = 1e-10 * scale
    if eig[0] < -tol or eig[0] + eig[1] < eig[2] - tol:
        moments = ", ".join(f"{e:.4g}" for e in eig)
        raise ModelError(
            f"{where}: principal moments of inertia {moments} kg·m² are not those of a rigid "
            f"body (non-negative, each at most the sum of the others){hint}; MuJoCo refuses them"
        )
    return m, com, frame


def _full_inertia(inertia: np.ndarray) -> list[float]:
    """MJCF ``fullinertia`` order: Ixx Iyy Izz Ixy Ixz Iyz."""
    return [
        inertia[0, 0],
        inertia[1, 1],
        inertia[2, 2],
        inertia[0, 1],
        inertia[0, 2],
        inertia[1, 2],
    ]


_REFERENCE = {"mass": "1", "pos": "0 0 0", "diaginertia": "1 1 1"}
_ZERO = {"mass": "0", "pos": "0 0 0", "diaginertia": "0 0 0"}


def _set_inertial(body: etree._Element, values: Mapping[str, str]) -> None:
    """Give ``body`` (of a scratch tree) exactly this ``<inertial>``."""
    for old in body.findall("inertial"):
        body.remove(old)
    body.insert(0, etree.Element("inertial", dict(values)))


def _welded(body: etree._Element) -> list[etree._Element]:
    """Bodies below ``body`` reached without crossing a joint: Pinocchio lumps them into it."""
    out, todo = [], [body]
    while todo:
        for child in todo.pop():
            if child.tag == "body" and not any(c.tag in ("joint", "freejoint") for c in child):
                out.append(child)
                todo.append(child)
    return out


def _has_mass(doc: MjcfDocument, body: etree._Element) -> bool:
    """Whether a body carries mass or inertia: its ``<inertial>``, else any geom of mass."""
    inertial = body.find("inertial")
    if inertial is not None:
        numbers = " ".join(
            inertial.get(k, "0") for k in ("mass", "diaginertia", "fullinertia")
        ).split()
        return any(v != "0" and number(v, 0.0, str(doc.path), "inertial") != 0 for v in numbers)
    return any(doc.attribute(g, "mass") not in ("0", "0.0") for g in body.iter("geom"))


def _label(body: etree._Element) -> str:
    return body.get("name") or f"on line {body.sourceline}"


def _reduced(model: pin.Model, lock: Mapping[str, float]) -> pin.Model:
    return robot_from_model(model, lock=lock).model


def _body_placement(model: pin.Model, joint_id: int) -> pin.SE3:
    """Placement of the MJCF body of joint ``joint_id`` in its joint frame (its BODY frame)."""
    for frame in model.frames:
        if frame.parentJoint == joint_id and frame.type == pin.FrameType.BODY:
            return frame.placement
    raise ModelError(f"no body frame for joint {model.names[joint_id]}")  # pragma: no cover


# --------------------------------------------------------------------------------------------
# Paths.


def _rebase_edits(doc: MjcfDocument, out_dir: Path, editor: _Editor) -> list[Edit]:
    """Edits keeping relative file references valid from ``out_dir`` (module docstring)."""
    src = doc.path.parent.resolve()
    dst = out_dir.resolve()
    if src == dst:
        return []

    def rel(value: str) -> str:
        return Path(os.path.relpath(src / value, dst)).as_posix()

    edits = []
    compilers = [e for e in doc.elements if e.tag == "compiler"]
    outside = [c for c in doc.expanded.iter("compiler") if doc.original(c) is None and c.attrib]
    if any(
        not os.path.isabs(c.get(a, "/"))
        for c in outside
        for a in ("meshdir", "texturedir", "assetdir")
    ):
        raise ModelError(
            f"{doc.path}: an included file sets relative asset directories; write the "
            f"identified model into {src} (next to its input)",
            file=str(doc.path),
        )
    for el in doc.elements:
        if el.tag == "include" and (file := el.get("file")) and not os.path.isabs(file):
            edits.append(editor.set_attrs(el, {"file": rel(file)}))

    def uses(kinds: Mapping[str, Sequence[str]]) -> bool:
        return any(
            (value := el.get(attr)) and not os.path.isabs(value)
            for tag, attrs in kinds.items()
            for el in doc.expanded.iter(tag)
            for attr in attrs
        )

    needed: dict[str, str] = {}
    given = {a for c in doc.expanded.iter("compiler") for a in c.attrib}
    for attr, kinds in (("meshdir", _MESH_FILES), ("texturedir", _TEXTURE_FILES)):
        if attr not in given and "assetdir" not in given and uses(kinds):
            needed[attr] = rel(".")
    for comp in compilers:
        values = {
            a: rel(value)
            for a in ("meshdir", "texturedir", "assetdir")
            if (value := comp.get(a)) is not None and not os.path.isabs(value)
        }
        if comp is compilers[0]:
            values.update(needed)
            needed = {}
        if values:
            edits.append(editor.set_attrs(comp, values))
    if needed:
        attrs = " ".join(f'{k}="{v}"' for k, v in needed.items())
        edits.append(editor.insert_first_child(doc.tree.getroot(), f"<compiler {attrs}/>"))
    return edits


# --------------------------------------------------------------------------------------------
# Rendering.


def render_identified_mjcf(
    mjcf_in: str | os.PathLike[str] | None,
    robot: Robot,
    body_params: ArrayLike,
    *,
    armature: JointParameter | None = None,
    damping: JointParameter | None = None,
    frictionloss: JointParameter | None = None,
    welded: Welded = "merge",
    out_dir: str | os.PathLike[str] | None = None,
    extension: ModelExtension | None = None,
) -> str:
    """The text of the identified MJCF (see :func:`write_identified_mjcf`); nothing is written.

    Args:
        mjcf_in: the MJCF file the robot was loaded from (default: ``robot.model_path``).
        robot: the :class:`dynid.Robot` identified.
        body_params: identified standard parameters (nbodies, 10), as for
            :func:`write_identified_mjcf`.
        armature: rotor inertia per joint [kg·m²].
        damping: viscous friction per joint [N·m·s/rad].
        frictionloss: Coulomb friction per joint [N·m].
        welded: ``"merge"`` or ``"keep"`` (see :func:`write_identified_mjcf`).
        out_dir: the directory the text is meant for (relative paths are rebased to it;
            default: that of the input).
        extension: the full model, as for :func:`write_identified_mjcf`.
    """
    path = _input_path(mjcf_in, robot)
    doc = _without_extension(read_mjcf(path))
    directory = Path(out_dir) if out_dir is not None else path.parent
    text, model = _render(
        doc,
        robot,
        body_params,
        {"armature": armature, "damping": damping, "frictionloss": frictionloss},
        directory,
        welded,
    )
    if extension is not None:
        text = _extend(doc, text, directory, robot, extension, model)
    return text


def _without_extension(doc: MjcfDocument) -> MjcfDocument:
    """The document without its dynid ``<custom>`` entries (a ``<custom>`` left empty goes).

    Raises:
        ModelError: a dynid entry in an included file (only the main file is edited).
    """
    entries = mjcf_extension_elements(doc)
    if not entries:
        return doc
    gone: list[etree._Element] = []
    for entry in entries:
        el = doc.original(entry)
        if el is None:
            raise ModelError(
                f"{doc.path}: <{entry.tag} name={entry.get('name')!r}> is in an included file; "
                "remove it there to write an identified model",
                file=str(doc.path),
            )
        gone.append(el)
    drop = []
    for custom in {id(parent_of(el)): parent_of(el) for el in gone}.values():
        kids = [e for e in custom if isinstance(e.tag, str)]
        if all(any(k is g for g in gone) for k in kids):
            drop.append(custom)
        else:
            drop.extend(k for k in kids if any(k is g for g in gone))
    text = _Editor(doc).apply([element_removal(doc.text, doc.span(el)) for el in drop])
    return parse_mjcf(doc.encode(text), doc.path)


def _own_inertials(
    doc: MjcfDocument, robot: Robot, extension: ModelExtension, bodies: Sequence[str]
) -> dict[str, np.ndarray]:
    """Each full body of ``extension`` as its MJCF body's own inertial, about the body frame.

    The body minus what the document lumps into it besides the MJCF body (welded bodies,
    locked subtrees), from the joint frame to the body frame.
    """
    source = str(doc.path)
    lock, names = dict(robot.locked), tuple(robot.joint_names)
    joints = {j.name: j for j in doc.joints}
    variant = copy.deepcopy(doc.expanded)
    twin = {
        id(a): b
        for a, b in zip(doc.expanded.iter(), variant.iter(), strict=True)
        if isinstance(a.tag, str)
    }
    for body in extension.inertials:
        _set_inertial(twin[id(joints[names[bodies.index(body)]].body)], _REFERENCE)
    others = body_parameters(_reduced(build_mjcf_model(doc, variant), lock))
    full = build_mjcf_model(doc)
    ref_inertia = pin.Inertia(1.0, np.zeros(3), np.eye(3))
    own = {}
    for body, pi in extension.inertials.items():
        i = bodies.index(body)
        placement = _body_placement(full, full.getJointId(names[i]))
        rest = others[i] - np.asarray(placement.act(ref_inertia).toDynamicParameters())
        hint = (
            "" if np.allclose(rest, 0.0, atol=1e-12) else " after subtracting what is welded to it"
        )
        where = f"{source}: body {body} (body of joint {names[i]}), full model"
        mass, com, inertia = _inertial_values(np.asarray(pi) - rest, placement, where, hint)
        own[body] = np.asarray(pin.Inertia(mass, com, inertia).toDynamicParameters())
    return own


def _extend(
    doc: MjcfDocument,
    text: str,
    out_dir: Path,
    robot: Robot,
    extension: ModelExtension,
    standard: pin.Model,
) -> str:
    """``text`` (the standard part, for ``out_dir``) with the dynid ``<custom>`` entries."""
    new = parse_mjcf(doc.encode(text), out_dir / doc.path.name)
    names = tuple(robot.joint_names)
    joints = {j.name: j for j in new.joints}
    bodies = [joints[n].body.get("name") or "" for n in names]
    check_extension_joints(extension, names, bodies)
    native = JointTerms.from_model(standard, names).value_of()
    entries = mjcf_entries(extension, _own_inertials(new, robot, extension, bodies), native)
    editor = _Editor(new)
    root = new.tree.getroot()
    custom = next((e for e in root if e.tag == "custom"), None)
    if custom is not None and new.span(custom).end != new.span(custom).head_end:
        edit = editor.append_children(custom, entries)
    else:
        kids = [e for e in root if isinstance(e.tag, str)]
        indent = _indent_of(new.text, new.span(kids[0]).start) if kids else "  "
        nl = editor.newline
        block = (
            f"<custom>{''.join(f'{nl}{indent}{indent}{e}' for e in entries)}{nl}{indent}</custom>"
        )
        if custom is not None:  # <custom/>
            edit = (new.span(custom).start, new.span(custom).end, block)
        else:
            edit = editor.append_children(root, [block])
    out = editor.apply([edit])
    _verify_extension(out, new, robot, extension, standard)
    return out


def _verify_extension(
    text: str,
    doc: MjcfDocument,
    robot: Robot,
    extension: ModelExtension,
    standard: pin.Model,
) -> None:
    """The written text: the standard part as without the extension, the extension exact."""
    final = parse_mjcf(doc.encode(text), doc.path)
    full_unlocked = build_mjcf_model(final)
    plain = _reduced(full_unlocked, robot.locked)
    same = all(
        np.array_equal(getattr(plain, f), getattr(standard, f))
        for f in ("armature", "damping", "friction")
    ) and np.array_equal(body_parameters(plain), body_parameters(standard))
    if not same:  # pragma: no cover - a dynid bug
        raise ModelError(
            f"{doc.path}: the dynid extension changes the standard model; please report"
        )
    stored = parse_mjcf_extension(final)
    full = plain
    if stored is not None and stored.inertials:
        full = _reduced(build_mjcf_model(final, full_mjcf_tree(final, stored)), robot.locked)
    model_joints = [j.name for j in final.joints]
    native = JointTerms.from_model(plain, robot.joint_names).value_of()
    check_round_trip(extension, stored, full, model_joints, native)


def _input_path(mjcf_in: str | os.PathLike[str] | None, robot: Robot) -> Path:
    if mjcf_in is None:
        if robot.model_path is None:
            raise InputError("the robot has no model file; pass mjcf_in")
        return Path(robot.model_path)
    return Path(mjcf_in)


def _render(
    doc: MjcfDocument,
    robot: Robot,
    body_params: ArrayLike,
    joint_values: Mapping[str, JointParameter | None],
    out_dir: Path,
    welded: Welded,
) -> tuple[str, pin.Model]:
    """(text, Pinocchio's reduced model of it)."""
    if welded not in ("merge", "keep"):
        raise InputError(f"welded must be 'merge' or 'keep', not {welded!r}")
    lock = dict(robot.locked)
    names = tuple(robot.joint_names)
    params, skip = body_table(body_params, names)
    tables = {attr: _joint_table(v, names, attr) for attr, v in joint_values.items()}
    full = build_mjcf_model(doc)
    model = _reduced(full, lock)
    _check_writable(doc, model, names, lock, skip)
    joints = {j.name: j for j in doc.joints}
    current = body_parameters(model)
    rewritten = [
        i
        for i in range(len(names))
        if not skip[i]
        and not np.allclose(
            params[i], current[i], rtol=1e-12, atol=1e-12 * np.max(np.abs(params[i]))
        )
    ]  # the others are the file's own values: keep their text
    merged = {
        names[i]: [b for b in _welded(joints[names[i]].body) if _has_mass(doc, b)]
        for i in rewritten
    }
    if welded == "keep":
        merged = {}
    others = _lumped(doc, joints, [names[i] for i in rewritten], merged, lock)
    bounds = _compiler_bounds(doc)
    editor = _Editor(doc)
    edits: list[Edit] = []
    for i in rewritten:
        name = names[i]
        body = _BodyWrite(joints[name], params[i], others[i], merged.get(name, []))
        edits.extend(_inertial_edits(doc, editor, full, body, welded, bounds))
    edits.extend(_joint_edits(doc, editor, full, tables, joints))
    edits.extend(_rebase_edits(doc, out_dir, editor))
    text = editor.apply(edits)
    written = _verify(text, doc, out_dir, lock, params, skip, tables, names)
    return text, written


def _check_writable(
    doc: MjcfDocument,
    model: pin.Model,
    names: Sequence[str],
    lock: Mapping[str, float],
    skip: np.ndarray,
) -> None:
    """Raise ModelError unless the document is the robot's and MuJoCo reads its inertials."""
    source = str(doc.path)
    model_names = tuple(model.names[i] for i in range(1, model.njoints))
    if model_names != tuple(names):
        raise ModelError(
            f"{source}: the robot's joints ({', '.join(names)}) are not those of this MJCF with "
            f"lock={lock} ({', '.join(model_names)}); pass the file the robot was loaded from",
            file=source,
        )
    if not np.all(skip) and doc.compiler("inertiafromgeom") == "true":
        raise ModelError(
            f'{source}: <compiler inertiafromgeom="true"> makes MuJoCo ignore every <inertial>; '
            "remove it (bodies without <inertial> still take theirs from their geoms)",
            file=source,
        )


def _original(doc: MjcfDocument, element: etree._Element, what: str) -> etree._Element:
    """The element of the main file's text that ``element`` (of the expanded tree) comes from."""
    el = doc.original(element)
    if el is None:
        source = str(doc.path)
        raise ModelError(
            f"{source}: {what} is defined in an included file; load the robot from that "
            "file to write its identified model",
            file=source,
        )
    return el


def _lumped(
    doc: MjcfDocument,
    joints: Mapping[str, MjcfJoint],
    rewritten: Sequence[str],
    merged: Mapping[str, Sequence[etree._Element]],
    lock: Mapping[str, float],
) -> np.ndarray:
    """What else each joint's body holds (welded bodies kept, locked subtrees), (n, 10).

    The model with the rewritten bodies' inertials set to a known reference and the merged ones
    to zero; the reference is subtracted by :func:`_inertial_edits`.
    """
    variant = copy.deepcopy(doc.expanded)
    twin = {
        id(a): b
        for a, b in zip(doc.expanded.iter(), variant.iter(), strict=True)
        if isinstance(a.tag, str)
    }
    for name in rewritten:
        _set_inertial(twin[id(joints[name].body)], _REFERENCE)
        for body in merged.get(name, []):
            _set_inertial(twin[id(body)], _ZERO)
    return body_parameters(_reduced(build_mjcf_model(doc, variant), lock))


@dataclass(frozen=True)
class _BodyWrite:
    """One joint's body to rewrite: its identified parameters and what else it holds."""

    joint: MjcfJoint
    params: np.ndarray  # identified body about the joint frame (10,)
    others: np.ndarray  # :func:`_lumped`'s row, the reference inertial included (10,)
    merged: Sequence[etree._Element]  # welded bodies whose inertials move into it


def _inertial_edits(
    doc: MjcfDocument,
    editor: _Editor,
    full: pin.Model,
    body: _BodyWrite,
    welded: Welded,
    bounds: tuple[float, float],
) -> list[Edit]:
    """The edits that give one body its identified ``<inertial>`` (and zero the merged ones)."""
    source = str(doc.path)
    name = body.joint.name
    placement = _body_placement(full, full.getJointId(name))
    ref_inertia = pin.Inertia(1.0, np.zeros(3), np.eye(3))
    others = body.others - np.asarray(placement.act(ref_inertia).toDynamicParameters())
    label = _label(body.joint.body)
    where = f"{source}: body {label} (body of joint {name})"
    hint = ""
    if not np.allclose(others, 0.0, atol=1e-12):
        hint = (
            " after subtracting the bodies locked to it, which keep their inertials"
            if welded == "merge"
            else " after subtracting the bodies welded or locked to it, which keep their "
            "inertials (welded='merge' puts the welded ones on it)"
        )
    mass, com, inertia = _inertial_values(body.params - others, placement, where, hint)
    smallest = float(np.min(np.linalg.eigvalsh(inertia)))
    for value, bound, what, attr in (
        (mass, bounds[0], "mass", "boundmass"),
        (smallest, bounds[1], "smallest principal moment of inertia", "boundinertia"),
    ):
        if value < bound:
            raise ModelError(
                f"{where}: identified {what} {value:.6g} is below <compiler {attr}="
                f'"{bound:g}">, which would raise it; remove {attr} from <compiler>',
                file=source,
            )
    values = {
        "mass": number_text(mass),
        "pos": _nums(com),
        "fullinertia": _nums(_full_inertia(inertia)),
    }
    edits: list[Edit] = []
    element = _original(doc, body.joint.body, f"body {label}")
    inertial = element.find("inertial")
    if inertial is None:
        attrs = " ".join(f'{k}="{v}"' for k, v in values.items())
        edits.append(editor.insert_first_child(element, f"<inertial {attrs}/>"))
    else:
        remove = ("diaginertia", *_ORIENTATIONS)
        rename = {"fullinertia": "diaginertia"}
        edits.append(editor.set_attrs(inertial, values, remove, rename))
    note = f"<!-- dynid: inertial merged into body {label} -->"
    for welded_body in body.merged:
        child = _original(doc, welded_body, f"body {_label(welded_body)}")
        inertial = child.find("inertial")
        if inertial is None:
            attrs = " ".join(f'{k}="{v}"' for k, v in _ZERO.items())
            edits.append(editor.insert_first_child(child, f"<inertial {attrs}/> {note}"))
        else:
            remove = ("fullinertia", *_ORIENTATIONS)
            edits.append(editor.set_attrs(inertial, _ZERO, remove, {"diaginertia": "fullinertia"}))
            end = doc.span(inertial).end
            edits.append((end, end, f" {note}"))
    return edits


def _compiler_bounds(doc: MjcfDocument) -> tuple[float, float]:
    """``<compiler boundmass boundinertia>`` [kg], [kg·m²]: MuJoCo raises smaller values to them."""
    source = str(doc.path)
    return (
        number(doc.compiler("boundmass"), 0.0, f"{source}: <compiler>", "boundmass"),
        number(doc.compiler("boundinertia"), 0.0, f"{source}: <compiler>", "boundinertia"),
    )


def _joint_edits(
    doc: MjcfDocument,
    editor: _Editor,
    full: pin.Model,
    tables: Mapping[str, Mapping[str, float]],
    joints: Mapping[str, MjcfJoint],
) -> list[Edit]:
    """The edits of the joint attributes whose identified value differs from the file's."""
    effective = {
        "armature": np.asarray(full.armature),
        "damping": np.asarray(full.damping),
        "frictionloss": np.asarray(full.friction),
    }
    per_joint: dict[str, dict[str, str]] = {}
    for attr, table in tables.items():
        for name, value in table.items():
            v = full.joints[full.getJointId(name)].idx_v
            if abs(effective[attr][v] - value) <= 1e-12 * max(1.0, abs(value)):
                continue
            per_joint.setdefault(name, {})[attr] = number_text(value)
    return [
        editor.set_attrs(_original(doc, joints[name].element, f"joint {name}"), values)
        for name, values in per_joint.items()
    ]


def _verify(
    text: str,
    doc: MjcfDocument,
    out_dir: Path,
    lock: Mapping[str, float],
    params: np.ndarray,
    skip: np.ndarray,
    tables: Mapping[str, Mapping[str, float]],
    names: Sequence[str],
) -> pin.Model:
    """Read the new text with Pinocchio: it must hold exactly the identified values."""
    source = str(doc.path)
    new = parse_mjcf(doc.encode(text), out_dir / doc.path.name)
    model = _reduced(build_mjcf_model(new), lock)
    got = body_parameters(model)
    scale = np.maximum(np.max(np.abs(params[~skip]), axis=1, initial=1.0), 1.0)
    err = np.max(np.abs(got[~skip] - params[~skip]), axis=1, initial=0.0) / scale
    if np.any(err > 1e-9):  # pragma: no cover - a dynid bug, not a user error
        i = int(np.flatnonzero(~skip)[np.argmax(err)])
        raise ModelError(
            f"{source}: the edited MJCF does not reproduce body {names[i]} (relative error "
            f"{err.max():.2g}); please report this"
        )
    fields = {"armature": model.armature, "damping": model.damping, "frictionloss": model.friction}
    for attr, table in tables.items():
        for name, want in table.items():
            have = fields[attr][model.joints[model.getJointId(name)].idx_v]
            if abs(have - want) > 1e-12 * max(1.0, abs(want)):  # pragma: no cover - a dynid bug
                raise ModelError(f"{source}: the edited MJCF does not reproduce {attr} of {name}")
    return model


# --------------------------------------------------------------------------------------------
# MuJoCo's reading.


def _check_with_mujoco(
    written: Path,
    source: Path,
    out: Path,
    model: pin.Model,
    lock: Mapping[str, float],
    names: Sequence[str],
) -> None:
    """Compile the written file with MuJoCo (if installed); its dynamics must be Pinocchio's.

    Skipped when MuJoCo cannot compile the input either (mesh files it cannot find, say).

    Raises:
        ModelError: MuJoCo refuses the written file although it reads the input, or computes
            other joint torques than Pinocchio (a construct the two read differently).
    """
    try:
        import mujoco
    except ImportError:
        return

    try:
        mj = mujoco.MjModel.from_xml_path(str(written))
    except ValueError as err:
        try:
            mujoco.MjModel.from_xml_path(str(source))
        except ValueError:
            return
        first = str(err).strip().splitlines()[0]
        raise ModelError(
            f"{out}: MuJoCo cannot read the identified model ({first})", file=str(out)
        ) from err
    mj.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    mj.jnt_stiffness[:] = 0.0
    mj.body_gravcomp[:] = 0.0
    mj.tendon_stiffness[:] = 0.0
    mj.tendon_damping[:] = 0.0
    mj.opt.density = 0.0
    mj.opt.viscosity = 0.0
    data = mujoco.MjData(mj)
    qadr = [int(mj.joint(n).qposadr[0]) for n in names]
    vadr = [int(mj.joint(n).dofadr[0]) for n in names]
    for attr, ours in (
        ("dof_armature", model.armature),
        ("dof_damping", model.damping),
        ("dof_frictionloss", model.friction),
    ):
        theirs = getattr(mj, attr)[vadr]
        if not np.allclose(theirs, ours, rtol=1e-12, atol=1e-15):
            raise ModelError(
                f"{out}: MuJoCo reads {attr[4:]} {theirs} where Pinocchio reads {np.asarray(ours)}"
                "; please report this",
                file=str(out),
            )
    pdata = model.createData()
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, v, a = rng.uniform(-1.0, 1.0, (3, len(names)))
        data.qpos[:] = mj.qpos0
        data.qvel[:] = 0.0
        data.qacc[:] = 0.0
        for joint, value in lock.items():
            data.qpos[int(mj.joint(joint).qposadr[0])] = value
        data.qpos[qadr], data.qvel[vadr], data.qacc[vadr] = q, v, a
        mujoco.mj_inverse(mj, data)
        tau = pin.rnea(model, pdata, q, v, a) + np.asarray(model.damping) * v
        gap = float(np.max(np.abs(data.qfrc_inverse[vadr] - tau)))
        if gap > 1e-8 * max(1.0, float(np.max(np.abs(tau)))):
            j = int(np.argmax(np.abs(data.qfrc_inverse[vadr] - tau)))
            raise ModelError(
                f"{out}: MuJoCo and Pinocchio read the identified model differently (torque of "
                f"{names[j]} differs by {gap:.3g}); the model uses a construct dynid does not "
                "check, please report it",
                file=str(out),
            )


def write_identified_mjcf(
    mjcf_in: str | os.PathLike[str] | None,
    out: str | os.PathLike[str],
    robot: Robot,
    body_params: ArrayLike,
    *,
    armature: JointParameter | None = None,
    damping: JointParameter | None = None,
    frictionloss: JointParameter | None = None,
    welded: Welded = "merge",
    protect: Sequence[str | os.PathLike[str]] = (),
    extension: ModelExtension | None = None,
) -> Path:
    r"""Write a copy of ``mjcf_in`` whose bodies and joints carry the identified parameters.

    Args:
        mjcf_in: the MJCF file the robot was loaded from (default: ``robot.model_path``). Only
            read, as are the files it includes.
        out: the identified MJCF to write (atomically: a temporary file, then a rename).
        robot: the :class:`dynid.Robot` identified (its joints and ``locked`` joints).
        body_params: identified standard parameters, shape (nbodies, 10) or (10·nbodies,), body
            ``i`` = the body of ``robot.joint_names[i]``, columns
            ``[m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` [kg, kg·m, kg·m²] about the joint
            frame origin (``Inertia.toDynamicParameters()``). A row of NaN leaves that body as it
            is.
        armature: rotor inertia per joint [kg·m²] (``armature``): an array (n,) in
            ``robot.joint_names`` order (NaN leaves a joint as it is) or a mapping joint → value.
        damping: viscous friction per joint [N·m·s/rad] (``damping``), given the same way.
        frictionloss: Coulomb friction per joint [N·m] (``frictionloss``, which MuJoCo applies as
            a stick–slip constraint, not as dynid's smooth tanh), given the same way.
        welded: what becomes of the bodies welded to an identified body (no joint between
            them; Pinocchio lumps them into it): ``"merge"`` (default) puts the whole identified
            body on the jointed one and gives the welded ones a zero ``<inertial>`` (with a
            comment); ``"keep"`` leaves them as they are and subtracts them (fails if the
            remainder is no rigid body).
        protect: other input files (the logs) that ``out`` must not overwrite.
        extension: the full model, written as dynid's ``<custom>`` entries
            (:mod:`dynid.model.extension`): the terms of every joint of the robot, the own
            inertial of the MJCF body of each of its bodies. The input's own dynid entries are
            replaced (those of locked joints too). ``None``: none is written, and the input's
            are dropped (they would not describe the new standard part).

    Returns:
        The path written.

    Raises:
        ModelError: missing or malformed MJCF, a robot that does not come from it, bodies or
            joints (or dynid entries) defined in an included file, a body whose identified
            inertia (standard or full) is no rigid body (after subtracting what stays welded or
            locked to it), a written model that MuJoCo refuses or reads differently from
            Pinocchio.
        InputError: ``out`` equal to an input; wrong shapes; NaN, infinite or negative values.
    """
    path = _input_path(mjcf_in, robot)
    doc = _without_extension(read_mjcf(path))
    out_path = Path(out)
    check_not_input(out_path, [path, *doc.includes, *protect])
    joint_values = {"armature": armature, "damping": damping, "frictionloss": frictionloss}
    out_dir = out_path.parent if str(out_path.parent) else Path(".")
    text, model = _render(doc, robot, body_params, joint_values, out_dir, welded)
    if extension is not None:
        text = _extend(doc, text, out_dir, robot, extension, model)
    with atomic_path(out_path) as tmp:
        tmp.write_bytes(doc.encode(text))
        _check_with_mujoco(tmp, path, out_path, model, robot.locked, robot.joint_names)
    return out_path
