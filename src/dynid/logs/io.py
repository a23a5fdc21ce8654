"""Read any supported log, chosen by content (then suffix); write CSV, NPZ or ROS bags by suffix.

Formats: CSV (text; :mod:`dynid.logs.csv`), NPZ (:mod:`dynid.logs.npz`), ROS 2 bags (a directory,
a ``.db3`` or an ``.mcap`` file) and ROS 1 ``.bag`` files (:mod:`dynid.logs.rosbag`). The first
bytes decide (zip → NPZ, ``#ROSBAG`` → ROS 1, MCAP and SQLite magics → ROS 2, other text → CSV),
so a misnamed file is still read, and binary garbage is refused with a message naming the file.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

from dynid.exceptions import InputError, LogFormatError
from dynid.logs.base import Log

__all__ = ["LogItem", "as_log", "detect_format", "log_items", "log_source", "read_log", "write_log"]

#: What the library's entry points take as a log: a file (or ROS 2 bag directory), or a Log.
LogItem = str | os.PathLike[str] | Log

_MAGIC = (
    (b"PK\x03\x04", "npz"),
    (b"PK\x05\x06", "npz"),
    (b"#ROSBAG", "rosbag1"),
    (b"\x89MCAP", "rosbag2"),
    (b"SQLite format 3\x00", "rosbag2"),
    (b"\x93NUMPY", "npy"),
)


def detect_format(path: str | os.PathLike[str]) -> str:
    """Format of a log file or directory: ``"csv"``, ``"npz"``, ``"rosbag1"`` or ``"rosbag2"``.

    Raises:
        LogFormatError: missing path, unreadable file, a directory that is not a ROS 2 bag, a
            single ``.npy`` array.
    """
    path = Path(path)
    source = str(path)
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "rosbag2"
        raise LogFormatError(
            f"{source}: a directory without metadata.yaml, so not a ROS 2 bag", file=source
        )
    try:
        with open(path, "rb") as fh:
            head = fh.read(16)
    except FileNotFoundError:
        raise LogFormatError(f"{source}: no such file", file=source) from None
    except OSError as err:
        raise LogFormatError(f"{source}: cannot read ({err.strerror})", file=source) from None
    for magic, kind in _MAGIC:
        if head.startswith(magic):
            if kind == "npy":
                raise LogFormatError(
                    f"{source}: a single .npy array, not a log; save named arrays with np.savez "
                    "(t, joint_names, q, tau)",
                    file=source,
                )
            return kind
    return "csv"


def read_log(
    path: str | os.PathLike[str],
    *,
    topic: str | None = "/joint_states",
    joints: Sequence[str] | None = None,
    stamps: str = "auto",
    effort: Literal["torque", "current"] = "torque",
) -> Log:
    """Read a log from a CSV, NPZ or ROS bag; the file is only read, never modified.

    Args:
        path: the log file (or ROS 2 bag directory).
        topic: ROS bags: the ``sensor_msgs/JointState`` topic (``None``: the only one).
        joints: ROS bags: joints to extract (default: the topic's most frequent name set).
        stamps: ROS bags: ``"auto"``, ``"header"`` or ``"bag"`` time stamps.
        effort: ROS bags: ``JointState.effort`` holds joint torques (``"torque"``, [N·m]) or motor
            currents (``"current"``, [A]: ``Log.current``, which needs drive gains). CSV and NPZ
            logs say it by their columns (``tau_<joint>``, ``i_<joint>``).

    Returns:
        The :class:`Log`, with joint names as the file spells them (map them onto the URDF's with
        :func:`dynid.logs.prepare_logs`). ``meta["format"]`` says which reader ran.

    Raises:
        LogFormatError: every problem of the file (missing, empty, binary, malformed numbers,
            missing columns, NaN/Inf, bad time stamps), naming the file, row and column.
        JointMismatchError: duplicated joint columns.
    """
    if effort not in ("torque", "current"):
        raise LogFormatError(f"effort must be 'torque' or 'current', not {effort!r}")
    kind = detect_format(path)
    if kind == "npz":
        from dynid.logs.npz import read_npz

        return read_npz(path)
    if kind in ("rosbag1", "rosbag2"):
        from dynid.logs.rosbag import read_rosbag

        return read_rosbag(path, topic=topic, joints=joints, stamps=stamps, effort=effort)  # type: ignore[arg-type]
    from dynid.logs.csv import read_csv

    return read_csv(path)


def write_log(log: Log, path: str | os.PathLike[str]) -> Path:
    """Write ``log`` by suffix: ``.csv``, ``.npz``, ``.bag`` (ROS 1) or ``.mcap`` (ROS 2).

    ``.mcap`` makes a ROS 2 bag directory of that name with MCAP storage. Writes are atomic; bags
    are never overwritten.

    Returns:
        The path written.

    Raises:
        LogFormatError: unknown suffix.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        from dynid.logs.csv import write_csv

        return write_csv(log, path)
    if suffix == ".npz":
        from dynid.logs.npz import write_npz

        return write_npz(log, path)
    if suffix in (".bag", ".mcap"):
        from dynid.logs.rosbag import write_rosbag

        return write_rosbag(log, path, storage="ros1" if suffix == ".bag" else "mcap")
    raise LogFormatError(
        f"{path}: unknown log format {suffix!r}; use .csv, .npz, .bag or .mcap", file=str(path)
    )


def log_items(value: LogItem | Sequence[LogItem]) -> tuple[LogItem, ...]:
    """One log or a sequence of them, as a tuple; anything else is an :class:`InputError`."""
    if isinstance(value, (str, os.PathLike, Log)):
        return (value,)
    out = tuple(value)
    for item in out:
        if not isinstance(item, (str, os.PathLike, Log)):
            raise InputError(f"a log must be a file path or a dynid Log, not {type(item).__name__}")
    return out


def log_source(item: LogItem) -> str:
    """The name a log goes by in messages and reports: its path, or the Log's source."""
    return (item.source or "log") if isinstance(item, Log) else os.fspath(item)


def as_log(
    item: LogItem,
    *,
    topic: str | None = "/joint_states",
    effort: Literal["torque", "current"] = "torque",
) -> Log:
    """``item`` itself if it is a Log, else the log :func:`read_log` reads from it."""
    if isinstance(item, Log):
        return item
    if not isinstance(item, (str, os.PathLike)):
        raise InputError(f"a log must be a file path or a dynid Log, not {type(item).__name__}")
    return read_log(item, topic=topic, effort=effort)
