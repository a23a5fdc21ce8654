"""The front door of the excitation design: :func:`design_excitation`."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from dynid._util.threads import serial_blas
from dynid.dynamics.rigid import gravity_torque
from dynid.exceptions import ConstraintError, InputError
from dynid.excite.baseline import random_fourier
from dynid.excite.basis import FourierBasis, period_grid
from dynid.excite.collision import (
    DEFAULT_COLLISION_MARGIN,
    Box,
    CollisionChecker,
    CollisionReport,
    Environment,
    dense_times,
)
from dynid.excite.conditioning import base_parameters_for
from dynid.excite.criterion import conditioning_figures, normalised_gram
from dynid.excite.defaults import (
    CRITERIA,
    DEFAULT_BASELINE,
    DEFAULT_FILTER,
    DEFAULT_GRID_POINTS,
    DEFAULT_HARMONICS,
    DEFAULT_MARGIN,
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_MIN_MOTION,
    DEFAULT_STARTS,
    DEFAULT_TORQUE_FRACTION,
    DEFAULT_TORQUE_NOISE,
    PASSBAND_TOLERANCE,
)
from dynid.excite.frequencies import design_frequencies
from dynid.excite.information import InformationReference
from dynid.excite.limits import (
    PerJoint,
    PositionLimits,
    design_limits,
    limit_usage,
    per_joint_values,
)
from dynid.excite.optimise import (
    dense_torque_usage,
    enforce_dense_torque,
    optimise_starts,
    retreat,
)
from dynid.excite.passband import passband_edge
from dynid.excite.problem import DesignProblem
from dynid.excite.result import ExcitationResult
from dynid.excite.terms import design_terms, payload_columns
from dynid.excite.transition import Transition, plan_transition
from dynid.filters.spec import parse_filter
from dynid.identification.regressor import joint_torque_regressor

if TYPE_CHECKING:
    from dynid.dynamics.terms import JointTerms
    from dynid.filters.base import DerivativeFilter
    from dynid.identification.base import BaseParameters
    from dynid.model.robot import Robot

__all__ = ["design_excitation"]


@serial_blas
def design_excitation(
    robot: Robot,
    duration: float,
    *,
    base_frequency: float | None = None,
    harmonics: int = DEFAULT_HARMONICS,
    bandwidth: float | None = None,
    filter: DerivativeFilter | str = DEFAULT_FILTER,
    dt: float = 1e-3,
    passband_tolerance: float = PASSBAND_TOLERANCE,
    criterion: str = CRITERIA[0],
    seed: int = 0,
    starts: int = DEFAULT_STARTS,
    screen: int = 16,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    rest: bool = True,
    margin: PerJoint = DEFAULT_MARGIN,
    span: PerJoint = None,
    center: PerJoint = None,
    position_limits: PositionLimits = None,
    velocity_limit: PerJoint = None,
    acceleration_limit: PerJoint = None,
    torque_limit: PerJoint = None,
    velocity_fraction: float = 1.0,
    torque_fraction: float | None = DEFAULT_TORQUE_FRACTION,
    armature: bool = False,
    friction: str = "none",
    terms: str | JointTerms | None = None,
    payload: str | None = None,
    torque_noise: PerJoint = DEFAULT_TORQUE_NOISE,
    start: PerJoint = None,
    floor: float | None = None,
    obstacles: Sequence[Box] = (),
    collision: bool = True,
    collision_margin: float = DEFAULT_COLLISION_MARGIN,
    objective_points: int | None = None,
    grid_points: int = DEFAULT_GRID_POINTS,
    evaluation_points: int | None = None,
    baseline: int = DEFAULT_BASELINE,
    min_motion: float | None = None,
) -> ExcitationResult:
    r"""Design an excitation trajectory: an optimised finite Fourier series within the limits.

    See :mod:`dynid.excite` for the criterion, the constraints and the optimiser.

    Args:
        robot: the :class:`~dynid.model.robot.Robot` (kinematics, inertias for the torque limits,
            joint limits from the URDF).
        duration: length of the excitation [s]; a whole number of periods.
        base_frequency: ω_f/2π [Hz]; its period must divide ``duration``. Default: the lowest
            whole number of periods of at most 10 s each (0.1 Hz for 20 s) whose H-th harmonic
            lies within the bandwidth.
        harmonics: number of harmonics H.
        bandwidth: highest frequency the harmonics may reach [Hz]; at most the filter's
            accurate passband, which is the default.
        filter: derivative estimator identification will use (an estimator or a
            :func:`~dynid.filters.spec.parse_filter` spec at ``dt``), for the passband.
        dt: sampling period of the logs and of the output grid [s].
        passband_tolerance: relative error defining the accurate passband (1 %).
        criterion: ``"dopt"`` (default: D-optimality, rows weighted by the torque noise),
            ``"iopt"`` (I-optimality: mean torque-prediction variance over the working region),
            ``"cond"`` (condition number of the column-normalised base regressor) or
            ``"logdet"`` (D-optimality, rows in units of the effort limits).
        seed: seed of the random starts and of the random baseline.
        starts: number of optimiser starts: the best of ``screen × starts`` random
            trajectories within the limits.
        screen: random candidates screened per start.
        max_iterations: SLSQP iterations per start and per power of the smooth condition
            number (:data:`~dynid.excite.SOFT_POWERS`).
        rest: start and end at rest (q̇ = q̈ = 0); needs H >= 2.
        margin: distance kept from the position limits [rad], scalar, (n,) or {joint: value}.
        span: largest peak-to-peak motion per joint [rad] (scalar, (n,) or {joint: value});
            default π (:data:`DEFAULT_SPAN`) or the range within the margins if narrower;
            ``inf``: the whole range.
        center: centre of the span per joint [rad] (default: mid-range).
        position_limits: override of the URDF's position limits, (n, 2) or {joint: (lo, hi)}.
        velocity_limit: override of the velocity limits [rad/s].
        acceleration_limit: acceleration limits [rad/s²] (default none).
        torque_limit: override of the effort limits [N·m].
        velocity_fraction: share of the velocity limits the trajectory may use.
        torque_fraction: share of the effort limits the torque (RNEA along the trajectory) may
            use (default 0.8, leaving room for the tracking controller); ``None``: no torque
            constraint.
        armature: design for a model with armature columns.
        friction: design for a model with these friction columns.
        terms: joint terms to design for instead of the two flags: a
            :class:`~dynid.dynamics.terms.JointTerms`, or a comma-separated list of terms every
            joint has (``"armature,viscous,coulomb,offset"``).
        payload: design for the 10 parameters of a payload fixed to this link, the robot
            known (:mod:`dynid.payload`): only the columns of the link's body are unknown.
        torque_noise: σ of the torque noise per joint [N·m] (scalar, (n,) or {joint: value}):
            the rows of joint j weigh 1/σ_j in the D- and I-criteria and in the reported
            information figures.
        start: the pose the executed trajectory starts and ends at, at rest (n,) or
            {joint: value} for every joint [rad]: quintic moves to the excitation's first pose
            and back are added (:mod:`dynid.excite.transition`; ``result.execution``).
        floor: height of a floor plane in the base frame [m] (z ≤ floor is solid).
        obstacles: box obstacles (:class:`~dynid.excite.collision.Box`, centre and size in the
            base frame).
        collision: check self-collision (and the floor and obstacles) with the model's
            collision geometry (:mod:`dynid.excite.collision`); a robot without any gets a note.
        collision_margin: security margin of the collision checks [m].
        objective_points: samples per period of the objective's regressor (default 12·H, at
            least 48).
        grid_points: constraint samples per period of the highest harmonic (torques: 8).
        evaluation_points: samples per period of the reported figures (default max(200, 24·H);
            on the UR5 design 200 and 2000 samples gave the same figures to 1e-12).
        baseline: number of random trajectories for the comparison.
        min_motion: every joint's RMS deviation from its mean position must be at least this
            share of half its span (a sinusoid over the whole span has 0.71); 0 lets joints stay
            almost still (see :data:`DEFAULT_MIN_MOTION`). Default: that floor for ``"cond"``
            and ``"logdet"``, none for ``"dopt"`` and ``"iopt"``, whose unnormalised information
            already rewards every joint's motion (and the floor, a non-convex constraint, kept
            the collision retreat from finding feasible points).

    Returns:
        An :class:`ExcitationResult`.

    Raises:
        ConstraintError: limits that cannot be met (span wider than the range, no room left by
            the margin, duration too short for the lowest harmonic, a harmonic beyond the
            passband, gravity alone beyond an effort limit), a robot without limits (names the
            joint and the constraint).
        InputError: unknown joints in per-joint options, bad numbers, unknown criterion.
    """
    wall0 = time.perf_counter()
    if criterion not in CRITERIA:
        raise InputError(f"unknown criterion {criterion!r}; use one of: {', '.join(CRITERIA)}")
    if not (isinstance(starts, (int, np.integer)) and starts >= 1):
        raise InputError(f"starts must be an integer >= 1, got {starts!r}")
    if rest and harmonics < 2:
        raise ConstraintError(
            "a trajectory that starts and ends at rest needs at least 2 harmonics (the first "
            "one's coefficients are fixed by q̇(0) = q̈(0) = 0); use --harmonics 2 or more"
        )
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be > 0 [s], got {dt}")
    if not (np.isfinite(velocity_fraction) and velocity_fraction > 0):
        raise InputError(f"velocity fraction must be > 0, got {velocity_fraction}")
    if torque_fraction is not None and not (np.isfinite(torque_fraction) and torque_fraction > 0):
        raise InputError(f"torque fraction must be > 0, got {torque_fraction}")
    if min_motion is None:
        min_motion = DEFAULT_MIN_MOTION if criterion in ("cond", "logdet") else 0.0
    if not (np.isfinite(min_motion) and 0 <= min_motion < 0.7):
        # A sinusoid over the whole span has an RMS of 0.71 × half the span: nothing more exists.
        raise InputError(f"min_motion must be in [0, 0.7), got {min_motion}")
    for name, value, least in (
        ("grid_points", grid_points, 4),
        ("screen", screen, 1),
        ("max_iterations", max_iterations, 1),
        ("baseline", baseline, 0),
    ):
        if not (isinstance(value, (int, np.integer)) and value >= least):
            raise InputError(f"{name} must be an integer >= {least}, got {value!r}")
    estimator = parse_filter(filter, dt=dt) if isinstance(filter, str) else filter
    passband = passband_edge(estimator, passband_tolerance) / (2 * np.pi)
    filter_name = str(getattr(estimator, "name", filter))
    f_b, bandwidth = design_frequencies(
        duration, harmonics, base_frequency, bandwidth, passband, filter_name
    )
    limits = design_limits(
        robot,
        margin=margin,
        span=span,
        center=center,
        position_limits=position_limits,
        velocity_limit=velocity_limit,
        acceleration_limit=acceleration_limit,
        torque_limit=torque_limit,
        velocity_fraction=velocity_fraction,
        torque_fraction=torque_fraction,
    )
    omega = 2 * np.pi * f_b
    period = 1.0 / f_b
    basis = FourierBasis(harmonics, omega, rest)
    jt = design_terms(robot, armature, friction, terms)
    columns = payload_columns(robot, payload, jt)
    base = base_parameters_for(robot, terms=jt, columns=columns)
    sigma = per_joint_values("torque noise", torque_noise, robot, DEFAULT_TORQUE_NOISE)
    if not np.all(np.isfinite(sigma) & (sigma > 0)):
        raise InputError(f"torque noise must be > 0 [N·m] for every joint, got {sigma.tolist()}")
    weight = 1.0 / sigma
    # The working region of the prediction variance: the box, the velocity limits, and the
    # accelerations a harmonic at the velocity limit reaches (or the acceleration limits).
    highest = 2 * np.pi * f_b * harmonics
    reach = np.where(
        np.isfinite(limits.acceleration), limits.acceleration, highest * limits.velocity
    )
    region = (limits.lower, limits.upper, limits.velocity, reach)
    reference = InformationReference.build(
        robot, base.rank, weight, region, terms=jt, columns=columns
    )
    if objective_points is None:
        objective_points = max(48, 12 * harmonics)
    if evaluation_points is None:
        evaluation_points = max(200, 24 * harmonics)
    problem = DesignProblem(
        robot,
        basis,
        limits,
        base,
        terms=jt,
        criterion=criterion,
        objective_points=objective_points,
        grid_points=grid_points,
        min_motion=min_motion,
        weight=None if criterion == "logdet" else weight,
        test=_base_test(reference, base, columns),
    )
    _check_gravity(robot, problem)
    pose = _start_pose(robot, start)
    notes: list[str] = []
    checker = None
    if collision:
        environment = Environment(
            floor=floor, obstacles=tuple(obstacles), margin=float(collision_margin)
        )
        checker = CollisionChecker(robot, environment, problem.mid if pose is None else pose)
        notes += checker.notes
        if not checker.available:
            checker = None
    elif floor is not None or obstacles:
        raise InputError("a floor or obstacles need the collision checks; drop --no-collision")
    constraints = problem.constraints()
    free = dense_free = None
    if checker is not None:
        coarse = period_grid(period, COARSE_COLLISION_POINTS)
        free = _free(problem, checker, coarse)
        dense_free = _dense_free(problem, checker, period)
    anchor = problem.resting_at(problem.mid if pose is None else pose)
    best_x, results = optimise_starts(
        problem,
        constraints,
        seed=seed,
        starts=starts,
        screen=screen,
        max_iterations=max_iterations,
        free=free,
        dense_free=dense_free,
        anchor=anchor,
    )
    best_x = enforce_dense_torque(problem, best_x, constraints, dt, max_iterations, free)
    if dense_free is not None and not dense_free(best_x):
        # The torque re-polish moved the design into contact (seen on UR5, seed 2): pull it
        # back towards the robot at rest at the reference pose, torques verified every Δ.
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
    names = tuple(robot.joint_names)
    report = None
    moves: tuple[Transition, Transition] | None = None
    if pose is not None:
        first = problem.setpoint(best_x, names).position(np.zeros(1))[0]
        move = plan_transition(robot, pose, first, limits, dt)
        moves = (move, move.reversed())
    if checker is not None:
        report = _final_report(problem, checker, best_x, period, moves, dt)
        if not report.free:
            raise ConstraintError(
                f"no collision-free design found: {report.collisions[0][1]} in contact at "
                f"t = {report.collisions[0][0]:.3f} s of "
                + ("the move from the start pose" if report.part == "move" else "the trajectory")
                + "; narrow the motion (--span, --center) or choose another --start"
            )
    sp = problem.setpoint(best_x, names)
    t_eval = period_grid(period, evaluation_points)
    q, dq, ddq = sp.position(t_eval), sp.velocity(t_eval), sp.acceleration(t_eval)
    log_cond, mean_log, info, var = _figures(robot, base, reference, columns, jt, q, dq, ddq)
    cond = float(np.exp(log_cond))
    spans = q.max(0) - q.min(0)
    mids = 0.5 * (q.max(0) + q.min(0))
    randoms = random_fourier(
        sp,
        spans,
        mids,
        count=baseline,
        seed=seed,
        rest=rest,
        points=evaluation_points,
        velocity_limit=limits.velocity,
        acceleration_limit=limits.acceleration,
    )
    rand = np.array(
        [
            _figures(
                robot,
                base,
                reference,
                columns,
                jt,
                r.position(t_eval),
                r.velocity(t_eval),
                r.acceleration(t_eval),
            )
            for r in randoms
        ]
    ).reshape(-1, 4)
    usage = limit_usage(robot, sp, limits, period, dt)
    return ExcitationResult(
        setpoint=sp,
        duration=float(duration),
        period=float(period),
        harmonics=int(harmonics),
        base_frequency=f_b,
        bandwidth=bandwidth,
        passband=float(passband),
        filter_name=filter_name,
        rest=bool(rest),
        criterion=criterion,
        condition_number=cond,
        log_det=float(mean_log),
        baseline_condition_numbers=np.exp(rand[:, 0]),
        notes=tuple(notes),
        collision=report,
        terms=jt.describe() if jt.width else {},
        payload=payload,
        transitions=moves,
        information=info,
        prediction_variance=var,
        baseline_information=rand[:, 2],
        baseline_prediction_variance=rand[:, 3],
        base_names=tuple(base.names[i] for i in base.independent),
        usage=usage,
        span=spans,
        center=mids,
        starts=results,
        seconds=time.perf_counter() - wall0,
        evaluations=problem.evaluations,
        dt=float(dt),
        joint_names=names,
        passband_tolerance=float(passband_tolerance),
    )


#: Samples per period of the coarse collision check of candidates.
COARSE_COLLISION_POINTS = 600


def _start_pose(robot: Robot, start: PerJoint) -> np.ndarray | None:
    """The start pose (n,) [rad], every joint given and within its limits, or None."""
    if start is None:
        return None
    pose = per_joint_values("start pose", start, robot, np.nan)
    missing = [j for j, v in zip(robot.joint_names, pose, strict=True) if not np.isfinite(v)]
    if missing:
        raise InputError(
            f"start pose: give every joint (missing: {', '.join(missing)}), e.g. --start "
            + ",".join("0" for _ in robot.joint_names)
        )
    for j, joint in enumerate(robot.joint_names):
        if not robot.lower[j] <= pose[j] <= robot.upper[j]:
            raise ConstraintError(
                f"start pose {pose[j]:.4g} rad of joint {joint} is outside its limits "
                f"[{robot.lower[j]:.4g}, {robot.upper[j]:.4g}]",
                joint=joint,
            )
    return pose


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


def _figures(
    robot: Robot,
    base: BaseParameters,
    reference: InformationReference,
    columns: np.ndarray | None,
    terms: JointTerms,
    q: np.ndarray,
    dq: np.ndarray,
    ddq: np.ndarray,
) -> tuple[float, float, float, float]:
    """(log cond, mean log eigenvalue, information det^(1/r), prediction variance) of a motion."""
    y = joint_torque_regressor(robot.model, robot.data, q, dq, ddq, terms=terms)
    log_cond, mean_log = conditioning_figures(
        normalised_gram(base.columns(y).reshape(-1, base.rank))
    )
    info, var = reference.figures(y if columns is None else y[..., columns])
    return float(log_cond), float(mean_log), float(info), float(var)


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
