"""The limits a design must keep: the options, resolved per joint on a robot, and their use.

:class:`Limits` holds what the user gives: position (within a margin of the limits), span
(peak-to-peak motion at most ``span``, default π, in a window the optimiser places), velocity
and, optionally, acceleration limits, and the share of the effort limits the torques may use.
:func:`design_limits` resolves them on a robot into per-joint arrays (:class:`JointLimits`),
checked; :func:`limit_usage` says how much of them a trajectory uses.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dynid.dynamics.rigid import inverse_dynamics
from dynid.exceptions import ConstraintError, InputError

if TYPE_CHECKING:
    from dynid.model.robot import Robot
    from dynid.simulation.setpoints import FourierSetpoint

__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_SPAN",
    "DEFAULT_TORQUE_FRACTION",
    "JointLimits",
    "Limits",
    "PerJoint",
    "PositionLimits",
    "design_limits",
    "limit_usage",
    "per_joint_values",
]

#: Default distance kept from the position limits [rad].
DEFAULT_MARGIN = 0.1
#: Default largest peak-to-peak motion of a joint [rad]: half a turn. Model files often give
#: the limits of a joint that may turn freely (UR5: ±2π), and nothing here knows the floor or
#: the robot's own links; a wider motion is asked for with ``span`` (``inf``: the whole range).
DEFAULT_SPAN = math.pi
#: Default share of the effort limits the torque along the trajectory may use (room for the
#: tracking controller).
DEFAULT_TORQUE_FRACTION = 0.8

#: A per-joint option: one value for every joint, one per joint (in the robot's order), or
#: ``{joint: value}`` for some joints (the others keep the default; ``None``: no value).
PerJoint = float | Sequence[float] | np.ndarray | Mapping[str, float | None] | None
#: Position limits replacing the model's: (n, 2) rows of [lo, hi], or ``{joint: (lo, hi)}``.
PositionLimits = np.ndarray | Sequence[Sequence[float]] | Mapping[str, Sequence[float]] | None


@dataclass(frozen=True)
class Limits:
    """The limits a design must keep, as given; per-joint values are a :data:`PerJoint`.

    Attributes:
        margin: distance kept from the position limits [rad] (``None``: :data:`DEFAULT_MARGIN`).
        span: largest peak-to-peak motion per joint [rad]; default π (:data:`DEFAULT_SPAN`) or
            the range within the margins if narrower; ``inf``: the whole range.
        center: centre of the span per joint [rad] (default: placed by the optimiser).
        position_limits: override of the model's position limits [rad], (n, 2) or
            {joint: (lo, hi)}.
        velocity_limit: override of the velocity limits [rad/s].
        acceleration_limit: acceleration limits [rad/s²] (default none).
        torque_limit: override of the effort limits [N·m].
        velocity_fraction: share of the velocity limits the trajectory may use.
        torque_fraction: share of the effort limits the torque (RNEA along the trajectory) may
            use (default 0.8, leaving room for the tracking controller); ``None``: no torque
            constraint.

    Raises:
        InputError: a velocity or torque fraction that is not a positive number.
    """

    margin: PerJoint = DEFAULT_MARGIN
    span: PerJoint = None
    center: PerJoint = None
    position_limits: PositionLimits = None
    velocity_limit: PerJoint = None
    acceleration_limit: PerJoint = None
    torque_limit: PerJoint = None
    velocity_fraction: float = 1.0
    torque_fraction: float | None = DEFAULT_TORQUE_FRACTION

    def __post_init__(self) -> None:
        if not (np.isfinite(self.velocity_fraction) and self.velocity_fraction > 0):
            raise InputError(f"velocity fraction must be > 0, got {self.velocity_fraction}")
        fraction = self.torque_fraction
        if fraction is not None and not (np.isfinite(fraction) and fraction > 0):
            raise InputError(f"torque fraction must be > 0, got {fraction}")


@dataclass(frozen=True)
class JointLimits:
    """The limits of a design on one robot, per joint (arrays (n,)): :func:`design_limits`.

    Attributes:
        lower: lower end of the box the motion must stay in: the range less the margins (a
            revolute range wider than a turn cut to the turn around mid-range), or the window of
            width ``span`` around a given centre [rad].
        upper: upper end of that box [rad].
        span: largest peak-to-peak motion [rad] (≤ upper − lower).
        velocity: velocity limits, times the velocity fraction [rad/s].
        acceleration: acceleration limits [rad/s²] (inf: not constrained).
        torque: allowed torque, the torque fraction of the effort limits [N·m] (inf: not
            constrained).
        torque_range: effort limits [N·m] (the row weights of the ``"logdet"`` criterion).
        joint_lower: the robot's own lower position limits (or their override) [rad].
        joint_upper: the robot's own upper position limits [rad].
    """

    lower: np.ndarray
    upper: np.ndarray
    span: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    torque: np.ndarray
    torque_range: np.ndarray
    joint_lower: np.ndarray
    joint_upper: np.ndarray


def _per_joint(
    name: str, value: PerJoint, robot: Robot, default: np.ndarray, *, allow_none: bool = True
) -> np.ndarray:
    """A per-joint option: scalar, (n,) sequence or {joint: value} mapping (others: default)."""
    names = robot.joint_names
    n = len(names)
    out = np.array(default, dtype=float, copy=True)
    if value is None:
        return out
    if isinstance(value, Mapping):
        for joint, v in value.items():
            if joint not in names:
                raise InputError(
                    f"{name}: unknown joint {joint!r} (joints: {', '.join(names)})", joint=joint
                )
            if v is None:
                if not allow_none:
                    raise InputError(
                        f"{name}: no value for joint {joint!r}; give a number", joint=joint
                    )
                out[names.index(joint)] = np.nan
            else:
                out[names.index(joint)] = float(v)
        return out
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise InputError(f"{name} has {arr.size} values; give 1 or {n} (one per joint)")
    return arr.copy()


def per_joint_values(name: str, value: PerJoint, robot: Robot, default: float) -> np.ndarray:
    """A per-joint option as an (n,) array: scalar, (n,) or {joint: value} (others: default).

    Raises:
        InputError: unknown joints, the wrong number of values.
    """
    return _per_joint(name, value, robot, np.full(robot.nq, float(default)), allow_none=False)


def design_limits(robot: Robot, limits: Limits | None = None) -> JointLimits:
    """The limits of a design on ``robot``: the model's, overridden by ``limits``, checked.

    Args:
        robot: the :class:`~dynid.model.robot.Robot` (its position, velocity and effort limits).
        limits: the options (default ``Limits()``).

    Raises:
        ConstraintError: a joint without position, velocity or (with a torque fraction) effort
            limits, a margin that leaves no room, a span wider than the range less the margins,
            a centre outside it, a non-positive acceleration limit (names the joint).
        InputError: unknown joints, the wrong number of values, a negative margin or span.
    """
    limits = Limits() if limits is None else limits
    given = _Given.of(robot, limits)
    for j, joint in enumerate(robot.joint_names):
        given.check(j, joint, limits.torque_fraction)
    box_lo, box_hi = _turn_box(robot, given)
    span = np.minimum(np.where(np.isnan(given.span), DEFAULT_SPAN, given.span), box_hi - box_lo)
    # With a centre the span is a fixed window (shifted inside the range if the centre is near
    # a limit); without one the window may lie anywhere in the range (the optimiser places it).
    center = given.center
    fixed = ~np.isnan(center)
    lo_w = np.clip(center - span / 2, box_lo, box_hi - span)
    lo_s = np.where(fixed, lo_w, box_lo)
    hi_s = np.where(fixed, lo_w + span, box_hi)
    eff = given.effort
    tq = (
        np.full(len(eff), np.inf)
        if limits.torque_fraction is None
        else limits.torque_fraction * eff
    )
    return JointLimits(
        lower=lo_s,
        upper=hi_s,
        span=span,
        velocity=limits.velocity_fraction * given.velocity,
        acceleration=given.acceleration,
        torque=tq,
        torque_range=eff,
        joint_lower=given.lower,
        joint_upper=given.upper,
    )


@dataclass(frozen=True)
class _Given:
    """The options of :class:`Limits` as (n,) arrays on one robot (nan: not given)."""

    lower: np.ndarray
    upper: np.ndarray
    margin: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    acceleration: np.ndarray
    span: np.ndarray
    center: np.ndarray

    @classmethod
    def of(cls, robot: Robot, limits: Limits) -> _Given:
        """The options on ``robot``, the position range checked first."""
        n = len(robot.joint_names)
        lower, upper = _position_range(robot, limits.position_limits)
        return cls(
            lower=lower,
            upper=upper,
            margin=_per_joint("margin", limits.margin, robot, np.full(n, DEFAULT_MARGIN)),
            velocity=_per_joint(
                "velocity limit", limits.velocity_limit, robot, robot.velocity_limit
            ),
            effort=_per_joint("torque limit", limits.torque_limit, robot, robot.effort_limit),
            acceleration=_per_joint(
                "acceleration limit", limits.acceleration_limit, robot, np.full(n, np.inf)
            ),
            span=_per_joint("span", limits.span, robot, np.full(n, np.nan)),
            center=_per_joint("center", limits.center, robot, np.full(n, np.nan)),
        )

    def check(self, j: int, joint: str, torque_fraction: float | None) -> None:
        """Refuse the options of joint j (named ``joint``) that cannot be met."""
        lower, upper, margin = self.lower[j], self.upper[j], self.margin[j]
        width = upper - lower
        if not (np.isfinite(margin) and margin >= 0):
            raise InputError(f"margin of joint {joint} must be >= 0 [rad], got {margin}")
        room = width - 2 * margin
        if room <= 0:
            raise ConstraintError(
                f"position margin {margin:.4g} rad of joint {joint} leaves no room in its "
                f"range [{lower:.4g}, {upper:.4g}]; use a smaller --margin (e.g. "
                f"--margin {joint}={0.25 * width:.3g}), or keep the joint still with --lock "
                f"{joint}={0.5 * (lower + upper):.4g}",
                joint=joint,
            )
        vel, eff, acc = self.velocity[j], self.effort[j], self.acceleration[j]
        if not (np.isfinite(vel) and vel > 0):
            raise ConstraintError(
                f"joint {joint} has no velocity limit ({vel:.6g} rad/s); give one, e.g. "
                f"--velocity-limit {joint}=2",
                joint=joint,
            )
        if torque_fraction is not None and not (np.isfinite(eff) and eff > 0):
            raise ConstraintError(
                f"joint {joint} has no effort limit ({eff:.6g} N·m); give one, e.g. "
                f"--torque-limit {joint}=50",
                joint=joint,
            )
        if not (acc > 0):
            raise ConstraintError(
                f"acceleration limit of joint {joint} must be > 0 [rad/s²], got {acc:.6g}",
                joint=joint,
            )
        self._check_window(j, joint, room)

    def _check_window(self, j: int, joint: str, room: float) -> None:
        lower, upper, margin = self.lower[j], self.upper[j], self.margin[j]
        asked, center = self.span[j], self.center[j]
        if not np.isnan(asked):
            if not asked > 0:
                raise InputError(f"span of joint {joint} must be > 0 [rad], got {asked}")
            if np.isfinite(asked) and asked > room * (1 + 1e-12):
                raise ConstraintError(
                    f"span {asked:.4g} rad of joint {joint} is wider than its range "
                    f"[{lower:.4g}, {upper:.4g}] less the margins ({room:.4g} rad); "
                    f"use --span {joint}={room:.4g} or less",
                    joint=joint,
                )
        if not np.isnan(center) and not (lower + margin < center < upper - margin):
            raise ConstraintError(
                f"centre {center:.4g} rad of joint {joint} is outside its range "
                f"[{lower:.4g}, {upper:.4g}] less the margins",
                joint=joint,
            )


def _position_range(robot: Robot, position_limits: PositionLimits) -> tuple[np.ndarray, ...]:
    """(lower, upper) position limits (n,) [rad]: the model's or their override, checked."""
    names = robot.joint_names
    n = len(names)
    lower, upper = robot.lower.copy(), robot.upper.copy()
    if position_limits is not None:
        if isinstance(position_limits, Mapping):
            for joint, pair in position_limits.items():
                j = _joint(robot, joint, "position limits")
                lower[j], upper[j] = _pair(f"position limits of {joint}", pair)
        else:
            arr = np.asarray(position_limits, dtype=float)
            if arr.shape != (n, 2):
                raise InputError(f"position limits have shape {arr.shape}, expected ({n}, 2)")
            lower, upper = arr[:, 0].copy(), arr[:, 1].copy()
    for j, joint in enumerate(names):
        if not (np.isfinite(lower[j]) and np.isfinite(upper[j]) and upper[j] > lower[j]):
            raise ConstraintError(
                f"joint {joint} has no position limits (lower {lower[j]:.6g}, upper "
                f"{upper[j]:.6g}); give them, e.g. --position-limit {joint}=-1.5,1.5",
                joint=joint,
            )
    return lower, upper


