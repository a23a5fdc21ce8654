"""Log formats: one module per format, and :data:`FORMATS`, the one table that lists them.

Each module declares its format as a :class:`LogFormat`: how its files are recognised (leading
magic bytes, or a ``sniff`` of the path and its first bytes), its reader and its writer, and
the :class:`~dynid.logs.ReaderOptions` fields its reader uses. :func:`dynid.logs.read_log`,
:func:`~dynid.logs.write_log` and :func:`~dynid.logs.detect_format` dispatch through the table.

* ``npz``: NPZ archives (:mod:`~dynid.logs.formats.npz`); writes ``.npz``; options: columns.
* ``rosbag1``, ``rosbag2``: ROS 1 bags and ROS 2 bags, sqlite3 or MCAP
  (:mod:`~dynid.logs.formats.rosbag`); write ``.bag`` and ``.mcap``; options: topic, joints,
  stamps, effort.
* ``rtde``: UR RTDE CSV records (:mod:`~dynid.logs.formats.rtde`); read only; options: effort,
  columns.
* ``csv``: CSV text in the log layout (:mod:`~dynid.logs.formats.csv`); writes ``.csv``;
  options: columns.

Adding a format: a module here that declares its ``LogFormat`` (reader, writer, detection),
and its line in :data:`FORMATS`. A module imports only light packages at its top; a package of
an optional extra (rosbags, the ``ros`` extra) is imported through
:func:`~dynid.logs.formats.base.import_extra` when a file is read or written, which names the
extra to install when it is missing.
"""

from __future__ import annotations

from pathlib import Path

from dynid.exceptions import LogFormatError
from dynid.logs.formats import csv, npz, rosbag, rtde
from dynid.logs.formats.base import HEAD_BYTES, LogFormat

__all__ = ["FORMATS", "LogFormat", "detect", "for_suffix", "get"]

#: Every log format, in the order detection tries them: first any whose magic bytes a file
#: starts with, then the sniffs in this order (the plain CSV, which takes any file, last).
FORMATS: tuple[LogFormat, ...] = (
    npz.NPZ,
    rosbag.ROS1,
    rosbag.ROS2,
    rtde.RTDE,
    csv.CSV,
)


def get(name: str) -> LogFormat:
    """The format called ``name``.

    Raises:
        LogFormatError: no format has that name.
    """
    for fmt in FORMATS:
        if fmt.name == name:
            return fmt
    names = ", ".join(f.name for f in FORMATS)
    raise LogFormatError(f"unknown log format {name!r}; formats: {names}")


def detect(path: Path) -> LogFormat:
    """The format of the file or directory ``path``, from its content (see :data:`FORMATS`).

    Raises:
        LogFormatError: a missing or unreadable path, or one that no format takes.
    """
    source = str(path)
    head = b""
    if not path.is_dir():
        try:
            with open(path, "rb") as fh:
                head = fh.read(HEAD_BYTES)
        except FileNotFoundError:
            raise LogFormatError(f"{source}: no such file", file=source) from None
        except OSError as err:
            raise LogFormatError(f"{source}: cannot read ({err.strerror})", file=source) from None
        for fmt in FORMATS:
            if any(head.startswith(m) for m in fmt.magic):
                return fmt
    for fmt in FORMATS:
        if fmt.sniff is not None and fmt.sniff(path, head):
            return fmt
    raise LogFormatError(f"{source}: not a log of any format dynid reads", file=source)


def for_suffix(path: Path) -> LogFormat:
    """The format :func:`dynid.logs.write_log` writes ``path`` in, by its suffix.

    Raises:
        LogFormatError: a suffix no format writes.
    """
    suffix = path.suffix.lower()
    for fmt in FORMATS:
        if fmt.write is not None and suffix in fmt.suffixes:
            return fmt
    known = [s for f in FORMATS if f.write is not None for s in f.suffixes]
    raise LogFormatError(
        f"{path}: unknown log format {suffix!r}; use {', '.join(known[:-1])} or {known[-1]}",
        file=str(path),
    )
