"""Read and write logs by file suffix: ``.csv`` (DESIGN.md layout) and ``.npz``.

CSV layout: a header row; ``t`` [s]; for every joint ``q_<joint>`` [rad] and ``tau_<joint>`` [N·m];
optional ``dq_<joint>`` [rad/s] and ``ddq_<joint>`` [rad/s²] (ground truth in simulated logs)
and, in simulated logs, ``qtrue_<joint>`` and ``tautrue_<joint>`` (noise-free values). Other
columns are ignored.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from dynid._io import atomic_path
from dynid.exceptions import LogFormatError
from dynid.logs.base import Log

__all__ = ["read_log", "write_log"]

# Column prefix for each optional Log field in CSV files, in the order they are written.
CSV_PREFIXES = {
    "q": "q_",
    "tau": "tau_",
    "dq": "dq_",
    "ddq": "ddq_",
    "q_true": "qtrue_",
    "tau_true": "tautrue_",
}
_FIELDS = tuple(CSV_PREFIXES)


def write_log(log: Log, path: str | os.PathLike[str]) -> Path:
    """Write ``log`` to ``path`` (``.csv`` or ``.npz``), atomically.

    Returns:
        The path written.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".npz"):
        raise LogFormatError(
            f"{path}: unknown log format {suffix!r}; use .csv or .npz", file=str(path)
        )
    with atomic_path(path) as tmp:
        if suffix == ".csv":
            header = ["t"]
            blocks = [log.t[:, None]]
            for name, prefix in CSV_PREFIXES.items():
                value = getattr(log, name)
                if value is not None:
                    header += [prefix + j for j in log.joint_names]
                    blocks.append(value)
            np.savetxt(
                tmp,
                np.hstack(blocks),
                delimiter=",",
                header=",".join(header),
                comments="",
                fmt="%.17g",
            )
        else:
            arrays = {
                name: getattr(log, name) for name in _FIELDS if getattr(log, name) is not None
            }
            np.savez(tmp, t=log.t, joint_names=np.array(log.joint_names), **arrays)
    return path


def read_log(path: str | os.PathLike[str]) -> Log:
    """Read a log written by :func:`write_log` (``.csv`` or ``.npz``)."""
    from dynid.logs import readers

    return readers.read(path)
