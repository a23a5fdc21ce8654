"""dynid: identify the dynamic parameters of robot arms from joint logs.

Derivatives come from the regressive differential filters of Cedro & Janecki; Pinocchio supplies the
rigid-body algorithms. Visualisation and the command line are not imported here, so ``import dynid``
stays light.
"""

from dynid.dynamics import forward_dynamics, inverse_dynamics
from dynid.exceptions import DynidError, IdentifiabilityWarning
from dynid.filters import RegressionFilter
from dynid.logs import Log, read_log, write_log
from dynid.measurement import Measurement
from dynid.parametrization import Parametrization, PointMassChain, StandardInertial
from dynid.pipeline import identify_robot
from dynid.report import IdentificationReport
from dynid.robot import Robot, load_robot
from dynid.setpoints import FourierSetpoint, StepSetpoint, TrajectorySetpoint

# ``simulate`` is deliberately not re-exported: binding the function here would shadow the
# ``dynid.simulate`` module (``import dynid.simulate as sim`` would then give the function).
# Use ``from dynid.simulate import simulate``.

__version__ = "0.1.0"

__all__ = [
    "DynidError",
    "FourierSetpoint",
    "IdentifiabilityWarning",
    "IdentificationReport",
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
    "identify_robot",
    "inverse_dynamics",
    "load_robot",
    "read_log",
    "write_log",
]
