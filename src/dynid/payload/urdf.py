"""Write a payload into a copy of a URDF: a new link with its inertia, fixed to the given link.

The copy is the input byte for byte, with one addition spliced into its text after the last
element of ``<robot>`` (in the file's own indentation and line endings)::

    <!-- payload identified by dynid -->
    <link name="payload">
      <inertial>
        <origin xyz="cx cy cz" rpy="0 0 0"/>
        <mass value="m"/>
        <inertia ixx="..." ixy="..." ixz="..." iyy="..." iyz="..." izz="..."/>
      </inertial>
    </link>
    <joint name="payload_joint" type="fixed">
      <parent link="LINK"/>
      <child link="payload"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </joint>

The new link's frame is the given link's, so the centre of mass and the inertia about it are
written in that link's frame, as identified. The text is then read back by lxml and Pinocchio:
the body of the link's parent joint must be the input's plus the payload (as Pinocchio merges
fixed links), every other body unchanged; only then is it written, atomically.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pinocchio as pin
from lxml import etree

from dynid._util.io import atomic_path, check_not_input, number_text
from dynid.exceptions import InputError, ModelError
from dynid.model.urdf_reader import UrdfDocument, read_urdf

if TYPE_CHECKING:
    import pinocchio
    from numpy.typing import ArrayLike

__all__ = ["PayloadInertia", "check_payload_link", "render_payload_urdf", "write_payload_urdf"]

#: Inertia elements written, in the order of ``<inertia>``'s attributes.
_CELLS = (("ixx", 0, 0), ("ixy", 0, 1), ("ixz", 0, 2), ("iyy", 1, 1), ("iyz", 1, 2), ("izz", 2, 2))


class PayloadInertia(Protocol):
    """A rigid body given in a link's frame (as :class:`~dynid.payload.PayloadResult` is)."""

    @property
    def mass(self) -> float:
        """Mass [kg]."""
        ...

    @property
    def com(self) -> ArrayLike:
        """Centre of mass in the link's frame (3,) [m]."""
        ...

    @property
    def inertia(self) -> ArrayLike:
        """Inertia about the centre of mass in the link's axes (3, 3) [kg·m²]."""
        ...


def _checked(payload: PayloadInertia) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia of a physical rigid body, or a one-line error."""
    m = float(payload.mass)
    c = np.asarray(payload.com, dtype=float)
    inertia = np.asarray(payload.inertia, dtype=float)
    if not (np.isfinite(m) and m > 0):
        raise InputError(f"payload mass must be a positive number [kg], not {m:g}")
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise InputError(f"payload centre of mass must be 3 finite numbers [m], not {c.tolist()}")
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise InputError("payload inertia must be a finite 3×3 matrix [kg·m²]")
    scale = max(float(np.max(np.abs(inertia))), 1e-300)
    if np.max(np.abs(inertia - inertia.T)) > 1e-9 * scale:
        raise InputError("payload inertia must be symmetric")
    inertia = 0.5 * (inertia + inertia.T)
    ev = np.linalg.eigvalsh(inertia)
    tol = 1e-10 * scale
    if ev[0] < -tol or ev[0] + ev[1] < ev[2] - tol:
        raise InputError(
            f"payload inertia is no rigid body's (principal moments "
            f"{', '.join(f'{e:.4g}' for e in ev)} kg·m²: negative, or against the triangle "
            "inequality)"
        )
    return m, c, inertia


def _indent(text: str, offset: int) -> str:
    start = text.rfind("\n", 0, offset) + 1
    prefix = text[start:offset]
    return prefix if not prefix.strip() else ""


def _snippet(
    urdf: UrdfDocument, link: str, name: str, joint: str, m: float, c: np.ndarray, i: np.ndarray
) -> tuple[int, str]:
    """Where to insert, and the text: after the last child element of ``<robot>``."""
    text = urdf.text
    nl = "\r\n" if "\r\n" in text else "\n"
    index = {id(e): k for k, e in enumerate(urdf.elements)}
    root = urdf.tree.getroot()
    top = [urdf.spans[index[id(e)]] for e in root if isinstance(e.tag, str)]
    indent = _indent(text, top[0].start) if top else "  "
    unit = "  "
    first = [e for e in root if isinstance(e.tag, str)]
    inner = [e for e in first[0] if isinstance(e.tag, str)] if first else []
    if inner:
        deeper = _indent(text, urdf.spans[index[id(inner[0])]].start)
        if deeper.startswith(indent) and len(deeper) > len(indent):
            unit = deeper[len(indent) :]
    a, b, d = indent + unit, indent + 2 * unit, indent
    inertia = " ".join(f'{k}="{number_text(i[r, col])}"' for k, r, col in _CELLS)
    xyz = " ".join(number_text(v) for v in c)
    lines = [
        f"{d}<!-- payload identified by dynid -->",
        f'{d}<link name="{name}">',
        f"{a}<inertial>",
        f'{b}<origin xyz="{xyz}" rpy="0 0 0"/>',
        f'{b}<mass value="{number_text(m)}"/>',
        f"{b}<inertia {inertia}/>",
        f"{a}</inertial>",
        f"{d}</link>",
        f'{d}<joint name="{joint}" type="fixed">',
        f'{a}<parent link="{link}"/>',
        f'{a}<child link="{name}"/>',
        f'{a}<origin xyz="0 0 0" rpy="0 0 0"/>',
        f"{d}</joint>",
    ]
    # After the last element, a blank line first; in a <robot> without elements, before </robot>.
    at = top[-1].end if top else urdf.spans[0].head_end
    lead = nl + nl if top else nl
    return at, lead + nl.join(lines) + ("" if top else nl)


def _bodies(model: pinocchio.Model) -> np.ndarray:
    return np.array(
        [np.asarray(model.inertias[j].toDynamicParameters()) for j in range(model.njoints)]
    )


def render_payload_urdf(
    urdf_in: str | os.PathLike[str],
    link: str,
    payload: PayloadInertia,
    *,
    name: str = "payload",
) -> str:
    """The text of the URDF with the payload (see :func:`write_payload_urdf`); nothing written."""
    text, _ = _render(urdf_in, link, payload, name)
    return text


def check_payload_link(urdf_in: str | os.PathLike[str], link: str, name: str = "payload") -> None:
    """Check that a payload ``name`` can be fixed to ``link`` of the URDF (before any work).

    Raises:
        ModelError: a missing or malformed URDF.
        InputError: no such link (the message lists them), or the URDF already has a link
            ``name`` or a joint ``<name>_joint``.
    """
    _names(read_urdf(urdf_in), os.fspath(urdf_in), link, name)


def _names(urdf: UrdfDocument, source: str, link: str, name: str) -> str:
    """The payload joint's name, after checking ``link`` and ``name`` against the URDF."""
    if link not in urdf.links:
        links = ", ".join(str(k) for k in urdf.links if k is not None)
        if None in urdf.links:
            links += ", and a <link> without a name"
        raise InputError(f"{source}: no link {link!r} (links: {links})", file=source)
    joint = f"{name}_joint"
    for kind, taken, what in (("link", urdf.links, name), ("joint", urdf.joints, joint)):
        if what in taken:
            raise InputError(
                f"{source}: it already has a {kind} {what!r}; choose another name for the "
                "payload (--name)",
                file=source,
            )
    return joint


