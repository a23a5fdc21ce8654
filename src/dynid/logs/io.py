"""Read any supported log, chosen by content; write one by suffix (the table of formats).

The formats are those of :data:`dynid.logs.formats.FORMATS`: CSV, UR RTDE records, NPZ, ROS 2
bags (a directory, a ``.db3`` or an ``.mcap`` file) and ROS 1 ``.bag`` files. The content
decides (zip → NPZ, ``#ROSBAG`` → ROS 1, MCAP and SQLite magics → ROS 2, a header naming
``timestamp`` and ``actual_q_0`` → RTDE, other text → CSV), so a misnamed file is still read,
and binary garbage is refused with a message naming the file. What the content cannot say
travels in one :class:`~dynid.logs.ReaderOptions`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from dynid.exceptions import InputError
from dynid.logs import formats
from dynid.logs.base import Log
from dynid.logs.options import ReaderOptions

__all__ = ["LogItem", "as_log", "detect_format", "log_items", "log_source", "read_log", "write_log"]

#: What the library's entry points take as a log: a file (or ROS 2 bag directory), or a Log.
LogItem = str | os.PathLike[str] | Log


def detect_format(path: str | os.PathLike[str]) -> str:
    """The format of a log file or directory, from its content.

    Returns:
        The format's name: ``"csv"``, ``"rtde"``, ``"npz"``, ``"rosbag1"`` or ``"rosbag2"``.

    Raises:
        LogFormatError: a missing path or an unreadable file.
    """
    return formats.detect(Path(path)).name


def read_log(
    path: str | os.PathLike[str], options: ReaderOptions | None = None, **changes: object
) -> Log:
    """Read a log from any format of :data:`dynid.logs.formats.FORMATS`; the file is only read.

    Args:
        path: the log file (or ROS 2 bag directory).
        options: what the file cannot say (:class:`~dynid.logs.ReaderOptions`: the ROS topic,
            what the effort channel holds, a column mapping, ...). Each reader uses those of its
            format.
        changes: fields of ``options`` to change, as a shorthand: ``read_log(path,
            topic="/arm/joint_states")`` is ``read_log(path, ReaderOptions(topic=...))``.

    Returns:
        The :class:`Log`, with joint names as the file spells them (map them onto the model's
        with :func:`dynid.logs.prepare_logs`). ``meta["format"]`` says which reader ran.

    Raises:
        LogFormatError: every problem of the file (missing, empty, binary, malformed numbers,
            missing columns, NaN/Inf, bad time stamps), naming the file, row and column.
        JointMismatchError: duplicated joint columns.
        MissingDependencyError: the format's optional package is not installed (ROS bags:
            ``pip install "dynid[ros]"``).
        InputError: an unknown option name.
    """
    options = (options or ReaderOptions()).updated(**changes)
    path = Path(path)
    return formats.detect(path).read(path, options)


def write_log(log: Log, path: str | os.PathLike[str]) -> Path:
    """Write ``log`` by suffix: ``.csv``, ``.npz``, ``.bag`` (ROS 1) or ``.mcap`` (ROS 2).

    ``.mcap`` makes a ROS 2 bag directory of that name with MCAP storage. Writes are atomic; bags
    are never overwritten.

    Returns:
        The path written.

    Raises:
        LogFormatError: unknown suffix.
        MissingDependencyError: the format's optional package is not installed.
    """
    path = Path(path)
    write = formats.for_suffix(path).write
    assert write is not None  # for_suffix returns writable formats only
    return write(log, path)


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


def as_log(item: LogItem, options: ReaderOptions | None = None, **changes: object) -> Log:
    """``item`` itself if it is a Log, else the log :func:`read_log` reads from it."""
    if isinstance(item, Log):
        return item
    if not isinstance(item, (str, os.PathLike)):
        raise InputError(f"a log must be a file path or a dynid Log, not {type(item).__name__}")
    return read_log(item, options, **changes)
