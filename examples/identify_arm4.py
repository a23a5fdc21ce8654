"""Identify the paper's arm from a simulated 16-bit, noisy log, as a library user would.

Shows: simulate a closed-loop log, identify the paper's masses and lengths with the regressive
filters (automatic filter choice), and compare with finite differences. Run:
``python examples/identify_arm4.py [--duration S]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import warnings

import numpy as np

from dynid import load_robot
from dynid.exceptions import IdentifiabilityWarning
from dynid.identification.engine import identify
from dynid.identification.fitting import FitOptions
from dynid.model.parametrization import PointMassChain
from dynid.paper.run import THETA_TRUE, excitation_spec, setpoint
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import simulate

THETA = np.array(THETA_TRUE)  # [kg] x4, [m] x4 (the paper's θ)


def main(duration: float = 30.0) -> dict[str, float]:
    """Simulate, identify, print a table; return the largest relative error per method."""
    robot = load_robot("arm4")
    # The band-limited multisine of `dynid paper`, stronger than the default for m1's sake.
    spec = dataclasses.replace(excitation_spec("fourier"), duration=duration)
    log = simulate(
        robot, setpoint(robot, spec), duration, measurement=Measurement(bits=16, noise=1.0)
    )
    param = PointMassChain(robot)
    errors = {}
    for label, estimator in (("regressive (auto)", "auto"), ("finite differences", "finite")):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IdentifiabilityWarning)
            result = identify(
                robot,
                log,
                parametrization=param,
                filter=estimator,
                options=FitOptions(start=1.3 * THETA),
            )
        err = np.abs(result.theta / THETA - 1)
        errors[label] = float(err.max())
        print(f"{label:20s} {result.filter_name:30s} max error {100 * err.max():9.3f} %")
        if caught:
            print(f"   {len(caught)} identifiability warnings, e.g.: {caught[0].message}")
        print(
            "   "
            + "  ".join(f"{n}={v:.4g}" for n, v in zip(param.names, result.theta, strict=True))
        )
    return errors


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="log length [s]")
    main(parser.parse_args().duration)
