"""Reading MJCF (MuJoCo XML) files into Pinocchio, with what Pinocchio's MJCF reader misses.

:func:`read_mjcf` parses a file with lxml and locates its elements in the text (for
:mod:`dynid.model.mjcf_writer`, which splices its edits into the original text);
:func:`build_mjcf_model` builds the Pinocchio model of a document and completes it. Pinocchio 4.1's
``buildModelFromMJCF`` reads bodies, joints, default classes, ``armature``, ``damping``,
``frictionloss`` (into ``model.friction``), ``ref``, inertials and primitive geom inertias as
MuJoCo does, but (checked against MuJoCo 3 on small files, see ``tests/test_mjcf.py``):

* it reads only the first body under ``<worldbody>`` (dynid refuses a second tree that has
  joints), ignores ``<include>`` (the included bodies are missing), duplicates the joints of a model
  with two ``<worldbody>`` sections (a menagerie ``scene.xml`` has two once its robot file is
  included), ignores ``<option gravity>``, converts the ``range`` of slide joints from degrees
  as if it were an angle, shifts joint ranges by ``ref`` although its ``q`` is MuJoCo's ``qpos``,
  reads effort limits from ``actuatorfrcrange`` only, and lets the ``childclass`` of an enclosing
  body fill in what a joint's own ``class`` leaves unset (MuJoCo uses the class alone). dynid
  inlines the includes, merges the sections, sets the gravity, reads ``armature``, ``damping``,
  ``frictionloss``, joint ranges and effort limits itself (``actuatorfrcrange``,
  the ``forcerange`` of the actuators of a joint, the ``ctrlrange`` of motors, times
  their ``gear``);
* it misreads constructs that dynid refuses with a one-line error: ``<frame>``, ``<replicate>``,
  ``<attach>`` (bodies lost), ``axisangle`` with an axis that is not a unit vector, an upper-case
  (extrinsic) ``eulerseq``, ``settotalmass``, a joint whose ``type``, ``pos``, ``axis`` or
  ``ref`` (a geom whose shape or mass) Pinocchio would take from the wrong class; and, for
  bodies whose inertia comes from their geoms, mesh geoms (no mass in Pinocchio), visual-only
  geoms (``contype = conaffinity = 0``: no mass in Pinocchio, mass in MuJoCo) and geoms outside
  ``inertiagrouprange``.

dynid also refuses what it cannot identify: free and ball joints, several joints in one body
(Pinocchio makes them one composite joint), unnamed joints (log columns are matched by name).
Joint springs (``stiffness``) and ``gravcomp`` are MuJoCo forces that dynid's model does not
have: they are reported as warnings.

lxml and Pinocchio are imported inside the functions: ``import dynid.model.robot`` loads neither.
"""

from __future__ import annotations

import copy
import math
import os
import tempfile
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from dynid.exceptions import DynidWarning, ModelError
from dynid.model.urdf_reader import ElementSpan, parent_of, scan_elements

__all__ = [
    "MJCF_SUFFIXES",
    "MjcfDocument",
    "MjcfJoint",
    "build_mjcf_geometry",
    "build_mjcf_model",
    "is_mjcf",
    "mjcf_by_root",
    "number",
    "parse_mjcf",
    "read_mjcf",
    "xml_root_name",
]

#: File suffixes taken for MJCF when the content does not tell (a malformed file).
MJCF_SUFFIXES = (".xml", ".mjcf")

#: Actuator elements: they share one default per class (later ones override earlier ones).
ACTUATOR_TAGS = (
    "general",
    "motor",
    "position",
    "velocity",
    "intvelocity",
    "damper",
    "cylinder",
    "muscle",
    "adhesion",
    "plugin",
)

#: Sections that a model may repeat (through includes); merged into the first for Pinocchio.
_MERGED_SECTIONS = ("compiler", "option", "size", "default", "worldbody")

#: Elements Pinocchio's reader skips with everything inside them.
_UNSUPPORTED = {
    "frame": "a <frame> (Pinocchio's MJCF reader ignores it); move its bodies out of it",
    "replicate": "a <replicate> (not read by Pinocchio); write the copies out",
    "attach": "an <attach> (not read by Pinocchio); write the attached model out",
    "composite": "a <composite> (not read by Pinocchio)",
    "flexcomp": "a <flexcomp> (not read by Pinocchio)",
}

_ORIENTATIONS = ("quat", "axisangle", "euler", "xyaxes", "zaxis")

#: Geom attributes that its mass and inertia depend on.
_GEOM_INERTIA_ATTRS = (
    "type",
    "size",
    "fromto",
    "pos",
    *_ORIENTATIONS,
    "mass",
    "density",
    "contype",
    "conaffinity",
    "group",
)


