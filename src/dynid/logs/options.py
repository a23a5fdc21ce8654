"""Reader options: what a log's reader cannot tell from the file itself, as one frozen object.

:func:`dynid.logs.read_log` takes a :class:`ReaderOptions`; so do the workflows that read logs
(``identify_robot(..., reader=...)``, ``identify_payload``, ``identify_drive_gains``) and the
command line builds one from ``--topic``, ``--effort`` and ``--columns``. Each reader uses the
options that concern its format and ignores the others (the table of
:mod:`dynid.logs.formats` says which reader uses which).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Literal, get_args

from dynid.exceptions import InputError, LogFormatError
from dynid.logs._columns import PREFIXES, TIME_NAMES
from dynid.logs.joints import name_value_pairs

__all__ = [
    "EFFORTS",
    "STAMPS",
    "Effort",
    "LogOptions",
    "ReaderOptions",
    "Stamps",
    "parse_columns",
]

#: What a log's effort channel holds: joint torques [N·m] or motor currents [A].
Effort = Literal["torque", "current"]
#: Which time stamps of a ROS bag make ``Log.t``.
Stamps = Literal["auto", "header", "bag"]
EFFORTS: tuple[str, ...] = get_args(Effort)
STAMPS: tuple[str, ...] = get_args(Stamps)


@dataclass(frozen=True)
class ReaderOptions:
    """How to read a log file, beyond what its content says.

    Attributes:
        topic: ROS bags: the ``sensor_msgs/JointState`` topic; ``None``: the bag's only one.
        joints: ROS bags: the joints to extract (default: the topic's most frequent name set).
        stamps: ROS bags: ``"header"`` (``header.stamp``), ``"bag"`` (receive time) or
            ``"auto"`` (header stamps unless some are zero).
        effort: which channel is the joint effort: ``"torque"`` [N·m] or ``"current"``, motor
            currents [A] (``Log.current``, torque = drive gain × current). ``None``: the
            format's own default. ROS bags: what ``JointState.effort`` holds (default torque).
            UR RTDE records: ``"current"`` (default) reads ``actual_current``, ``"torque"``
            reads ``target_moment`` as the torque (the controller's target, not a
            measurement) and keeps the currents. CSV and NPZ logs say it by their columns.
        columns: CSV and column NPZ logs: the file's names for the log layout's columns,
            ``{layout name: file name}``. A key is ``"time"`` (or ``"t"``), a prefix of the
            layout (``"q_"``, ``"tau_"``, ``"i_"``, ``"dq_"``, ``"ddq_"``, ``"qtrue_"``,
            ``"tautrue_"``) mapped to the file's prefix, or one whole column (``"q_elbow"``)
            mapped to one file column. ``{"time": "t", "q_": "pos_", "tau_": "eff_"}`` reads
            ``pos_elbow`` as ``q_elbow``. Names the mapping replaces are ignored in the file.
        motion_only: CSV and column NPZ logs: read a file that has neither torque nor current
            columns as positions only (``dynid predict``: a prediction without errors);
            otherwise such a file is refused.
    """

    topic: str | None = "/joint_states"
    joints: tuple[str, ...] | None = None
    stamps: Stamps = "auto"
    effort: Effort | None = None
    columns: Mapping[str, str] = field(default_factory=dict)
    motion_only: bool = False

    def __post_init__(self) -> None:
        if self.effort is not None and self.effort not in EFFORTS:
            raise LogFormatError(f"effort must be 'torque' or 'current', not {self.effort!r}")
        if self.stamps not in STAMPS:
            raise LogFormatError(f"stamps must be 'auto', 'header' or 'bag', not {self.stamps!r}")
        if self.joints is not None:
            object.__setattr__(self, "joints", tuple(str(j) for j in self.joints))
        object.__setattr__(self, "columns", _checked_columns(self.columns))

    def __hash__(self) -> int:
        return hash(
            (
                self.topic,
                self.joints,
                self.stamps,
                self.effort,
                self.motion_only,
                *self.columns.items(),
            )
        )

    def updated(self, **changes: object) -> ReaderOptions:
        """These options with some fields changed (``dataclasses.replace``, checked).

        Raises:
            InputError: a name that is not a field of ReaderOptions.
        """
        names = [f.name for f in fields(self)]
        unknown = [name for name in changes if name not in names]
        if unknown:
            raise InputError(
                f"unknown reader option {unknown[0]!r}; ReaderOptions has {', '.join(names)}"
            )
        return replace(self, **changes) if changes else self  # type: ignore[arg-type]

    def effort_or(self, default: Effort) -> ReaderOptions:
        """These options, with ``effort`` set to ``default`` where it is left to the format."""
        return self if self.effort is not None else replace(self, effort=default)


def _checked_columns(columns: Mapping[str, str]) -> dict[str, str]:
    """A copy of a column mapping whose keys are layout names and whose values are not empty.

    Raises:
        InputError: a key that is not ``time``, a layout prefix or a layout column, an empty
            file name, or one file name given to two keys.
    """
    if not isinstance(columns, Mapping):
        raise InputError(
            f"columns must map layout names to file names ({{'q_': 'pos_'}}), not "
            f"{type(columns).__name__}"
        )
    out: dict[str, str] = {}
    prefixes = tuple(PREFIXES.values())
    for key, value in columns.items():
        key, value = str(key).strip(), str(value).strip()
        is_time = key.lower() in TIME_NAMES
        if not (is_time or any(key.startswith(p) for p in prefixes)):
            raise InputError(
                f"columns: {key!r} is not a column of the log layout; use time, a prefix "
                f"({', '.join(prefixes)}) or a column such as q_<joint>"
            )
        if not value:
            raise InputError(f"columns: {key} maps to an empty name")
        if value in out.values():
            other = next(k for k, v in out.items() if v == value)
            raise InputError(f"columns: {other} and {key} both map to {value!r}")
        out["time" if is_time else key] = value
    return out


def parse_columns(items: str | Iterable[str]) -> dict[str, str]:
    """Parse ``"LAYOUT=FILE"`` entries (repeated, or comma-separated) into a column mapping.

    ``"time=timestamp,q_=pos_,tau_=eff_"`` gives ``{"time": "timestamp", "q_": "pos_", "tau_":
    "eff_"}`` (see :attr:`ReaderOptions.columns`).

    Raises:
        InputError: an entry without ``=``, or a layout name given twice.
    """
    out: dict[str, str] = {}
    for key, value in name_value_pairs(items, "columns"):
        if key in out:
            raise InputError(f"columns: {key} is mapped twice")
        out[key] = value
    return out


@dataclass(frozen=True)
class LogOptions:
    """How logs are read and prepared onto the model, in every workflow that reads logs.

    Attributes:
        reader: how to read the files (:class:`ReaderOptions`).
        joint_map: log joint name → model joint name.
        max_gap: steps longer than this many sampling periods split a log; ``None`` (default)
            decides from the motion which steps can be interpolated across
            (:func:`dynid.logs.timing.gap_threshold`).
        drive_gains: model joint → drive gain [N·m/A]: the torques are the gain × the logs' motor
            currents (:func:`dynid.logs.apply_drive_gains`).
    """

    reader: ReaderOptions = field(default_factory=ReaderOptions)
    joint_map: Mapping[str, str] | None = None
    max_gap: float | None = None
    drive_gains: Mapping[str, float] | None = None

    def __post_init__(self) -> None:
        gap = self.max_gap
        if gap is not None and not (gap == gap and gap > 1.0 and gap != float("inf")):
            raise InputError(f"max_gap must be a number of sampling periods above 1, not {gap}")
