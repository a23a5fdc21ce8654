"""What a log format declares (:class:`LogFormat`), and the import of its optional package."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from dynid.exceptions import MissingDependencyError
from dynid.logs.base import Log
from dynid.logs.options import ReaderOptions

__all__ = ["HEAD_BYTES", "LogFormat", "import_extra"]

#: Bytes of a file that detection reads: enough for magic numbers and a text header.
HEAD_BYTES = 65536

Reader = Callable[[Path, ReaderOptions], Log]
Writer = Callable[[Log, Path], Path]
Sniff = Callable[[Path, bytes], bool]


@dataclass(frozen=True)
class LogFormat:
    """One log format: how its files are recognised, read and written.

    Attributes:
        name: the format's name (``Log.meta["format"]``, :func:`dynid.logs.detect_format`).
        description: what it is, for messages (``"ROS 1 bag"``).
        read: ``read(path, options)`` → :class:`~dynid.logs.Log`.
        write: ``write(log, path)`` → the path written; ``None`` for a format dynid only reads.
        suffixes: the suffixes :func:`dynid.logs.write_log` chooses this format by (reading goes
            by content, whatever the suffix).
        magic: leading bytes of every file of this format.
        sniff: for a format without magic bytes: ``sniff(path, head)`` → whether ``path`` (a
            file whose first :data:`HEAD_BYTES` bytes are ``head``, or a directory, then
            ``head == b""``) is of this format.
        options: the :class:`~dynid.logs.ReaderOptions` fields its reader uses.
        extra: the ``pip install "dynid[extra]"`` its reader and writer need (None: none).
    """

    name: str
    description: str
    read: Reader
    write: Writer | None = None
    suffixes: tuple[str, ...] = ()
    magic: tuple[bytes, ...] = ()
    sniff: Sniff | None = None
    options: tuple[str, ...] = ()
    extra: str | None = None


def import_extra(module: str, extra: str, needs: str) -> ModuleType:
    """``module`` of an optional extra, imported; else a one-line error naming the extra.

    Args:
        module: the module (``"rosbags.highlevel"``).
        extra: the extra of ``pyproject.toml`` that installs it (``"ros"``).
        needs: what needs it, as the message begins (``"log.bag: ROS bags need rosbags"``).

    Raises:
        MissingDependencyError: ``needs: pip install "dynid[extra]"`` when it is not installed.
    """
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise MissingDependencyError(f'{needs}: pip install "dynid[{extra}]"') from err