@dataclass(frozen=True)
class MjcfJoint:
    """One joint of an MJCF model, as dynid reads it.

    Attributes:
        name: the joint's name.
        kind: ``"hinge"`` or ``"slide"``.
        element: the ``<joint>`` element (in :attr:`MjcfDocument.expanded`).
        body: the ``<body>`` element that holds it (the body it moves).
        lower: lower position limit [rad] / [m] (-inf if not limited).
        upper: upper position limit [rad] / [m] (+inf if not limited).
        effort: largest torque [N·m] / force [N] its drives give (inf if not limited).
        armature: rotor inertia [kg·m²] / [kg] (``armature``).
        damping: viscous friction [N·m·s/rad] / [N·s/m] (``damping``).
        frictionloss: dry friction [N·m] / [N] (``frictionloss``).
    """

    name: str
    kind: str
    element: etree._Element
    body: etree._Element
    lower: float
    upper: float
    effort: float
    armature: float = 0.0
    damping: float = 0.0
    frictionloss: float = 0.0


@dataclass
class MjcfDocument:
    """An MJCF file as read: its text with element spans, and the model with includes inlined.

    Attributes:
        path: the file.
        text: the decoded text.
        raw: the bytes read.
        bom: whether the file starts with a UTF-8 byte-order mark.
        encoding: the XML declaration's encoding (default utf-8).
        tree: lxml's tree of the file itself.
        elements: every element of :attr:`tree` in document order, ``elements[k]`` at
            ``spans[k]`` in the text.
        spans: text positions of the elements (empty if they cannot be found, see :meth:`span`).
        expanded: the whole model: a copy of :attr:`tree` with includes inlined and
            repeated sections merged (what Pinocchio is given).
        includes: the included files, resolved.
        joints: the model's joints in Pinocchio's order (depth first).
    """

    path: Path
    text: str
    raw: bytes
    bom: bool
    encoding: str
    tree: etree._ElementTree
    elements: list[etree._Element]
    spans: list[ElementSpan]
    expanded: etree._Element
    includes: tuple[Path, ...]
    joints: tuple[MjcfJoint, ...] = ()
    _origin: dict[int, etree._Element] = field(default_factory=dict, repr=False)
    _keep: list[etree._Element] = field(default_factory=list, repr=False)
    _defaults: _Defaults | None = field(default=None, repr=False)
    _index: dict[int, int] = field(default_factory=dict, repr=False)

    def encode(self, text: str) -> bytes:
        """``text`` as bytes in this file's encoding, with its byte-order mark if it had one."""
        return (b"\xef\xbb\xbf" if self.bom else b"") + text.encode(self.encoding)

    _uneditable: str | None = field(default=None, repr=False)

    def original(self, element: etree._Element) -> etree._Element | None:
        """The element of :attr:`tree` that ``element`` of :attr:`expanded` copies.

        None if ``element`` comes from an included file.
        """
        return self._origin.get(id(element))

    def compiler(self, attr: str, default: str | None = None) -> str | None:
        """Value of a ``<compiler>`` attribute (the last given wins), or ``default``."""
        value = default
        for el in self.expanded.iter("compiler"):
            value = el.get(attr, value)
        return value

    def attribute(self, element: etree._Element, attr: str) -> str | None:
        """Value of ``attr`` of ``element`` after MJCF default classes (None if unset)."""
        assert self._defaults is not None
        return self._defaults.get(element, attr)

    def agree(self, element: etree._Element, attrs: tuple[str, ...], where: str) -> None:
        """Refuse an element whose ``attrs`` Pinocchio takes from another default class.

        Raises:
            ModelError: naming the attribute and what to do (set it on the element itself).
        """
        assert self._defaults is not None
        for attr in attrs:
            ours = self._defaults.get(element, attr)
            theirs = self._defaults.get_pinocchio(element, attr)
            if ours != theirs:
                raise ModelError(
                    f"{where}: Pinocchio takes {attr}={theirs!r} from the enclosing childclass "
                    f"where MuJoCo's class {self._defaults.class_of(element)!r} gives {ours!r}; "
                    f"set {attr} on the <{element.tag}> itself",
                    file=str(self.path),
                )

    def span(self, element: etree._Element) -> ElementSpan:
        """Text span of an element of :attr:`tree`.

        Raises:
            ModelError: the file has constructs (a DTD, entities) that hide the positions.
        """
        if self._uneditable is not None:
            raise ModelError(f"{self.path}: {self._uneditable}", file=str(self.path))
        if not self._index:
            self._index = {id(e): k for k, e in enumerate(self.elements)}
        return self.spans[self._index[id(element)]]


