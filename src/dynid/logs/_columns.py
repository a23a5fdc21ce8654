"""Column layout shared by CSV files and column-style NPZ archives (DESIGN.md's log contract).

A header names the columns: ``t`` (or ``time``) [s]; for every joint ``q_<joint>`` [rad] and
``tau_<joint>`` [N·m] or the motor current ``i_<joint>`` [A] (or both); optional ``dq_<joint>``
[rad/s], ``ddq_<joint>`` [rad/s²] and, in simulated logs, ``qtrue_<joint>`` and
``tautrue_<joint>`` (noise-free values). A log of currents without torques needs drive gains
[N·m/A] before identification (:func:`dynid.logs.apply_drive_gains`). Other columns are
ignored. Names are stripped of surrounding quotes and blanks and of a trailing unit in brackets
(``q_elbow [rad]``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field

from dynid.exceptions import JointMismatchError, LogFormatError

__all__ = ["PREFIXES", "TIME_NAMES", "ColumnPlan", "clean_name", "plan_columns"]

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


def clean_name(name: str) -> str:
    """Header cell → column name: no quotes, no surrounding blanks, no trailing ``[unit]``."""
    name = name.strip().strip("\"'").strip()
    return _UNIT.sub("", name)


@dataclass
class ColumnPlan:
    """Where each signal of a log sits among the columns of a file.

    Attributes:
        time: index of the time column.
        joints: joint names, in the order of the ``q_`` columns.
        fields: signal name (``"q"``, ``"tau"``, ...) → column index of each joint.
        names: the cleaned column names.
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


def plan_columns(raw_names: Sequence[str], source: str) -> ColumnPlan:
    """Map a header onto the log layout.

    Args:
        raw_names: header cells, in file order.
        source: the file, for messages.

    Raises:
        LogFormatError: no time column, no position columns, neither torque nor current columns,
            a joint with a position but no torque (current) column, or the reverse.
        JointMismatchError: a column of the layout that appears twice.
    """
    names = [clean_name(n) for n in raw_names]
    found = ", ".join(names) if len(names) <= 12 else ", ".join(names[:12]) + ", ..."
    where: dict[str, list[int]] = {}
    for i, name in enumerate(names):
        if name.lower() in TIME_NAMES or _split(name) is not None:
            where.setdefault(name, []).append(i + 1)
    dups = {name: cols for name, cols in where.items() if len(cols) > 1}
    if dups:
        listed = "; ".join(
            f"{name} (columns {', '.join(map(str, cols))})" for name, cols in dups.items()
        )
        first = next(iter(dups))
        err = (
            JointMismatchError if any(n.lower() not in TIME_NAMES for n in dups) else LogFormatError
        )
        raise err(
            f"{source}: duplicated columns: {listed}; keep one of each",
            file=source,
            column=first,
        )
    times = [i for i, n in enumerate(names) if n.lower() in TIME_NAMES]
    if not times:
        raise LogFormatError(
            f"{source}: no time column 't' [s] in the header (found: {found})", file=source
        )
    if len(times) > 1:
        raise LogFormatError(
            f"{source}: both {names[times[0]]} and {names[times[1]]} look like the time column; "
            "keep one",
            file=source,
            column=names[times[1]],
        )
    groups: dict[str, dict[str, int]] = {fld: {} for fld in PREFIXES}
    ignored: list[str] = []
    for i, name in enumerate(names):
        if i == times[0]:
            continue
        split = _split(name)
        if split is None:
            ignored.append(name)
        else:
            groups[split[0]][split[1]] = i
    if not groups["q"]:
        raise LogFormatError(
            f"{source}: no position columns q_<joint> [rad] (found: {found})", file=source
        )
    # The torque-carrying signal every joint needs: the torques, else the motor currents.
    effort = "tau" if groups["tau"] else "current"
    if not groups[effort]:
        raise LogFormatError(
            f"{source}: no torque columns tau_<joint> [N·m] nor motor currents i_<joint> [A] "
            f"(found: {found})",
            file=source,
        )
    effort_prefix = PREFIXES[effort]
    what = "torque" if effort == "tau" else "current"
    joints = tuple(sorted(groups["q"], key=groups["q"].__getitem__))
    no_effort = [j for j in joints if j not in groups[effort]]
    no_q = [j for j in groups[effort] if j not in groups["q"]]
    if no_effort or no_q:
        parts = []
        if no_effort:
            parts.append(f"no {what} column for " + ", ".join(f"q_{j}" for j in no_effort))
        if no_q:
            parts.append("no position column for " + ", ".join(f"{effort_prefix}{j}" for j in no_q))
        raise LogFormatError(
            f"{source}: {'; '.join(parts)} (every joint needs q_<joint> and "
            f"{effort_prefix}<joint>)",
            file=source,
            joint=(no_effort + no_q)[0],
        )
    fields = {
        "q": [groups["q"][j] for j in joints],
        effort: [groups[effort][j] for j in joints],
    }
    notes = []
    for fld, prefix in PREFIXES.items():
        if fld in fields or not groups[fld]:
            continue
        have = [j for j in joints if j in groups[fld]]
        if len(have) == len(joints):
            fields[fld] = [groups[fld][j] for j in joints]
        else:
            missing = [j for j in joints if j not in groups[fld]]
            notes.append(
                f"{source}: optional {prefix}<joint> columns incomplete (none for "
                f"{', '.join(missing)}): ignored"
            )
        ignored.extend(prefix + j for j in groups[fld] if j not in joints or fld not in fields)
    return ColumnPlan(
        time=times[0], joints=joints, fields=fields, names=names, ignored=ignored, notes=notes
    )
