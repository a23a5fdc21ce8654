r"""Closed-loop simulation of a robot under the paper's PD law: ABA + fixed-step RK4.

The controller is eq. (24) of the paper, with optional gravity feed-forward,

.. math:: Mzr_j = K_{pj}(\varphi_{rj} - \varphi_j) - K_{dj}\dot\varphi_j\ [+\ g_j(\varphi)],

the plant is eq. (23) with every joint term of the robot's model (:mod:`dynid.dynamics.terms`),
integrated by the classical fourth-order Runge–Kutta method at the sampling period Δ (default
1 ms). A simulation is built from small objects: the set-point
(:mod:`dynid.simulation.setpoints`), the controller :class:`~dynid.simulation.control.PD`, the
step length :class:`RK4` and the sensors :class:`~dynid.simulation.measurement.Measurement`::

    simulate(robot, setpoint, 20.0, controller=PD(gravity_feedforward=True),
             integrator=RK4(substeps=2), measurement=Measurement(bits=18))

Two controller modes:

- continuous (default): the PD law acts continuously; the set-point is evaluated at every RK4
  stage time (see :mod:`dynid.simulation.setpoints` for why this matters).
- held (``PD(held=True)``, ``"discrete"`` in the log's meta): as on a real robot, the torque is
  computed from the state sampled at t_k and held over [t_k, t_k + Δ) (zero-order hold); the log
  records the held torque. The feedback uses the noise-free sampled state (the measurement model
  applies to the log only).

With ``RK4(samples_per_step=N)`` (continuous controller only, no gravity feed-forward, no joint
term but viscous friction, no substeps) one RK4 step spans N samples: its stages need the
set-point only at the samples (N even), the states of the samples inside the step come from
quintic Hermite interpolation of q, q̇, q̈ at both ends, and one more ABA each gives their
accelerations, so N + 3 ABA calls cover N samples instead of 4N. A step with a kink of the
set-point inside (:meth:`Setpoint.kinks <dynid.simulation.setpoints.Setpoint.kinks>`, e.g. a
low-passed step) is split into one-sample steps, where RK4's order would drop. The integrator
itself is :mod:`dynid.simulation._rk4`.

By default the step length follows the closed loop's stiffest mode |λ|max (:func:`fastest_mode`,
at the start state): N samples per step while N·Δ·|λ|max ≤ :data:`STEP_BOUND` (at most
:data:`MAX_SAMPLES_PER_STEP`), substeps where Δ·|λ|max would exceed :data:`STABLE_BOUND`.

The log holds the measured q and τ (:class:`~dynid.simulation.measurement.Measurement`) and the
noise-free truth q, q̇, q̈, τ at the sample times, which satisfies
``inverse_dynamics(q_true, dq, ddq) == tau_true`` to rounding: q̈ and τ of sample k are the
first RK4 stage of step k (with N > 1, for a sample inside a step: ABA at its interpolated state
under the PD torque there).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dynid.dynamics.rigid import gravity_torque
from dynid.dynamics.terms import StateTerms
from dynid.exceptions import ConstraintError, InputError, JointMismatchError, SimulationError
from dynid.logs import Log
from dynid.simulation._rk4 import Integrator, span_steps
from dynid.simulation.control import PD, fastest_mode, static_equilibrium
from dynid.simulation.measurement import Measurement
from dynid.simulation.setpoints import FourierSetpoint, Setpoint, StepSetpoint, TrajectorySetpoint

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from dynid.model.robot import Robot

__all__ = [
    "MAX_SAMPLES_PER_STEP",
    "RK4",
    "STABLE_BOUND",
    "STEP_BOUND",
    "default_setpoint",
    "simulate",
]

#: The integration stops when a joint speed exceeds this multiple of its velocity limit (or
#: 1e4 rad/s for joints without a usable one): no physical motion of the robot gets there.
DIVERGENCE_FACTOR = 100.0

#: Most samples one RK4 step spans by default (``samples_per_step=None``), where spanning applies:
#: the continuous PD loop without gravity feed-forward, joint terms beyond viscous friction or
#: substeps.
MAX_SAMPLES_PER_STEP = 4

#: The default step length H = N·Δ keeps H·|λ|max at most this, λ the eigenvalues of the closed
#: loop linearised at the start state (:func:`fastest_mode`). RK4's stability limit is 2.78; at
#: 0.35 its per-step error on that mode is (Hλ)⁵/120 ≈ 4e-5 of the mode's amplitude. Measured on
#: 20 s of arm4 and UR5 (steps and Fourier) against RK4 at Δ/4: at most 0.008 of a 16-bit LSB in q.
STEP_BOUND = 0.35

#: The default substeps S keep (Δ/S)·|λ|max at most this: 2.8 times inside RK4's stability limit
#: (|λ| grows as the pose changes the inertia); the decay of that mode over one step is then
#: within 2 % of exact. Only where one step per sample would exceed it (stiff light links).
STABLE_BOUND = 1.0


@dataclass(frozen=True)
class RK4:
    """The classical fourth-order Runge–Kutta method at a fixed step: how long the step is.

    Attributes:
        substeps: RK4 steps per sample (the log keeps every ``substeps``-th state). ``None``
            (default): 1, or with the continuous controller as many as keep (Δ/S)·|λ|max
            within :data:`STABLE_BOUND`, λ the closed loop's eigenvalues at the start state
            (:func:`fastest_mode`): a stiff light link (xArm7's, Z1's gripper) is simulated
            instead of diverging.
        samples_per_step: samples spanned by one RK4 step of the continuous PD loop. With
            N ≥ 2, one step of N·Δ goes from sample k to k + N; the states in between come from
            quintic Hermite interpolation and their accelerations from one ABA each (N + 3 ABA
            per N samples instead of 4N). Only with the continuous controller, no gravity
            feed-forward, no joint terms but viscous friction, one substep: an explicit N ≥ 2
            with any other setting makes :func:`simulate` raise InputError. ``None`` (default):
            the largest N ≤ :data:`MAX_SAMPLES_PER_STEP` with N·Δ·|λ|max ≤ :data:`STEP_BOUND`
            where spanning applies (4 for arm4 and UR5 at 1 kHz, 1 for Panda), else 1. The
            log's ``meta`` records the values used and |λ|max (``fastest_mode``).

    Raises:
        InputError: a value that is not an integer ≥ 1.
    """

    substeps: int | None = None
    samples_per_step: int | None = None

    def __post_init__(self) -> None:
        for name in ("samples_per_step", "substeps"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, np.integer)) and value >= 1):
                raise InputError(f"{name} must be an integer >= 1, got {value!r}")


@dataclass(frozen=True)
class _Loop:
    """The closed loop as it is simulated: the settings resolved for one robot and set-point."""

    dt: float  # sampling period Δ [s]
    steps: int  # samples after the first
    kp: np.ndarray  # (n,) [N·m/rad]
    kd: np.ndarray  # (n,) [N·m·s/rad]
    x0: np.ndarray  # start state [q0, q̇0] (2n,)
    fastest: float  # |λ|max of the closed loop at the start state [rad/s]
    span: int  # samples per RK4 step
    substeps: int  # RK4 steps per sample


def default_setpoint(
    robot: Robot,
    excitation: str = "steps",
    duration: float = 20.0,
    *,
    seed: int = 0,
    # Any: the keywords of whichever of two constructors `excitation` names at run time (each
    # takes its own; a wrong one is a TypeError there).
    **options: Any,
) -> Setpoint:
    """The default excitation of ``dynid simulate``: ``"steps"`` or ``"fourier"``.

    Args:
        robot: the :class:`~dynid.model.robot.Robot`.
        excitation: ``"steps"`` (:meth:`StepSetpoint.default`) or ``"fourier"``
            (:meth:`FourierSetpoint.default`).
        duration: length [s].
        seed: seed of the random levels / phases.
        **options: passed to the ``default`` constructor (e.g. ``cutoff``, ``harmonics``).
    """
    if excitation == "steps":
        return StepSetpoint.default(robot, duration, seed=seed, **options)
    if excitation == "fourier":
        return FourierSetpoint.default(robot, duration, seed=seed, **options)
    raise InputError(f"unknown excitation {excitation!r}; use 'steps' or 'fourier'")


def _matching_setpoint(robot: Robot, setpoint: Setpoint) -> Setpoint:
    if not isinstance(setpoint, Setpoint):
        raise InputError(f"setpoint must be a dynid Setpoint, got {type(setpoint).__name__}")
    names = setpoint.joint_names
    if names is not None and tuple(names) != tuple(robot.joint_names):
        if isinstance(setpoint, TrajectorySetpoint):
            return setpoint.reorder(robot.joint_names)
        unknown = [j for j in names if j not in robot.joint_names]
        raise JointMismatchError(
            f"set-point joints {', '.join(names)} do not match the robot's "
            f"({', '.join(robot.joint_names)})",
            joint=unknown[0] if unknown else None,
        )
    if setpoint.n_joints != robot.nq:
        raise InputError(
            f"set-point has {setpoint.n_joints} joints, the robot {robot.nq} "
            f"({', '.join(robot.joint_names)})"
        )
    return setpoint


def _setpoint_values(robot: Robot, setpoint: Setpoint, grid: np.ndarray) -> np.ndarray:
    """The set-point at the times ``grid``, checked: shape, finite, within the joint limits."""
    ref = setpoint.position(grid)
    if ref.shape != (grid.size, robot.nq):
        raise InputError(
            f"set-point returned shape {ref.shape}, expected ({grid.size}, {robot.nq})"
        )
    bad = np.argwhere(~np.isfinite(ref))
    if bad.size:
        k, j = (int(i) for i in bad[0])
        raise InputError(
            f"set-point of joint {robot.joint_names[j]} is {ref[k, j]} at t = {grid[k]:.6g} s",
            joint=robot.joint_names[j],
        )
    lower, upper = robot.lower, robot.upper
    tol = 1e-9 * np.maximum(1.0, np.abs(np.where(np.isfinite(upper), upper, 1.0)))
    out = (ref < lower - tol) | (ref > upper + tol)
    if np.any(out):
        k, j = (int(i) for i in np.argwhere(out)[0])
        raise ConstraintError(
            f"set-point of joint {robot.joint_names[j]} is {ref[k, j]:.6g} at t = "
            f"{grid[k]:.6g} s, outside the joint limits [{lower[j]:.6g}, {upper[j]:.6g}]",
            joint=robot.joint_names[j],
        )
    return ref


def _step_plan(integrator: RK4, controller: PD, nonlinear_terms: bool) -> tuple[int, int]:
    """Checked ``(samples_per_step, substeps)``; 0 for a value chosen later (:func:`_auto_steps`).

    Raises:
        InputError: N ≥ 2 samples per step where spanning does not apply.
    """
    samples_per_step, substeps = integrator.samples_per_step, integrator.substeps
    why = (
        "the discrete controller"
        if controller.held
        else "gravity feed-forward"
        if controller.gravity_feedforward
        else "joint terms other than viscous friction"
        if nonlinear_terms
        else f"substeps={substeps}"
        if substeps is not None and substeps != 1
        else None
    )
    if samples_per_step is not None and samples_per_step > 1 and why is not None:
        raise InputError(
            f"samples_per_step={samples_per_step} needs the continuous controller without gravity "
            f"feed-forward, joint terms other than viscous friction, or substeps; not with {why} "
            "(use samples_per_step=1)"
        )
    span = 1 if why is not None and samples_per_step is None else int(samples_per_step or 0)
    sub = 1 if controller.held and substeps is None else int(substeps or 0)
    return span, sub


def _auto_steps(span: int, substeps: int, dt: float, fastest: float) -> tuple[int, int]:
    """Fill in the values :func:`_step_plan` left at 0, from ``dt · fastest`` (see STEP_BOUND).

    Substeps first: the fewest with (Δ/S)·|λ|max ≤ :data:`STABLE_BOUND` (1 where one RK4 step per
    sample is stable with that margin); then, with one substep, the most samples per step
    (up to :data:`MAX_SAMPLES_PER_STEP`) with N·Δ·|λ|max ≤ :data:`STEP_BOUND`.
    """
    x = dt * fastest
    if substeps == 0:
        substeps = 1 if span > 1 or x <= STABLE_BOUND else math.ceil(x / STABLE_BOUND)
    if span == 0:
        fits = math.floor(STEP_BOUND / x) if x > 0 else MAX_SAMPLES_PER_STEP
        span = max(1, min(MAX_SAMPLES_PER_STEP, fits)) if substeps == 1 else 1
    return span, substeps


def simulate(
    robot: Robot,
    setpoint: Setpoint,
    duration: float | None = None,
    *,
    dt: float = 1e-3,
    controller: PD = PD(),  # noqa: B008 (frozen, so one shared default is safe)
    integrator: RK4 = RK4(),
    measurement: Measurement | None = None,
    seed: int = 0,
    q0: ArrayLike | None = None,
    dq0: ArrayLike | None = None,
) -> Log:
    r"""Simulate the robot under the PD law of eq. (24) and return the sampled log.

    Args:
        robot: the :class:`~dynid.model.robot.Robot`; its model is used as it is (a parametrization
            may have written θ into it), every joint term of :attr:`Robot.terms
            <dynid.model.robot.Robot.terms>` included (friction, offsets, load-dependent
            friction, ...).
        setpoint: the set-point φ_r(t) (:mod:`dynid.simulation.setpoints`), columns in the robot's
            joint order (a :class:`~dynid.simulation.setpoints.TrajectorySetpoint` is reordered by
            name).
        duration: simulated time [s]; ``None`` = the set-point's own duration (trajectories).
            The log has ``round(duration / dt) + 1`` samples, from t = 0 to the end inclusive.
        dt: sampling period Δ [s] (default 1 ms).
        controller: the PD law (:class:`~dynid.simulation.control.PD`); default: gains scaled to
            the robot (:func:`~dynid.simulation.control.default_gains`), acting continuously.
        integrator: the RK4 step length (:class:`RK4`); default: chosen from the closed loop's
            stiffest mode.
        measurement: sensor model of the logged q and τ; ``None``: :class:`Measurement()
            <dynid.simulation.measurement.Measurement>` (the paper's 16-bit A/D, σ = 1 LSB);
            :meth:`Measurement.exact() <dynid.simulation.measurement.Measurement.exact>` for none.
        seed: seed of the measurement noise.
        q0: initial positions (n,) [rad]; default: the rest pose of the loop at the set-point's
            start (:func:`static_equilibrium`), so the log starts at rest.
        dq0: initial velocities (n,) [rad/s]; default zero.

    Returns:
        A :class:`~dynid.logs.Log` with measured ``q``, ``tau`` and the truth ``q_true``,
        ``dq``, ``ddq``, ``tau_true`` (applied motor torques [N·m]); ``meta`` records the
        settings, gains, measurement ranges and the wall-clock time.

    Raises:
        InputError: bad shapes, negative gains, options that are not a PD, RK4 or Measurement,
            non-finite set-points.
        JointMismatchError: a set-point for other joints.
        ConstraintError: a set-point outside the joint limits.
        SimulationError: the state diverged (names the time and the joint).
    """
    wall0 = time.perf_counter()
    measurement = Measurement() if measurement is None else measurement
    setpoint, steps = _validated(robot, setpoint, duration, dt, controller, integrator, measurement)
    loop = _plan(robot, setpoint, steps, dt, controller, integrator, q0, dq0)
    zlog = _integrate(robot, setpoint, controller, loop)
    q_true, dq_true, ddq_true, tau_true = _truth(robot, controller, loop, zlog)
    q_meas, tau_meas, minfo = _measure(measurement, robot, q_true, tau_true, seed)
    wall = time.perf_counter() - wall0
    return Log(
        t=np.arange(steps + 1) * dt,
        joint_names=robot.joint_names,
        q=q_meas,
        tau=tau_meas,
        dq=dq_true,
        ddq=ddq_true,
        q_true=q_true,
        tau_true=tau_true,
        source="simulation",
        meta=_meta(robot, setpoint, controller, loop, minfo, seed, wall),
    )


def _validated(
    robot: Robot,
    setpoint: Setpoint,
    duration: float | None,
    dt: float,
    controller: PD,
    integrator: RK4,
    measurement: Measurement,
) -> tuple[Setpoint, int]:
    """The set-point in the robot's joint order and the number of steps, the options checked."""
    for name, value, kind in (
        ("controller", controller, PD),
        ("integrator", integrator, RK4),
        ("measurement", measurement, Measurement),
    ):
        if not isinstance(value, kind):
            raise InputError(
                f"{name} must be a {kind.__name__}, got {type(value).__name__} {value!r}"
            )
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be > 0 [s], got {dt}")
    setpoint = _matching_setpoint(robot, setpoint)
    if duration is None:
        duration = setpoint.duration
        if duration is None:
            raise InputError(f"{type(setpoint).__name__} has no own duration; pass duration")
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 [s], got {duration}")
    eps = robot.terms.eps
    if not eps > 0:
        raise InputError(
            f"the model's Coulomb sign scale eps must be > 0 [rad/s] in a simulation (a "
            f"discontinuous sign breaks RK4), got {eps}"
        )
    steps = round(duration / dt)
    if steps < 1:
        raise InputError(f"duration {duration} s is shorter than one sample (dt = {dt} s)")
    return setpoint, steps


def _plan(
    robot: Robot,
    setpoint: Setpoint,
    steps: int,
    dt: float,
    controller: PD,
    integrator: RK4,
    q0: ArrayLike | None,
    dq0: ArrayLike | None,
) -> _Loop:
    """Gains, start state and step length of the loop.

    The gains and the start state come from the set-point at t = 0; the default RK4 step length
    comes from them (the closed loop's fastest mode).
    """
    n = robot.nq
    # The terms outside the linear RK4 update (viscous friction is in it, the armature in ABA).
    nonlinear = bool(StateTerms(robot.terms, exclude=("armature", "viscous")))
    span, substeps = _step_plan(integrator, controller, nonlinear)
    r0 = _setpoint_values(robot, setpoint, np.zeros(1))[0]
    kp, kd = controller.gains(robot, r0)
    if q0 is None:
        q0 = static_equilibrium(robot, r0, kp, gravity_feedforward=controller.gravity_feedforward)
    q0 = np.asarray(q0, dtype=float)
    dq0 = np.zeros(n) if dq0 is None else np.asarray(dq0, dtype=float)
    for label, vec in (("q0", q0), ("dq0", dq0)):
        if vec.shape != (n,) or not np.all(np.isfinite(vec)):
            raise InputError(f"{label} must be a finite vector of shape ({n},), got {vec.tolist()}")
    fastest = fastest_mode(robot, q0, kp, kd)
    span, substeps = _auto_steps(span, substeps, dt, fastest)
    return _Loop(dt, steps, kp, kd, np.concatenate([q0, dq0]), fastest, span, substeps)


def _viscous(robot: Robot) -> np.ndarray:
    """The joints' viscous friction (n,) [N·m·s/rad] (0 where the model has none)."""
    values = robot.terms.value_of()
    return np.array([values[j].get("viscous", 0.0) for j in robot.joint_names])


def _integrate(robot: Robot, setpoint: Setpoint, controller: PD, loop: _Loop) -> np.ndarray:
    """The RK4 work vectors of every sample, (samples, 9n) (see :class:`Integrator`).

    Raises:
        SimulationError: the state diverged.
    """
    n, dt, steps = robot.nq, loop.dt, loop.steps
    integ = Integrator(
        robot.model,
        robot.data,
        dt / loop.substeps,
        loop.kp,
        loop.kd,
        _viscous(robot),
        robot.terms,
        gravity_feedforward=controller.gravity_feedforward,
        held=controller.held,
    )
    vlim = robot.velocity_limit
    known = np.isfinite(vlim) & (vlim > 0) & (vlim < 1e4)
    vbound = np.where(known, DIVERGENCE_FACTOR * np.where(known, vlim, 0.0), 1e4)
    zlog = np.empty((steps + 1, 9 * n))
    names = robot.joint_names
    check = lambda k0, k1: _check_block(zlog, k0, k1, n, vbound, dt, names)  # noqa: E731
    with np.errstate(all="ignore"):
        if integ.spans and loop.substeps == 1:
            starts, lengths = span_steps(steps, loop.span, dt, setpoint.kinks())
            # Set-point at the samples, and at the middle of each RK4 step (stages 2-3) where
            # that is not a sample (an odd number of samples in the step).
            halves = 2 * starts + lengths  # step midpoints in half samples
            odd = halves % 2 == 1
            grid = np.concatenate([np.arange(steps + 1) * dt, halves[odd] * (0.5 * dt)])
            ref = _setpoint_values(robot, setpoint, grid)
            ref, ref_odd = ref[: steps + 1], ref[steps + 1 :]
            ref_mid = np.empty((starts.size, n))
            ref_mid[~odd] = ref[halves[~odd] // 2]
            ref_mid[odd] = ref_odd
            b, bmid = loop.kp * ref, loop.kp * ref_mid
            integ.run_span(loop.x0, b, bmid, starts, lengths, zlog, check)
        else:
            # Set-point at every half internal step: RK4 stages 1, 2-3, 4 of step i sit at grid
            # points 2i, 2i+1, 2i+2; the held torque needs it at the samples only.
            h = dt / loop.substeps
            grid = np.arange(2 * steps * loop.substeps + 1) * (0.5 * h)
            if controller.held:
                grid = grid[:: 2 * loop.substeps]
            b = loop.kp * _setpoint_values(robot, setpoint, grid)
            integ.run(loop.x0, b, steps, loop.substeps, zlog, check)
    return zlog


def _truth(
    robot: Robot, controller: PD, loop: _Loop, zlog: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The noise-free q, q̇, q̈ and motor torque τ at the samples, from the work vectors."""
    n = robot.nq
    q, dq, ddq = (np.ascontiguousarray(zlog[:, i * n : (i + 1) * n]) for i in range(3))
    if controller.held:
        return q, dq, ddq, zlog[:, 6 * n : 7 * n].copy()  # the torque held over each period
    # Motor torque of eq. (24) at the samples (the loop gave ABA the torque net of friction).
    tau = zlog[:, 6 * n : 7 * n] - loop.kp * q - loop.kd * dq
    if controller.gravity_feedforward:
        tau = tau + gravity_torque(robot.model, robot.data, q)
    return q, dq, ddq, tau


def _measure(
    measurement: Measurement,
    robot: Robot,
    q_true: np.ndarray,
    tau_true: np.ndarray,
    seed: int,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """The measured q and τ and the measurement's record for ``meta`` (JSON-able)."""
    if measurement.is_exact:
        return q_true.copy(), tau_true.copy(), {"bits": 0, "exact": True}
    return measurement.apply(robot, q_true, tau_true, seed)


def _meta(
    robot: Robot,
    setpoint: Setpoint,
    controller: PD,
    loop: _Loop,
    measurement: dict[str, Any],
    seed: int,
    wall: float,
) -> dict[str, Any]:
    """The log's ``meta``: the settings as simulated, the measurement and the wall time [s]."""
    names = robot.joint_names
    terms = robot.terms
    values = terms.value_of()
    n = robot.nq
    duration = loop.steps * loop.dt
    return {
        "simulated": True,
        "robot": str(robot.model_path) if robot.model_path else None,
        "joint_names": list(names),
        "duration": duration,
        "dt": loop.dt,
        "substeps": loop.substeps,
        "samples_per_step": loop.span,
        "fastest_mode": loop.fastest,
        "integrator": "rk4" if loop.span == 1 else "rk4+hermite",
        "controller": controller.mode,
        "gravity_feedforward": bool(controller.gravity_feedforward),
        "kp": loop.kp.tolist(),
        "kd": loop.kd.tolist(),
        "natural_frequency": controller.natural_frequency,
        "damping_ratio": controller.damping_ratio,
        "viscous_friction": _viscous(robot).tolist(),
        "coulomb_friction": [values[j].get("coulomb", 0.0) for j in names],
        "joint_terms": values,
        "coulomb_eps": terms.eps,
        "q0": loop.x0[:n].tolist(),
        "dq0": loop.x0[n:].tolist(),
        "setpoint": setpoint.describe(),
        "measurement": measurement,
        "seed": seed,
        "wall_time": wall,
        "real_time_factor": duration / wall if wall > 0 else math.inf,
    }


def _check_block(
    zlog: np.ndarray,
    k0: int,
    k1: int,
    n: int,
    vbound: np.ndarray,
    dt: float,
    names: tuple[str, ...],
) -> None:
    """Raise SimulationError if samples k0..k1-1 hold a non-finite state or a runaway speed."""
    q, v = zlog[k0:k1, :n], zlog[k0:k1, n : 2 * n]
    bad = ~np.isfinite(q) | ~np.isfinite(v) | (np.abs(v) > vbound)
    if not bad.any():
        return
    k, j = (int(i) for i in np.argwhere(bad)[0])
    raise SimulationError(
        f"simulation diverged at t = {(k0 + k) * dt:.6g} s: joint {names[j]} reached "
        f"q = {q[k, j]:.4g} rad, dq = {v[k, j]:.4g} rad/s (divergence bound {vbound[j]:.4g} "
        "rad/s); lower the gains, raise kd, use substeps, or check the model"
    )
