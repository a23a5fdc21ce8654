"""Joint logs: the :class:`Log` container, its readers and writers, and their preparation.

Readers (:func:`read_log`, by content): CSV, NPZ, ROS 2 bags (sqlite3, MCAP), ROS 1 bags.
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
from dynid.logs.joints import match_joints, parse_joint_map, parse_lock
from dynid.logs.prepare import PreparedLogs, prepare_logs
from dynid.logs.quality import DataQuality, find_stale, quantization_step
from dynid.logs.timing import (
    GapThreshold,
    TimingRepair,
    gap_threshold,
    motion_bandwidth,
    regularize,
    repair_timing,
    resample,
)

__all__ = [
    "DataQuality",
    "GapThreshold",
    "Log",
    "LogItem",
    "PreparedLogs",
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
    "parse_joint_map",
    "parse_lock",
    "prepare_logs",
    "quantization_step",
    "read_log",
    "regularize",
    "repair_timing",
    "resample",
    "write_log",
]
