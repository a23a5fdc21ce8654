r"""Where a payload sits: the link it is fixed to, the joint that carries it, and its inertia.

Pinocchio merges the links fixed to each other into one body: a payload fixed to a link adds
its spatial inertia to the body of the link's parent joint, expressed in that joint's frame. Its
10 standard parameters there, :math:`\pi = [m, mc_x, mc_y, mc_z, I_{xx}, I_{xy}, I_{yy},
I_{xz}, I_{yz}, I_{zz}]` (``Inertia.toDynamicParameters()``: first moment and inertia about the
joint frame's origin), enter the joint torques linearly, through that body's 10 columns of the
joint-torque regressor. In the link's frame (placement :math:`{}^J T_L = (R, p)` relative to
the joint) the payload has mass :math:`m`, centre of mass :math:`c_L = R^\top(c_J - p)` with
:math:`c_J = h/m`, and inertia about the centre of mass :math:`I_L = R^\top I_C R` with
:math:`I_C = I_O - (\|h\|^2 E - h h^\top)/m`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from dynid.exceptions import InputError

if TYPE_CHECKING:
    import pinocchio

    from dynid.model.robot import Robot

__all__ = [
    "PayloadFrame",
    "payload_frame",
    "rigid_body",
    "standard_parameters",
]


@dataclass(frozen=True)
class PayloadFrame:
    """The link a payload is fixed to, and the joint whose body carries it.

    Attributes:
        link: the link's name (a BODY frame of the model).
        joint: name of the joint whose body the link belongs to.
        joint_id: that joint's index in the Pinocchio model (1-based).
        index: that joint's index in the robot's joint order (0-based), = its body's row.
        rotation: orientation R of the link's frame in the joint's frame (3, 3).
        translation: origin p of the link's frame in the joint's frame (3,) [m].
    """

    link: str
    joint: str
    joint_id: int
    index: int
    rotation: np.ndarray
    translation: np.ndarray

    @property
    def columns(self) -> slice:
        """The payload's 10 columns in the robot's joint-torque regressor."""
        return slice(10 * self.index, 10 * self.index + 10)

    def placement(self) -> pinocchio.SE3:
        """The link's placement in the joint frame, as a Pinocchio ``SE3``."""
        return pin.SE3(self.rotation, self.translation)


def payload_frame(robot: Robot, link: str) -> PayloadFrame:
    """Locate ``link`` in the robot's model.

    Raises:
        InputError: an unknown link (the message lists the links), or one the robot does not
            move (fixed to the world, or the base).
    """
    model = robot.model
    bodies = [f for f in model.frames if f.type == pin.FrameType.BODY]
    found = [f for f in bodies if f.name == link]
    moving = [str(f.name) for f in bodies if f.parentJoint != 0]
    where = f"{robot.model_path}: " if robot.model_path is not None else ""
    if not found:
        raise InputError(
            f"{where}no link {link!r} (links the robot moves: {', '.join(moving)}); give --link "
            "the name of the link the payload is fixed to"
        )
    frame = found[0]
    joint_id = int(frame.parentJoint)
    if joint_id == 0:
        raise InputError(
            f"{where}link {link!r} is fixed to the world: no joint moves it, so no joint torque "
            f"measures a payload on it; give a link the robot moves ({', '.join(moving)})"
        )
    name = str(model.names[joint_id])
    return PayloadFrame(
        link=str(link),
        joint=name,
        joint_id=joint_id,
        index=list(robot.joint_names).index(name),
        rotation=np.array(frame.placement.rotation, dtype=float),
        translation=np.array(frame.placement.translation, dtype=float),
    )


def _symmetric(p: np.ndarray) -> np.ndarray:
    ixx, ixy, iyy, ixz, iyz, izz = p
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def rigid_body(
    frame: PayloadFrame, pi: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    r"""Mass [kg], COM (3,) [m] and inertia about the COM (3, 3) [kg·m²] in the link's frame.

    Args:
        frame: the payload's link.
        pi: its 10 standard parameters in the joint frame (module docstring).

    Returns:
        ``(mass, com, inertia, jacobian)``, the last the derivative (12, 10) of
        ``[com, inertia.ravel()]`` with respect to ``pi`` (to propagate a covariance; the mass
        is ``pi[0]`` itself).

    Raises:
        InputError: a mass that is not positive (no centre of mass).
    """
    pi = np.asarray(pi, dtype=float)
    m, h = float(pi[0]), pi[1:4]
    if not m > 0:
        raise InputError(f"payload mass {m:.6g} kg is not positive: it has no centre of mass")
    rot, p = frame.rotation, frame.translation
    c_joint = h / m
    com = rot.T @ (c_joint - p)
    inertia_o = _symmetric(pi[4:10])
    shift = (float(h @ h) * np.eye(3) - np.outer(h, h)) / m
    inertia = rot.T @ (inertia_o - shift) @ rot
    inertia = 0.5 * (inertia + inertia.T)
    jac = np.zeros((12, 10))
    # COM: c_J = h/m.
    jac[0:3, 0] = rot.T @ (-h / m**2)
    jac[0:3, 1:4] = rot.T / m
    # Inertia about the COM, rotated: linear in I_O, plus the shift's derivatives.
    basis = np.eye(6)
    for k in range(6):
        jac[3:, 4 + k] = (rot.T @ _symmetric(basis[k]) @ rot).ravel()
    jac[3:, 0] = (rot.T @ (shift / m) @ rot).ravel()
    for k in range(3):
        e = np.eye(3)[k]
        d_shift = (2.0 * h[k] * np.eye(3) - np.outer(e, h) - np.outer(h, e)) / m
        jac[3:, 1 + k] = -(rot.T @ d_shift @ rot).ravel()
    return m, com, inertia, jac


def standard_parameters(
    frame: PayloadFrame, mass: float, com: np.ndarray, inertia: np.ndarray
) -> np.ndarray:
    """The 10 standard parameters in the joint frame of a payload given in the link's frame.

    Args:
        frame: the payload's link.
        mass: [kg].
        com: centre of mass in the link's frame (3,) [m].
        inertia: inertia about the centre of mass in the link's axes (3, 3) [kg·m²].
    """
    body = pin.Inertia(float(mass), np.asarray(com, dtype=float), np.asarray(inertia, dtype=float))
    return np.asarray(frame.placement().act(body).toDynamicParameters(), dtype=float)
