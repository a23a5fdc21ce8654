"""From raw logs to what the filters need: URDF joint names, one uniform Δ, gap-free segments.

:func:`prepare_logs` is the single entry point of ``dynid identify``: it maps joints
(:mod:`dynid.logs.joints`), checks values and stamps, splits at gaps and resamples jitter
(:mod:`dynid.logs.timing`). Several logs (and the segments of one log) stay separate: the filters
run on each segment on its own and their outputs are stacked, never filtered across a boundary.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np

from dynid.exceptions import InputError
from dynid.logs._checks import check_finite
from dynid.logs.base import SIGNALS, Log
from dynid.logs.joints import match_joints
from dynid.logs.timing import Interpolation, nominal_dt, regularize, require_samples

__all__ = ["PreparedLogs", "prepare_logs"]


@dataclass(frozen=True)
class PreparedLogs(Sequence[Log]):
    """Uniformly sampled, gap-free segments of one or more logs, ready for filtering.

    Behaves as a sequence of :class:`Log` (the segments, in input order).

    Attributes:
        segments: the segments; each ``meta`` has ``source``-wise ``notes`` and ``segment``,
            ``n_segments``, ``dt``, ``resampled``, ``interpolation``, ``jitter``, ``t_range``.
        dt: the common sampling period Δ [s] of every segment.
        joint_names: the robot's joints, the column order of every segment.
        notes: what was done to the data (resampling, splitting, dropped segments, skipped
            messages, ignored columns), one line each, for the CLI to print.
    """

    segments: tuple[Log, ...]
    dt: float
    joint_names: tuple[str, ...]
    notes: tuple[str, ...]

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


def prepare_logs(
    logs: Log | Sequence[Log],
    robot: Any,
    *,
    joint_map: Mapping[str, str] | None = None,
    lock: Mapping[str, float] | Iterable[str] | None = None,
    ignore: Iterable[str] = (),
    dt: float | None = None,
    max_gap: float = 1.5,
    uniform_tol: float = 1e-3,
    interpolation: Interpolation = "akima",
    min_samples: int = 2,
) -> PreparedLogs:
    """Map joints onto the robot's, repair timing and cut the logs into uniform segments.

    Args:
        logs: one log or several (e.g. from :func:`dynid.read_log`).
        robot: a :class:`dynid.Robot` (its joint names and locked joints are used) or the robot's
            joint names in model order.
        joint_map: log joint name → URDF joint name.
        lock: joints locked in the model (default: ``robot.locked``); logged columns of these are
            dropped.
        ignore: log joints to drop although the URDF lacks them.
        dt: the common period Δ [s]; default: the smallest nominal period among the logs (mean
            step outside gaps; logs at a coarser rate are resampled onto it, which adds no
            information but keeps one Δ).
        max_gap: steps longer than ``max_gap`` times a log's median step split it (default 1.5:
            any missing sample splits).
        uniform_tol: segments whose steps all lie within ``uniform_tol``·Δ of Δ are kept as they
            are; others are resampled (see :mod:`dynid.logs.timing`).
        interpolation: ``"akima"`` (default), ``"linear"`` or ``"cubic"``.
        min_samples: the fewest samples a log (and a kept segment) must have; ``dynid identify``
            passes the filter window 2M + 1.

    Returns:
        The :class:`PreparedLogs`.

    Raises:
        JointMismatchError: joint names that do not match (all listed at once).
        LogFormatError: NaN/Inf, time stamps that repeat or go back, a log shorter than
            ``min_samples``, a log whose segments are all shorter.
        InputError: no logs, or invalid options.
    """
    if isinstance(logs, Log):
        logs = [logs]
    logs = list(logs)
    if not logs:
        raise InputError("no logs given")
    if isinstance(robot, (str, bytes, os.PathLike)):
        raise InputError("robot must be a dynid Robot or a sequence of joint names, not a path")
    names = tuple(robot.joint_names) if hasattr(robot, "joint_names") else tuple(robot)
    if lock is None:
        lock = dict(getattr(robot, "locked", {}) or {})
    notes: list[str] = []
    matched = []
    for log in logs:
        notes.extend(log.meta.get("notes", []))
        m = match_joints(log, names, joint_map=joint_map, lock=lock, ignore=ignore)
        notes.extend(n for n in m.meta.get("notes", []) if n not in notes)
        source = log.source or "log"
        present = [s for s in SIGNALS if getattr(m, s) is not None]
        for s in present:
            check_finite(getattr(m, s), [f"{s}[{j}]" for j in m.joint_names], source)
        check_finite(m.t, ["t"], source)
        require_samples(m, min_samples)
        ignored = m.meta.get("ignored_columns") or []
        if ignored:
            shown = ", ".join(ignored[:8]) + (", ..." if len(ignored) > 8 else "")
            notes.append(f"{source}: ignored {len(ignored)} columns: {shown}")
        matched.append(m)
    common = float(dt) if dt is not None else min(nominal_dt(m.t, max_gap) for m in matched)
    if not (np.isfinite(common) and common > 0):
        raise InputError(f"dt must be a positive number of seconds, not {dt}")
    segments: list[Log] = []
    for m in matched:
        segs, more = regularize(
            m,
            dt=common,
            max_gap=max_gap,
            uniform_tol=uniform_tol,
            interpolation=interpolation,
            min_samples=min_samples,
        )
        notes.extend(more)
        segments.extend(segs)
    return PreparedLogs(segments=tuple(segments), dt=common, joint_names=names, notes=tuple(notes))
