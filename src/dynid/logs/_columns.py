"""Column layout shared by CSV files and column NPZ archives: the log contract of dynid.

A header names the columns: ``t`` (or ``time``) [s]; for every joint ``q_<joint>`` [rad] and
``tau_<joint>`` [N·m] or the motor current ``i_<joint>`` [A] (or both); optional ``dq_<joint>``
[rad/s], ``ddq_<joint>`` [rad/s²] and, in simulated logs, ``qtrue_<joint>`` and
``tautrue_<joint>`` (noise-free values). A log of currents without torques needs drive gains
[N·m/A] before identification (:func:`dynid.logs.apply_drive_gains`). Other columns are
ignored. Names are stripped of surrounding quotes and blanks and of a trailing unit in brackets
(``q_elbow [rad]``).

Files that name their columns otherwise are read through a column mapping ``{layout name: file
name}`` (:attr:`dynid.logs.ReaderOptions.columns`): ``time`` → the file's time column, a prefix
(``q_``) → the file's prefix (``pos_``), a whole column (``q_elbow``) → one file column. Names
the mapping replaces (a ``t`` column when ``time`` is mapped, ``q_x`` when ``q_`` is) are
ignored.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from dynid.exceptions import JointMismatchError, LogFormatError

__all__ = ["PREFIXES", "TIME_NAMES", "ColumnPlan", "clean_name", "plan_columns", "time_names"]

# Column prefix of every signal of a Log, in the order writers emit them.
PREFIXES: dict[str, str] = {
    "q": "q_",
    "tau": "tau_",
    "dq": "dq_",
    "ddq": "ddq_",
    "q_true": "qtrue_",
    "tau_true": "tautrue_",
    "current": "i_",
}
TIME_NAMES = ("t", "time")
_UNIT = re.compile(r"\s*[\[(][^\[\]()]*[\])]\s*$")
_WHAT = {"q": "position", "tau": "torque", "current": "current"}


def clean_name(name: str) -> str:
    """Header cell → column name: no quotes, no surrounding blanks, no trailing ``[unit]``."""
    name = name.strip().strip("\"'").strip()
    return _UNIT.sub("", name)


def time_names(columns: Mapping[str, str] | None = None) -> tuple[str, ...]:
    """Lower-case names a header's time column may have under the mapping ``columns``."""
    mapped = (columns or {}).get("time")
    return (mapped.lower(),) if mapped else TIME_NAMES


@dataclass
class ColumnPlan:
    """Where each signal of a log sits among the columns of a file.

    Attributes:
        time: index of the time column.
        joints: joint names, in the order of the ``q_`` columns.
        fields: signal name (``"q"``, ``"tau"``, ...) → column index of each joint.
        names: the cleaned column names, as the file spells them.
        ignored: columns that are not part of the log layout.
        notes: remarks for the user (incomplete optional groups that were dropped).
    """

    time: int
    joints: tuple[str, ...]
    fields: dict[str, list[int]]
    names: list[str]
    ignored: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def used(self) -> list[int]:
        """Sorted indices of the columns that are read."""
        cols = {self.time}
        for idx in self.fields.values():
            cols.update(idx)
        return sorted(cols)


def _split(name: str) -> tuple[str, str] | None:
    # No prefix is a prefix of another ("q_" vs "qtrue_", "dq_" vs "ddq_"), so the first match is
    # the only one.
    for fld, prefix in PREFIXES.items():
        if name.startswith(prefix) and len(name) > len(prefix):
            return fld, name[len(prefix) :]
    return None


def _is_layout(name: str) -> bool:
    return name.lower() in TIME_NAMES or _split(name) is not None


