"""Workflows on files.

:func:`identify_robot` (check, load, read, identify, validate, self-check, write) and its
:class:`IdentificationReport`.
"""

from dynid.workflow.identify import METHODS, PLOT_FILES, identify_robot
from dynid.workflow.report import (
    IdentificationRefused,
    IdentificationReport,
    SelfCheck,
    TorqueFit,
    torque_fit,
)

__all__ = [
    "METHODS",
    "PLOT_FILES",
    "IdentificationRefused",
    "IdentificationReport",
    "SelfCheck",
    "TorqueFit",
    "identify_robot",
    "torque_fit",
]
