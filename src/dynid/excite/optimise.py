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
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.optimize

from dynid.dynamics.rigid import inverse_dynamics
from dynid.exceptions import ConstraintError, InputError
from dynid.excite.result import StartResult

if TYPE_CHECKING:
    from scipy.optimize import OptimizeResult

    from dynid.excite.problem import Constraint, DesignProblem

__all__ = [
    "DEFAULT_BASELINE",
    "DEFAULT_GRID_POINTS",
    "DEFAULT_MAX_ITERATIONS",
    "DEFAULT_SCREEN",
    "DEFAULT_STARTS",
    "FEASIBLE",
    "Search",
    "dense_torque_usage",
    "enforce_dense_torque",
    "optimise_starts",
    "retreat",
    "slsqp",
]

#: Default number of optimiser starts that must succeed (a failed start is replaced by the next
#: candidate). Two: with the D-criterion the best-scored start alone identified less steadily
#: from a simulated run than the better of two.
DEFAULT_STARTS = 2
#: Default number of random candidates screened per start.
DEFAULT_SCREEN = 16
#: Default SLSQP iterations per start and per power of the smooth condition number.
DEFAULT_MAX_ITERATIONS = 200
#: Default constraint samples per period of the highest harmonic.
DEFAULT_GRID_POINTS = 16
#: Default number of random trajectories a design is rated against.
DEFAULT_BASELINE = 200

#: Largest constraint violation (units of the limits) of a feasible point.
FEASIBLE = 1e-6
#: Iterates in a row far outside the limits after which an SLSQP run is stopped.
LOST = 3
#: SLSQP's tolerance on the objective. 1e-6 rather than 1e-9: on UR5 (D-criterion, whose value
#: is −log det^(1/r) ≈ −11.5) the same optimum to 1e-3 in 30 instead of 44 iterations.
FTOL = 1e-6


@dataclass(frozen=True)
class Search:
    """How a design's optimum is searched for, and what it is rated against.

    Attributes:
        seed: seed of the random starts and of the random baseline (candidate c is drawn with
            the seed sequence [seed, c]).
        starts: number of SLSQP starts that must succeed: the best of ``screen × starts``
            random trajectories within the limits (a failed start is replaced by the next
            candidate, up to 2 starts + 1 in all).
        screen: random candidates screened per start.
        max_iterations: SLSQP iterations per start and per power of the smooth condition
            number (:data:`~dynid.excite.criterion.SOFT_POWERS`).
        objective_points: samples per period of the objective's regressor (``None``: 12·H, at
            least 48).
        grid_points: constraint samples per period of the highest harmonic (torques: 8).
        evaluation_points: samples per period of the reported figures (``None``:
            max(200, 24·H)).
        baseline: number of random trajectories the design is rated against
            (:func:`~dynid.excite.baseline.random_fourier`).

    Raises:
        InputError: counts that are not integers, or too small.
    """

    seed: int = 0
    starts: int = DEFAULT_STARTS
    screen: int = DEFAULT_SCREEN
    max_iterations: int = DEFAULT_MAX_ITERATIONS
    objective_points: int | None = None
    grid_points: int = DEFAULT_GRID_POINTS
    evaluation_points: int | None = None
    baseline: int = DEFAULT_BASELINE

    def __post_init__(self) -> None:
        for name, least in (
            ("starts", 1),
            ("grid_points", 4),
            ("screen", 1),
            ("max_iterations", 1),
            ("baseline", 0),
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, np.integer)) and value >= least):
                raise InputError(f"{name} must be an integer >= {least}, got {value!r}")

    def objective_samples(self, harmonics: int) -> int:
        """Samples per period of the objective for H = ``harmonics``."""
        return max(48, 12 * harmonics) if self.objective_points is None else self.objective_points

    def evaluation_samples(self, harmonics: int) -> int:
        """Samples per period of the reported figures for H = ``harmonics``."""
        if self.evaluation_points is None:
            return max(200, 24 * harmonics)
        return self.evaluation_points


