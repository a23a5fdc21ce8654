"""The optimiser of the design: SLSQP from screened random starts, then torques checked every Δ.

The criterion has many local optima, so SLSQP starts from the best ``starts`` of
``screen × starts`` seeded random trajectories scaled into the limits
(:meth:`~dynid.excite.problem.DesignProblem.random_start`). The condition number is minimised
through its smooth bound at increasing powers p (continuation,
:data:`~dynid.excite.criterion.SOFT_POWERS`): a low p shapes the whole spectrum, a high one its
ends. Starts are ranked by the condition number itself.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from dynid.dynamics import inverse_dynamics
from dynid.exceptions import ConstraintError
from dynid.excite.criterion import SOFT_POWERS
from dynid.excite.result import StartResult

if TYPE_CHECKING:
    from scipy.optimize import OptimizeResult

    from dynid.excite.problem import Constraint, DesignProblem

__all__ = ["dense_torque_usage", "enforce_dense_torque", "optimise_starts", "slsqp"]


def slsqp(
    problem: DesignProblem, x: np.ndarray, constraints: list[Constraint], iterations: int
) -> OptimizeResult:
    """One SLSQP run on the problem's objective from x (scipy's ``OptimizeResult``)."""
    import scipy.optimize

    return scipy.optimize.minimize(
        problem.objective,
        x,
        jac=problem.gradient,
        constraints=constraints,
        method="SLSQP",
        options={"maxiter": iterations, "ftol": 1e-9},
    )


def optimise_starts(
    problem: DesignProblem,
    constraints: list[Constraint],
    *,
    seed: int,
    starts: int,
    screen: int,
    max_iterations: int,
) -> tuple[np.ndarray, tuple[StartResult, ...]]:
    """The best feasible variables over the starts, and every start's outcome.

    Args:
        problem: the design problem.
        constraints: its constraints (:meth:`~dynid.excite.problem.DesignProblem.constraints`).
        seed: seed of the random candidates (candidate c is drawn with the seeds [seed, c]).
        starts: number of SLSQP starts.
        screen: random candidates screened per start.
        max_iterations: SLSQP iterations per start and per power.

    Raises:
        ConstraintError: if no start met the limits.
    """
    results: list[StartResult] = []
    best_x: np.ndarray | None = None
    best_f = np.inf
    # Screening: the landscape has many local optima, so the optimiser starts from the best
    # of many random candidates (cheap: one batched regressor call for all of them).
    candidates = np.array(
        [problem.random_start(np.random.default_rng([seed, c])) for c in range(screen * starts)]
    )
    scores = problem.values(candidates)
    # The condition number is minimised through its smooth bound at increasing powers p
    # (continuation): a low p shapes the whole spectrum, a high one its ends.
    powers = SOFT_POWERS if problem.criterion == "cond" else SOFT_POWERS[:1]
    for s in np.argsort(scores, kind="stable")[:starts].tolist():
        t0 = time.perf_counter()
        x = candidates[s]
        iterations, message = 0, ""
        for power in powers:
            problem.set_power(power)
            sol = slsqp(problem, x, constraints, max_iterations)
            x = np.asarray(sol.x, dtype=float)
            iterations += int(sol.get("nit", 0))
            message = str(sol.get("message", ""))
        feasible = problem.violation(x) <= 1e-6
        f = problem.objective(x)
        log_cond = problem.log_condition_number(x)
        results.append(
            StartResult(
                candidate=s,
                condition_number=float(np.exp(log_cond)),
                objective=f,
                feasible=feasible,
                iterations=iterations,
                seconds=time.perf_counter() - t0,
                message=message,
            )
        )
        # Starts are ranked by the figure the design is judged by: the condition number
        # itself for "cond" (the smooth bound is only the optimiser's means).
        rank = log_cond if problem.criterion == "cond" else f
        if feasible and rank < best_f:
            best_x, best_f = x, rank
    if best_x is None:
        raise ConstraintError(
            "no start of the optimiser met the limits; relax the limits (--margin, "
            "--torque-fraction) or lower the base frequency"
        )
    return best_x, tuple(results)


def dense_torque_usage(problem: DesignProblem, x: np.ndarray, dt: float) -> float:
    """Peak |τ| / allowed torque over one period sampled every ``dt`` (0 without torque limits)."""
    robot = problem.robot
    period = 2 * np.pi / problem.basis.omega
    t = dt * np.arange(int(np.ceil(period / dt)))
    q, dq, ddq = problem.states(x, problem.basis.matrices(t))
    tau = inverse_dynamics(robot.model, robot.data, q, dq, ddq)
    fin = np.isfinite(problem.limits.torque)
    if not np.any(fin):
        return 0.0
    return float((np.abs(tau[:, fin]) / problem.limits.torque[fin]).max())


def enforce_dense_torque(
    problem: DesignProblem,
    x: np.ndarray,
    constraints: list[Constraint],
    dt: float,
    iterations: int,
) -> np.ndarray:
    """Re-polish with a tighter torque bound until the torque limits hold at every Δ.

    Torques are not band-limited, so the coarse torque grid of the problem may miss a peak: the
    bound is lowered by the excess and SLSQP run again, up to four times.

    Raises:
        ConstraintError: if the limits still fail between the constraint samples.
    """
    if not problem.has_torque():
        return x
    for _ in range(4):
        peak = dense_torque_usage(problem, x, dt)
        if peak <= 1.0:
            return x
        problem.torque_rho *= 0.998 / peak
        x = np.asarray(slsqp(problem, x, constraints, iterations).x, dtype=float)
    peak = dense_torque_usage(problem, x, dt)
    if peak > 1.0:
        raise ConstraintError(
            f"the designed trajectory needs {peak:.1%} of the allowed torque between the "
            "constraint samples; raise grid_points (--grid-points)"
        )
    return x
