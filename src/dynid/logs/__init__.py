"""Joint logs: the :class:`Log` container, its readers and writers, and their preparation.

Readers (:func:`read_log`, by content): CSV, NPZ, ROS 2 bags (sqlite3, MCAP), ROS 1 bags.
:func:`prepare_logs` maps joint names onto the URDF's and repairs timing (uniform Δ, segments split
at gaps) for the derivative filters.
"""

from dynid.logs.base import Log
from dynid.logs.io import detect_format, read_log, write_log
from dynid.logs.joints import match_joints, parse_joint_map, parse_lock
from dynid.logs.prepare import PreparedLogs, prepare_logs
from dynid.logs.timing import regularize, resample

__all__ = [
    "Log",
    "PreparedLogs",
    "detect_format",
    "match_joints",
    "parse_joint_map",
    "parse_lock",
    "prepare_logs",
    "read_log",
    "regularize",
    "resample",
    "write_log",
]
