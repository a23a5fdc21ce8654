"""From raw logs to what the filters need: URDF joint names, one uniform Δ, gap-free segments.

:func:`prepare_logs` is the single entry point of ``dynid identify``: it maps joints
(:mod:`dynid.logs.joints`), checks values and stamps and refuses export mistakes
(:mod:`dynid.logs._checks`), removes stale samples (:mod:`dynid.logs.quality`), splits at gaps and
resamples jitter and dropouts (:mod:`dynid.logs.timing`), and measures each log's
:class:`~dynid.logs.quality.DataQuality`. Several logs (and the segments of one log) stay separate:
the filters run on each segment on its own and their outputs are stacked, never filtered across a
boundary.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, overload

import numpy as np

from dynid.exceptions import InputError, JointMismatchError, LogFormatError, SignalError
from dynid.logs._checks import (
    check_degrees,
    check_finite,
    check_increasing,
    check_motion,
    check_time_unit,
    check_torques,
)
from dynid.logs.base import SIGNALS, Log, map_signals
from dynid.logs.drive_gains import DRIVE_GAIN_HINT, apply_drive_gains, check_gains
from dynid.logs.joints import match_joints
from dynid.logs.options import LogOptions
from dynid.logs.quality import (
    STILL_RANGE,
    DataQuality,
    find_stale,
    quantization_step,
    saturation,
)
from dynid.logs.timing import (
    MAX_BRIDGE,
    GapThreshold,
    Interpolation,
    TimingRepair,
    gap_threshold,
    nominal_dt,
    repair_timing,
    require_samples,
)

if TYPE_CHECKING:
    from dynid.model.robot import Robot

__all__ = ["PreparedLogs", "prepare_logs", "prepare_with"]


@dataclass(frozen=True)
class PreparedLogs(Sequence[Log]):
    """Uniformly sampled, gap-free segments of one or more logs, ready for filtering.

    Behaves as a sequence of :class:`Log` (the segments, in input order).

    Attributes:
        segments: the segments; each ``meta`` has ``source``-wise ``notes`` and ``segment``,
            ``n_segments``, ``dt``, ``resampled``, ``interpolation``, ``jitter``, ``t_range``.
        dt: the common sampling period Δ [s] of every segment.
        joint_names: the robot's joints, the column order of every segment.
        notes: what was done to the data (resampling, splitting, dropped segments, stale
            samples removed, skipped messages, ignored columns), one line each, for the CLI to
            print.
        quality: the :class:`~dynid.logs.quality.DataQuality` of every input log, in input order.
    """

    segments: tuple[Log, ...]
    dt: float
    joint_names: tuple[str, ...]
    notes: tuple[str, ...]
    quality: tuple[DataQuality, ...] = ()

    @overload
    def __getitem__(self, index: int) -> Log: ...

    @overload
    def __getitem__(self, index: slice) -> Sequence[Log]: ...

    def __getitem__(self, index: int | slice) -> Log | Sequence[Log]:
        return self.segments[index]

    def __len__(self) -> int:
        return len(self.segments)

    def __iter__(self) -> Iterator[Log]:
        return iter(self.segments)

    @property
    def n_samples(self) -> int:
        """Total number of samples over all segments."""
        return sum(s.n_samples for s in self.segments)

    @property
    def shortest(self) -> int:
        """Samples in the shortest segment (the longest filter window that fits every segment)."""
        return min(s.n_samples for s in self.segments)


def prepare_with(
    logs: Log | Sequence[Log],
    robot: Robot,
    inputs: LogOptions,
    *,
    dt: float | None = None,
    still: bool = False,
) -> PreparedLogs:
    """:func:`prepare_logs` with a workflow's :class:`~dynid.logs.options.LogOptions`.

    The joint map, the gap threshold and the drive gains come from ``inputs``; the locked joints
    from ``robot``.
    """
    return prepare_logs(
        logs,
        robot,
        joint_map=inputs.joint_map,
        max_gap=inputs.max_gap,
        drive_gains=inputs.drive_gains,
        dt=dt,
        still=still,
    )


def prepare_logs(
    logs: Log | Sequence[Log],
    robot: Robot | Sequence[str],
    *,
    joint_map: Mapping[str, str] | None = None,
    lock: Mapping[str, float] | Iterable[str] | None = None,
    ignore: Iterable[str] = (),
    dt: float | None = None,
    max_gap: float | None = None,
    uniform_tol: float = 1e-3,
    interpolation: Interpolation = "akima",
    min_samples: int = 2,
    drive_gains: Mapping[str, float] | None = None,
    still: bool = False,
) -> PreparedLogs:
    """Map joints onto the robot's, refuse export mistakes, repair samples and timing.

    For every log, in this order: joints mapped; values finite, stamps strictly increasing, in
    seconds; positions that change, in radians (if the robot's limits are known), torques that
    are measurements (:mod:`dynid.logs._checks`); stale samples removed
    (:func:`~dynid.logs.quality.find_stale`); the log split at gaps and resampled onto the
    common Δ (:func:`~dynid.logs.timing.repair_timing`); its data quality measured.

    Args:
        logs: one log or several (e.g. from :func:`dynid.read_log`).
        robot: a :class:`dynid.Robot` (its joint names, locked joints and limits are used) or the
            robot's joint names in model order (then positions are not checked against limits).
        joint_map: log joint name → URDF joint name.
        lock: joints locked in the model (default: ``robot.locked``); logged columns of these are
            dropped.
        ignore: log joints to drop although the URDF lacks them.
        dt: the common period Δ [s]; default: the smallest nominal period among the logs (mean
            step outside gaps; logs at a coarser rate are resampled onto it, which adds no
            information but keeps one Δ).
        max_gap: None (default): a step splits a log only where its motion cannot be interpolated
            across it (:func:`~dynid.logs.timing.gap_threshold`: 1/(8 f_m) for the motion's
            bandwidth f_m, within [2.5 Δ, 0.25 s]); a number: steps longer than ``max_gap`` times
            a log's median step split it (1.5: any missing sample splits).
        uniform_tol: segments whose steps all lie within ``uniform_tol``·Δ of Δ are kept as they
            are; others are resampled (see :mod:`dynid.logs.timing`).
        interpolation: ``"akima"`` (default), ``"linear"`` or ``"cubic"``.
        min_samples: the fewest samples a log (and a kept segment) must have; ``dynid identify``
            passes the filter window 2M + 1.
        drive_gains: URDF joint name → drive gain K [N·m/A]: the torques are K × the logs' motor
            currents (:func:`~dynid.logs.drive_gains.apply_drive_gains`; a log of currents only
            needs a gain for every joint, and the given gains override a log's own torques).
        still: accept a log in which the robot holds a pose (``dynid predict``: a pose held
            while someone pushes the arm is offline collision detection); the identification
            refuses such a log, which holds no dynamics.

    Returns:
        The :class:`PreparedLogs` (segments, common Δ, notes, one
        :class:`~dynid.logs.quality.DataQuality` per log).

    Raises:
        JointMismatchError: joint names that do not match (all listed at once), drive gains for
            joints the robot does not have.
        LogFormatError: a log of motor currents without drive gains (or drive gains for a log
            without currents), NaN/Inf, time stamps that repeat or go back, stamps in milliseconds,
            positions in degrees, a log shorter than ``min_samples``, a log whose segments are
            all shorter.
        SignalError: positions that never change, a robot that never moved, torques all exactly
            zero, a joint that moves while its torque stays at one value.
        InputError: no logs, or invalid options.
    """
    if isinstance(logs, Log):
        logs = [logs]
    logs = list(logs)
    if not logs:
        raise InputError("no logs given")
    names, lock, limits = _robot(robot, lock)
    if max_gap is not None and not (np.isfinite(max_gap) and max_gap > 1):
        raise InputError(f"max_gap must exceed 1 (a multiple of the period Δ), not {max_gap}")
    gains = _gains(drive_gains, names)
    notes: list[str] = []
    checked: list[_Checked] = []
    for log in logs:
        notes.extend(log.notes)
        m = _match(log, names, joint_map, lock, ignore, gains)
        notes.extend(n for n in m.notes if n not in notes)
        notes.extend(_ignored(m))
        checked.append(_check(m, min_samples, limits, max_gap, still))
    common = float(dt) if dt is not None else min(c.dt for c in checked)
    if not (np.isfinite(common) and common > 0):
        raise InputError(f"dt must be a positive number of seconds, not {dt}")
    segments: list[Log] = []
    quality: list[DataQuality] = []
    for c in checked:
        notes.extend(c.stale_notes())
        done = repair_timing(
            c.clean,
            dt=common,
            gap=c.gap,
            min_samples=min_samples,
            logged=c.log.t,
            uniform_tol=uniform_tol,
            interpolation=interpolation,
        )
        notes.extend(done.notes)
        segments.extend(done.segments)
        quality.append(_quality(c, done))
    return PreparedLogs(
        segments=tuple(segments),
        dt=common,
        joint_names=names,
        notes=tuple(notes),
        quality=tuple(quality),
    )


def _ignored(log: Log) -> list[str]:
    """The note on the columns a log's reader ignored, if any."""
    ignored = log.meta.get("ignored_columns") or []
    if not ignored:
        return []
    shown = ", ".join(ignored[:8]) + (", ..." if len(ignored) > 8 else "")
    return [f"{log.source or 'log'}: ignored {len(ignored)} columns: {shown}"]


def _robot(
    robot: Robot | Sequence[str], lock: Mapping[str, float] | Iterable[str] | None
) -> tuple[tuple[str, ...], Mapping[str, float] | Iterable[str], dict[str, np.ndarray | None]]:
    """The robot's joint names, the locked joints (default: the robot's) and its limits."""
    if isinstance(robot, (str, bytes, os.PathLike)):
        raise InputError("robot must be a dynid Robot or a sequence of joint names, not a path")
    names = tuple(robot.joint_names) if hasattr(robot, "joint_names") else tuple(robot)
    if lock is None:
        lock = dict(getattr(robot, "locked", {}) or {})
    limits = {key: getattr(robot, key, None) for key in ("lower", "upper", "velocity_limit")}
    return names, lock, limits


def _gains(
    drive_gains: Mapping[str, float] | None, names: Sequence[str]
) -> dict[str, float] | None:
    """The drive gains, checked: finite, positive, for joints of the robot."""
    if drive_gains is None:
        return None
    gains = check_gains(drive_gains)
    unknown = [j for j in gains if j not in names]
    if unknown:
        raise JointMismatchError(
            f"drive gain for joint {unknown[0]}, which the robot does not have (joints: "
            f"{', '.join(names)})",
            joint=unknown[0],
        )
    return gains


def _match(
    log: Log,
    names: Sequence[str],
    joint_map: Mapping[str, str] | None,
    lock: Mapping[str, float] | Iterable[str],
    ignore: Iterable[str],
    gains: Mapping[str, float] | None,
) -> Log:
    """``log`` on the robot's joints, with torques from its currents where gains are given."""
    m = match_joints(log, names, joint_map=joint_map, lock=lock, ignore=ignore)
    if gains is not None:
        return apply_drive_gains(m, gains)
    if m.tau is None and m.current is not None:
        raise LogFormatError(
            f"{m.source or 'log'}: motor currents i_<joint> [A] but no torques; {DRIVE_GAIN_HINT}",
            file=m.source,
        )
    return m


@dataclass(frozen=True)
class _Checked:
    """A log whose joints match and whose values passed the checks, with its stale samples."""

    log: Log
    source: str
    stale: np.ndarray
    clean: Log
    gap: GapThreshold
    dt: float

    def stale_notes(self) -> list[str]:
        """The note on the stale samples removed, if any."""
        if not self.stale.any():
            return []
        return [
            f"{self.source}: {int(self.stale.sum())} stale samples "
            f"({100 * self.stale.mean():.3g} %: positions repeated exactly while the robot "
            "moved) removed and interpolated over"
        ]


def _check(
    m: Log,
    min_samples: int,
    limits: Mapping[str, np.ndarray | None],
    max_gap: float | None,
    still: bool = False,
) -> _Checked:
    source = m.source or "log"
    for s in SIGNALS:
        if getattr(m, s) is not None:
            check_finite(getattr(m, s), [f"{s}[{j}]" for j in m.joint_names], source)
    check_finite(m.t, ["t"], source)
    require_samples(m, min_samples)
    check_increasing(m.t, source)
    check_time_unit(m.t, source)
    check_motion(m.q, m.joint_names, source, 0.0 if still else m.duration)
    check_degrees(m.t, m.q, m.joint_names, source, **limits)
    if m.tau is not None:
        check_torques(m.q, m.tau, m.joint_names, source)
    stale = find_stale(m.t, m.q)
    clean = _keep(m, ~stale)
    if clean.n_samples < min_samples:
        raise SignalError(
            f"{source}: {int(stale.sum())} of {m.n_samples} samples are stale (positions "
            f"repeated exactly while the robot moved), leaving {clean.n_samples}, fewer than the "
            f"{min_samples} needed; check the driver's publishing rate",
            file=m.source,
        )
    gap = gap_threshold(clean.t, clean.q, max_gap=max_gap, dt=nominal_dt(m.t, threshold=MAX_BRIDGE))
    own = nominal_dt(m.t, threshold=gap.seconds)
    return _Checked(log=m, source=source, stale=stale, clean=clean, gap=gap, dt=own)


def _keep(log: Log, mask: np.ndarray) -> Log:
    if mask.all():
        return log
    cols = map_signals(log, lambda a: a[mask])
    return replace(log, t=log.t[mask], **cols)


def _quality(c: _Checked, done: TimingRepair) -> DataQuality:
    m = c.log
    delta = c.dt
    step = np.diff(m.t)
    regular = step[step <= done.threshold.seconds]
    periods = np.maximum(np.rint(regular / delta), 1.0)
    dev = np.abs(regular - periods * delta) / delta
    span = np.ptp(m.q, axis=0)
    return DataQuality(
        source=c.source,
        joint_names=m.joint_names,
        n_samples=m.n_samples,
        duration=m.duration,
        rate=1.0 / delta,
        dt=delta,
        jitter_rms=float(np.sqrt(np.mean(dev**2))) if dev.size else 0.0,
        jitter_max=float(dev.max()) if dev.size else 0.0,
        dropouts=int(np.sum(periods >= 2)),
        stale=int(c.stale.sum()),
        stale_fraction=float(c.stale.mean()),
        gaps=done.gaps,
        longest_gap=done.longest_gap,
        longest_step=done.longest_step,
        gap_threshold=done.threshold.seconds,
        gap_rule=done.threshold.rule,
        bandwidth=done.threshold.bandwidth,
        segments_kept=len(done.segments),
        segments_dropped=done.dropped,
        samples_kept_fraction=done.kept / m.n_samples,
        position_step=tuple(float(x) for x in quantization_step(m.q)[0]),
        torque_step=(
            (np.nan,) * len(m.joint_names)
            if m.tau is None
            else tuple(float(x) for x in quantization_step(m.tau)[0])
        ),
        range=tuple(float(x) for x in span),
        still_joints=tuple(n for n, r in zip(m.joint_names, span, strict=True) if r < STILL_RANGE),
        saturated=(
            (0.0,) * len(m.joint_names)
            if m.tau is None
            else tuple(float(x) for x in saturation(m.tau))
        ),
    )
