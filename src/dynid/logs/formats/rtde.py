"""UR RTDE records: the CSV files that Universal Robots' RTDE clients record, read as logs.

The RTDE recorders (``record.py`` of UR's RTDE Python client, ur_rtde's
``startFileRecording``) write one row per controller cycle (125 or 500 Hz), space- or
comma-separated, under a header naming every value: ``timestamp`` [s] (time since the
controller started) and ``<field>_<i>`` for the i-th value of a vector field, e.g.
``actual_q_0`` … ``actual_q_5`` [rad], ``actual_qd_0`` … [rad/s], ``actual_current_0`` … [A],
``target_moment_0`` … [N·m], ``target_q_0`` …, ``target_current_0`` …, ``actual_TCP_pose_0`` ….

A record is read as a CSV log with the column mapping ``time=timestamp``, ``q_=actual_q_``,
``dq_=actual_qd_`` (when recorded) and ``i_=actual_current_``; other fields are ignored. Its
joints are numbered ``0`` … ``5``: :func:`dynid.logs.prepare_logs` takes them as the model's
joints in order (:func:`dynid.logs.joints.name_by_position`). UR arms have no joint torque
sensors, so by default the log holds motor currents (torque = drive gain × current: the
``drive_gains`` of :func:`~dynid.logs.prepare_logs`, ``--drive-gain``, or ``dynid gains``).
``ReaderOptions(effort="torque")`` (``--effort torque``) reads ``target_moment`` as the torque
instead, keeping the currents: the controller's target torques, from its own model, not a
measurement. A ``columns`` mapping of the reader options overrides these entries.

Recognised by its header: a first line naming ``timestamp`` and ``actual_q_0``.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

from dynid.exceptions import LogFormatError
from dynid.logs.base import Log
from dynid.logs.formats.base import HEAD_BYTES, LogFormat
from dynid.logs.formats.csv import header_names, read_csv
from dynid.logs.options import ReaderOptions

__all__ = ["RTDE", "read_rtde"]

#: The RTDE fields a record's log is read from: layout prefix → field prefix.
FIELDS = {"q_": "actual_q_", "dq_": "actual_qd_", "i_": "actual_current_", "tau_": "target_moment_"}


def _has(names: list[str], prefix: str) -> bool:
    return any(n.startswith(prefix) and len(n) > len(prefix) for n in names)


def read_rtde(path: str | os.PathLike[str], options: ReaderOptions | None = None) -> Log:
    """Read a UR RTDE record (module docstring) into a :class:`Log`.

    Args:
        path: the record (``.csv`` or ``.txt``). It is only read.
        options: ``effort`` (``"current"``, the default: ``actual_current`` [A] as
            ``Log.current``; ``"torque"``: ``target_moment`` [N·m] as ``Log.tau`` as well) and a
            ``columns`` mapping that overrides the record's.

    Returns:
        The log, joints numbered ``0`` … ``n-1``; ``meta["format"]`` is ``"rtde"``.

    Raises:
        LogFormatError: a record without the fields it needs (naming them and what to record),
            and every problem of a CSV log (:func:`~dynid.logs.formats.csv.read_csv`).
    """
    path = Path(path)
    source = str(path)
    options = options or ReaderOptions()
    try:
        with open(path, "rb") as fh:
            names = header_names(fh.read(HEAD_BYTES))
    except FileNotFoundError:
        raise LogFormatError(f"{source}: no such file", file=source) from None
    except OSError as err:
        raise LogFormatError(f"{source}: cannot read ({err.strerror})", file=source) from None
    torque = options.effort == "torque"
    wanted = ["i_", "tau_"] if torque else ["i_"]
    if not _has(names, FIELDS[wanted[-1]]) and wanted[-1] not in options.columns:
        field = FIELDS[wanted[-1]]
        other = (
            "or read the currents as they are (effort='current', --effort current)"
            if torque
            else "or read target_moment_<i> as the torques (effort='torque', --effort torque)"
        )
        raise LogFormatError(
            f"{source}: UR RTDE record without {field}<i> columns; record {field.rstrip('_')}, "
            f"{other}",
            file=source,
            column=f"{field}0",
        )
    columns = {"time": "timestamp", "q_": FIELDS["q_"]}
    for key in ("dq_", *wanted):
        if _has(names, FIELDS[key]):
            columns[key] = FIELDS[key]
    columns.update(options.columns)
    log = read_csv(path, replace(options, columns=columns))
    log = replace(log, meta={**log.meta, "format": "rtde"})
    if torque:
        log = log.with_notes(
            f"{source}: torques read from target_moment (the controller's target joint "
            "torques, not measured)"
        )
    return log


def _is_record(path: Path, head: bytes) -> bool:
    if path.is_dir():
        return False
    names = header_names(head)
    return "timestamp" in names and "actual_q_0" in names


RTDE = LogFormat(
    name="rtde",
    description="UR RTDE record",
    read=read_rtde,
    sniff=_is_record,
    options=("effort", "columns"),
)
