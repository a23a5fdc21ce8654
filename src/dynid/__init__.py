"""dynid: identify the dynamic parameters of robot arms from joint logs.

Derivatives come from the regressive differential filters of Cedro & Janecki; Pinocchio supplies the
rigid-body algorithms. Visualisation and the command line are not imported here, so ``import dynid``
stays light.
"""

from dynid.exceptions import DynidError, IdentifiabilityWarning
from dynid.filters import RegressionFilter
from dynid.logs import Log, read_log, write_log
from dynid.robot import Robot, load_robot

__version__ = "0.1.0"

__all__ = [
    "DynidError",
    "IdentifiabilityWarning",
    "Log",
    "RegressionFilter",
    "Robot",
    "__version__",
    "load_robot",
    "read_log",
    "write_log",
]
