"""The robot model.

:class:`Robot` and :func:`load_robot` (URDF, MJCF, bundled, example-robot-data), the readers and
writers of each file format, and the parametrizations that map a parameter vector into the
model.
"""

from dynid.model.parametrization import (
    FRICTION_MODELS,
    Parametrization,
    PointMassChain,
    StandardInertial,
    perturb_bodies,
)
from dynid.model.robot import JointValues, Robot, bundled_model_path, load_robot, robot_from_model
from dynid.model.write import WrittenModel, model_format, write_identified_model

__all__ = [
    "FRICTION_MODELS",
    "JointValues",
    "Parametrization",
    "PointMassChain",
    "Robot",
    "StandardInertial",
    "WrittenModel",
    "bundled_model_path",
    "load_robot",
    "model_format",
    "perturb_bodies",
    "robot_from_model",
    "write_identified_model",
]
