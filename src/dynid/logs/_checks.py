"""Checks shared by every log reader: finite values and strictly increasing time stamps.

Readers pass a ``where`` function that turns a sample index into the words a user can find in the
file ("line 12" for CSV, "sample 10" for NPZ, "message 10 (bag time 3.2 s)" for bags), so that every
message names the file, the place and what is wrong.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from dynid.exceptions import LogFormatError

__all__ = ["check_finite", "check_increasing", "sample_label"]


def sample_label(k: int) -> str:
    """Default place label: the 0-based sample index."""
    return f"sample {k}"


def check_finite(
    values: np.ndarray,
    columns: Sequence[str],
    source: str,
    where: Callable[[int], str] = sample_label,
) -> None:
    """Raise if ``values`` (K, c) holds a NaN or an infinity; name its row and column.

    Args:
        values: samples, one column per name in ``columns``.
        columns: column names used in the message.
        source: the file, for the message.
        where: sample index → place in the file.

    Raises:
        LogFormatError: at the first non-finite value (in file order).
    """
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    bad = ~np.isfinite(values)
    if not bad.any():
        return
    row = int(np.argmax(bad.any(axis=1)))
    col = int(np.argmax(bad[row]))
    value = values[row, col]
    kind = "NaN" if np.isnan(value) else ("+Inf" if value > 0 else "-Inf")
    raise LogFormatError(
        f"{source}: {where(row)}, column {columns[col]}: {kind} (every value must be a finite "
        "number; remove or repair that sample)",
        file=source,
        column=columns[col],
        row=row,
    )


def check_increasing(
    t: np.ndarray, source: str, where: Callable[[int], str] = sample_label, column: str = "t"
) -> None:
    """Raise unless the time stamps ``t`` [s] are strictly increasing.

    Raises:
        LogFormatError: naming the first sample whose stamp repeats or goes back in time.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return
    step = np.diff(t)
    bad = step <= 0
    if not bad.any():
        return
    k = int(np.argmax(bad)) + 1
    if step[k - 1] == 0:
        what = f"time stamp {t[k]:.9g} s repeats the previous sample's (duplicated sample?)"
    else:
        what = f"time goes backwards, from {t[k - 1]:.9g} s to {t[k]:.9g} s"
    raise LogFormatError(
        f"{source}: {where(k)}, column {column}: {what}; time stamps must increase strictly",
        file=source,
        column=column,
        row=k,
    )
