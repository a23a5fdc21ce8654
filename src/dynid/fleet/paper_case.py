"""The paper's Monte Carlo case: arm4, θ = masses and lengths of the point-mass chain.

Each draw runs the paper's identification (:func:`dynid.paper.run.identify_log`, started 30 % off)
on a fresh draw of the sensor (16-bit A/D, σ = 1 LSB by default); the error measure is the max
relative error of θ̂.

- The exact simulation is made once (:func:`dynid.paper.run.make_logs`) and sent to every worker;
  draw ``d`` measures it with the noise seed derived from ``(seed, d)``, so a draw is the same
  whichever worker runs it, and in whichever order.
- ``perturb`` > 0 also perturbs the arm for each draw (θ_d = θ (1 + perturb·N(0, 1)), clipped
  to ≥ 10 % of θ) and simulates it anew on the worker; errors are then relative to θ_d.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dynid.exceptions import DynidError, InputError
from dynid.filters.spec import is_auto
from dynid.fleet.draws import Attempt, DrawRow, method_filter, method_rows
from dynid.fleet.item import one_line
from dynid.logs import Log
from dynid.model.parametrization import PointMassChain
from dynid.model.robot import load_robot
from dynid.paper.run import (
    EXCITATIONS,
    METHODS,
    THETA_TRUE,
    PaperRow,
    excitation_spec,
    identify_log,
    make_logs,
)
from dynid.simulation.measurement import Measurement

if TYPE_CHECKING:
    from dynid.filters.base import DerivativeFilter

__all__ = ["PARAMETERS", "START_FACTOR", "PaperCase", "draw_seed", "simulate_case"]

#: arm4's parameters, in θ order.
PARAMETERS = ("m1", "m2", "m3", "m4", "l1", "l2", "l3", "l4")
#: Every identification starts at this multiple of the true θ (the paper's 30 % off).
START_FACTOR = 1.3
#: Smallest perturbed parameter, as a share of the nominal one.
_FLOOR = 0.1


def draw_seed(seed: int, draw: int, stream: int) -> int:
    """An independent seed for ``stream`` of draw ``draw`` of a run seeded ``seed``."""
    return int(np.random.SeedSequence([seed, draw, stream]).generate_state(1)[0])


def simulate_case(
    excitation: str, duration: float | None, seed: int, truth: Sequence[float]
) -> Log:
    """The exact log of the arm4 with parameters ``truth`` under the paper's ``excitation``."""
    spec = excitation_spec(excitation)
    if duration is not None:
        spec = dataclasses.replace(spec, duration=duration)
    robot = load_robot("arm4")
    PointMassChain(robot).apply(robot.model, list(truth))
    return make_logs(robot, spec, seed=seed, logs=("exact",))["exact"]


@dataclass(frozen=True)
class PaperCase:
    """The arm4 case (see the module); plain settings, so that it travels to Dask workers.

    Attributes:
        excitation: ``"steps"`` (the paper's) or ``"fourier"``.
        duration: log length [s] (``None``: the excitation's, 20 s for the steps).
        seed: seed of the set-point and of every draw's noise (and perturbation).
        perturb: relative standard deviation of a per-draw perturbation of θ (0: none).
        noise: sensor noise before quantisation [LSB].
        bits: A/D resolution.
    """

    excitation: str = "steps"
    duration: float | None = None
    seed: int = 0
    perturb: float = 0.0
    noise: float = 1.0
    bits: int = 16

    title = "max relative parameter error over the draws (arm4, θ = masses and lengths)"
    metric = "max_rel_error"
    breakdown_names = tuple(f"rel_error_{p}" for p in PARAMETERS)
    parameter_names = PARAMETERS

    def __post_init__(self) -> None:
        if self.excitation not in EXCITATIONS:
            raise InputError(
                f"unknown excitation {self.excitation!r}; use one of: {', '.join(EXCITATIONS)}"
            )
        if not (0.0 <= self.perturb < 1.0):
            raise InputError(
                f"perturb must be a relative standard deviation in [0, 1), not {self.perturb}"
            )

    def settings(self) -> dict[str, float | int | str]:
        """What the case fixes."""
        return {
            "robot": "arm4",
            "excitation": self.excitation,
            "duration": float("nan") if self.duration is None else self.duration,
            "seed": self.seed,
            "perturb": self.perturb,
            "noise": self.noise,
            "bits": self.bits,
        }

    def truth(self, draw: int) -> tuple[float, ...]:
        """θ of the arm of draw ``draw``."""
        if self.perturb == 0.0:
            return tuple(THETA_TRUE)
        rng = np.random.default_rng(draw_seed(self.seed, draw, 1))
        nominal = np.asarray(THETA_TRUE)
        theta = nominal * (1.0 + self.perturb * rng.standard_normal(nominal.size))
        return tuple(float(v) for v in np.maximum(theta, _FLOOR * nominal))

    def shared(self) -> Log | None:
        """The exact log of the nominal arm (``None`` when every draw simulates its own)."""
        if self.perturb > 0:
            return None
        return simulate_case(self.excitation, self.duration, self.seed, self.truth(0))

    def draw(self, shared: object, draw: int, methods: Sequence[str]) -> list[DrawRow]:
        """Draw ``draw``: measure (after simulating, when perturbed) and identify per method."""
        truth = self.truth(draw)
        exact = shared if isinstance(shared, Log) else None
        if exact is None:
            try:
                exact = simulate_case(self.excitation, self.duration, self.seed, truth)
            except DynidError as err:  # a perturbed arm the PD loop cannot hold, say
                return [
                    DrawRow.failed(draw, m, one_line(err), truth, math.nan, 0.0) for m in methods
                ]
        sensor = Measurement(bits=self.bits, noise=self.noise)
        assert exact.q_true is not None and exact.tau_true is not None
        q, tau, info = sensor.apply(
            load_robot("arm4"), exact.q_true, exact.tau_true, draw_seed(self.seed, draw, 0)
        )
        log = dataclasses.replace(
            exact, q=q, tau=tau, meta={**exact.meta, "measurement": info}, source=f"draw {draw}"
        )

        def identify(method: str) -> PaperRow:
            how: str | DerivativeFilter
            if is_auto(method):
                how = "regressive-harris"  # the paper's name of the automatic choice
            elif method in METHODS:
                how = method
            else:
                est = method_filter(method, self.excitation, log.dt)
                assert est is not None and not isinstance(est, str)
                how = est
            return identify_log(
                log, how, self.excitation, start_factor=START_FACTOR, truth=truth,
                label=f"draw {draw}",
            )  # fmt: skip

        def score(row: PaperRow, _: float) -> Attempt:
            # The seconds of the paper's identification itself, as its table reports them.
            rel = row.rel_errors(truth)
            errors = (float(np.max(np.abs(rel))), rel, START_FACTOR - 1.0)
            return row.filter_name, errors, row.theta, row.seconds

        return method_rows(draw, methods, identify, score, truth, START_FACTOR - 1.0)
