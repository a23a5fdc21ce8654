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
    from dynid.dynamics import forward_dynamics, inverse_dynamics
    from dynid.exceptions import DynidError, IdentifiabilityWarning
    from dynid.filters import RegressionFilter
    from dynid.identify import identify
    from dynid.identify.result import IdentificationResult
    from dynid.logs import Log, read_log, write_log
    from dynid.measurement import Measurement
    from dynid.parametrization import Parametrization, PointMassChain, StandardInertial
    from dynid.pipeline import identify_robot
    from dynid.report import IdentificationRefused, IdentificationReport
    from dynid.robot import Robot, load_robot
    from dynid.setpoints import FourierSetpoint, StepSetpoint, TrajectorySetpoint

# ``simulate`` is deliberately not exported: binding the function here would shadow the
# ``dynid.simulate`` module (``import dynid.simulate as sim`` would then give the function).
# Use ``from dynid.simulate import simulate``. For the same reason no name here may be that of a
# submodule: once the submodule is imported, the package attribute is the module and
# ``__getattr__`` below is never asked. The one exception is ``identify``: the package
# ``dynid.identify`` is itself callable as its front door, so the name is the package.

#: Exported name → the module that defines it.
_EXPORTS = {
    "DynidError": "dynid.exceptions",
    "FourierSetpoint": "dynid.setpoints",
    "IdentifiabilityWarning": "dynid.exceptions",
    "IdentificationRefused": "dynid.report",
    "IdentificationReport": "dynid.report",
    "IdentificationResult": "dynid.identify.result",
    "Log": "dynid.logs",
    "Measurement": "dynid.measurement",
    "Parametrization": "dynid.parametrization",
    "PointMassChain": "dynid.parametrization",
    "RegressionFilter": "dynid.filters",
    "Robot": "dynid.robot",
    "StandardInertial": "dynid.parametrization",
    "StepSetpoint": "dynid.setpoints",
    "TrajectorySetpoint": "dynid.setpoints",
    "forward_dynamics": "dynid.dynamics",
    "identify": "dynid.identify",
    "identify_robot": "dynid.pipeline",
    "inverse_dynamics": "dynid.dynamics",
    "load_robot": "dynid.robot",
    "read_log": "dynid.logs",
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
    "read_log",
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
