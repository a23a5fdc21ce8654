"""Workflows on files.

:func:`identify_robot` (check, load, read, identify, validate, self-check, write) and its
:class:`IdentificationReport`.
"""

from dynid.workflow.identify import ESTIMATORS, FRICTION_MODELS, PLOT_FILES, identify_robot
from dynid.workflow.report import (
    IdentificationRefused,
    IdentificationReport,
    SelfCheck,
    TorqueFit,
    torque_fit,
)

__all__ = [
    "ESTIMATORS",
    "FRICTION_MODELS",
    "PLOT_FILES",
    "IdentificationRefused",
    "IdentificationReport",
    "SelfCheck",
    "TorqueFit",
    "identify_robot",
    "torque_fit",
]
