"""The Monte Carlo case of any robot: standard parameters, judged on a held-out motion.

For a robot whose true parameters are its model file's (URDF, MJCF, a bundled or an
example-robot-data name):

1. Two exact logs are simulated once (:func:`dynid.simulation.simulator.simulate`, the PD loop of
   ``dynid simulate``): a training motion (``default_setpoint(robot, excitation, seed=seed)``)
   and a held-out one (the same excitation, another seed).
2. Draw ``d`` measures the training log with its own noise seed (16-bit A/D, σ = 1 LSB by
   default) and identifies it with each method as ``dynid identify`` does by default (standard
   inertial parameters, each joint's terms chosen from the data, the physically consistent
   fit), started from a model 30 % off (every body's mass, first and second moments and every
   joint term × 1.3 — a physically valid model).
3. The error measure is the one a user sees in ``dynid identify``'s validation: the relative
   RMS error of the torques the identified model predicts along the held-out motion (its exact
   q, q̇, q̈) against the applied ones, all joints pooled; the parts are the joints' errors.
   Standard parameters are not identifiable one by one, so the rows keep the *base* parameters
   (:func:`dynid.identification.base.base_parameters` of the rigid body), identified and true.

``perturb`` > 0 also perturbs the robot per draw
(:func:`dynid.model.parametrization.perturb_bodies`: masses and inertia elements × (1 ± U(perturb)),
centres of mass moved by ± U(0.1·perturb) m) and simulates both motions anew on the worker.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from dynid.dynamics.rigid import inverse_dynamics
from dynid.exceptions import DynidError, InputError
from dynid.fleet.draws import EXACT, Attempt, DrawRow, method_filter, method_rows
from dynid.fleet.item import one_line
from dynid.fleet.paper_case import START_FACTOR, draw_seed
from dynid.identification import identify, predict_at
from dynid.identification.base import base_parameters, structural_regressor
from dynid.identification.fitting import FitOptions
from dynid.model.parametrization import StandardInertial, perturb_bodies
from dynid.model.robot import Robot, load_robot
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate
from dynid.workflow.report import TorqueFit

if TYPE_CHECKING:
    from dynid.identification import IdentificationResult
    from dynid.identification.base import BaseParameters
    from dynid.logs import Log

__all__ = ["DEFAULT_DURATION", "RobotCase", "RobotLogs"]

#: Length of the training and held-out motions [s] when none is given.
DEFAULT_DURATION = 20.0
#: Centre-of-mass spread of a perturbed robot per unit of ``perturb`` [m].
_COM_SPREAD = 0.1
#: Seed offset of the held-out motion's set-point.
_HELD_OUT_SEED = 7919


@dataclass(frozen=True)
class RobotLogs:
    """The exact training and held-out logs of one robot (the data shared by the draws)."""

    train: Log
    held_out: Log


@functools.lru_cache(maxsize=4)
def _load(source: str) -> tuple[Robot, BaseParameters]:
    """The robot of ``source`` and its rigid-body base parameters (once per process)."""
    robot = load_robot(source)
    rigid = StandardInertial(robot)
    return robot, base_parameters(structural_regressor(robot.model), rigid.names)


def _copy(robot: Robot) -> Robot:
    return dataclasses.replace(robot, model=robot.model.copy())


def _with_bodies(robot: Robot, pi: np.ndarray, joint_factor: float = 1.0) -> Robot:
    """A copy of ``robot`` with standard parameters ``pi`` (nb·10,), joint terms × factor."""
    out = _copy(robot)
    model = out.model
    for i, row in enumerate(np.asarray(pi, dtype=float).reshape(-1, 10), start=1):
        model.inertias[i] = pin.Inertia.FromDynamicParameters(row)
    for name in ("armature", "damping", "friction"):
        setattr(model, name, joint_factor * np.asarray(getattr(model, name), dtype=float))
    return out


@dataclass(frozen=True)
class RobotCase:
    """The case of one robot (see the module); plain settings, so that it travels to workers.

    Build it with :meth:`RobotCase.of`, which loads the robot once to check it and to name the
    columns.

    Attributes:
        source: the robot: a URDF or MJCF path, ``"arm4"``, or an example-robot-data name.
        joints: its joints, in order.
        base_names: names of its rigid-body base parameters (the independent standard ones).
        excitation: ``"fourier"`` (default) or ``"steps"``
            (:func:`dynid.simulation.simulator.default_setpoint`).
        duration: length of both motions [s].
        seed: seed of the set-points and of every draw's noise (and perturbation).
        perturb: spread of a per-draw perturbation of the bodies (0: none).
        noise: sensor noise before quantisation [LSB].
        bits: A/D resolution.
    """

    source: str
    joints: tuple[str, ...]
    base_names: tuple[str, ...]
    excitation: str = "fourier"
    duration: float = DEFAULT_DURATION
    seed: int = 0
    perturb: float = 0.0
    noise: float = 1.0
    bits: int = 16

    metric = "heldout_error"

    @classmethod
    def of(
        cls,
        source: str,
        *,
        excitation: str = "fourier",
        duration: float | None = None,
        seed: int = 0,
        perturb: float = 0.0,
        noise: float = 1.0,
        bits: int = 16,
    ) -> RobotCase:
        """The case of ``source``, the robot loaded once here to check it and name the columns.

        Raises:
            ModelError: the model cannot be loaded.
            InputError: an unknown excitation, a bad duration or perturbation.
        """
        if excitation not in ("fourier", "steps"):
            raise InputError(f"unknown excitation {excitation!r}; use one of: fourier, steps")
        length = DEFAULT_DURATION if duration is None else duration
        if not (math.isfinite(length) and length > 0):
            raise InputError(f"duration must be > 0 [s], not {length}")
        if not (math.isfinite(perturb) and 0.0 <= perturb < 1.0):
            raise InputError(f"perturb must be a relative spread in [0, 1), not {perturb}")
        robot, base = _load(source)
        return cls(
            source=source,
            joints=robot.joint_names,
            base_names=tuple(base.names[i] for i in base.independent),
            excitation=excitation,
            duration=length,
            seed=seed,
            perturb=perturb,
            noise=noise,
            bits=bits,
        )

    @property
    def title(self) -> str:
        """The line above the summary table."""
        return (
            f"relative error of the torques predicted on a held-out motion ({self.source}, "
            "standard parameters and joint terms)"
        )

    @property
    def breakdown_names(self) -> tuple[str, ...]:
        """One held-out error per joint."""
        return tuple(f"heldout_error_{j}" for j in self.joints)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The rigid-body base parameters."""
        return self.base_names

    def settings(self) -> dict[str, float | int | str]:
        """What the case fixes."""
        return {
            "robot": self.source,
            "excitation": self.excitation,
            "duration": self.duration,
            "seed": self.seed,
            "perturb": self.perturb,
            "noise": self.noise,
            "bits": self.bits,
        }

    def truth(self, draw: int) -> np.ndarray:
        """Standard parameters (nb·10,) of the robot of draw ``draw``."""
        robot, _ = _load(self.source)
        if self.perturb == 0.0:
            return StandardInertial(robot).from_model(robot.model)
        return perturb_bodies(
            robot.model,
            seed=draw_seed(self.seed, draw, 1),
            mass=self.perturb,
            com=_COM_SPREAD * self.perturb,
            inertia=self.perturb,
        ).ravel()

    def simulate(self, truth: np.ndarray) -> RobotLogs:
        """The exact training and held-out logs of the robot with parameters ``truth``."""
        robot = _with_bodies(_load(self.source)[0], truth)
        logs = []
        for seed in (self.seed, self.seed + _HELD_OUT_SEED):
            setpoint = default_setpoint(robot, self.excitation, self.duration, seed=seed)
            logs.append(simulate(robot, setpoint, self.duration, measurement=Measurement.exact()))
        return RobotLogs(train=logs[0], held_out=logs[1])

    def shared(self) -> RobotLogs | None:
        """The exact logs of the nominal robot (``None`` when every draw simulates its own)."""
        return None if self.perturb > 0 else self.simulate(self.truth(0))

    def draw(self, shared: object, draw: int, methods: Sequence[str]) -> list[DrawRow]:
        """Draw ``draw``: measure (after simulating, when perturbed) and identify per method."""
        robot, base = _load(self.source)
        pi_true = self.truth(draw)
        truth_beta = tuple(float(v) for v in base.from_standard(pi_true))
        if isinstance(shared, RobotLogs):
            logs = shared
        else:
            try:
                logs = self.simulate(pi_true)
            except DynidError as err:  # a perturbed robot the PD loop cannot hold, say
                return [
                    DrawRow.failed(draw, m, one_line(err), truth_beta, math.nan, 0.0)
                    for m in methods
                ]
        train, held = logs.train, logs.held_out
        assert train.q_true is not None and train.tau_true is not None
        q, tau, info = Measurement(bits=self.bits, noise=self.noise).apply(
            robot, train.q_true, train.tau_true, draw_seed(self.seed, draw, 0)
        )
        log = dataclasses.replace(
            train, q=q, tau=tau, meta={**train.meta, "measurement": info}, source=f"draw {draw}"
        )
        start = _with_bodies(robot, START_FACTOR * pi_true, START_FACTOR)
        assert held.q_true is not None and held.dq is not None and held.ddq is not None
        assert held.tau_true is not None
        motion = (held.q_true, held.dq, held.ddq)
        start_error = _held_out_error(
            inverse_dynamics(start.model, start.model.createData(), *motion), held.tau_true
        )[0]
        nb10 = 10 * (robot.model.njoints - 1)

        def identify_one(method: str) -> tuple[IdentificationResult, np.ndarray]:
            est = method_filter(method, self.excitation, log.dt)
            with warnings.catch_warnings():
                # Identifiability notes of every draw would flood the terminal: the rows carry
                # the outcome.
                warnings.simplefilter("ignore")
                result = identify(
                    start,
                    log,
                    filter="auto" if est is None else est,
                    options=FitOptions(truth=method == EXACT),
                    terms="auto",
                )
            assert result.parametrization is not None  # every identification sets it
            return result, predict_at(start, result.parametrization, result.theta, *motion)

        def score(outcome: tuple[IdentificationResult, np.ndarray], seconds: float) -> Attempt:
            result, predicted = outcome
            assert held.tau_true is not None  # a simulated log
            overall, per_joint = _held_out_error(predicted, held.tau_true)
            beta = base.from_standard(np.asarray(result.theta[:nb10], dtype=float))
            return result.filter_name, (overall, per_joint, start_error), beta, seconds

        return method_rows(draw, methods, identify_one, score, truth_beta, start_error)


def _held_out_error(predicted: np.ndarray, applied: np.ndarray) -> tuple[float, tuple[float, ...]]:
    """Relative RMS error, all joints pooled, and per joint (fractions), as the report's."""
    fit = TorqueFit(
        label="held-out",
        sources=("held-out",),
        joint_names=tuple(f"j{i}" for i in range(applied.shape[1])),
        n_samples=applied.shape[0],
        torque_rms=np.sqrt(np.mean(applied**2, axis=0)),
        residual_rms=np.sqrt(np.mean((predicted - applied) ** 2, axis=0)),
    )
    return fit.relative_rms, tuple(float(v) for v in fit.nrmse)
