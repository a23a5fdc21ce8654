r"""Closed-loop simulation of a robot under the paper's PD law: ABA + fixed-step RK4.

The controller is eq. (24) of the paper, with optional gravity feed-forward,

.. math:: Mzr_j = K_{pj}(\varphi_{rj} - \varphi_j) - K_{dj}\dot\varphi_j\ [+\ g_j(\varphi)],

the plant is eq. (23) with joint friction (:mod:`dynid.dynamics.rigid`), integrated by the classical
fourth-order Runge–Kutta method at the sampling period Δ (default 1 ms), optionally with
``substeps`` internal steps per sample. Two controller modes:

- ``"continuous"`` (default): the PD law acts continuously; the set-point is evaluated at every RK4
  stage time (see :mod:`dynid.simulation.setpoints` for why this matters).
- ``"discrete"``: as on a real robot, the torque is computed from the state sampled at t_k and held
  over [t_k, t_k + Δ) (zero-order hold); the log records the held torque. The feedback uses the
  noise-free sampled state (the measurement model applies to the log only).

With ``samples_per_step=N`` (continuous controller only, no gravity feed-forward, no joint term
but viscous friction, no substeps) one RK4 step spans N samples: its stages need the set-point only
at the samples (N even), the states of the samples inside the step come from quintic Hermite
interpolation of q, q̇, q̈ at both ends, and one more ABA each gives their accelerations, so N + 3
ABA calls cover N samples instead of 4N. A step with a kink of the set-point inside
(:meth:`Setpoint.kinks <dynid.simulation.setpoints.Setpoint.kinks>`, e.g. a low-passed step) is
split into one-sample steps, where RK4's order would drop.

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
import os
import time
from collections.abc import Callable, Mapping
from itertools import pairwise
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from dynid.dynamics.rigid import LOAD_PASSES, LOAD_TOLERANCE, gravity_torque
from dynid.dynamics.terms import LOAD_TERMS, JointTerms, StateTerms
from dynid.exceptions import ConstraintError, InputError, JointMismatchError, SimulationError
from dynid.logs import Log
from dynid.simulation.control import (
    CONTROLLERS,
    DEFAULT_DAMPING_RATIO,
    DEFAULT_MAX_SAG,
    DEFAULT_NATURAL_FREQUENCY,
    check_gains,
    default_gains,
    fastest_mode,
    static_equilibrium,
)
from dynid.simulation.measurement import Measurement
from dynid.simulation.setpoints import FourierSetpoint, Setpoint, StepSetpoint, TrajectorySetpoint

if TYPE_CHECKING:
    import pinocchio
    from numpy.typing import ArrayLike

    from dynid.model.robot import JointValues, Robot

# The controller's constants, gains and rest pose live in dynid.simulation.control; they are
# re-exported here, where they were first defined (``from dynid.simulation.simulator import
# default_gains`` keeps working).
__all__ = [
    "CONTROLLERS",
    "DEFAULT_DAMPING_RATIO",
    "DEFAULT_MAX_SAG",
    "DEFAULT_NATURAL_FREQUENCY",
    "DEFAULT_SAMPLES_PER_STEP",
    "MAX_SAMPLES_PER_STEP",
    "STABLE_BOUND",
    "STEP_BOUND",
    "default_gains",
    "default_setpoint",
    "fastest_mode",
    "simulate",
    "static_equilibrium",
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

#: Deprecated: the default is no longer one value (``samples_per_step=None`` chooses it per
#: simulation, up to :data:`MAX_SAMPLES_PER_STEP`). Kept so that imports of it keep working.
DEFAULT_SAMPLES_PER_STEP = None

# Fewest rows for Pinocchio's batched ABA (below, a Python loop costs less than its thread pool).
_BATCH_MIN = 64

# RK4 steps per block of the fast loop with substeps (a work array of this many rows).
_SUBSTEP_ROWS = 4096

# Samples between two divergence checks (a vectorised check of the block just logged).
_CHECK_EVERY = 200


def default_setpoint(
    robot: Robot,
    excitation: str = "steps",
    duration: float = 20.0,
    *,
    seed: int = 0,
    **options: JointValues | None,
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


def _override(robot: Robot, value: JointValues, name: str, default: np.ndarray) -> JointValues:
    """``value``, or for a mapping joint → value the defaults with those joints replaced."""
    return robot.joint_vector(value, name, default) if isinstance(value, Mapping) else value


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


def _step_plan(
    samples_per_step: int | None,
    substeps: int | None,
    controller: str,
    gravity_feedforward: bool,
    nonlinear_terms: bool,
) -> tuple[int, int]:
    """Checked ``(samples_per_step, substeps)``; 0 for a value chosen later (:func:`_auto_steps`).

    Raises:
        InputError: a value that is not an integer ≥ 1; N ≥ 2 samples per step where spanning
            does not apply.
    """
    for name, value in (("samples_per_step", samples_per_step), ("substeps", substeps)):
        if value is not None and not (isinstance(value, (int, np.integer)) and value >= 1):
            raise InputError(f"{name} must be an integer >= 1, got {value!r}")
    why = (
        "the discrete controller"
        if controller != "continuous"
        else "gravity feed-forward"
        if gravity_feedforward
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
    sub = 1 if controller != "continuous" and substeps is None else int(substeps or 0)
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


def _span_steps(
    steps: int, span: int, dt: float, kinks: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """First sample and length (in samples) of every RK4 step of ``samples_per_step=span``.

    Steps of ``span`` samples from sample 0 (the last one shorter if ``span`` does not divide
    ``steps``); a step with a kink of the set-point strictly inside is split into steps of one
    sample, where RK4 is as accurate as with ``samples_per_step=1``.
    """
    starts = np.arange(0, steps, span)
    lengths = np.minimum(span, steps - starts)
    kinks = np.sort(np.asarray(kinks, dtype=float).ravel())
    first = np.searchsorted(kinks, starts * dt, side="right")
    last = np.searchsorted(kinks, (starts + lengths) * dt, side="left")
    split = (last > first) & (lengths > 1)
    if split.any():
        starts = np.concatenate(
            [
                starts[~split],
                *(s + np.arange(n) for s, n in zip(starts[split], lengths[split], strict=True)),
            ]
        )
        lengths = np.concatenate([lengths[~split], np.ones(int(lengths[split].sum()), int)])
        order = np.argsort(starts, kind="stable")
        starts, lengths = starts[order], lengths[order]
    return starts, lengths


def simulate(
    robot: Robot,
    setpoint: Setpoint,
    duration: float | None = None,
    *,
    dt: float = 1e-3,
    kp: JointValues | None = None,
    kd: JointValues | None = None,
    gravity_feedforward: bool = False,
    controller: str = "continuous",
    substeps: int | None = None,
    samples_per_step: int | None = None,
    measurement: Measurement | None = None,
    seed: int = 0,
    q0: ArrayLike | None = None,
    dq0: ArrayLike | None = None,
    natural_frequency: float = DEFAULT_NATURAL_FREQUENCY,
    damping_ratio: float = DEFAULT_DAMPING_RATIO,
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
        kp: proportional gains, scalar, (n,) or {joint: value} [N·m/rad]; default
            :func:`default_gains` at the set-point's start pose (also for the joints a mapping
            leaves out).
        kd: derivative gains, scalar, (n,) or {joint: value} [N·m·s/rad]; default
            :func:`default_gains`.
        gravity_feedforward: add g(q) to the PD torque.
        controller: ``"continuous"`` or ``"discrete"`` (torque from the noise-free state
            sampled at t_k, held over the period).
        substeps: RK4 steps per sample (the log keeps every ``substeps``-th state). ``None``
            (default): 1, or with the continuous controller as many as keep (Δ/S)·|λ|max within
            :data:`STABLE_BOUND`, λ the closed loop's eigenvalues at the start state
            (:func:`fastest_mode`): a stiff light link (xArm7's, Z1's gripper) is simulated
            instead of diverging.
        samples_per_step: samples spanned by one RK4 step of the continuous PD loop. With
            N ≥ 2, one step of N·Δ goes from sample k to k + N; the states in between come from
            quintic Hermite interpolation and their accelerations from one ABA each (N + 3 ABA
            per N samples instead of 4N). Only with ``controller="continuous"``, no gravity
            feed-forward, no joint terms but viscous friction, one substep: an explicit N ≥ 2 with
            any other setting raises InputError. ``None`` (default): the largest N ≤
            :data:`MAX_SAMPLES_PER_STEP` with N·Δ·|λ|max ≤ :data:`STEP_BOUND` where spanning
            applies (4 for arm4 and UR5 at 1 kHz, 1 for Panda), else 1. ``meta`` records the
            values used and |λ|max (``fastest_mode``).
        measurement: sensor model of the logged q and τ; default :class:`Measurement()
            <dynid.simulation.measurement.Measurement>` (the paper's 16-bit A/D, σ = 1 LSB);
            :meth:`Measurement.exact() <dynid.simulation.measurement.Measurement.exact>` for none.
        seed: seed of the measurement noise.
        q0: initial positions (n,) [rad]; default: the rest pose of the loop at the set-point's
            start (:func:`static_equilibrium`), so the log starts at rest.
        dq0: initial velocities (n,) [rad/s]; default zero.
        natural_frequency: ω_n of the default gains [rad/s].
        damping_ratio: ζ of the default gains.

    Returns:
        A :class:`~dynid.logs.Log` with measured ``q``, ``tau`` and the truth ``q_true``,
        ``dq``, ``ddq``, ``tau_true`` (applied motor torques [N·m]); ``meta`` records the
        settings, gains, measurement ranges and the wall-clock time.

    Raises:
        InputError: bad shapes, negative gains, unknown controller, non-finite set-points.
        JointMismatchError: a set-point for other joints.
        ConstraintError: a set-point outside the joint limits.
        SimulationError: the state diverged (names the time and the joint).
    """
    import pinocchio as pin

    wall0 = time.perf_counter()
    model, data = robot.model, robot.data
    n = robot.nq
    names = robot.joint_names
    if controller not in CONTROLLERS:
        raise InputError(f"unknown controller {controller!r}; use one of: {', '.join(CONTROLLERS)}")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be > 0 [s], got {dt}")
    setpoint = _matching_setpoint(robot, setpoint)
    if duration is None:
        duration = setpoint.duration
        if duration is None:
            raise InputError(f"{type(setpoint).__name__} has no own duration; pass duration")
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 [s], got {duration}")
    terms = robot.terms
    if not terms.eps > 0:
        raise InputError(
            f"the model's Coulomb sign scale eps must be > 0 [rad/s] in a simulation (a "
            f"discontinuous sign breaks RK4), got {terms.eps}"
        )
    measurement = Measurement() if measurement is None else measurement
    if not isinstance(measurement, Measurement):
        raise InputError(f"measurement must be a Measurement, got {type(measurement).__name__}")

    steps = round(duration / dt)
    if steps < 1:
        raise InputError(f"duration {duration} s is shorter than one sample (dt = {dt} s)")
    values = terms.value_of()
    fv = np.array([values[j].get("viscous", 0.0) for j in names])
    # The terms outside the linear RK4 update (viscous friction is in it, the armature in ABA).
    nonlinear = bool(StateTerms(terms, exclude=("armature", "viscous")))
    span, substeps = _step_plan(
        samples_per_step, substeps, controller, gravity_feedforward, nonlinear
    )
    # The gains and the start state come from the set-point at t = 0; the default RK4 step
    # length comes from them (the closed loop's fastest mode).
    r0 = _setpoint_values(robot, setpoint, np.zeros(1))[0]
    if kp is None or kd is None or isinstance(kp, Mapping) or isinstance(kd, Mapping):
        kp_def, kd_def = default_gains(
            robot,
            r0,
            natural_frequency,
            damping_ratio,
            max_sag=None if gravity_feedforward else DEFAULT_MAX_SAG,
        )
        kp = kp_def if kp is None else _override(robot, kp, "kp", kp_def)
        kd = kd_def if kd is None else _override(robot, kd, "kd", kd_def)
    kp = check_gains("kp", kp, n)
    kd = check_gains("kd", kd, n)

    if q0 is None:
        q0 = static_equilibrium(robot, r0, kp, gravity_feedforward=gravity_feedforward)
    q0 = np.asarray(q0, dtype=float)
    dq0 = np.zeros(n) if dq0 is None else np.asarray(dq0, dtype=float)
    for label, vec in (("q0", q0), ("dq0", dq0)):
        if vec.shape != (n,) or not np.all(np.isfinite(vec)):
            raise InputError(f"{label} must be a finite vector of shape ({n},), got {vec.tolist()}")

    fastest = fastest_mode(robot, q0, kp, kd)
    span, substeps = _auto_steps(span, substeps, dt, fastest)
    h = dt / substeps
    if span > 1:
        starts, lengths = _span_steps(steps, span, dt, setpoint.kinks())
        # Set-point at the samples, and at the middle of each RK4 step (stages 2-3) where that
        # is not a sample (an odd number of samples in the step).
        halves = 2 * starts + lengths  # step midpoints in half samples
        odd = halves % 2 == 1
        grid = np.concatenate([np.arange(steps + 1) * dt, halves[odd] * (0.5 * dt)])
    else:
        # Set-point at every half internal step: RK4 stages 1, 2-3, 4 of step i sit at grid
        # points 2i, 2i+1, 2i+2.
        grid = np.arange(2 * steps * substeps + 1) * (0.5 * h)
        if controller == "discrete":
            grid = grid[:: 2 * substeps]
    ref = _setpoint_values(robot, setpoint, grid)
    if span > 1:
        ref, ref_extra = ref[: steps + 1], ref[steps + 1 :]
        ref_mid = np.empty((starts.size, n))
        ref_mid[~odd] = ref[halves[~odd] // 2]
        ref_mid[odd] = ref_extra

    vlim = robot.velocity_limit
    known = np.isfinite(vlim) & (vlim > 0) & (vlim < 1e4)
    vbound = np.where(known, DIVERGENCE_FACTOR * np.where(known, vlim, 0.0), 1e4)

    samples = steps + 1
    zlog = np.empty((samples, 9 * n))
    integrator = _Integrator(
        pin, model, data, n, h, kp, kd, fv, terms, gravity_feedforward, controller
    )
    check = lambda k0, k1: _check_block(zlog, k0, k1, n, vbound, dt, names)  # noqa: E731
    with np.errstate(all="ignore"):
        if span > 1:
            integrator.run_span(
                np.concatenate([q0, dq0]), kp * ref, kp * ref_mid, starts, lengths, zlog, check
            )
        else:
            integrator.run(np.concatenate([q0, dq0]), kp * ref, steps, substeps, zlog, check)
    q_true = zlog[:, :n]
    dq_true = zlog[:, n : 2 * n]
    ddq_true = zlog[:, 2 * n : 3 * n]
    if controller == "continuous":
        # Motor torque of eq. (24) at the samples (the loop gave ABA the torque net of friction).
        tau_true = zlog[:, 6 * n : 7 * n] - kp * q_true - kd * dq_true
        if gravity_feedforward:
            tau_true = tau_true + gravity_torque(model, data, q_true)
    else:
        tau_true = zlog[:, 6 * n : 7 * n].copy()  # the torque held over each period
    t = np.arange(samples) * dt
    if measurement.is_exact:
        q_meas, tau_meas = q_true.copy(), tau_true.copy()
        minfo: dict[str, Any] = {"bits": 0, "exact": True}  # JSON-able
    else:
        q_meas, tau_meas, minfo = measurement.apply(robot, q_true, tau_true, seed)
    wall_sim = time.perf_counter() - wall0
    meta = {
        "simulated": True,
        "robot": str(robot.model_path) if robot.model_path else None,
        "joint_names": list(names),
        "duration": steps * dt,
        "dt": dt,
        "substeps": substeps,
        "samples_per_step": span,
        "fastest_mode": fastest,
        "integrator": "rk4" if span == 1 else "rk4+hermite",
        "controller": controller,
        "gravity_feedforward": bool(gravity_feedforward),
        "kp": kp.tolist(),
        "kd": kd.tolist(),
        "natural_frequency": natural_frequency,
        "damping_ratio": damping_ratio,
        "viscous_friction": fv.tolist(),
        "coulomb_friction": [values[j].get("coulomb", 0.0) for j in names],
        "joint_terms": values,
        "coulomb_eps": terms.eps,
        "q0": q0.tolist(),
        "dq0": dq0.tolist(),
        "setpoint": setpoint.describe(),
        "measurement": minfo,
        "seed": seed,
        "wall_time": wall_sim,
        "real_time_factor": steps * dt / wall_sim if wall_sim > 0 else math.inf,
    }
    return Log(
        t=t,
        joint_names=names,
        q=q_meas,
        tau=tau_meas,
        dq=dq_true.copy(),
        ddq=ddq_true.copy(),
        q_true=q_true.copy(),
        tau_true=tau_true,
        source="simulation",
        meta=meta,
    )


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


class _Integrator:
    r"""Fixed-step RK4 of the closed loop, written as matrix products on one work vector.

    The Python loop is the cost (Pinocchio's ABA takes ~1.5 µs), so each RK4 stage is one matrix
    product, one ``aba`` call and one slice assignment. The work vector is
    ``z = [q, q̇, a1, a2, a3, a4, b0, b½, b1]`` (9n): the state, the four stage accelerations and
    the set-point term :math:`K_p\varphi_r` at t, t + h/2, t + h. Every RK4 stage state is linear
    in z — for stage 3, e.g., :math:`q_3 = q + \tfrac h2 \dot q + \tfrac{h^2}{4} a_1`,
    :math:`\dot q_3 = \dot q + \tfrac h2 a_2` — and so is the PD torque net of viscous friction,
    :math:`b - K_p q_s - (K_d + f_v)\dot q_s`; one (3n × 9n) matrix per stage gives
    [q_s, q̇_s, τ_s], and one (2n × 9n) matrix the RK4 update
    :math:`q' = q + h\dot q + \tfrac{h^2}{6}(a_1 + a_2 + a_3)`,
    :math:`\dot q' = \dot q + \tfrac h6 (a_1 + 2a_2 + 2a_3 + a_4)`.

    In ``discrete`` mode the b slot holds the held motor torque instead, and the stage torque is
    that torque minus viscous friction. Gravity feed-forward and the other joint terms are added to
    the stage torque outside the matrix product (they are nonlinear).
    """

    def __init__(
        self,
        pin: ModuleType,
        model: pinocchio.Model,
        data: pinocchio.Data,
        n: int,
        h: float,
        kp: np.ndarray,
        kd: np.ndarray,
        fv: np.ndarray,
        terms: JointTerms,
        gravity_feedforward: bool,
        controller: str,
    ) -> None:
        self.pin, self.model, self.data, self.n, self.h = pin, model, data, n, h
        self.discrete = controller == "discrete"
        self.gff = bool(gravity_feedforward)
        self.rest = StateTerms(terms, exclude=("armature", "viscous", *LOAD_TERMS))
        self.loaded = StateTerms(terms, only=LOAD_TERMS)
        self.nonlinear = bool(self.rest) or bool(self.loaded)
        self.armature = np.asarray(model.armature, dtype=float)
        # The last stage's acceleration and rigid-body torque (the load terms' iteration).
        self._acc = np.zeros(n)
        self._load: np.ndarray | None = None
        self.kp, self.kd, self.fv = kp, kd, fv
        self.stages, self.update = self._matrices(h, kp, kd, fv)
        self.hold = np.hstack([np.diag(kp), np.diag(kd)])  # discrete: u = b - [K_p, K_d] x
        self._y = np.empty(3 * n)  # [q_s, q̇_s, τ_s] of the current stage

    def _matrices(
        self, h: float, kp: np.ndarray, kd: np.ndarray, fv: np.ndarray
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """The four (3n × 9n) stage matrices and the (2n × 9n) update of one RK4 step of h."""
        n = self.n
        eye = np.eye(n)
        zero = np.zeros((n, n))

        def row(*blocks: float) -> np.ndarray:
            # One block row of coefficients c_i * I over the 9 slots of z.
            return np.hstack([c * eye if c else zero for c in blocks])

        h2 = 0.5 * h
        # Rows of the stage states in z; the last entry of each tuple picks the b slot.
        states = [
            ((1, 0, 0, 0, 0, 0), (0, 1, 0, 0, 0, 0), 6),
            ((1, h2, 0, 0, 0, 0), (0, 1, h2, 0, 0, 0), 7),
            ((1, h2, h * h / 4, 0, 0, 0), (0, 1, 0, h2, 0, 0), 7),
            ((1, h, 0, h * h / 2, 0, 0), (0, 1, 0, 0, h, 0), 8),
        ]
        kpm = np.diag(kp)
        kdm = np.diag(fv) if self.discrete else np.diag(kd + fv)
        stages = []
        for qrow, vrow, slot in states:
            cq = row(*qrow, 0, 0, 0)
            cv = row(*vrow, 0, 0, 0)
            cb = np.zeros((n, 9 * n))
            cb[:, n * (6 if self.discrete else slot) : n * (7 if self.discrete else slot + 1)] = eye
            tau = cb - (zero if self.discrete else kpm) @ cq - kdm @ cv
            stages.append(np.vstack([cq, cv, tau]))
        update = np.vstack(
            [
                row(1, h, h * h / 6, h * h / 6, h * h / 6, 0, 0, 0, 0),
                row(0, 1, h / 6, h / 3, h / 3, h / 6, 0, 0, 0),
            ]
        )
        return stages, update

    def run(
        self,
        x0: np.ndarray,
        b: np.ndarray,
        steps: int,
        substeps: int,
        zlog: np.ndarray,
        check: Callable[[int, int], None],
    ) -> None:
        """Integrate ``steps`` samples from x0; row k of ``zlog`` gets z at the start of sample k.

        Args:
            x0: initial state [q, q̇] (2n,).
            b: K_p φ_r on the half-step grid (continuous) or at the samples (discrete), (·, n).
            steps: number of samples to advance.
            substeps: RK4 steps per sample.
            zlog: output, (steps + 1, 9n).
            check: ``check(k0, k1)`` raises on divergence in rows k0..k1-1 of ``zlog``.
        """
        n = self.n
        n2 = 2 * n
        z = np.zeros(9 * n)
        z[:n2] = x0
        if self.discrete:
            bz = None
        else:
            # b at t, t + h/2, t + h for every internal step i: rows 2i, 2i+1, 2i+2.
            bz = np.hstack([b[:-1:2], b[1::2], b[2::2]])
        fast = not (self.discrete or self.gff or self.nonlinear)
        last = 0
        if fast and substeps == 1:
            last = self._run_fast(z, bz, steps, zlog, check)
        elif fast:
            last = self._run_fast_substeps(z, bz, steps, substeps, zlog, check)
        for k in range(last, steps):
            for s in range(substeps):
                if self.discrete:
                    if s == 0:
                        z[6 * n : 7 * n] = self._held(z, b[k])
                else:
                    z[6 * n :] = bz[k * substeps + s]
                self._stages(z)
                if s == 0:
                    zlog[k] = z
                z[:n2] = self.update @ z
            if k - last >= _CHECK_EVERY:
                check(last, k + 1)
                last = k + 1
        # Last sample: its acceleration is stage 1 of the step that would follow.
        if self.discrete:
            z[6 * n : 7 * n] = self._held(z, b[steps])
        else:
            z[6 * n : 7 * n] = b[-1]
        self._stages(z, only_first=True)
        zlog[steps] = z
        check(last, steps + 1)

    def _run_fast(
        self,
        z: np.ndarray,
        bz: np.ndarray,
        steps: int,
        zlog: np.ndarray,
        check: Callable[[int, int], None],
        stride: int = 1,
        matrices: tuple[list[np.ndarray], np.ndarray] | None = None,
    ) -> int:
        """The default case (continuous PD, no joint terms but viscous friction, no feed-forward).

        The same computation as the general loop, inlined with local names and precomputed
        slices: the Python overhead per RK4 stage is what limits the real-time factor.

        With ``stride`` > 1 (:meth:`run_span`) each of the ``steps`` RK4 steps spans ``stride``
        samples (``matrices`` built for that step length): the work vectors are rows 0, stride,
        2·stride, ... of ``zlog`` and the rows between them are left as they are.
        """
        n = self.n
        aba, model, data = self.pin.aba, self.model, self.data
        stages, update = (self.stages, self.update) if matrices is None else matrices
        # Bound ndarray.dot: no __array_function__ dispatch per call.
        dot1, dot2, dot3, dot4 = (w.dot for w in stages)
        advance = update.dot
        # Stage products go into one buffer whose q, q̇, τ views are made once.
        y = np.empty(3 * n)
        yq, yv, yt = y[:n], y[n : 2 * n], y[2 * n :]
        s1, s2, s3, s4 = (slice((2 + i) * n, (3 + i) * n) for i in range(4))
        sx, sb = slice(0, 2 * n), slice(6 * n, 9 * n)
        rows = zlog[: steps * stride + 1 : stride]
        # Row k of rows is the work vector of step k: its set-point slots are filled beforehand
        # and the RK4 update writes the next state straight into row k + 1.
        rows[:steps, sb] = bz[:steps]
        rows[0, sx] = z[sx]
        # The stage products read every slot of the row, the accelerations not computed yet with
        # coefficient 0: they must hold numbers (0 · NaN left in reused memory is NaN).
        rows[:steps, sx.stop : sb.start] = 0.0
        last = 0
        for k, zk, x_next in zip(range(steps), rows[:steps], rows[1:, sx], strict=True):
            dot1(zk, y)
            zk[s1] = aba(model, data, yq, yv, yt)
            dot2(zk, y)
            zk[s2] = aba(model, data, yq, yv, yt)
            dot3(zk, y)
            zk[s3] = aba(model, data, yq, yv, yt)
            dot4(zk, y)
            zk[s4] = aba(model, data, yq, yv, yt)
            advance(zk, x_next)
            if k - last >= _CHECK_EVERY:
                check(last * stride, (k + 1) * stride)
                last = k + 1
        check(last * stride, steps * stride)
        z[sx] = rows[steps, sx]
        return steps

    def _run_fast_substeps(
        self,
        z: np.ndarray,
        bz: np.ndarray,
        steps: int,
        substeps: int,
        zlog: np.ndarray,
        check: Callable[[int, int], None],
    ) -> int:
        """The fast loop with ``substeps`` RK4 steps per sample (a stiff closed loop).

        Blocks of samples are integrated by :meth:`_run_fast` in a work array of one row per
        RK4 step; every ``substeps``-th row is a sample's row of ``zlog`` (the same values as
        the general loop logs). Divergence is checked on the samples of each block.
        """
        block = max(1, _SUBSTEP_ROWS // substeps)  # samples per block
        work = np.empty((block * substeps + 1, zlog.shape[1]))

        def unchecked(k0: int, k1: int) -> None:
            """The work rows are checked once they are logged."""

        for k0 in range(0, steps, block):
            m = min(block, steps - k0)
            rows = slice(k0 * substeps, (k0 + m) * substeps)
            self._run_fast(z, bz[rows], m * substeps, work, unchecked)
            zlog[k0 : k0 + m] = work[: m * substeps : substeps]
            check(k0, k0 + m)
        return steps

    def run_span(
        self,
        x0: np.ndarray,
        b: np.ndarray,
        bmid: np.ndarray,
        starts: np.ndarray,
        lengths: np.ndarray,
        zlog: np.ndarray,
        check: Callable[[int, int], None],
    ) -> None:
        r"""Integrate from x0 with RK4 steps spanning several samples each.

        Only for the fast case (continuous PD, only viscous friction, no feed-forward, one RK4
        step per sample otherwise). RK4 step i goes from sample ``starts[i]`` to
        ``starts[i] + lengths[i]`` (H = lengths[i]·Δ; consecutive, from sample 0). The state of
        each sample inside a step is the quintic Hermite interpolant of q, q̇, q̈ at both ends
        of the step (q̈ at the end is stage 1 of the next step); its acceleration is one more
        ABA at that state, so every logged row holds ``q̈ = ABA(q, q̇, τ)`` with the PD torque
        τ of the sample, as in :meth:`run`.

        Args:
            x0: initial state [q, q̇] (2n,).
            b: K_p φ_r at the samples, (samples, n).
            bmid: K_p φ_r at the middle of each RK4 step, (len(starts), n).
            starts: first sample of each RK4 step (:func:`_span_steps`).
            lengths: samples spanned by each RK4 step.
            zlog: output, (samples, 9n); rows of the samples inside a step hold only
                [q, q̇, q̈] and (slot 6) K_p φ_r.
            check: ``check(k0, k1)`` raises on divergence in rows k0..k1-1 of ``zlog``.
        """
        n = self.n
        steps = int(starts[-1] + lengths[-1])
        # Rows inside a step are filled last; the divergence checks read them before (as zeros).
        zlog[:] = 0.0
        z = np.zeros(9 * n)
        z[: 2 * n] = x0
        bz = np.hstack([b[starts], bmid, b[starts + lengths]])
        kp, kd, fv = self.kp, self.kd, self.fv
        matrices = {}
        # Runs of consecutive steps of equal length: one strided loop each.
        cuts = np.concatenate([[0], np.flatnonzero(np.diff(lengths)) + 1, [starts.size]])
        runs = [(int(starts[i]), int(lengths[i]), i, int(j - i)) for i, j in pairwise(cuts)]
        for first, length, i, count in runs:
            if length not in matrices:
                matrices[length] = self._matrices(length * self.h, kp, kd, fv)

            def shifted(k0: int, k1: int, off: int = first) -> None:
                check(off + k0, off + k1)

            self._run_fast(
                z, bz[i : i + count], count, zlog[first:], shifted, length, matrices[length]
            )
        # Last sample: its acceleration is stage 1 of the step that would follow.
        z[6 * n : 7 * n] = b[steps]
        self._stages(z, only_first=True)
        zlog[steps] = z
        inside = [
            self._interpolate(zlog, first, length, count)
            for first, length, _, count in runs
            if length > 1
        ]
        if inside:
            rows = np.concatenate(inside)
            q, v = zlog[rows, :n], zlog[rows, n : 2 * n]
            tau = b[rows] - kp * q - (kd + fv) * v  # net of viscous friction, as in the stages
            zlog[rows, 2 * n : 3 * n] = self._aba_batch(q, v, tau)
            zlog[rows, 6 * n : 7 * n] = b[rows]
        check(0, steps + 1)

    def _aba_batch(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ABA at every row of q, v, τ (rows, n): Pinocchio's batched ``abaInParallel``.

        Its C++ loop over the rows (in up to two threads) avoids a Python call per row; it
        agrees with ``aba`` to rounding (a few 1e-14 relative). Pinocchio builds without
        OpenMP lack it: then one ``aba`` call per row.
        """
        batch = getattr(self.pin, "abaInParallel", None)
        if batch is None or q.shape[0] < _BATCH_MIN:
            aba, model, data = self.pin.aba, self.model, self.data
            return np.array([aba(model, data, *x) for x in zip(q, v, tau, strict=True)])
        threads = min(2, os.cpu_count() or 1)
        out = np.empty(q.shape)
        batch(threads, self.pin.ModelPool(self.model, threads), q.T, v.T, tau.T, out.T)
        return out

    def _interpolate(self, zlog: np.ndarray, first: int, span: int, count: int) -> np.ndarray:
        """Fill q, q̇ of the samples inside ``count`` RK4 steps of ``span`` samples from ``first``.

        Quintic Hermite interpolation on each step [t_0, t_0 + H] from q, H q̇, H² q̈ at both
        ends (exact for quintic motions; error O(H⁶)). Returns the rows filled.
        """
        n = self.n
        H = span * self.h
        stop = first + span * count
        # The step ends are every span-th row: strided views, no gathers.
        z0, z1 = zlog[first:stop:span], zlog[first + span : stop + 1 : span]
        data = [
            z0[:, :n],
            H * z0[:, n : 2 * n],
            H * H * z0[:, 2 * n : 3 * n],
            z1[:, :n],
            H * z1[:, n : 2 * n],
            H * H * z1[:, 2 * n : 3 * n],
        ]
        filled = []
        for j in range(1, span):
            s = j / span
            s2, s3, s4, s5 = s * s, s**3, s**4, s**5
            # Basis weights of q0, H q̇0, H² q̈0, q1, H q̇1, H² q̈1 for q(s) and dq/ds.
            wq = (
                1 - 10 * s3 + 15 * s4 - 6 * s5,
                s - 6 * s3 + 8 * s4 - 3 * s5,
                (s2 - 3 * s3 + 3 * s4 - s5) / 2,
                10 * s3 - 15 * s4 + 6 * s5,
                -4 * s3 + 7 * s4 - 3 * s5,
                (s3 - 2 * s4 + s5) / 2,
            )
            wv = (
                -30 * s2 + 60 * s3 - 30 * s4,
                1 - 18 * s2 + 32 * s3 - 15 * s4,
                (2 * s - 9 * s2 + 12 * s3 - 5 * s4) / 2,
                30 * s2 - 60 * s3 + 30 * s4,
                -12 * s2 + 28 * s3 - 15 * s4,
                (3 * s2 - 8 * s3 + 5 * s4) / 2,
            )
            rows = zlog[first + j : stop : span]
            rows[:, :n] = sum(w * d for w, d in zip(wq, data, strict=True))
            rows[:, n : 2 * n] = sum(w * d for w, d in zip(wv, data, strict=True)) / H
            filled.append(np.arange(first + j, stop, span))
        return np.concatenate(filled)

    def _held(self, z: np.ndarray, b: np.ndarray) -> np.ndarray:
        u = b - self.hold @ z[: 2 * self.n]
        if self.gff:
            u = u + self.pin.computeGeneralizedGravity(self.model, self.data, z[: self.n])
        return u

    def _stages(self, z: np.ndarray, only_first: bool = False) -> None:
        """The four RK4 stages of one step (or only the first), accelerations written into z."""
        n, aba, model, data = self.n, self.pin.aba, self.model, self.data
        y = self._y
        yq, yv, yt = y[:n], y[n : 2 * n], y[2 * n :]
        for i, w in enumerate(self.stages[:1] if only_first else self.stages):
            np.dot(w, z, y)
            u = yt
            if self.gff and not self.discrete:
                u = u + self.pin.computeGeneralizedGravity(model, data, yq)
            if self.loaded:
                z[(2 + i) * n : (3 + i) * n] = self._loaded(yq, yv, u)
                continue
            if self.rest:
                u = u - self.rest(yv)
            z[(2 + i) * n : (3 + i) * n] = aba(model, data, yq, yv, u)

    def _loaded(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """ABA with load-dependent friction: fixed-point passes on the rigid-body torque.

        The same iteration as :func:`dynid.dynamics.rigid.forward_dynamics` on one state.
        """
        aba, model, data = self.pin.aba, self.model, self.data
        base = u - self.rest(v) if self.rest else u
        # Start from the previous stage's solution: a few passes then reach the tolerance.
        a, load = self._acc, base if self._load is None else self._load
        for _ in range(LOAD_PASSES):
            net = base - self.loaded(v, None, load)
            before = a
            a = aba(model, data, q, v, net)
            load = net - self.armature * a
            if np.max(np.abs(a - before)) <= LOAD_TOLERANCE * (1.0 + np.max(np.abs(a))):
                break
        self._acc, self._load = a, load
        return a
