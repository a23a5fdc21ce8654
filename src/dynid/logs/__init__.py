"""Joint logs: the :class:`Log` container and its readers and writers (CSV, NPZ, ROS bags)."""

from dynid.logs.base import Log
from dynid.logs.io import read_log, write_log

__all__ = ["Log", "read_log", "write_log"]
