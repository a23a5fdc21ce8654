"""Closed-loop simulation.

PD control, set-points, the sensor model and the RK4 simulator that writes logs with ground
truth: ``simulate(robot, setpoint, duration, controller=PD(...), integrator=RK4(...),
measurement=Measurement(...))``.
"""

from dynid.simulation.control import (
    CONTROLLERS,
    DEFAULT_DAMPING_RATIO,
    DEFAULT_MAX_SAG,
    DEFAULT_NATURAL_FREQUENCY,
    PD,
    check_gains,
    default_gains,
    fastest_mode,
    static_equilibrium,
)
from dynid.simulation.measurement import Measurement
from dynid.simulation.setpoints import (
    DEFAULT_CUTOFF,
    FourierSetpoint,
    Setpoint,
    StepSetpoint,
    TrajectorySetpoint,
)
from dynid.simulation.simulator import (
    MAX_SAMPLES_PER_STEP,
    RK4,
    STABLE_BOUND,
    STEP_BOUND,
    default_setpoint,
    simulate,
)

__all__ = [
    "CONTROLLERS",
    "DEFAULT_CUTOFF",
    "DEFAULT_DAMPING_RATIO",
    "DEFAULT_MAX_SAG",
    "DEFAULT_NATURAL_FREQUENCY",
    "MAX_SAMPLES_PER_STEP",
    "PD",
    "RK4",
    "STABLE_BOUND",
    "STEP_BOUND",
    "FourierSetpoint",
    "Measurement",
    "Setpoint",
    "StepSetpoint",
    "TrajectorySetpoint",
    "check_gains",
    "default_gains",
    "default_setpoint",
    "fastest_mode",
    "simulate",
    "static_equilibrium",
]
