"""The :class:`Log` container: joint positions and torques or motor currents, and ground truth."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any, Literal, TypedDict, cast

import numpy as np

from dynid.exceptions import JointMismatchError, LogFormatError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["SIGNALS", "Log", "SignalName", "Signals", "map_signals"]

#: The name of one of a Log's per-joint signals.
SignalName = Literal["q", "tau", "dq", "ddq", "q_true", "tau_true", "current"]

# The per-joint signals of a Log, (K, n) arrays each; "q" is required, and "tau" or "current".
SIGNALS: tuple[SignalName, ...] = ("q", "tau", "dq", "ddq", "q_true", "tau_true", "current")


class Signals(TypedDict, total=False):
    """Some or all of a :class:`Log`'s signals by name (the keys of :data:`SIGNALS`).

    As keyword arguments of ``Log`` or ``dataclasses.replace``.
    """

    q: np.ndarray
    tau: np.ndarray | None
    dq: np.ndarray | None
    ddq: np.ndarray | None
    q_true: np.ndarray | None
    tau_true: np.ndarray | None
    current: np.ndarray | None


def map_signals(log: Log, fn: Callable[[np.ndarray], np.ndarray]) -> Signals:
    """Every signal of ``log`` through ``fn``; an absent one (``None``) stays ``None``."""
    # The keys are SIGNALS, each a key of Signals, and "q" is never None.
    return cast(
        Signals,
        {
            name: (None if getattr(log, name) is None else fn(getattr(log, name)))
            for name in SIGNALS
        },
    )


def _aligned(value: ArrayLike) -> np.ndarray:
    """``value`` as a float array, row-major (C-contiguous) in aligned memory (copied if not).

    Arrays received from another process may sit at odd addresses in a message buffer (Dask
    delivers large ones so), and scipy's compiled routines refuse unaligned arrays. Row-major
    storage makes every sample ``log.q[k]`` a contiguous row, which writers that serialise one
    sample at a time need (rosbags refuses strided arrays); readers that gather columns (the
    CSV reader) hand over column-major arrays.
    """
    return np.require(value, dtype=float, requirements=("A", "C"))


def _as_matrix(
    name: str, value: ArrayLike, shape: tuple[int, int], source: str | None
) -> np.ndarray:
    arr = _aligned(value)
    if arr.ndim == 1 and shape[1] == 1:
        arr = arr[:, None]
    if arr.shape != shape:
        where = f"{source}: " if source else ""
        raise LogFormatError(
            f"{where}{name} has shape {arr.shape}, expected {shape} (samples x joints)", file=source
        )
    return arr


@dataclass(frozen=True)
class Log:
    """A log of one robot's joints, sampled at times ``t``.

    Every array is stored as float64, row-major (C-contiguous) and aligned, copied on
    construction only where it is not.

    Attributes:
        t: sample times, shape (K,) [s], strictly increasing.
        joint_names: names of the n joints, in column order (as in the URDF).
        q: measured joint positions, shape (K, n) [rad] (or [m] for prismatic joints).
        tau: measured joint torques, shape (K, n) [N·m] (or [N]); ``None`` in a log that carries
            motor currents only (torque = drive gain × current, see
            :func:`dynid.logs.apply_drive_gains`).
        dq: joint velocities if the log has them (simulated logs: ground truth), (K, n) [rad/s].
        ddq: joint accelerations if the log has them (simulated logs: ground truth), (K, n)
            [rad/s²].
        q_true: noise-free positions of a simulated log, (K, n) [rad].
        tau_true: noise-free torques of a simulated log, (K, n) [N·m].
        current: measured motor currents if the log has them, (K, n) [A] (robots without torque
            sensors, such as UR arms, log these).
        source: where the log came from (a file name), used in error messages.
        meta: free-form information (simulation settings, resampling notes).
        motion_only: a log of positions alone, without torques or currents (read with
            :attr:`ReaderOptions.motion_only <dynid.logs.ReaderOptions.motion_only>`, for
            ``dynid predict``); any other log needs ``tau`` or ``current``.
    """

    t: np.ndarray
    joint_names: tuple[str, ...]
    q: np.ndarray
    tau: np.ndarray | None = None
    dq: np.ndarray | None = None
    ddq: np.ndarray | None = None
    q_true: np.ndarray | None = None
    tau_true: np.ndarray | None = None
    source: str | None = None
    meta: dict[str, Any] = field(default_factory=dict)  # JSON-able, free-form
    current: np.ndarray | None = None
    motion_only: bool = False

    def __post_init__(self) -> None:
        t = _aligned(self.t).reshape(-1)
        names = tuple(str(n) for n in self.joint_names)
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise JointMismatchError(
                f"{self.source or 'log'}: duplicated joints {', '.join(dup)}", file=self.source
            )
        shape = (t.size, len(names))
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "joint_names", names)
        if self.tau is None and self.current is None and not self.motion_only:
            raise LogFormatError(
                f"{self.source or 'log'}: no torques (tau) and no motor currents (current); a "
                "log needs one of them",
                file=self.source,
            )
        for name in SIGNALS:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _as_matrix(name, value, shape, self.source))

    def __reduce__(self) -> tuple[type[Log], tuple[object, ...]]:
        """Pickle through the constructor: an unpickled log is checked and its arrays aligned."""
        return (type(self), tuple(getattr(self, f.name) for f in fields(self)))

    @property
    def notes(self) -> tuple[str, ...]:
        """What readers and preparation did to the log, one line each (``meta["notes"]``)."""
        return tuple(self.meta.get("notes", ()))

    def with_notes(self, *notes: str) -> Log:
        """The log with ``notes`` appended to its :attr:`notes`."""
        return replace(self, meta={**self.meta, "notes": [*self.notes, *notes]})

    @property
    def n_samples(self) -> int:
        """Number of samples K."""
        return int(self.t.size)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.joint_names)

    @property
    def duration(self) -> float:
        """Time between the first and the last sample [s]."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def dt(self) -> float:
        """Median sampling period [s]."""
        if self.t.size < 2:
            raise LogFormatError(f"{self.source or 'log'}: fewer than 2 samples", file=self.source)
        return float(np.median(np.diff(self.t)))

    def select(self, joint_names: Sequence[str]) -> Log:
        """Return the log restricted to (and reordered as) ``joint_names``.

        Raises:
            JointMismatchError: if a requested joint is not in the log.
        """
        missing = [n for n in joint_names if n not in self.joint_names]
        if missing:
            raise JointMismatchError(
                f"{self.source or 'log'}: joints missing from the log: {', '.join(missing)} "
                f"(log has: {', '.join(self.joint_names)})",
                file=self.source,
                joint=missing[0],
            )
        idx = [self.joint_names.index(n) for n in joint_names]
        cols = map_signals(self, lambda a: a[:, idx])
        return replace(self, joint_names=tuple(joint_names), **cols)

    def slice(self, start: int, stop: int) -> Log:
        """Return samples ``start:stop`` of the log."""
        cols = map_signals(self, lambda a: a[start:stop])
        return replace(self, t=self.t[start:stop], **cols)
