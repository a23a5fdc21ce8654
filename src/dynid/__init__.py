"""dynid: identify the dynamic parameters of robot arms from joint logs.

Derivatives come from the regressive differential filters of Cedro & Janecki; Pinocchio supplies the
rigid-body algorithms. Visualisation and the command line are not imported here, so ``import dynid``
stays light.

The names below are imported on first use (PEP 562): ``import dynid`` loads neither numpy, scipy
nor Pinocchio, so that ``dynid --help`` starts fast; ``from dynid import Robot`` imports what
``Robot`` needs and nothing else.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from dynid._version import __version__

if TYPE_CHECKING:
    from dynid.dynamics.rigid import forward_dynamics, inverse_dynamics
    from dynid.exceptions import DynidError, IdentifiabilityWarning
    from dynid.filters import RegressionFilter
    from dynid.identification.engine import identify
    from dynid.identification.result import IdentificationResult
    from dynid.logs import Log, read_log, write_log
    from dynid.model.parametrization import Parametrization, PointMassChain, StandardInertial
    from dynid.model.robot import Robot, load_robot
    from dynid.simulation.measurement import Measurement
    from dynid.simulation.setpoints import FourierSetpoint, StepSetpoint, TrajectorySetpoint
    from dynid.simulation.simulator import simulate
    from dynid.workflow.identify import identify_robot
    from dynid.workflow.predict import predict
    from dynid.workflow.report import IdentificationRefused, IdentificationReport

# No name here may be that of a subpackage or module of dynid: once it is imported, the package
# attribute is the module and ``__getattr__`` below is never asked.

#: Exported name → the module that defines it.
_EXPORTS = {
    "DynidError": "dynid.exceptions",
    "FourierSetpoint": "dynid.simulation.setpoints",
    "IdentifiabilityWarning": "dynid.exceptions",
    "IdentificationRefused": "dynid.workflow.report",
    "IdentificationReport": "dynid.workflow.report",
    "IdentificationResult": "dynid.identification.result",
    "Log": "dynid.logs",
    "Measurement": "dynid.simulation.measurement",
    "Parametrization": "dynid.model.parametrization",
    "PointMassChain": "dynid.model.parametrization",
    "RegressionFilter": "dynid.filters",
    "Robot": "dynid.model.robot",
    "StandardInertial": "dynid.model.parametrization",
    "StepSetpoint": "dynid.simulation.setpoints",
    "TrajectorySetpoint": "dynid.simulation.setpoints",
    "forward_dynamics": "dynid.dynamics.rigid",
    "identify": "dynid.identification.engine",
    "identify_robot": "dynid.workflow.identify",
    "inverse_dynamics": "dynid.dynamics.rigid",
    "load_robot": "dynid.model.robot",
    "predict": "dynid.workflow.predict",
    "read_log": "dynid.logs",
    "simulate": "dynid.simulation.simulator",
    "write_log": "dynid.logs",
}

__all__ = [
    "DynidError",
    "FourierSetpoint",
    "IdentifiabilityWarning",
    "IdentificationRefused",
    "IdentificationReport",
    "IdentificationResult",
    "Log",
    "Measurement",
    "Parametrization",
    "PointMassChain",
    "RegressionFilter",
    "Robot",
    "StandardInertial",
    "StepSetpoint",
    "TrajectorySetpoint",
    "__version__",
    "forward_dynamics",
    "identify",
    "identify_robot",
    "inverse_dynamics",
    "load_robot",
    "predict",
    "read_log",
    "simulate",
    "write_log",
]


def __getattr__(name: str) -> object:
    """Import an exported name on first use (PEP 562) and keep it in the module."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'dynid' has no attribute {name!r}")
    imported = importlib.import_module(module)
    value = imported if module == f"dynid.{name}" else getattr(imported, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
