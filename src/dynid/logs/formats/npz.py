"""NPZ logs: numpy archives, in one of two layouts.

* Matrix layout (what :func:`write_npz` writes): ``t`` (K,) [s], ``joint_names`` (n,) strings,
  ``q`` and ``tau`` (K, n) [rad], [N·m], optional ``dq``, ``ddq``, ``q_true``, ``tau_true`` and
  ``current`` (K, n) [A]; a log of motor currents may have ``current`` instead of ``tau``.
* Column layout: one 1-D array per CSV column (``t``, ``q_<joint>``, ``tau_<joint>``,
  ``i_<joint>``, ...), as ``np.savez(path, **columns)`` of a CSV would give; other names are
  read through a column mapping (:attr:`dynid.logs.ReaderOptions.columns`).

Archives are opened with ``allow_pickle=False``: object arrays are refused, never unpickled.
"""

from __future__ import annotations

import os
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from dynid._util.io import atomic_path
from dynid.exceptions import LogFormatError
from dynid.logs._checks import check_finite, check_increasing
from dynid.logs._columns import plan_columns
from dynid.logs.base import SIGNALS, Log, Signals
from dynid.logs.formats.base import LogFormat
from dynid.logs.options import ReaderOptions

__all__ = ["NPZ", "read_npz", "write_npz"]


def _numeric(name: str, arr: np.ndarray, source: str) -> np.ndarray:
    if arr.dtype.kind not in "biuf":
        raise LogFormatError(
            f"{source}: array {name} holds {arr.dtype} values, not numbers",
            file=source,
            column=name,
        )
    return arr.astype(float)


def _load(path: Path, source: str) -> dict[str, np.ndarray]:
    try:
        archive: np.lib.npyio.NpzFile | np.ndarray = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise LogFormatError(f"{source}: no such file", file=source) from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise LogFormatError(f"{source}: not a readable NPZ archive ({err})", file=source) from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise LogFormatError(
            f"{source}: a single .npy array, not an NPZ log archive (use np.savez with named "
            "arrays t, joint_names, q, tau)",
            file=source,
        )
    with archive:
        try:
            return {k: archive[k] for k in archive.files}
        except ValueError as err:
            raise LogFormatError(
                f"{source}: an array needs pickle, which dynid never loads ({err})", file=source
            ) from None
        except (OSError, EOFError, zipfile.BadZipFile) as err:
            raise LogFormatError(f"{source}: damaged NPZ archive ({err})", file=source) from None


def read_npz(path: str | os.PathLike[str], options: ReaderOptions | None = None) -> Log:
    """Read an NPZ log (either layout of the module docstring).

    Args:
        path: the archive. It is only read.
        options: its ``columns`` mapping, for column archives that name their arrays otherwise.

    Raises:
        LogFormatError: not an archive, missing or mis-shaped arrays, non-numeric arrays, NaN/Inf,
            time stamps that repeat or go back.
        JointMismatchError: duplicated joint names.
    """
    path = Path(path)
    source = str(path)
    arrays = _load(path, source)
    if not arrays:
        raise LogFormatError(f"{source}: empty NPZ archive (no arrays)", file=source)
    if "q" in arrays or "joint_names" in arrays:
        return _read_matrix(arrays, source)
    options = options or ReaderOptions()
    return _read_columns(arrays, source, options.columns, options.motion_only)


def _read_matrix(arrays: dict[str, np.ndarray], source: str) -> Log:
    required = ("t", "joint_names", "q", "tau" if "current" not in arrays else "current")
    for key in required:
        if key not in arrays:
            label = {"q": "positions", "tau": "torques (or 'current', motor currents [A])"}.get(
                key, "times" if key == "t" else "joint names"
            )
            raise LogFormatError(
                f"{source}: no array {key!r} ({label}); found: {', '.join(arrays)}",
                file=source,
                column=key,
            )
    names_arr = arrays["joint_names"]
    if names_arr.dtype.kind not in "US" or names_arr.ndim != 1:
        raise LogFormatError(
            f"{source}: joint_names must be a 1-D array of strings, not {names_arr.dtype} "
            f"{names_arr.shape}",
            file=source,
            column="joint_names",
        )
    names = tuple(n.decode() if isinstance(n, bytes) else str(n) for n in names_arr.tolist())
    t = _numeric("t", arrays["t"], source)
    if t.ndim != 1:
        raise LogFormatError(f"{source}: t must be 1-D, not {t.shape}", file=source, column="t")
    if t.size == 0:
        raise LogFormatError(f"{source}: no samples (t is empty)", file=source, column="t")
    fields: Signals = {}
    for key in SIGNALS:
        if key not in arrays:
            continue
        value = _numeric(key, arrays[key], source)
        if value.ndim == 1 and len(names) == 1:
            value = value[:, None]
        if value.shape != (t.size, len(names)):
            raise LogFormatError(
                f"{source}: array {key} has shape {value.shape}, expected {(t.size, len(names))} "
                "(samples x joints)",
                file=source,
                column=key,
            )
        check_finite(value, [f"{key}[{j}]" for j in names], source)
        fields[key] = value
    check_finite(t, ["t"], source)
    check_increasing(t, source)
    ignored = [k for k in arrays if k not in (*SIGNALS, "t", "joint_names")]
    meta = {"format": "npz", "ignored_columns": ignored, "notes": []}
    return Log(t=t, joint_names=names, source=source, meta=meta, **fields)


def _read_columns(
    arrays: dict[str, np.ndarray],
    source: str,
    columns: Mapping[str, str],
    motion_only: bool = False,
) -> Log:
    keys = list(arrays)
    plan = plan_columns(keys, source, columns, motion_only=motion_only)
    used = plan.used
    by_index: dict[int, np.ndarray] = {}
    size = None
    for c in used:
        value = _numeric(keys[c], arrays[keys[c]], source)
        if value.ndim != 1 or (size is not None and value.size != size):
            raise LogFormatError(
                f"{source}: array {keys[c]} has shape {value.shape}; every column array must be "
                f"1-D with the same length ({size if size is not None else 'K'})",
                file=source,
                column=keys[c],
            )
        size = value.size
        by_index[c] = value
    if not size:
        raise LogFormatError(f"{source}: no samples (arrays are empty)", file=source)
    values = np.column_stack([by_index[c] for c in used])
    check_finite(values, [plan.names[c] for c in used], source)
    t = by_index[plan.time]
    check_increasing(t, source, column=plan.names[plan.time])
    fields = {fld: np.column_stack([by_index[c] for c in idx]) for fld, idx in plan.fields.items()}
    meta = {"format": "npz", "ignored_columns": list(plan.ignored), "notes": list(plan.notes)}
    motion = "tau" not in fields and "current" not in fields
    return Log(t=t, joint_names=plan.joints, source=source, meta=meta, motion_only=motion, **fields)


def write_npz(log: Log, path: str | os.PathLike[str]) -> Path:
    """Write ``log`` as an NPZ archive (matrix layout), atomically.

    Returns:
        The path written.
    """
    path = Path(path)
    arrays = {name: getattr(log, name) for name in SIGNALS if getattr(log, name) is not None}
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez(tmp, t=log.t, joint_names=np.array(log.joint_names), **arrays)
    return path


NPZ = LogFormat(
    name="npz",
    description="NPZ archive",
    read=read_npz,
    write=write_npz,
    suffixes=(".npz",),
    # Zip archives, and single .npy arrays (refused by the reader with what to save instead).
    magic=(b"PK\x03\x04", b"PK\x05\x06", b"\x93NUMPY"),
    options=("columns",),
)