class _Header:
    """A header's cleaned names, their layout names under a column mapping, and the messages."""

    def __init__(self, raw_names: Sequence[str], source: str, columns: Mapping[str, str]):
        self.names = [clean_name(n) for n in raw_names]
        self.source = source
        self.columns = dict(columns)
        shown = self.names if len(self.names) <= 12 else [*self.names[:12], "..."]
        self.found = ", ".join(shown)
        self.layout = [self._layout_name(n) for n in self.names]
        self._check_mapping()

    def prefix(self, fld: str) -> str:
        """The file's prefix of a signal (``pos_`` where the mapping says ``q_=pos_``)."""
        return self.columns.get(PREFIXES[fld], PREFIXES[fld])

    def _layout_name(self, name: str) -> str | None:
        """The layout name of file column ``name``; None for a name the mapping replaces."""
        for key, value in self.columns.items():
            if key in PREFIXES.values():
                continue
            if name == value:
                return "t" if key == "time" else key
        by_length = sorted(
            ((v, k) for k, v in self.columns.items() if k in PREFIXES.values()),
            key=lambda pair: -len(pair[0]),
        )
        for value, key in by_length:
            if name.startswith(value) and len(name) > len(value):
                return key + name[len(value) :]
        if name.lower() in TIME_NAMES and "time" in self.columns:
            return None
        split = _split(name)
        if split is not None and (PREFIXES[split[0]] in self.columns or name in self.columns):
            return None
        return name

    def _check_mapping(self) -> None:
        """Every entry of the mapping must name a column of the file (one line if not)."""
        for key, value in self.columns.items():
            if key in PREFIXES.values():
                if any(n.startswith(value) and len(n) > len(value) for n in self.names):
                    continue
                missing, what = f"{value}<joint>", f"the {key}<joint> columns"
            elif value in self.names:
                continue
            else:
                missing, what = value, "the time [s]" if key == "time" else key
            raise LogFormatError(
                f"{self.source}: no column {missing} for {what} (column mapping {key}={value}; "
                f"found: {self.found})",
                file=self.source,
                column=value,
            )

    def refuse_duplicates(self) -> None:
        where: dict[str, list[int]] = {}
        for i, name in enumerate(self.layout):
            if name is not None and _is_layout(name):
                where.setdefault(name, []).append(i + 1)
        dups = {name: cols for name, cols in where.items() if len(cols) > 1}
        if not dups:
            return
        listed = "; ".join(
            f"{name} (columns {', '.join(map(str, cols))})" for name, cols in dups.items()
        )
        joint = any(n.lower() not in TIME_NAMES for n in dups)
        raise (JointMismatchError if joint else LogFormatError)(
            f"{self.source}: duplicated columns: {listed}; keep one of each",
            file=self.source,
            column=next(iter(dups)),
        )

    def time_column(self) -> int:
        times = [i for i, n in enumerate(self.layout) if n is not None and n.lower() in TIME_NAMES]
        if not times:
            raise LogFormatError(
                f"{self.source}: no time column 't' [s] in the header (found: {self.found})",
                file=self.source,
            )
        if len(times) > 1:
            raise LogFormatError(
                f"{self.source}: both {self.names[times[0]]} and {self.names[times[1]]} look like "
                "the time column; keep one",
                file=self.source,
                column=self.names[times[1]],
            )
        return times[0]

    def groups(self, time: int) -> tuple[dict[str, dict[str, int]], list[str]]:
        """Signal → {joint: column}, and the names of the columns outside the layout."""
        groups: dict[str, dict[str, int]] = {fld: {} for fld in PREFIXES}
        ignored: list[str] = []
        for i, name in enumerate(self.layout):
            if i == time:
                continue
            split = None if name is None else _split(name)
            if split is None:
                ignored.append(self.names[i])
            else:
                groups[split[0]][split[1]] = i
        return groups, ignored

    def require_pairs(
        self, groups: dict[str, dict[str, int]], motion_only: bool = False
    ) -> tuple[str | None, tuple[str, ...]]:
        """The effort signal (``tau``, else ``current``) and the joints; both for every joint.

        With ``motion_only``, a file without any effort column gives ``None`` (positions only).
        """
        if not groups["q"]:
            raise LogFormatError(
                f"{self.source}: no position columns {self.prefix('q')}<joint> [rad] (found: "
                f"{self.found})",
                file=self.source,
            )
        effort = "tau" if groups["tau"] else "current"
        joints = tuple(sorted(groups["q"], key=groups["q"].__getitem__))
        if not groups[effort] and motion_only:
            return None, joints
        if not groups[effort]:
            raise LogFormatError(
                f"{self.source}: no torque columns {self.prefix('tau')}<joint> [N·m] nor motor "
                f"currents {self.prefix('current')}<joint> [A] (found: {self.found})",
                file=self.source,
            )
        no_effort = [j for j in joints if j not in groups[effort]]
        no_q = [j for j in groups[effort] if j not in groups["q"]]
        if no_effort or no_q:
            q_prefix, e_prefix = self.prefix("q"), self.prefix(effort)
            parts = []
            if no_effort:
                parts.append(
                    f"no {_WHAT[effort]} column for " + ", ".join(q_prefix + j for j in no_effort)
                )
            if no_q:
                parts.append("no position column for " + ", ".join(e_prefix + j for j in no_q))
            raise LogFormatError(
                f"{self.source}: {'; '.join(parts)} (every joint needs {q_prefix}<joint> and "
                f"{e_prefix}<joint>)",
                file=self.source,
                joint=(no_effort + no_q)[0],
            )
        return effort, joints


def plan_columns(
    raw_names: Sequence[str],
    source: str,
    columns: Mapping[str, str] | None = None,
    *,
    motion_only: bool = False,
) -> ColumnPlan:
    """Map a header onto the log layout.

    Args:
        raw_names: header cells, in file order.
        source: the file, for messages.
        columns: the file's names for layout columns (module docstring); default: the layout's
            own names.
        motion_only: accept a file without torque and current columns (positions only).

    Raises:
        LogFormatError: no time column, no position columns, neither torque nor current columns,
            a joint with a position but no torque (current) column, or the reverse; a mapping
            entry that names no column of the file.
        JointMismatchError: a column of the layout that appears twice.
    """
    header = _Header(raw_names, source, columns or {})
    header.refuse_duplicates()
    time = header.time_column()
    groups, ignored = header.groups(time)
    effort, joints = header.require_pairs(groups, motion_only)
    fields = {"q": [groups["q"][j] for j in joints]}
    if effort is not None:
        fields[effort] = [groups[effort][j] for j in joints]
    notes = []
    for fld in PREFIXES:
        if fld in fields or not groups[fld]:
            continue
        missing = [j for j in joints if j not in groups[fld]]
        if not missing:
            fields[fld] = [groups[fld][j] for j in joints]
        else:
            notes.append(
                f"{source}: optional {header.prefix(fld)}<joint> columns incomplete (none for "
                f"{', '.join(missing)}): ignored"
            )
        kept = fields.get(fld, [])
        ignored.extend(header.names[c] for c in groups[fld].values() if c not in kept)
    return ColumnPlan(
        time=time, joints=joints, fields=fields, names=header.names, ignored=ignored, notes=notes
    )
