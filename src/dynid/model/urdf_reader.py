"""Reading and checking URDF files: the XML parsed by lxml, its elements located in the text.

:func:`check_urdf` is the quiet pre-check of :func:`dynid.model.robot.load_robot` (Pinocchio's URDF
parser prints multi-line complaints to stderr before failing). :func:`read_urdf` gives what
:mod:`dynid.model.urdf_writer` edits: the file's text, encoding and element tree, with the text span
of every element (lxml gives no byte offsets, so a small tokenizer maps lxml's elements onto the
text), and :func:`inertial_values` reads a link's ``<inertial>``.

lxml is imported inside the functions: ``import dynid.model.robot`` does not load it.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lxml import etree

from dynid.exceptions import ModelError

__all__ = [
    "INERTIA_KEYS",
    "ElementSpan",
    "UrdfDocument",
    "attr_values",
    "check_physical_inertia",
    "check_urdf",
    "element_removal",
    "inertial_element_values",
    "inertial_values",
    "parse_urdf",
    "read_urdf",
    "scan_elements",
]

#: Attributes of ``<inertia>``, in the order of the writer's output.
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")

_TOKEN = re.compile(
    r"""<!--.*?-->
    |<!\[CDATA\[.*?\]\]>
    |<\?.*?\?>
    |<!DOCTYPE(?:[^\[>]|\[.*?\])*>
    |(?P<end></(?P<endname>[^\s>]+)\s*>)
    |(?P<start><(?P<name>[^\s/>!?]+)(?:\s+[^\s=/>]+\s*=\s*(?:"[^"]*"|'[^']*'))*\s*(?P<empty>/?)>)
    """,
    re.S | re.X,
)


@dataclass
class ElementSpan:
    """Where one element sits in the text (character offsets)."""

    name: str  #: tag as written (with its namespace prefix)
    start: int  #: offset of "<"
    head_end: int  #: offset after the start tag's ">"
    end: int = -1  #: offset after the end tag's ">" (= head_end for <x/>)
    inner_end: int = -1  #: offset of "</" (= head_end for <x/>)


def scan_elements(text: str) -> list[ElementSpan]:
    """Element spans in document order (the order of lxml's ``iter()``).

    Raises:
        ValueError: markup the tokenizer does not know, unbalanced or unclosed elements.
    """
    spans: list[ElementSpan] = []
    stack: list[ElementSpan] = []
    pos = text.find("<")
    while pos >= 0:
        m = _TOKEN.match(text, pos)
        if m is None:
            raise ValueError(f"unrecognised markup at offset {pos}")
        if m.group("start"):
            span = ElementSpan(m.group("name"), pos, m.end())
            spans.append(span)
            if m.group("empty"):
                span.end = span.inner_end = m.end()
            else:
                stack.append(span)
        elif m.group("end"):
            if not stack or stack[-1].name != m.group("endname"):
                raise ValueError(f"unbalanced end tag at offset {pos}")
            span = stack.pop()
            span.inner_end, span.end = pos, m.end()
        pos = text.find("<", m.end())
    if stack:
        raise ValueError("unclosed elements")
    return spans


def element_removal(text: str, span: ElementSpan) -> tuple[int, int, str]:
    """The edit ``(start, end, "")`` removing an element from ``text``.

    An element alone on its line goes with the line (its indentation and the line break before
    it), so that no blank line is left.
    """
    line_start = text.rfind("\n", 0, span.start) + 1
    start = span.start
    if line_start > 0 and not text[line_start : span.start].strip():
        start = line_start - 1
        if start > 0 and text[start - 1] == "\r":
            start -= 1
    return (start, span.end, "")


@dataclass
class UrdfDocument:
    """A URDF file as read: its bytes and text, lxml's tree, and the elements' text spans.

    Attributes:
        path: the file.
        text: the decoded text.
        raw: the bytes read.
        bom: whether the file starts with a UTF-8 byte-order mark.
        encoding: the XML declaration's encoding (default utf-8).
        tree: lxml's element tree.
        elements: every element in document order (comments and processing instructions left
            out), ``elements[k]`` at ``spans[k]`` in the text.
        spans: text positions of the elements.
        links: ``<link>`` elements by name (``None``: one without a name, which Pinocchio's
            parser refuses).
        joints: ``<joint>`` elements by name (``None`` as for links).
    """

    path: Path
    text: str
    raw: bytes
    bom: bool
    encoding: str
    tree: etree._ElementTree
    elements: list[etree._Element]
    spans: list[ElementSpan]
    links: dict[str | None, etree._Element]
    joints: dict[str | None, etree._Element]

    def encode(self, text: str) -> bytes:
        """``text`` as bytes in this file's encoding, with its byte-order mark if it had one."""
        return (b"\xef\xbb\xbf" if self.bom else b"") + text.encode(self.encoding)


def parent_of(element: etree._Element) -> etree._Element:
    """The parent of an element that is not its tree's root (lxml types it as optional)."""
    parent = element.getparent()
    assert parent is not None, f"<{element.tag}> is the root"
    return parent


def attributes(element: etree._Element) -> dict[str, str]:
    """A copy of an element's attributes, name → value."""
    # lxml-stubs type the names and values as str | bytes; lxml returns str.
    return dict(element.attrib)  # type: ignore[arg-type]


def required_attr(element: etree._Element, name: str) -> str:
    """An attribute that a file Pinocchio has read must have (a joint's ``<child link>``)."""
    value = element.get(name)
    assert value is not None, f"<{element.tag}> without {name}"
    return value


def required_child(element: etree._Element, tag: str) -> etree._Element:
    """A child element that a file Pinocchio has read must have (a joint's ``<child>``)."""
    child = element.find(tag)
    assert child is not None, f"<{element.tag}> without <{tag}>"
    return child


def read_urdf(path: str | os.PathLike[str]) -> UrdfDocument:
    """Read a URDF file with lxml and locate its elements in the text.

    Raises:
        ModelError: missing, unreadable or empty file; malformed or truncated XML (with the
            line); a root element other than ``<robot>``; an encoding that does not decode;
            entities or a DTD whose elements cannot be located in the text.
    """
    path = Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ModelError(f"{source}: no such URDF file", file=source) from None
    except OSError as err:
        raise ModelError(f"{source}: cannot read ({err.strerror})", file=source) from None
    return parse_urdf(raw, path)


def parse_urdf(raw: bytes, path: Path) -> UrdfDocument:
    """Parse the bytes of a URDF file as if read from ``path`` (named in messages).

    Raises:
        ModelError: as :func:`read_urdf`.
    """
    source = str(path)
    if not raw.strip():
        raise ModelError(f"{source}: empty file, not a URDF", file=source)
    parser = etree.XMLParser(
        remove_blank_text=False, remove_comments=False, resolve_entities=False, no_network=True
    )
    try:
        root = etree.fromstring(raw, parser)
    except etree.XMLSyntaxError as err:
        msg = str(err.msg or err).splitlines()[0]
        raise ModelError(
            f"{source}: not a valid URDF (line {err.lineno}: {msg}); truncated or not XML?",
            file=source,
        ) from None
    if etree.QName(root).localname != "robot":
        raise ModelError(
            f"{source}: not a URDF (root element is <{root.tag}>, not <robot>)", file=source
        )
    tree = root.getroottree()
    encoding = tree.docinfo.encoding or "utf-8"
    bom = raw.startswith(b"\xef\xbb\xbf")
    try:
        text = raw.decode("utf-8-sig" if bom else encoding)
    except (LookupError, UnicodeDecodeError) as err:
        raise ModelError(f"{source}: cannot decode as {encoding} ({err})", file=source) from None
    elements = [e for e in root.iter() if isinstance(e.tag, str)]
    try:
        spans = scan_elements(text)
    except ValueError as err:
        raise ModelError(f"{source}: cannot locate the XML elements ({err})", file=source) from None
    if len(spans) != len(elements) or any(
        etree.QName(e).localname != s.name.rpartition(":")[2]
        for e, s in zip(elements, spans, strict=False)
    ):
        raise ModelError(
            f"{source}: XML constructs (entities or DTD) that dynid cannot edit in place",
            file=source,
        )
    links = {e.get("name"): e for e in root.findall("link")}
    joints = {e.get("name"): e for e in root.findall("joint")}
    return UrdfDocument(path, text, raw, bom, encoding, tree, elements, spans, links, joints)


def check_urdf(path: str | os.PathLike[str]) -> None:
    """Raise a one-line :class:`ModelError` unless ``path`` is a readable, well-formed URDF.

    A quiet pre-check for loaders: Pinocchio's URDF parser (urdfdom) prints its own multi-line
    complaints to stderr before failing, which a command line should not show.

    Raises:
        ModelError: missing, unreadable or empty file; malformed or truncated XML (with the
            line); a root element other than ``<robot>``.
    """
    read_urdf(path)


def attr_values(value: str | None, n: int, what: str, where: str) -> np.ndarray:
    """The ``n`` numbers of an attribute value (zeros if the attribute is absent).

    Raises:
        ModelError: a value that is not ``n`` numbers (``where``: file and element, ``what``:
            the attribute).
    """
    if value is None:
        return np.zeros(n)
    try:
        arr = np.array([float(v) for v in value.split()])
    except ValueError:
        raise ModelError(f"{where}: {what}={value!r} is not {n} numbers") from None
    if arr.size != n:
        raise ModelError(f"{where}: {what}={value!r} is not {n} numbers")
    return arr


def inertial_values(
    link: etree._Element, where: str
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(mass [kg], origin xyz [m], origin rpy [rad], inertia [kg·m²] in the origin frame).

    All zero for a link without ``<inertial>``; absent attributes count as zero.

    Raises:
        ModelError: an attribute that is not the right count of numbers.
    """
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros(3), np.zeros((3, 3))
    return inertial_element_values(inertial, where)


def inertial_element_values(
    inertial: etree._Element, where: str
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`inertial_values` of an element written in the syntax of ``<inertial>``.

    Raises:
        ModelError: an attribute that is not the right count of numbers.
    """
    origin = inertial.find("origin")
    xyz = attr_values(None if origin is None else origin.get("xyz"), 3, "xyz", where)
    rpy = attr_values(None if origin is None else origin.get("rpy"), 3, "rpy", where)
    mass_el = inertial.find("mass")
    mass = attr_values(None if mass_el is None else mass_el.get("value"), 1, "mass", where)[0]
    el = inertial.find("inertia")
    vals = {k: attr_values(None if el is None else el.get(k), 1, k, where)[0] for k in INERTIA_KEYS}
    inertia = np.array(
        [
            [vals["ixx"], vals["ixy"], vals["ixz"]],
            [vals["ixy"], vals["iyy"], vals["iyz"]],
            [vals["ixz"], vals["iyz"], vals["izz"]],
        ]
    )
    return float(mass), xyz, rpy, inertia


def check_physical_inertia(inertia_c: np.ndarray, scale: float, where: str, hint: str = "") -> None:
    """Refuse an inertia about the centre of mass that no rigid body has.

    Positive semi-definite and realisable (each principal moment at most the sum of the
    others). ``scale`` [kg·m²] is the size of the inertia about the frame origin that
    ``inertia_c`` was computed from: differences below 1e-10 of it are rounding, not physics.

    Raises:
        ModelError: ``where``: what is not physical, then ``hint``.
    """
    eig = np.linalg.eigvalsh(inertia_c)
    tol = 1e-10 * scale
    if eig[0] < -tol:
        raise ModelError(
            f"{where}: inertia about the centre of mass is not positive semi-definite "
            f"(principal moments {', '.join(f'{e:.4g}' for e in eig)} kg·m²){hint}"
        )
    if eig[0] + eig[1] < eig[2] - tol:
        raise ModelError(
            f"{where}: principal moments {', '.join(f'{e:.4g}' for e in eig)} kg·m² violate the "
            f"triangle inequality (no mass distribution has them){hint}"
        )