def slsqp(
    problem: DesignProblem,
    x: np.ndarray,
    constraints: list[Constraint],
    iterations: int,
    free: Callable[[np.ndarray], bool] | None = None,
) -> OptimizeResult:
    """One SLSQP run on the problem's objective from x (scipy's ``OptimizeResult``).

    SLSQP may leave the feasible set for good when the linearised torque limits contradict
    the linear ones ("Inequality constraints incompatible"; seen on UR5 with the D-criterion,
    where the iterate then ran far outside every limit): the best feasible iterate is kept, and
    returned in ``x`` when the last one is infeasible (``message`` says so). Such a run is
    stopped after :data:`LOST` iterates in a row beyond the limits by more than 0.1 %: it did not
    come back in the cases seen, and its iterations were the most expensive. With ``free`` (a
    collision check), only collision-free iterates count as feasible.
    """
    best: list[tuple[float, np.ndarray]] = []
    lost = [0]
    if problem.violation(x) <= FEASIBLE and (free is None or free(x)):
        best.append((problem.objective(x), x.copy()))

    def watch(xk: np.ndarray) -> None:
        v = problem.violation(xk)
        if v <= FEASIBLE:
            f = problem.objective(xk)
            if (not best or f < best[0][0]) and (free is None or free(xk)):
                best[:] = [(f, xk.copy())]
        lost[0] = lost[0] + 1 if v > 1e-3 else 0
        if best and lost[0] >= LOST:
            raise StopIteration

    # scipy-stubs type a constraint dict's fun as scalar-valued; SLSQP takes vector-valued ones.
    sol = scipy.optimize.minimize(  # type: ignore[call-overload]
        problem.objective,
        x,
        jac=problem.gradient,
        constraints=constraints,
        method="SLSQP",
        callback=watch,
        options={"maxiter": iterations, "ftol": FTOL},
    )
    if best and (
        problem.violation(sol.x) > FEASIBLE
        or (free is not None and not np.array_equal(sol.x, best[0][1]) and not free(sol.x))
    ):
        sol.x = best[0][1]
        sol.message = f"{sol.message} (best feasible iterate kept)"
    return sol


def retreat(
    problem: DesignProblem,
    safe: np.ndarray,
    goal: np.ndarray,
    free: Callable[[np.ndarray], bool],
    steps: int = 7,
) -> np.ndarray | None:
    """The point of the segment from ``safe`` to ``goal`` nearest ``goal`` that is free.

    ``free(z)``: whether z is collision-free. Bisection on z(α) = safe + α (goal − safe), every
    point also within the limits (the linear ones hold on the whole segment; the torque and
    motion floor are checked). ``None`` if nothing beyond α = 0 is (then ``safe`` itself is the
    answer only if it is free).
    """

    def ok(z: np.ndarray) -> bool:
        return problem.violation(z) <= FEASIBLE and free(z)

    if ok(goal):
        return goal.copy()
    found = _shrink(goal, safe, ok, steps)
    if found is None and ok(safe):
        return safe.copy()
    return found


def _shrink(
    goal: np.ndarray, anchor: np.ndarray, free: Callable[[np.ndarray], bool], steps: int = 7
) -> np.ndarray | None:
    """The free point of the segment anchor → goal nearest goal (bisection; None if none)."""
    lo, hi, found = 0.0, 1.0, None
    for _ in range(steps):
        alpha = 0.5 * (lo + hi)
        z = anchor + alpha * (goal - anchor)
        if free(z):
            lo, found = alpha, z
        else:
            hi = alpha
    return found


def optimise_starts(
    problem: DesignProblem,
    constraints: list[Constraint],
    search: Search,
    *,
    free: Callable[[np.ndarray], bool] | None = None,
    dense_free: Callable[[np.ndarray], bool] | None = None,
    anchor: np.ndarray | None = None,
) -> tuple[np.ndarray, tuple[StartResult, ...]]:
    """The best feasible variables over the starts, and every start's outcome.

    With collision checks, the starts are the best-scored candidates that are collision-free
    (``free``, a check on a coarse grid), and the optimum of each start that collides on the
    dense grid (``dense_free``) is pulled back along the segment to its start until it does not
    (:func:`retreat`): reject and re-seed rather than a penalty inside SLSQP, whose collision
    distances would cost ~0.2 ms per sample and pair set at every iteration.

    Args:
        problem: the design problem.
        constraints: its constraints (:meth:`~dynid.excite.problem.DesignProblem.constraints`).
        search: seed, starts, candidates screened per start, SLSQP iterations.
        free: coarse collision check of variables z (None: no collision checks).
        dense_free: the dense check of z (default ``free``).
        anchor: collision-free variables (the robot at rest at the reference pose): when too
            few candidates are free, the best colliding ones are pulled back towards it.

    Raises:
        ConstraintError: if no start met the limits, or no collision-free design was found.
    """
    candidates, order = _screen(problem, search)
    # Starts that fail (infeasible, colliding) are replaced by the next candidates, up to
    # ``tries`` starts in all.
    tries = 2 * search.starts + 1
    collided = 0
    if free is not None:
        order, collided = _free_starts(candidates, order, search.starts, free, anchor)
    dense_free = dense_free or free
    results: list[StartResult] = []
    best_x: np.ndarray | None = None
    best_f = np.inf
    successes = 0
    for s in order[:tries]:
        if successes >= search.starts:
            break
        x, result, rank = _run_start(
            problem, constraints, candidates[s], s, search.max_iterations, free, dense_free
        )
        results.append(result)
        successes += int(result.feasible)
        if x is not None and result.feasible and rank < best_f:
            best_x, best_f = x, rank
    if best_x is None and free is not None:
        raise ConstraintError(
            "no collision-free design found: every start collided on the dense grid"
            + (f" ({collided} of the random candidates collided already)" if collided else "")
            + "; narrow the motion (--span, --center) or move the obstacles"
        )
    if best_x is None:
        raise ConstraintError(
            "no start of the optimiser met the limits; relax the limits (--margin, "
            "--torque-fraction) or lower the base frequency"
        )
    return best_x, tuple(results)


