"""The front door of the excitation design: :func:`design_excitation`.

A design is built from small option objects, then solved: :class:`~dynid.excite.Series`
(harmonics, band), :class:`~dynid.excite.Limits`, :class:`~dynid.excite.Criterion`,
:class:`~dynid.excite.Search`, :class:`~dynid.excite.Environment` and
:class:`~dynid.excite.Execution`. The steps: the problem (:func:`_plan`), the
starts and their optimisation (:func:`_optimise`), the checks of what is executed
(:func:`_execution`), the figures against random multisines (:func:`_result`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from dynid._util.threads import serial_blas
from dynid.dynamics.rigid import gravity_torque
from dynid.exceptions import ConstraintError, InputError
from dynid.excite.baseline import random_fourier
from dynid.excite.basis import FourierBasis, period_grid
from dynid.excite.collision import CollisionChecker, CollisionReport, Environment, dense_times
from dynid.excite.conditioning import base_parameters_for
from dynid.excite.criterion import (
    DEFAULT_TORQUE_NOISE,
    Criterion,
    conditioning_figures,
    normalised_gram,
)
from dynid.excite.frequencies import Series, design_frequencies
from dynid.excite.information import InformationReference
from dynid.excite.limits import JointLimits, Limits, design_limits, limit_usage, per_joint_values
from dynid.excite.optimise import (
    Search,
    dense_torque_usage,
    enforce_dense_torque,
    optimise_starts,
    retreat,
)
from dynid.excite.passband import passband_edge
from dynid.excite.problem import DesignProblem
from dynid.excite.result import ExcitationResult, StartResult
from dynid.excite.terms import design_terms, payload_columns
from dynid.excite.transition import Execution, Transition, plan_transition
from dynid.filters.spec import parse_filter
from dynid.identification.regressor import joint_torque_regressor

if TYPE_CHECKING:
    from dynid.dynamics.terms import JointTerms
    from dynid.identification.base import BaseParameters
    from dynid.model.robot import Robot

__all__ = ["design_excitation"]

#: Samples per period of the coarse collision check of candidates.
COARSE_COLLISION_POINTS = 600

_Option = TypeVar("_Option")


@serial_blas
def design_excitation(
    robot: Robot,
    duration: float,
    *,
    series: Series | None = None,
    limits: Limits | None = None,
    criterion: Criterion | None = None,
    search: Search | None = None,
    environment: Environment | None = None,
    execution: Execution | None = None,
    terms: str | JointTerms | None = None,
    payload: str | None = None,
) -> ExcitationResult:
    r"""Design an excitation trajectory: an optimised finite Fourier series within the limits.

    See :mod:`dynid.excite` for the criterion, the constraints and the optimiser. Every option
    object has good defaults: ``design_excitation(robot, 20.0)`` is ``dynid excite``'s design.

    Args:
        robot: the :class:`~dynid.model.robot.Robot` (kinematics, inertias for the torque limits,
            joint limits from its model file).
        duration: length of the excitation [s]; a whole number of periods.
        series: harmonics, base frequency, bandwidth, rest conditions and the derivative filter
            whose passband bounds the harmonics (:class:`~dynid.excite.Series`; default
            ``Series()``).
        limits: position margins, spans, centres, velocity, acceleration and torque limits
            (:class:`~dynid.excite.Limits`; default ``Limits()``).
        criterion: the criterion, the torque noise and the motion floor
            (:class:`~dynid.excite.Criterion`; default ``Criterion()``: D-optimality).
        search: seed, starts, SLSQP iterations, sample grids and the random baseline
            (:class:`~dynid.excite.Search`; default ``Search()``).
        environment: self-collision, floor, box obstacles and the security margin, checked with
            the model's collision geometry (:class:`~dynid.excite.Environment`; a robot without
            any gets a note). Default ``Environment()``: self-collision only; one with nothing
            to check, ``Environment(self_collision=False)``, turns the checks off.
        execution: the sampling period of the logs and of the output, and the start pose the
            executed trajectory starts and ends at (:class:`~dynid.excite.Execution`; default
            ``Execution()``: 1 ms, no start pose).
        terms: joint terms to design for: a :class:`~dynid.dynamics.terms.JointTerms`, or a
            comma-separated list of terms every joint has (``"armature,viscous,coulomb,offset"``;
            default none).
        payload: design for the 10 parameters of a payload fixed to this link, the robot
            known (:mod:`dynid.payload`): only the columns of the link's body are unknown.

    Returns:
        An :class:`~dynid.excite.ExcitationResult`.

    Raises:
        ConstraintError: limits that cannot be met (span wider than the range, no room left by
            the margin, duration too short for the lowest harmonic, a harmonic beyond the
            passband, gravity alone beyond an effort limit), a robot without limits (names the
            joint and the constraint), no collision-free design.
        InputError: unknown joints in per-joint options, bad numbers, an option of the wrong
            type.
    """
    wall0 = time.perf_counter()
    series = _option("series", series, Series)
    limits = _option("limits", limits, Limits)
    criterion = _option("criterion", criterion, Criterion)
    search = _option("search", search, Search)
    environment = _option("environment", environment, Environment)
    execution = _option("execution", execution, Execution)
    plan = _plan(robot, duration, series, limits, criterion, search, execution.dt, terms, payload)
    _check_gravity(robot, plan.problem)
    pose = execution.start_pose(robot)
    checker, notes = _collision_checker(robot, environment, plan.problem, pose)
    best_x, starts = _optimise(plan, checker, pose)
    moves, report = _execution(plan, checker, best_x, pose)
    return _result(plan, best_x, starts, notes, report, moves, time.perf_counter() - wall0)


def _option(name: str, value: _Option | None, kind: type[_Option]) -> _Option:
    """An option object: ``value``, or the default one of its type."""
    if value is None:
        return kind()
    if not isinstance(value, kind):
        raise InputError(
            f"{name} must be a dynid.excite.{kind.__name__}, got {type(value).__name__}: "
            f"e.g. {name}={kind.__name__}()"
        )
    return value


@dataclass(frozen=True)
class _Plan:
    """A design's problem before it is solved, and what its figures are measured with.

    Attributes:
        robot: the robot.
        duration: length of the excitation [s].
        series: the series options.
        criterion: the criterion options.
        search: the search options.
        dt: sampling period [s].
        payload: the payload link, or None.
        filter_name: the filter the passband refers to.
        passband: edge of its accurate passband [Hz].
        base_frequency: f_b [Hz].
        bandwidth: the band the harmonics stay in [Hz].
        limits: the limits per joint.
        terms: the joint terms designed for.
        columns: the standard columns designed for (None: all).
        base: the base parameters.
        reference: the reference of the base-invariant figures.
        problem: the optimisation problem.
    """

    robot: Robot
    duration: float
    series: Series
    criterion: Criterion
    search: Search
    dt: float
    payload: str | None
    filter_name: str
    passband: float
    base_frequency: float
    bandwidth: float
    limits: JointLimits
    terms: JointTerms
    columns: np.ndarray | None
    base: BaseParameters
    reference: InformationReference
    problem: DesignProblem

    @property
    def period(self) -> float:
        """The period T = 1/f_b [s]."""
        return 1.0 / self.base_frequency

    def figures(
        self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray
    ) -> tuple[float, float, float, float]:
        """(log cond, mean log eigenvalue, information det^(1/r), prediction variance)."""
        robot, base = self.robot, self.base
        y = joint_torque_regressor(robot.model, robot.data, q, dq, ddq, terms=self.terms)
        log_cond, mean_log = conditioning_figures(
            normalised_gram(base.columns(y).reshape(-1, base.rank))
        )
        info, var = self.reference.figures(y if self.columns is None else y[..., self.columns])
        return float(log_cond), float(mean_log), float(info), float(var)


def _plan(
    robot: Robot,
    duration: float,
    series: Series,
    limits: Limits,
    criterion: Criterion,
    search: Search,
    dt: float,
    terms: str | JointTerms | None,
    payload: str | None,
) -> _Plan:
    """The problem: frequencies within the passband, limits, base parameters, criterion."""
    spec = series.filter
    filt = parse_filter(spec, dt=dt) if isinstance(spec, str) else spec
    passband = passband_edge(filt, series.passband_tolerance) / (2 * np.pi)
    filter_name = str(getattr(filt, "name", spec))
    harmonics = series.harmonics
    f_b, bandwidth = design_frequencies(
        duration, harmonics, series.base_frequency, series.bandwidth, passband, filter_name
    )
    joint_limits = design_limits(robot, limits)
    basis = FourierBasis(harmonics, 2 * np.pi * f_b, series.rest)
    jt = design_terms(robot, terms)
    columns = payload_columns(robot, payload, jt)
    base = base_parameters_for(robot, terms=jt, columns=columns)
    sigma = per_joint_values("torque noise", criterion.torque_noise, robot, DEFAULT_TORQUE_NOISE)
    if not np.all(np.isfinite(sigma) & (sigma > 0)):
        raise InputError(f"torque noise must be > 0 [N·m] for every joint, got {sigma.tolist()}")
    weight = 1.0 / sigma
    # The working region of the prediction variance: the box, the velocity limits, and the
    # accelerations a harmonic at the velocity limit reaches (or the acceleration limits).
    highest = 2 * np.pi * f_b * harmonics
    lim = joint_limits
    reach = np.where(np.isfinite(lim.acceleration), lim.acceleration, highest * lim.velocity)
    region = (lim.lower, lim.upper, lim.velocity, reach)
    reference = InformationReference.build(
        robot, base.rank, weight, region, terms=jt, columns=columns, count=criterion.test_states
    )
    problem = DesignProblem(
        robot,
        basis,
        joint_limits,
        base,
        terms=jt,
        criterion=criterion,
        objective_points=search.objective_samples(harmonics),
        grid_points=search.grid_points,
        weight=None if criterion.objective.effort_rows else weight,
        test=_base_test(reference, base, columns),
    )
    return _Plan(
        robot=robot,
        duration=float(duration),
        series=series,
        criterion=criterion,
        search=search,
        dt=float(dt),
        payload=payload,
        filter_name=filter_name,
        passband=float(passband),
        base_frequency=f_b,
        bandwidth=bandwidth,
        limits=joint_limits,
        terms=jt,
        columns=columns,
        base=base,
        reference=reference,
        problem=problem,
    )


def _collision_checker(
    robot: Robot, environment: Environment, problem: DesignProblem, pose: np.ndarray | None
) -> tuple[CollisionChecker | None, list[str]]:
    """The collision checker of the environment (None: nothing checked), and its notes."""
    if not environment.checks_anything:
        return None, []
    checker = CollisionChecker(robot, environment, problem.mid if pose is None else pose)
    return (checker if checker.available else None), list(checker.notes)


def _optimise(
    plan: _Plan, checker: CollisionChecker | None, pose: np.ndarray | None
) -> tuple[np.ndarray, tuple[StartResult, ...]]:
    """The optimum over the starts, torques verified every Δ, collision-free on the dense grid."""
    problem, search, dt = plan.problem, plan.search, plan.dt
    constraints = problem.constraints()
    free = dense_free = None
    if checker is not None:
        coarse = period_grid(plan.period, COARSE_COLLISION_POINTS)
        free = _free(problem, checker, coarse)
        dense_free = _dense_free(problem, checker, plan.period)
    anchor = problem.resting_at(problem.mid if pose is None else pose)
    best_x, starts = optimise_starts(
        problem, constraints, search, free=free, dense_free=dense_free, anchor=anchor
    )
    best_x = enforce_dense_torque(problem, best_x, constraints, dt, search.max_iterations, free)
    if dense_free is not None and not dense_free(best_x):
        # The torque re-polish moved the design into contact: pull it back towards the robot
        # at rest at the reference pose, torques verified every Δ.
        check = dense_free

        def safe(z: np.ndarray) -> bool:
            return dense_torque_usage(problem, z, dt) <= 1.0 and check(z)

        back = retreat(problem, anchor, best_x, safe)
        if back is None:
            raise ConstraintError(
                "no collision-free design found: the torque repair moved the design into "
                "contact; narrow the motion (--span, --center) or raise --grid-points"
            )
        best_x = back
    return best_x, starts


def _execution(
    plan: _Plan, checker: CollisionChecker | None, z: np.ndarray, pose: np.ndarray | None
) -> tuple[tuple[Transition, Transition] | None, CollisionReport | None]:
    """The moves from and back to the start pose, and the dense collision check of it all.

    Raises:
        ConstraintError: a contact in the trajectory or in the moves.
    """
    robot, problem = plan.robot, plan.problem
    moves: tuple[Transition, Transition] | None = None
    if pose is not None:
        first = problem.setpoint(z, tuple(robot.joint_names)).position(np.zeros(1))[0]
        move = plan_transition(robot, pose, first, plan.limits, plan.dt)
        moves = (move, move.reversed())
    if checker is None:
        return moves, None
    report = _final_report(problem, checker, z, plan.period, moves, plan.dt)
    if not report.free:
        raise ConstraintError(
            f"no collision-free design found: {report.collisions[0][1]} in contact at "
            f"t = {report.collisions[0][0]:.3f} s of "
            + ("the move from the start pose" if report.part == "move" else "the trajectory")
            + "; narrow the motion (--span, --center) or choose another --start"
        )
    return moves, report


def _result(
    plan: _Plan,
    z: np.ndarray,
    starts: tuple[StartResult, ...],
    notes: list[str],
    report: CollisionReport | None,
    moves: tuple[Transition, Transition] | None,
    seconds: float,
) -> ExcitationResult:
    """The result: the trajectory, its figures and those of the random baseline."""
    robot, series, base = plan.robot, plan.series, plan.base
    names = tuple(robot.joint_names)
    sp = plan.problem.setpoint(z, names)
    points = plan.search.evaluation_samples(series.harmonics)
    t_eval = period_grid(plan.period, points)
    q, dq, ddq = sp.position(t_eval), sp.velocity(t_eval), sp.acceleration(t_eval)
    log_cond, mean_log, info, var = plan.figures(q, dq, ddq)
    spans = q.max(0) - q.min(0)
    mids = 0.5 * (q.max(0) + q.min(0))
    randoms = random_fourier(
        sp, spans, mids, count=plan.search.baseline, seed=plan.search.seed, rest=series.rest,
        points=points, velocity_limit=plan.limits.velocity,
        acceleration_limit=plan.limits.acceleration,
    )  # fmt: skip
    rand = np.array(
        [
            plan.figures(r.position(t_eval), r.velocity(t_eval), r.acceleration(t_eval))
            for r in randoms
        ]
    ).reshape(-1, 4)
    return ExcitationResult(
        setpoint=sp,
        duration=plan.duration,
        period=float(plan.period),
        harmonics=int(series.harmonics),
        base_frequency=plan.base_frequency,
        bandwidth=plan.bandwidth,
        passband=plan.passband,
        filter_name=plan.filter_name,
        rest=bool(series.rest),
        criterion=plan.criterion.kind,
        condition_number=float(np.exp(log_cond)),
        log_det=float(mean_log),
        baseline_condition_numbers=np.exp(rand[:, 0]),
        notes=tuple(notes),
        collision=report,
        terms=plan.terms.describe() if plan.terms.width else {},
        payload=plan.payload,
        transitions=moves,
        information=info,
        prediction_variance=var,
        baseline_information=rand[:, 2],
        baseline_prediction_variance=rand[:, 3],
        base_names=tuple(base.names[i] for i in base.independent),
        usage=limit_usage(robot, sp, plan.limits, plan.period, plan.dt),
        span=spans,
        center=mids,
        starts=starts,
        seconds=seconds,
        evaluations=plan.problem.evaluations,
        dt=plan.dt,
        joint_names=names,
        passband_tolerance=float(series.passband_tolerance),
    )


def _free(
    problem: DesignProblem, checker: CollisionChecker, times: np.ndarray
) -> Callable[[np.ndarray], bool]:
    """Collision check of variables z on the given times."""
    mats = problem.basis.matrices(times)

    def check(z: np.ndarray) -> bool:
        return checker.first_collision(problem.states(z, mats)[0]) is None

    return check


def _dense_free(
    problem: DesignProblem, checker: CollisionChecker, period: float
) -> Callable[[np.ndarray], bool]:
    """Collision check of variables z on the dense grid of their own velocities."""
    probe = problem.basis.matrices(period_grid(period, COARSE_COLLISION_POINTS))

    def check(z: np.ndarray) -> bool:
        step = checker.step(problem.states(z, probe)[1])
        times = dense_times(period, step)
        return checker.first_collision(problem.states(z, problem.basis.matrices(times))[0]) is None

    return check


def _final_report(
    problem: DesignProblem,
    checker: CollisionChecker,
    z: np.ndarray,
    period: float,
    moves: tuple[Transition, Transition] | None,
    dt: float,
) -> CollisionReport:
    """Dense check of the design over one period, then of the moves (times after the excitation)."""
    probe = problem.basis.matrices(period_grid(period, COARSE_COLLISION_POINTS))
    step = checker.step(problem.states(z, probe)[1])
    times = dense_times(period, step)
    report = checker.report(times, problem.states(z, problem.basis.matrices(times))[0])
    if moves is None or not report.free:
        return report
    move = moves[0]
    tm = move.states(dt * np.arange(round(move.duration / dt) + 1))[1]
    tt = dense_times(move.duration, checker.step(tm))
    extra = checker.report(tt, move.states(tt)[0], distances=False)
    if extra.free:
        return report
    return replace(report, collisions=extra.collisions, part="move")


def _base_test(
    reference: InformationReference, base: BaseParameters, columns: np.ndarray | None
) -> np.ndarray:
    """The reference's test regressor in the base columns of the design's problem."""
    if columns is None:
        return reference.standard_test[:, base.independent]
    local = np.searchsorted(columns, base.independent)
    return reference.standard_test[:, local]


def _check_gravity(robot: Robot, problem: DesignProblem) -> None:
    """Refuse a box whose centre already needs more torque than allowed to hold still."""
    if not problem.has_torque():
        return
    g = np.abs(gravity_torque(robot.model, robot.data, problem.mid)) / problem.limits.torque
    if np.any(g >= 1):
        j = int(np.argmax(g))
        raise ConstraintError(
            f"gravity alone needs {g[j]:.0%} of the allowed torque of joint "
            f"{robot.joint_names[j]} at the centre of its range; raise --torque-fraction or "
            "move the centre (--center)",
            joint=robot.joint_names[j],
        )