def _render(
    urdf_in: str | os.PathLike[str], link: str, payload: PayloadInertia, name: str
) -> tuple[str, UrdfDocument]:

    source = os.fspath(urdf_in)
    urdf = read_urdf(urdf_in)
    joint = _names(urdf, source, link, name)
    m, c, inertia = _checked(payload)
    at, snippet = _snippet(urdf, link, name, joint, m, c, inertia)
    text = urdf.text[:at] + snippet + urdf.text[at:]
    try:
        etree.fromstring(urdf.encode(text), etree.XMLParser(resolve_entities=False))
    except etree.XMLSyntaxError as err:  # pragma: no cover - a dynid bug
        raise ModelError(f"{source}: the edited URDF is not well-formed ({err})") from err

    def build(xml: str) -> pinocchio.Model:
        try:
            return pin.buildModelFromXML(xml)
        except (RuntimeError, ValueError) as err:
            raise ModelError(f"{source}: Pinocchio cannot read it ({err})", file=source) from err

    _verify(build(urdf.text), build(text), link, name, m, c, inertia, source)
    return text, urdf


def _verify(
    before: pinocchio.Model,
    after: pinocchio.Model,
    link: str,
    name: str,
    m: float,
    c: np.ndarray,
    inertia: np.ndarray,
    source: str,
) -> None:
    """The new model: the link's body plus the payload, everything else as before."""
    frame = before.frames[before.getFrameId(link, pin.FrameType.BODY)]
    joint = int(frame.parentJoint)
    expected = _bodies(before)
    placed = frame.placement.act(pin.Inertia(m, c, inertia))
    expected[joint] += np.asarray(placed.toDynamicParameters())
    got = _bodies(after)
    same_joints = list(before.names) == list(after.names)
    added = after.existFrame(name) and after.frames[after.getFrameId(name)].parentJoint == joint
    scale = np.maximum(np.max(np.abs(expected), axis=1), 1.0)
    err = np.max(np.abs(got - expected), axis=1) / scale
    # The universe's inertia (index 0) is not kept by every Pinocchio version: not compared.
    if not (same_joints and added and np.all(err[1:] <= 1e-9)):  # pragma: no cover - a bug
        raise ModelError(
            f"{source}: the URDF with the payload does not reproduce the payload on {link} "
            "when Pinocchio reads it; please report this"
        )


def write_payload_urdf(
    urdf_in: str | os.PathLike[str],
    out: str | os.PathLike[str],
    link: str,
    payload: PayloadInertia,
    *,
    name: str = "payload",
    protect: Sequence[str | os.PathLike[str]] = (),
) -> Path:
    """Write a copy of ``urdf_in`` with ``payload`` as a new link fixed to ``link``.

    Args:
        urdf_in: the robot's URDF (only read).
        out: the URDF to write (atomically; never an input).
        link: the link the payload is fixed to.
        payload: mass [kg], centre of mass (3,) [m] and inertia about it (3, 3) [kg·m²] in
            ``link``'s frame, e.g. a :class:`~dynid.payload.PayloadResult`.
        name: the new link's name (its joint is ``<name>_joint``).
        protect: other input files ``out`` must not overwrite (the logs).

    Returns:
        The path written.

    Raises:
        InputError: an unknown link (the message lists them), a name the URDF already has, a
            payload that is no rigid body, ``out`` equal to an input.
        ModelError: a missing or malformed URDF.
    """
    check_not_input(out, [urdf_in, *protect])
    text, urdf = _render(urdf_in, link, payload, name)
    out_path = Path(out)
    with atomic_path(out_path) as tmp:
        tmp.write_bytes(urdf.encode(text))
    return out_path