def _turn_box(robot: Robot, given: _Given) -> tuple[np.ndarray, np.ndarray]:
    """The box the motion stays in: the range less the margins, within one turn if revolute.

    A revolute joint's dynamics repeat every 2π: a range wider than that adds no configuration,
    so the box is the turn centred on mid-range (±π for UR5's ±2π joints, also the default
    range of the position A/D converter of ``dynid simulate``). An explicit wider span (inf:
    the whole range) keeps the whole range.
    """
    lower, upper, margin = given.lower, given.upper, given.margin
    box_lo, box_hi = lower + margin, upper - margin
    mid = 0.5 * (lower + upper)
    not_prismatic = np.array(
        [
            not str(robot.model.joints[j + 1].shortname()).startswith("JointModelP")
            for j in range(len(lower))
        ]
    )
    turn = not_prismatic & (box_hi - box_lo > 2 * np.pi) & ~(given.span > 2 * np.pi - 2 * margin)
    box_lo = np.where(turn, np.maximum(box_lo, mid - np.pi), box_lo)
    box_hi = np.where(turn, np.minimum(box_hi, mid + np.pi), box_hi)
    return box_lo, box_hi


def _joint(robot: Robot, joint: str, what: str) -> int:
    if joint not in robot.joint_names:
        raise InputError(
            f"{what}: unknown joint {joint!r} (joints: {', '.join(robot.joint_names)})",
            joint=joint,
        )
    return robot.joint_names.index(joint)