def _screen(problem: DesignProblem, search: Search) -> tuple[np.ndarray, list[int]]:
    """The random candidates (C, size) and their indices, best-scored first.

    The landscape has many local optima, so the optimiser starts from the best of many random
    candidates (cheap: one batched regressor call for all of them).
    """
    candidates = np.array(
        [
            problem.random_start(np.random.default_rng([search.seed, c]))
            for c in range(search.screen * search.starts)
        ]
    )
    scores = problem.values(candidates)
    return candidates, np.argsort(scores, kind="stable").tolist()


def _free_starts(
    candidates: np.ndarray,
    order: list[int],
    starts: int,
    free: Callable[[np.ndarray], bool],
    anchor: np.ndarray | None,
) -> tuple[list[int], int]:
    """The collision-free candidates in order (up to 2 starts + 1), and how many collided.

    When fewer than ``starts`` are free, the best colliding ones are shrunk towards ``anchor``
    until they are (in ``candidates``; the motion floor may then fail: SLSQP restores it).

    Raises:
        ConstraintError: if no candidate is free, even shrunk.
    """
    tries = 2 * starts + 1
    chosen = []
    for c in order:
        if free(candidates[c]):
            chosen.append(c)
            if len(chosen) == tries:
                break
    collided = len(order) - len(chosen) if len(chosen) < starts else 0
    if len(chosen) < starts and anchor is not None:
        for c in [c for c in order if c not in chosen][: tries - len(chosen)]:
            back = _shrink(candidates[c], anchor, free)
            if back is not None:
                candidates[c] = back
                chosen.append(c)
    if not chosen:
        raise ConstraintError(
            f"no collision-free design found: all {len(order)} random starts collide; "
            "narrow the motion (--span, --center) or move the obstacles"
        )
    return chosen, collided


def _run_start(
    problem: DesignProblem,
    constraints: list[Constraint],
    start: np.ndarray,
    candidate: int,
    iterations: int,
    free: Callable[[np.ndarray], bool] | None,
    dense_free: Callable[[np.ndarray], bool] | None,
) -> tuple[np.ndarray | None, StartResult, float]:
    """One start: (its optimum or None if it collided for good, its outcome, its rank).

    The condition number is minimised through its smooth bound at increasing powers p
    (continuation): a low p shapes the whole spectrum, a high one its ends. A start is ranked
    by the figure the design is judged by: the condition number itself for ``"cond"``
    (:attr:`~dynid.excite.criterion.Objective.ranked_by_condition`), else the objective.
    """
    t0 = time.perf_counter()
    x = start
    done, message = 0, ""
    for power in problem.criterion.objective.powers:
        problem.set_power(power)
        sol = slsqp(problem, x, constraints, iterations, free)
        x = np.asarray(sol.x, dtype=float)
        done += int(sol.get("nit", 0))
        message = str(sol.get("message", ""))
    if dense_free is not None and not dense_free(x):
        back = retreat(problem, start, x, free or dense_free)
        if back is not None and not dense_free(back):
            back = retreat(problem, start, back, dense_free)
        message += (
            "; collided, pulled back towards the start" if back is not None else ("; collided")
        )
        if back is None:
            seconds = time.perf_counter() - t0
            failed = StartResult(
                candidate, float("nan"), float("inf"), False, done, seconds, message
            )
            return None, failed, np.inf
        x = back
    feasible = problem.violation(x) <= FEASIBLE
    f = problem.objective(x)
    log_cond = problem.log_condition_number(x)
    result = StartResult(
        candidate=candidate,
        condition_number=float(np.exp(log_cond)),
        objective=f,
        feasible=feasible,
        iterations=done,
        seconds=time.perf_counter() - t0,
        message=message,
    )
    return x, result, log_cond if problem.criterion.objective.ranked_by_condition else f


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
    free: Callable[[np.ndarray], bool] | None = None,
) -> np.ndarray:
    """Re-polish with a tighter torque bound until the torque limits hold at every Δ.

    Torques are not band-limited, so the coarse torque grid of the problem may miss a peak: the
    bound is lowered by the excess and SLSQP run again, up to four times (with ``free``, a
    collision check, its iterates count only when collision-free).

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
        x = np.asarray(slsqp(problem, x, constraints, iterations, free).x, dtype=float)
    peak = dense_torque_usage(problem, x, dt)
    if peak > 1.0:
        raise ConstraintError(
            f"the designed trajectory needs {peak:.1%} of the allowed torque between the "
            "constraint samples; raise grid_points (--grid-points)"
        )
    return x
