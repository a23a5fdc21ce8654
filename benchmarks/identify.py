"""The paper's speed claim: inverse-model identification against output error (issue 4, §3).

The paper (section "Identification") says its inverse-model method needs no differential equation
solved per iteration, unlike the classic output-error method, which "allows speeding up the
identification procedure significantly". Both are run here on the same arm4 log — the
``dynid paper`` table's quantised + noise log (16-bit A/D, σ = 1 LSB) of the chosen excitation —
from the same start, 30 % above the truth on every parameter:

- **inverse model** (eq. (25)): :func:`dynid.identification.engine.identify` with the automatic
  regressive filter choice (its ~15 rehearsal identifications included in the time), and, for
  reference, the same identification with the chosen filter given directly;
- **output error**: for every candidate θ the closed loop is simulated with
  :func:`dynid.simulation.simulator.simulate` — the same set-point, the same PD gains and the same
  start pose as the log, the simulator that made the log (an advantage: no model error) — and
  ``scipy.optimize.least_squares`` (trust-region reflective, the parametrization's bounds,
  2-point finite-difference Jacobian) fits the simulated to the measured positions.

Printed: wall time, CPU time, solver evaluations (simulations for output error), worst relative
parameter error, θ̂, and the ratios. Goal: inverse model ≥ 20× faster at equal or better accuracy.

Run: ``PYTHONPATH=src python benchmarks/identify.py [--excitation fourier|steps] [--seed 0]``
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import scipy.optimize

from dynid.exceptions import SimulationError
from dynid.identification.engine import identify
from dynid.identification.fitting import FitOptions
from dynid.model.parametrization import PointMassChain
from dynid.model.robot import load_robot
from dynid.paper.run import MAX_EVALUATIONS, MAX_SAMPLES, THETA_TRUE, excitation_spec, make_logs
from dynid.simulation.control import PD
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate

GOAL = 20.0


def inverse_model(log, start, filter="auto"):
    """θ̂ by eq. (25) from ``log``, the identifying model holding ``start``."""
    robot = load_robot("arm4")
    param = PointMassChain(robot)
    param.apply(robot.model, start)
    result = identify(
        robot,
        log,
        parametrization=param,
        filter=filter,
        options=FitOptions(start=start, max_samples=MAX_SAMPLES, max_evaluations=MAX_EVALUATIONS),
    )
    return result.theta, result.solver_evaluations, result


def output_error(log, setpoint, start, max_nfev):
    """θ̂ minimising Σ ‖q_sim(θ) − q_measured‖² over closed-loop simulations.

    Also returns the trace ``[(seconds since start, cost, θ)]`` of every evaluation, to find when
    the solver's best point so far first reached a given accuracy.
    """
    robot = load_robot("arm4")
    param = PointMassChain(robot)
    kp, kd = np.asarray(log.meta["kp"]), np.asarray(log.meta["kd"])
    q0 = np.asarray(log.meta["q0"])
    duration = log.meta["duration"]
    evaluations = 0
    failed = 0
    trace = []
    t0 = time.perf_counter()

    def residual(theta: np.ndarray) -> np.ndarray:
        nonlocal evaluations, failed
        evaluations += 1
        out = _residual(theta)
        trace.append((time.perf_counter() - t0, float(out @ out), np.array(theta)))
        return out

    def _residual(theta: np.ndarray) -> np.ndarray:
        nonlocal failed
        param.apply(robot.model, theta)
        try:
            sim = simulate(
                robot,
                setpoint,
                duration,
                controller=PD(kp=kp, kd=kd),
                q0=q0,
                measurement=Measurement.exact(),
            )
        except SimulationError:
            # A candidate whose closed loop diverges: a large, finite residual steers away.
            failed += 1
            return np.full(log.q.size, 10.0)
        return (sim.q - log.q).reshape(-1)

    sol = scipy.optimize.least_squares(
        residual,
        start,
        bounds=(param.lower, param.upper),
        method="trf",
        x_scale=np.abs(start),
        max_nfev=max_nfev,
    )
    return sol.x, evaluations, failed, sol, trace


def reached(trace, target):
    """(seconds, evaluations) after which the best point so far is within ``target``, or None."""
    best = np.inf
    for k, (seconds, cost, theta) in enumerate(trace):
        if cost < best:
            best = cost
            if _err(theta) <= target:
                return seconds, k + 1
    return None


def _err(theta):
    truth = np.asarray(THETA_TRUE)
    return float(np.max(np.abs(np.asarray(theta) - truth) / truth))


def _timed(fn, *args, **kwargs):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - w0, time.process_time() - c0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--excitation", choices=("fourier", "steps"), default="fourier")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--start", type=float, default=1.3, help="start = START × θ")
    parser.add_argument(
        "--max-simulations",
        type=int,
        default=400,
        help="cap on the output-error residual evaluations (default 400)",
    )
    args = parser.parse_args()
    warnings.simplefilter("ignore")

    truth_robot = load_robot("arm4")
    spec = excitation_spec(args.excitation)
    log = make_logs(truth_robot, spec, seed=args.seed, logs=("quantized+noise",))["quantized+noise"]
    setpoint = default_setpoint(
        truth_robot, spec.name, spec.duration, seed=args.seed, **spec.options
    )
    start = args.start * np.asarray(THETA_TRUE)
    print(
        f"arm4, {spec.name} excitation ({spec.description}), {spec.duration:g} s at 1 kHz, "
        f"quantized+noise log (seed {args.seed}); start = {args.start:g} θ"
    )

    (theta_i, nfev_i, res_i), wall_i, cpu_i = _timed(inverse_model, log, start)
    chosen = res_i.filter
    (theta_f, nfev_f, _), wall_f, cpu_f = _timed(inverse_model, log, start, filter=chosen)
    (theta_o, nfev_o, failed, sol, trace), wall_o, cpu_o = _timed(
        output_error, log, setpoint, start, args.max_simulations
    )

    rows = [
        (f"inverse model, auto filter ({res_i.filter_name})", wall_i, cpu_i, nfev_i, theta_i),
        (f"inverse model, {chosen.name} given", wall_f, cpu_f, nfev_f, theta_f),
        ("output error (closed-loop simulations)", wall_o, cpu_o, nfev_o, theta_o),
    ]
    print(f"\n{'method':<56}{'wall [s]':>9}{'CPU [s]':>9}{'evals':>7}{'max err':>10}")
    for label, wall, cpu, nfev, theta in rows:
        print(f"{label:<56}{wall:>9.2f}{cpu:>9.2f}{nfev:>7}{100 * _err(theta):>9.3g}%")
    print("\nθ̂:")
    print(f"  {'true':<12}" + "".join(f"{v:>10.5g}" for v in THETA_TRUE))
    for label, theta in (("inverse", theta_i), ("output error", theta_o)):
        print(f"  {label:<12}" + "".join(f"{v:>10.5g}" for v in theta))
    status = sol.message + (f"; {failed} diverged simulations" if failed else "")
    print(f"\noutput-error solver: {status}")
    ratio_wall, ratio_cpu = wall_o / wall_i, cpu_o / cpu_i
    accurate = _err(theta_i) <= _err(theta_o)
    print(
        f"inverse model (auto filter) is {ratio_wall:.1f}× faster (wall), {ratio_cpu:.1f}× (CPU); "
        f"with the filter given: {wall_o / wall_f:.0f}× (wall)"
    )
    print(
        f"accuracy: inverse {100 * _err(theta_i):.3g} % vs output error {100 * _err(theta_o):.3g} %"
        f" ({'equal or better' if accurate else 'WORSE'})"
    )
    hit = reached(trace, _err(theta_i))
    if hit is None:
        print("output error never reached the inverse model's accuracy")
        met = False
    else:
        seconds, count = hit
        print(
            f"output error first reached the inverse model's accuracy "
            f"({100 * _err(theta_i):.3g} %) after {count} simulations, {seconds:.1f} s: the "
            f"inverse model is {seconds / wall_i:.1f}× faster at equal accuracy "
            f"({seconds / wall_f:.0f}× with the filter given)"
        )
        met = seconds / wall_i >= GOAL
    print(f"goal ≥ {GOAL:g}× faster at equal or better accuracy: {'met' if met else 'NOT met'}")


if __name__ == "__main__":
    main()
