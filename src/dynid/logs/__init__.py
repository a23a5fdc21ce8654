"""Joint logs: the :class:`Log` container, its readers and writers, and their preparation.

Readers (:func:`read_log`, by content; one module per format in :mod:`dynid.logs.formats`):
CSV, UR RTDE records, NPZ, ROS 2 bags (sqlite3, MCAP), ROS 1 bags; what a file cannot say
(a ROS topic, what the effort channel holds, a column mapping) travels in one
:class:`ReaderOptions`.
:func:`prepare_logs` maps joint names onto the URDF's, refuses export mistakes, removes stale
samples (:func:`find_stale`) and repairs timing (uniform Δ; segments split only at gaps the motion
cannot be interpolated across, :func:`gap_threshold`) for the derivative filters, and measures
each log's :class:`DataQuality`. Logs of motor currents become torques with drive gains
(:func:`apply_drive_gains`, ``prepare_logs(drive_gains=...)``).
"""

from dynid.logs.base import Log
from dynid.logs.drive_gains import apply_drive_gains, motor_gains
from dynid.logs.io import (
    LogItem,
    as_log,
    detect_format,
    log_items,
    log_source,
    read_log,
    write_log,
)
from dynid.logs.joints import match_joints, name_by_position, parse_joint_map, parse_lock
from dynid.logs.options import LogOptions, ReaderOptions, parse_columns
from dynid.logs.prepare import PreparedLogs, prepare_logs, prepare_with
from dynid.logs.quality import DataQuality, find_stale, quantization_step
from dynid.logs.timing import (
    GapThreshold,
    TimingRepair,
    gap_threshold,
    motion_bandwidth,
    repair_timing,
    resample,
)

__all__ = [
    "DataQuality",
    "GapThreshold",
    "Log",
    "LogItem",
    "LogOptions",
    "PreparedLogs",
    "ReaderOptions",
    "TimingRepair",
    "apply_drive_gains",
    "as_log",
    "detect_format",
    "find_stale",
    "gap_threshold",
    "log_items",
    "log_source",
    "match_joints",
    "motion_bandwidth",
    "motor_gains",
    "name_by_position",
    "parse_columns",
    "parse_joint_map",
    "parse_lock",
    "prepare_logs",
    "prepare_with",
    "quantization_step",
    "read_log",
    "repair_timing",
    "resample",
    "write_log",
]