def _pair(what: str, pair: Sequence[float]) -> tuple[float, float]:
    arr = np.asarray(pair, dtype=float).reshape(-1)
    if arr.size != 2 or not np.all(np.isfinite(arr)):
        raise InputError(f"{what} must be two finite numbers LO,HI, got {pair!r}")
    return float(arr[0]), float(arr[1])


def limit_usage(
    robot: Robot, setpoint: FourierSetpoint, limits: JointLimits, period: float, dt: float
) -> dict[str, np.ndarray]:
    """Peak share of each limit per joint over one period, sampled every ``dt``.

    Returns:
        ``{"position", "span", "velocity", "acceleration", "torque"}`` → (n,) arrays: the
        peak distance from the box's centre over its half-width, the peak-to-peak motion over
        the span, and the peaks of |q̇|, |q̈| and |τ| (RNEA with friction) over their limits
        (0 where a limit is infinite).
    """
    t = dt * np.arange(int(np.ceil(period / dt)) + 1)
    q, dq, ddq = setpoint.position(t), setpoint.velocity(t), setpoint.acceleration(t)
    tau = inverse_dynamics(robot.model, robot.data, q, dq, ddq)
    mid = 0.5 * (limits.lower + limits.upper)
    half = 0.5 * (limits.upper - limits.lower)
    with np.errstate(divide="ignore", invalid="ignore"):
        acc = np.where(
            np.isfinite(limits.acceleration),
            np.abs(ddq).max(0) / limits.acceleration,
            0.0,
        )
        torque = np.where(np.isfinite(limits.torque), np.abs(tau).max(0) / limits.torque, 0.0)
    return {
        "position": np.abs(q - mid).max(0) / half,
        "span": (q.max(0) - q.min(0)) / limits.span,
        "velocity": np.abs(dq).max(0) / limits.velocity,
        "acceleration": acc,
        "torque": torque,
    }