def xml_root_name(path: str | os.PathLike[str]) -> str | None:
    """Local name of the root element of an XML file, or None if it does not parse that far."""
    try:
        for _, el in etree.iterparse(
            str(path), events=("start",), resolve_entities=False, no_network=True
        ):
            return str(etree.QName(el).localname)
    except (etree.XMLSyntaxError, OSError):
        return None
    return None  # pragma: no cover - iterparse yields the root or raises


def is_mjcf(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is an MJCF file: a ``<mujoco>`` root, or a malformed ``.xml``/``.mjcf``.

    A file that is not well-formed counts as MJCF by its suffix, so that the MJCF reader names
    what is wrong with it.
    """
    return mjcf_by_root(path, xml_root_name(path))


def mjcf_by_root(path: str | os.PathLike[str], root: str | None) -> bool:
    """:func:`is_mjcf` for a file whose root element's name (:func:`xml_root_name`) is known."""
    if root is not None:
        return root == "mujoco"
    return Path(path).suffix.lower() in MJCF_SUFFIXES


def read_mjcf(path: str | os.PathLike[str]) -> MjcfDocument:
    """Read an MJCF file (and the files it includes) and locate its elements in the text.

    Raises:
        ModelError: missing, unreadable or empty file; malformed XML (with the line); a root
            other than ``<mujoco>``; a missing or malformed included file; an unknown default
            class; a construct dynid does not support (module docstring).
    """
    path = Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ModelError(f"{source}: no such MJCF file", file=source) from None
    except OSError as err:
        raise ModelError(f"{source}: cannot read ({err.strerror})", file=source) from None
    return parse_mjcf(raw, path)


def parse_mjcf(raw: bytes, path: Path) -> MjcfDocument:
    """Parse the bytes of an MJCF file as if read from ``path`` (includes relative to it).

    Raises:
        ModelError: as :func:`read_mjcf`.
    """
    source = str(path)
    if not raw.strip():
        raise ModelError(f"{source}: empty file, not an MJCF model", file=source)
    root = _parse_xml(raw, source)
    if etree.QName(root).localname != "mujoco":
        raise ModelError(
            f"{source}: not an MJCF model (root element is <{root.tag}>, not <mujoco>)",
            file=source,
        )
    tree = root.getroottree()
    encoding = tree.docinfo.encoding or "utf-8"
    bom = raw.startswith(b"\xef\xbb\xbf")
    try:
        text = raw.decode("utf-8-sig" if bom else encoding)
    except (LookupError, UnicodeDecodeError) as err:
        raise ModelError(f"{source}: cannot decode as {encoding} ({err})", file=source) from None
    elements = [e for e in root.iter() if isinstance(e.tag, str)]
    # Reading needs no text positions, editing does: a file they cannot be found in is refused
    # by MjcfDocument.span (the writer), not here.
    uneditable = None
    try:
        spans = scan_elements(text)
    except ValueError as err:
        spans, uneditable = [], f"cannot locate the XML elements ({err})"
    if uneditable is None and (
        len(spans) != len(elements)
        or any(
            etree.QName(e).localname != s.name.rpartition(":")[2]
            for e, s in zip(elements, spans, strict=False)
        )
    ):
        spans, uneditable = [], "XML constructs (entities or DTD) that dynid cannot edit in place"
    expanded = copy.deepcopy(root)
    copies = [e for e in expanded.iter() if isinstance(e.tag, str)]
    origin = {id(c): e for c, e in zip(copies, elements, strict=True)}
    includes = _inline_includes(expanded, path, [path.resolve()])
    _merge_sections(expanded)
    doc = MjcfDocument(
        path, text, raw, bom, encoding, tree, elements, spans, expanded, tuple(includes)
    )
    doc._origin = origin
    doc._keep = copies
    doc._uneditable = uneditable
    doc._defaults = _Defaults(expanded, source)
    doc.joints = tuple(_joints(doc))
    return doc


def _parse_xml(raw: bytes, source: str) -> etree._Element:
    parser = etree.XMLParser(
        remove_blank_text=False, remove_comments=False, resolve_entities=False, no_network=True
    )
    try:
        return etree.fromstring(raw, parser)
    except etree.XMLSyntaxError as err:
        msg = str(err.msg or err).splitlines()[0]
        raise ModelError(
            f"{source}: not a valid MJCF file (line {err.lineno}: {msg}); truncated or not XML?",
            file=source,
        ) from None


def _inline_includes(root: etree._Element, main: Path, stack: list[Path]) -> list[Path]:
    """Replace every ``<include file>`` under ``root`` by the included file's children."""
    found: list[Path] = []
    for inc in list(root.iter("include")):
        name = inc.get("file")
        where = f"{main}: <include> on line {inc.sourceline}"
        if not name:
            raise ModelError(f"{where} has no file attribute", file=str(main))
        # MuJoCo resolves includes relative to the directory of the main model file.
        target = Path(name) if os.path.isabs(name) else main.parent / name
        if target.resolve() in stack:
            raise ModelError(f"{where}: {name} includes itself", file=str(main))
        try:
            raw = target.read_bytes()
        except OSError:
            raise ModelError(f"{where}: included file {target} not found", file=str(main)) from None
        sub = _parse_xml(raw, str(target))
        if etree.QName(sub).localname != "mujoco":
            raise ModelError(
                f"{target}: included file's root is <{sub.tag}>, not <mujoco>", file=str(target)
            )
        found.append(target)
        found.extend(_inline_includes(sub, main, [*stack, target.resolve()]))
        parent = parent_of(inc)  # under root, the <mujoco> of a file
        at = parent.index(inc)
        parent.remove(inc)
        for k, child in enumerate(list(sub)):
            parent.insert(at + k, child)
    return found


def _merge_sections(root: etree._Element) -> None:
    """Move the children of repeated top-level sections into the first one of each."""
    for tag in _MERGED_SECTIONS:
        sections = [e for e in root if e.tag == tag]
        for extra in sections[1:]:
            if tag in ("compiler", "option", "size"):
                for k, v in extra.attrib.items():
                    sections[0].set(k, v)
                sections[0].extend(list(extra))
            else:
                sections[0].extend(list(extra))
            root.remove(extra)


class _Defaults:
    """MJCF default classes: ``<default class>`` trees and the class of each element."""

    def __init__(self, root: etree._Element, source: str) -> None:
        self.source = source
        self.classes: dict[str, etree._Element] = {}
        for d in root.iter("default"):
            parent = d.getparent()
            name = d.get("class")
            if name is None:
                if parent is None or parent.tag != "mujoco":
                    raise ModelError(
                        f"{source}: <default> on line {d.sourceline} has no class name",
                        file=source,
                    )
                name = "main"
            self.classes.setdefault(name, d)

    def class_of(self, element: etree._Element) -> str:
        own = element.get("class")
        if own is not None:
            return own
        node = element.getparent()
        while node is not None and node.tag not in ("worldbody", "mujoco", "actuator"):
            if node.get("childclass") is not None:
                return str(node.get("childclass"))
            node = node.getparent()
        return "main"

    def chain(self, name: str, element: etree._Element) -> Iterator[etree._Element]:
        if name not in self.classes:
            if name == "main":
                return
            raise ModelError(
                f"{self.source}: <{element.tag}> on line {element.sourceline} uses the unknown "
                f"default class {name!r}",
                file=self.source,
            )
        node: etree._Element | None = self.classes[name]
        while node is not None and node.tag == "default":
            yield node
            node = node.getparent()

    def _lookup(self, element: etree._Element, attr: str, classes: list[str]) -> str | None:
        own = element.get(attr)
        if own is not None:
            return str(own)
        tags = ACTUATOR_TAGS if element.tag in ACTUATOR_TAGS else (element.tag,)
        for name in classes:
            for d in self.chain(name, element):
                for child in reversed([c for c in d if c.tag in tags]):
                    value = child.get(attr)
                    if value is not None:
                        return str(value)
        return None

    def get(self, element: etree._Element, attr: str) -> str | None:
        """MuJoCo's value: the element's own, else that of its one class and its parents."""
        return self._lookup(element, attr, [self.class_of(element)])

    def get_pinocchio(self, element: etree._Element, attr: str) -> str | None:
        """Pinocchio 4.1's value: own, else its class's, else the childclass's, else main's.

        MuJoCo uses the element's class *instead of* the enclosing ``childclass``; Pinocchio
        falls back to the childclass for what the class leaves unset.
        """
        classes = []
        if element.get("class") is not None:
            classes.append(str(element.get("class")))
        node = element.getparent()
        while node is not None and node.tag not in ("worldbody", "mujoco"):
            if node.get("childclass") is not None:
                classes.append(str(node.get("childclass")))
                break
            node = node.getparent()
        classes.append("main")
        return self._lookup(element, attr, classes)


def _numbers(value: str, n: int, where: str, what: str) -> np.ndarray:
    try:
        arr = np.array([float(v) for v in value.split()])
    except ValueError:
        arr = np.zeros(0)
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise ModelError(f"{where}: {what}={value!r} is not {n} numbers")
    return arr


def number(value: str | None, default: float, where: str, what: str) -> float:
    """One number of an attribute (``default`` if absent).

    Raises:
        ModelError: a value that is not one finite number (``where``: file and element).
    """
    return default if value is None else float(_numbers(value, 1, where, what)[0])


def _limited(flag: str | None, given: bool, autolimits: bool, where: str, what: str) -> bool:
    """MuJoCo's rule for ``limited`` / ``forcelimited`` / ``ctrllimited``."""
    if flag in ("true", "false"):
        return flag == "true"
    if flag not in (None, "auto"):
        raise ModelError(f"{where}: {what}={flag!r} is not true, false or auto")
    if given and not autolimits:
        raise ModelError(
            f'{where}: a range without {what} while <compiler autolimits="false">; set '
            f'{what}="true" or "false"'
        )
    return given


def _where(doc_path: Path, element: etree._Element, label: str | None = None) -> str:
    name = element.get("name")
    what = f"{element.tag} {name}" if name else f"<{element.tag}>"
    line = f" (line {element.sourceline})" if element.sourceline and not name else ""
    return f"{doc_path}: {label or what}{line}"


def _bodies(root: etree._Element) -> Iterator[tuple[etree._Element, bool]]:
    """``root`` and every body below it, with whether it moves (it or an ancestor has a joint)."""

    def walk(node: etree._Element, moving: bool) -> Iterator[tuple[etree._Element, bool]]:
        moves = moving or any(c.tag in ("joint", "freejoint") for c in node)
        yield node, moves
        for child in node:
            if child.tag == "body":
                yield from walk(child, moves)

    yield from walk(root, False)


def _robot_tree(doc: MjcfDocument, worldbody: etree._Element) -> etree._Element | None:
    """The first body under ``<worldbody>``: the only tree Pinocchio reads."""
    trees = [c for c in worldbody if c.tag == "body"]
    for other in trees[1:]:
        joint = next((e for e in other.iter("joint", "freejoint")), None)
        if joint is not None:
            name = other.get("name") or f"on line {other.sourceline}"
            raise ModelError(
                f"{doc.path}: body {name} is a second tree of moving bodies under <worldbody>; "
                "Pinocchio (and dynid) read the first one only: load a file with the robot "
                "alone, or make it the first body",
                file=str(doc.path),
            )
    return trees[0] if trees else None


@dataclass(frozen=True)
class _Compiler:
    """The ``<compiler>`` settings that the joints are read with."""

    radian: bool  # angle="radian" (MuJoCo's default is degree)
    autolimits: bool
    eulerseq: str
    from_geoms: str | None  # inertiafromgeom
    group_range: np.ndarray  # inertiagrouprange (2,)


def _compiler(doc: MjcfDocument) -> _Compiler:
    """The document's compiler settings; ModelError for those Pinocchio does not apply."""
    source = str(doc.path)
    total_mass = doc.compiler("settotalmass")
    if total_mass is not None and _numbers(total_mass, 1, source, "settotalmass")[0] > 0:
        raise ModelError(
            f"{source}: <compiler settotalmass> rescales the masses in MuJoCo but not in "
            "Pinocchio; scale the masses in the file and remove it",
            file=source,
        )
    return _Compiler(
        radian=doc.compiler("angle", "degree") == "radian",
        autolimits=doc.compiler("autolimits", "true") == "true",
        eulerseq=doc.compiler("eulerseq", "xyz") or "xyz",
        from_geoms=doc.compiler("inertiafromgeom", "auto"),
        group_range=_numbers(
            doc.compiler("inertiagrouprange", "0 5") or "0 5", 2, source, "inertiagrouprange"
        ),
    )


def _joints(doc: MjcfDocument) -> Iterator[MjcfJoint]:
    """The joints of a document in Pinocchio's order, after dynid's checks (module docstring)."""
    source = str(doc.path)
    compiler = _compiler(doc)
    worldbody = doc.expanded.find("worldbody")
    if worldbody is None:
        return
    for el in worldbody.iter():
        if el.tag in _UNSUPPORTED:
            raise ModelError(
                f"{_where(doc.path, el)}: dynid does not read {_UNSUPPORTED[el.tag]}",
                file=source,
            )
    effort = _efforts(doc, compiler.autolimits)
    tree = _robot_tree(doc, worldbody)
    if tree is None:
        return
    for body, moving in _bodies(tree):
        where = _where(doc.path, body, f"body {body.get('name')}" if body.get("name") else None)
        joint, kind = _body_joint(doc, body, where)
        _check_orientations(doc, body, where, compiler.eulerseq)
        if moving:
            _check_inertia_source(
                doc, body, where, compiler.from_geoms, compiler.group_range, compiler.eulerseq
            )
            gravcomp = body.get("gravcomp")
            if gravcomp is not None and _numbers(gravcomp, 1, where, "gravcomp")[0] != 0:
                warnings.warn(
                    f"{where}: gravcomp={gravcomp} is a MuJoCo force that dynid's model does "
                    "not have: torques logged in MuJoCo lack that share of gravity",
                    DynidWarning,
                    stacklevel=4,
                )
        if joint is not None:
            yield _joint(doc, joint, kind, body, where, compiler, effort)


def _body_joint(
    doc: MjcfDocument, body: etree._Element, where: str
) -> tuple[etree._Element | None, str]:
    """The body's one joint and its type (``None`` for a body welded to its parent).

    Raises:
        ModelError: a free joint, or more than one joint in the body.
    """
    source = str(doc.path)
    joints = [c for c in body if c.tag in ("joint", "freejoint")]
    kinds = [
        "free" if c.tag == "freejoint" else (doc.attribute(c, "type") or "hinge") for c in joints
    ]
    if "free" in kinds:
        raise ModelError(
            f"{where} has a free joint: dynid supports fixed-base arms only (remove the "
            "free joint to fix the robot to the world)",
            file=source,
        )
    if len(joints) > 1:
        names = ", ".join(c.get("name") or "?" for c in joints)
        raise ModelError(
            f"{where} has {len(joints)} joints ({names}), which Pinocchio merges into one "
            "composite joint; dynid needs one joint per body (nest a body per joint)",
            file=source,
        )
    return (joints[0], kinds[0]) if joints else (None, "")


def _joint(
    doc: MjcfDocument,
    joint: etree._Element,
    kind: str,
    body: etree._Element,
    where: str,
    compiler: _Compiler,
    effort: Mapping[str, float],
) -> MjcfJoint:
    """One hinge or slide joint, checked, with its limits and drive attributes."""
    source = str(doc.path)
    name = joint.get("name")
    jwhere = f"{source}: joint {name}" if name else f"{where}: its joint"
    if not name:
        raise ModelError(
            f"{jwhere} has no name; dynid matches log columns by joint name: name it",
            file=source,
        )
    if kind not in ("hinge", "slide"):
        raise ModelError(
            f"{jwhere} is a {kind} joint; dynid supports hinge and slide joints only",
            file=source,
            joint=name,
        )
    doc.agree(joint, ("type", "pos", "axis", "ref"), jwhere)
    rng = doc.attribute(joint, "range")
    limited = _limited(
        doc.attribute(joint, "limited"), rng is not None, compiler.autolimits, jwhere, "limited"
    )
    lower, upper = -math.inf, math.inf
    if limited and rng is not None:
        lower, upper = _numbers(rng, 2, jwhere, "range")
        if kind == "hinge" and not compiler.radian:
            lower, upper = math.radians(lower), math.radians(upper)
    stiffness = doc.attribute(joint, "stiffness")
    if stiffness is not None and _numbers(stiffness, 1, jwhere, "stiffness")[0] != 0:
        warnings.warn(
            f"{jwhere}: stiffness={stiffness} is a spring that dynid's model does not have: "
            "torques logged in MuJoCo include its force",
            DynidWarning,
            stacklevel=5,  # the caller of the code that reads the joints, as for gravcomp
        )
    drive = {
        attr: float(_numbers(doc.attribute(joint, attr) or "0", 1, jwhere, attr)[0])
        for attr in ("armature", "damping", "frictionloss")
    }
    return MjcfJoint(
        name=name,
        kind=kind,
        element=joint,
        body=body,
        lower=float(lower),
        upper=float(upper),
        effort=effort.get(name, _joint_effort(doc, joint, jwhere, compiler.autolimits)),
        armature=drive["armature"],
        damping=drive["damping"],
        frictionloss=drive["frictionloss"],
    )


def _check_orientations(doc: MjcfDocument, body: etree._Element, where: str, eulerseq: str) -> None:
    """Refuse the orientations that Pinocchio 4.1 reads differently from MuJoCo."""
    for el in (body, *[c for c in body if c.tag in ("inertial", "geom")]):
        axisangle = el.get("axisangle")
        if axisangle is not None:
            axis = _numbers(axisangle, 4, where, "axisangle")[:3]
            if abs(float(np.linalg.norm(axis)) - 1.0) > 1e-9:
                raise ModelError(
                    f"{where}: <{el.tag} axisangle={axisangle!r}>: Pinocchio misreads an axis "
                    "that is not a unit vector; normalise it or give a quat",
                    file=str(doc.path),
                )
        if el.get("euler") is not None and eulerseq != eulerseq.lower():
            raise ModelError(
                f"{where}: <{el.tag} euler> with <compiler eulerseq={eulerseq!r}>: Pinocchio "
                "reads upper-case (extrinsic) axes as intrinsic ones; give a quat or a "
                "lower-case eulerseq",
                file=str(doc.path),
            )


def _check_inertia_source(
    doc: MjcfDocument,
    body: etree._Element,
    where: str,
    from_geoms: str | None,
    group_range: np.ndarray,
    eulerseq: str,
) -> None:
    """Refuse geom-derived inertias that Pinocchio computes differently from MuJoCo."""
    explicit = body.find("inertial") is not None
    if from_geoms == "false" or (from_geoms != "true" and explicit):
        return
    for geom in (c for c in body if c.tag == "geom"):
        gwhere = _where(doc.path, geom, f"geom {geom.get('name')}" if geom.get("name") else None)
        mass = doc.attribute(geom, "mass")
        if mass is not None and _numbers(mass, 1, gwhere, "mass")[0] == 0:
            continue
        kind = doc.attribute(geom, "type") or "sphere"
        group = _numbers(doc.attribute(geom, "group") or "0", 1, gwhere, "group")[0]
        visual = (doc.attribute(geom, "contype") or "1") == "0" and (
            doc.attribute(geom, "conaffinity") or "1"
        ) == "0"
        doc.agree(geom, _GEOM_INERTIA_ATTRS, gwhere)
        if not group_range[0] <= group <= group_range[1]:
            reason = f"is in group {group:g}, outside inertiagrouprange (no mass in MuJoCo, mass "
            reason += "in Pinocchio)"
        elif kind == "mesh":
            reason = "is a mesh (no mass in Pinocchio, mass in MuJoCo)"
        elif visual:
            reason = "has contype=conaffinity=0 (no mass in Pinocchio, mass in MuJoCo)"
        else:
            _check_orientations(doc, geom, gwhere, eulerseq)
            continue
        raise ModelError(
            f"{where} takes its inertia from its geoms, and {gwhere.split(': ', 1)[1]} {reason}; "
            "give the body an explicit <inertial>",
            file=str(doc.path),
        )


def _joint_effort(doc: MjcfDocument, joint: etree._Element, where: str, autolimits: bool) -> float:
    """Effort limit from the joint's own ``actuatorfrcrange`` (inf if not limited)."""
    rng = doc.attribute(joint, "actuatorfrcrange")
    flag = doc.attribute(joint, "actuatorfrclimited")
    if rng is None or not _limited(flag, True, autolimits, where, "actuatorfrclimited"):
        return math.inf
    lo, hi = _numbers(rng, 2, where, "actuatorfrcrange")
    return float(max(abs(lo), abs(hi)))


def _efforts(doc: MjcfDocument, autolimits: bool) -> dict[str, float]:
    """Effort limits of the joints driven by actuators, joint name → [N·m] / [N].

    An actuator on a joint gives at most ``|gear| · max|forcerange|`` (``<motor>``: also
    ``|gear| · max|ctrlrange|``, its force being its control); several actuators on one joint
    add up; the joint's own ``actuatorfrcrange`` caps the sum.
    """
    total: dict[str, float] = {}
    for section in doc.expanded.findall("actuator"):
        for act in section:
            if act.tag not in ACTUATOR_TAGS:
                continue
            joint = act.get("joint") or act.get("jointinparent")
            if joint is None:
                continue
            where = _where(doc.path, act)
            gear_text = doc.attribute(act, "gear") or "1"
            # Only the first of the six gear numbers acts on a joint transmission.
            gear = abs(float(_numbers(gear_text.split()[0], 1, where, "gear")[0]))
            limit = math.inf
            fr = doc.attribute(act, "forcerange")
            if fr is not None and _limited(
                doc.attribute(act, "forcelimited"), True, autolimits, where, "forcelimited"
            ):
                limit = float(np.max(np.abs(_numbers(fr, 2, where, "forcerange"))))
            cr = doc.attribute(act, "ctrlrange")
            if (
                act.tag == "motor"
                and cr is not None
                and _limited(
                    doc.attribute(act, "ctrllimited"), True, autolimits, where, "ctrllimited"
                )
            ):
                limit = min(limit, float(np.max(np.abs(_numbers(cr, 2, where, "ctrlrange")))))
            total[joint] = total.get(joint, 0.0) + gear * limit
    for element in doc.expanded.iter("joint"):
        name = element.get("name")
        if name in total:
            own = _joint_effort(doc, element, f"{doc.path}: joint {name}", autolimits)
            total[name] = min(total[name], own)
    return total


# --------------------------------------------------------------------------------------------
# Pinocchio.


def _for_pinocchio(doc: MjcfDocument, expanded: etree._Element | None = None) -> bytes:
    """The expanded model as bytes, asset directories absolute (it is read from elsewhere)."""
    root = copy.deepcopy(doc.expanded if expanded is None else expanded)
    base = doc.path.parent.resolve()
    compiler = root.find("compiler")
    if compiler is None:
        compiler = etree.Element("compiler")
        root.insert(0, compiler)
    asset = compiler.get("assetdir")
    for attr in ("meshdir", "texturedir"):
        rel = compiler.get(attr, asset) or ""
        compiler.set(attr, str(base / rel) if not os.path.isabs(rel) else rel)
    if "assetdir" in compiler.attrib:
        del compiler.attrib["assetdir"]
    return etree.tostring(root, encoding="utf-8", xml_declaration=True)


def _pinocchio_error(doc: MjcfDocument, err: Exception) -> ModelError:
    text = str(err).strip()
    first = text.splitlines()[0] if text else type(err).__name__
    return ModelError(f"{doc.path}: Pinocchio cannot read this MJCF ({first})", file=str(doc.path))


def build_mjcf_model(doc: MjcfDocument, expanded: etree._Element | None = None) -> pin.Model:
    """Pinocchio's model of an MJCF document, completed by dynid (module docstring).

    Joint limits and effort limits are those of :attr:`MjcfDocument.joints`; the gravity is that
    of ``<option gravity>`` (zero with ``<flag gravity="disable">``).

    Args:
        doc: the document.
        expanded: a variant of ``doc.expanded`` to build instead, with the same bodies and joints
            (:mod:`dynid.model.mjcf_writer` builds one with other inertials).

    Raises:
        ModelError: Pinocchio fails to read it, or reads other joints than dynid does.
    """
    with tempfile.TemporaryDirectory(prefix="dynid-mjcf-") as tmp:
        file = Path(tmp) / "model.xml"
        file.write_bytes(_for_pinocchio(doc, expanded))
        try:
            model = pin.buildModelFromMJCF(str(file))
        except (RuntimeError, ValueError, IndexError, KeyError) as err:
            raise _pinocchio_error(doc, err) from err
    _complete(doc, model)
    return model


def build_mjcf_geometry(
    doc: MjcfDocument, model: pin.Model, kind: pin.GeometryType
) -> pin.GeometryModel:
    """Pinocchio's geometry (``pin.VISUAL`` or ``pin.COLLISION``) of an MJCF document.

    Raises:
        ModelError: Pinocchio fails to read it (a mesh file that is missing, for instance).
    """
    with tempfile.TemporaryDirectory(prefix="dynid-mjcf-") as tmp:
        file = Path(tmp) / "model.xml"
        file.write_bytes(_for_pinocchio(doc))
        try:
            return pin.buildGeomFromMJCF(model, str(file), kind)
        except (RuntimeError, ValueError, IndexError, KeyError) as err:
            raise _pinocchio_error(doc, err) from err


def _complete(doc: MjcfDocument, model: pin.Model) -> None:
    """Set what Pinocchio's reader leaves out or gets wrong: limits, efforts, gravity."""
    names = [str(model.names[i]) for i in range(1, model.njoints)]
    ours = [j.name for j in doc.joints]
    if names != ours:
        raise ModelError(
            f"{doc.path}: Pinocchio reads the joints {', '.join(names)}, dynid "
            f"{', '.join(ours)}; please report this model",
            file=str(doc.path),
        )
    lower = np.array(model.lowerPositionLimit)
    upper = np.array(model.upperPositionLimit)
    effort = np.array(model.effortLimit)
    armature = np.array(model.armature)
    damping = np.array(model.damping)
    friction = np.array(model.friction)
    for i, joint in enumerate(doc.joints, start=1):
        q, v = model.joints[i].idx_q, model.joints[i].idx_v
        lower[q], upper[q], effort[v] = joint.lower, joint.upper, joint.effort
        armature[v], damping[v], friction[v] = joint.armature, joint.damping, joint.frictionloss
    model.lowerPositionLimit = lower
    model.upperPositionLimit = upper
    model.effortLimit = effort
    model.armature = armature
    model.damping = damping
    model.friction = friction
    gravity = np.array([0.0, 0.0, -9.81])
    for option in doc.expanded.iter("option"):
        if (text := option.get("gravity")) is not None:
            gravity = _numbers(text, 3, str(doc.path), "<option gravity>")
        for flag in option.iter("flag"):
            if flag.get("gravity") == "disable":
                gravity = np.zeros(3)
    model.gravity.linear = gravity
