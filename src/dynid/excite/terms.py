"""What a design is for: the joint terms of the regressor, or only a payload's 10 parameters."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dynid.dynamics.terms import LOAD_TERMS, TERMS, JointTerms
from dynid.exceptions import InputError
from dynid.payload.frame import payload_frame

if TYPE_CHECKING:
    from dynid.model.robot import Robot

__all__ = ["design_terms", "payload_columns"]


def design_terms(robot: Robot, terms: str | JointTerms | None) -> JointTerms:
    """The joint terms a design is for.

    Args:
        robot: the :class:`~dynid.model.robot.Robot`.
        terms: a :class:`~dynid.dynamics.terms.JointTerms`, or terms every joint has,
            comma-separated (``"armature,viscous,coulomb,offset"``; ``"none"`` or ``None``: no
            terms).

    Raises:
        InputError: an unknown term, a load term (its column needs an identified robot), joint
            terms for other joints.
    """
    joints = tuple(robot.joint_names)
    if terms is None:
        return JointTerms.uniform(joints, [])
    if isinstance(terms, str):
        names = [t.strip() for t in terms.split(",") if t.strip() and t.strip() != "none"]
        unknown = [t for t in names if t not in TERMS]
        if unknown:
            raise InputError(f"unknown joint term {unknown[0]!r} (terms: {', '.join(TERMS)})")
        terms = JointTerms.uniform(joints, names)
    if terms.joints != joints:
        raise InputError(
            f"joint terms for joints {', '.join(terms.joints)}; the robot has {', '.join(joints)}"
        )
    load = [t for t in LOAD_TERMS if terms.has(t)]
    if load:
        raise InputError(
            f"joint term {load[0]!r} needs the torques of an identified robot; design without it"
        )
    return terms


def payload_columns(robot: Robot, link: str | None, terms: JointTerms) -> np.ndarray | None:
    """The 10 regressor columns of the body carrying a payload on ``link`` (None: no payload).

    A payload fixed to a link adds its 10 inertial parameters to the body of the joint that
    moves the link (expressed in that joint's frame: a fixed linear map from the link's frame,
    which changes no determinant ratio). With the robot known, only they are unknown.

    Raises:
        InputError: an unknown link or one the robot does not move; joint terms with a payload.
    """
    if link is None:
        return None
    if terms.width:
        raise InputError(
            "a payload design has the robot known, joint terms included: drop --terms, "
            "--armature and --friction"
        )
    frame = payload_frame(robot, link)
    return np.arange(frame.columns.start, frame.columns.stop)
