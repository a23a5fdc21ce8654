"""Payload identification: a load's mass, centre of mass and inertia from logs of a known robot.

:func:`identify_payload` fits the 10 inertial parameters of a payload fixed to a link to the
torques the robot's known model (identified before, without the load) leaves unexplained
(:mod:`dynid.payload.estimate`); :func:`write_payload_urdf` adds it to a copy of the URDF as a
fixed child link (:mod:`dynid.payload.urdf`). ``dynid payload`` runs both.
"""

from dynid.payload.estimate import MAX_COM_STD, MAX_MASS_STD, identify_payload
from dynid.payload.frame import PayloadFrame, payload_frame, rigid_body, standard_parameters
from dynid.payload.known import KnownRobot, known_robot
from dynid.payload.result import PayloadResult
from dynid.payload.urdf import (
    PayloadInertia,
    check_payload_link,
    render_payload_urdf,
    write_payload_urdf,
)

__all__ = [
    "MAX_COM_STD",
    "MAX_MASS_STD",
    "KnownRobot",
    "PayloadFrame",
    "PayloadInertia",
    "PayloadResult",
    "check_payload_link",
    "identify_payload",
    "known_robot",
    "payload_frame",
    "render_payload_urdf",
    "rigid_body",
    "standard_parameters",
    "write_payload_urdf",
]
