"""Checks of log values: what every reader checks, and the export mistakes prepare_logs refuses.

Readers check finite values and strictly increasing time stamps; they pass a ``where`` function
that turns a sample index into the words a user can find in the file ("line 12" for CSV, "sample
10" for NPZ, "message 10 (bag time 3.2 s)" for bags), so that every message names the file, the
place and what is wrong.

:func:`dynid.logs.prepare_logs` also refuses logs that cannot be what they claim, each with the
likely cause and what to do: time stamps in milliseconds (or a log far too slow for dynamics),
positions that never change or a robot that never moved, positions in degrees (when the URDF's
limits are known), torques that are all exactly zero, a torque channel stuck at one value while
its joint moves.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from dynid.exceptions import LogFormatError, SignalError
from dynid.logs.quality import STILL_RANGE

__all__ = [
    "MAX_PERIOD",
    "STILL_SECONDS",
    "check_degrees",
    "check_finite",
    "check_increasing",
    "check_motion",
    "check_time_unit",
    "check_torques",
    "peak_speed",
    "sample_label",
]

#: Logs at least this long [s] must move some joint by STILL_RANGE.
STILL_SECONDS = 1.0
#: The longest sampling period accepted [s]: slower logs cannot show a robot's dynamics, and a
#: median step this long is what time stamps in milliseconds (or µs, ns) look like.
MAX_PERIOD = 0.2
# Degrees: a joint beyond its limits by more than max(span, 2π) rad, or faster than 3x its
# velocity limit, contradicts radians; divided by 180/π every joint must fit within 5 % (+0.02
# rad) of its span and 1.5x its velocity limit.
_RAD_SPEED = 3.0
_DEG_SPEED = 1.5
# Speeds are secant slopes over this baseline [s] (at least one step): noise-robust.
_SPEED_BASELINE = 0.05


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


def check_time_unit(t: np.ndarray, source: str, column: str = "t") -> None:
    """Raise if the median step of stamps ``t`` exceeds :data:`MAX_PERIOD` (0.2 s).

    Raises:
        LogFormatError: a median step that long: stamps in ms (µs, ns), or a log too slow.
    """
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return
    step = float(np.median(np.diff(t)))
    if step > MAX_PERIOD:
        raise LogFormatError(
            f"{source}: column {column}: samples are {step:.4g} s apart (median step), far too "
            f"slow for dynamics (at most {MAX_PERIOD:g} s): if the time stamps are in "
            "milliseconds (or µs, ns), convert them to seconds",
            file=source,
            column=column,
        )


def check_motion(
    q: np.ndarray, joint_names: Sequence[str], source: str, duration: float = np.inf
) -> None:
    """Raise unless some joint of positions ``q`` (K, n) [rad] moves by :data:`STILL_RANGE`.

    A log shorter than :data:`STILL_SECONDS` may be too short to move that far: it is left to the
    checks of length (the filter's window), whose message says what to do.

    Raises:
        SignalError: positions that never change (all stale), or a robot that never moved.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[0] < 2:
        return
    span = np.ptp(q, axis=0)
    if not np.any(span > 0):
        raise SignalError(
            f"{source}: the positions never change ({q.shape[0]} samples all equal to the first: "
            "a driver publishing a stale state, or the wrong columns); log the measured joint "
            "positions while the robot moves",
            file=source,
        )
    if duration >= STILL_SECONDS and np.all(span < STILL_RANGE):
        j = int(np.argmax(span))
        raise SignalError(
            f"{source}: the robot never moved: every joint spans less than {STILL_RANGE:g} rad "
            f"(most: {joint_names[j]}, {span[j]:.3g} rad), so the log holds no dynamics; record "
            "an excitation trajectory (dynid excite)",
            file=source,
            joint=joint_names[j],
        )


def check_torques(q: np.ndarray, tau: np.ndarray, joint_names: Sequence[str], source: str) -> None:
    """Raise on torques ``tau`` (K, n) [N·m] that cannot be measurements.

    Raises:
        SignalError: every torque exactly 0, or a joint that moves (by :data:`STILL_RANGE`)
            while its torque stays at one value.
    """
    q = np.asarray(q, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if not np.any(tau):
        raise SignalError(
            f"{source}: every torque is exactly 0 (a driver publishing effort 0, or torques not "
            "recorded); log the measured joint torques (or motor currents times drive gains)",
            file=source,
        )
    stuck = (np.ptp(tau, axis=0) == 0) & (np.ptp(q, axis=0) >= STILL_RANGE)
    if stuck.any():
        j = int(np.argmax(stuck))
        name = joint_names[j]
        raise SignalError(
            f"{source}: joint {name}: the torque stays at {tau[0, j]:.6g} N·m while the joint "
            f"moves {np.ptp(q[:, j]):.3g} rad (a channel not recorded, or a driver that does not "
            f"publish it); check column tau_{name}",
            file=source,
            column=f"tau_{name}",
            joint=name,
        )


def _finite_limit(x: np.ndarray | None, n: int) -> np.ndarray:
    if x is None:
        return np.full(n, np.nan)
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.size != n:
        return np.full(n, np.nan)
    return np.where(np.isfinite(x) & (np.abs(x) < 1e6), x, np.nan)


def peak_speed(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """99th percentile of each joint's speed [rad/s], from secants over ~50 ms (noise-robust)."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.size < 2:
        return np.zeros(q.shape[1])
    m = int(min(max(np.ceil(_SPEED_BASELINE / np.median(np.diff(t))), 1), t.size - 1))
    v = np.abs(q[m:] - q[:-m]) / (t[m:] - t[:-m])[:, None]
    return np.percentile(v, 99, axis=0)


def check_degrees(
    t: np.ndarray,
    q: np.ndarray,
    joint_names: Sequence[str],
    source: str,
    *,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
    velocity_limit: np.ndarray | None = None,
) -> None:
    """Raise if positions ``q`` (K, n) at stamps ``t`` [s] look like degrees, not radians.

    Only joints with finite limits take part. Degrees when some joint lies beyond its position
    limits by more than max(span, 2π) rad or moves faster than 3x its velocity limit, and every
    joint, divided by 180/π, fits its limits (within 5 % of the span + 0.02 rad, 1.5x the
    velocity limit).

    Raises:
        LogFormatError: naming the joint that contradicts radians most plainly.
    """
    q = np.asarray(q, dtype=float)
    n = q.shape[1]
    lo, hi = _finite_limit(lower, n), _finite_limit(upper, n)
    vmax = _finite_limit(velocity_limit, n)
    vmax = np.where(vmax > 0, vmax, np.nan)
    if np.all(np.isnan(lo) | np.isnan(hi)) and np.all(np.isnan(vmax)):
        return
    qmin, qmax = q.min(axis=0), q.max(axis=0)
    speed = peak_speed(t, q)
    span = hi - lo
    with np.errstate(invalid="ignore"):
        beyond = np.maximum(lo - qmin, qmax - hi)
        far = beyond > np.maximum(span, 2 * np.pi)
        fast = speed > _RAD_SPEED * vmax
        k = np.pi / 180
        margin = 0.05 * span + 0.02
        fits_pos = (qmin * k >= lo - margin) & (qmax * k <= hi + margin)
        fits_vel = speed * k <= _DEG_SPEED * vmax
    fits_pos |= np.isnan(lo) | np.isnan(hi)
    fits_vel |= np.isnan(vmax)
    if not (np.any(far | fast) and np.all(fits_pos & fits_vel)):
        return
    j = int(np.argmax(far | fast))
    name = joint_names[j]
    if far[j]:
        what = (
            f"spans {qmin[j]:.4g} to {qmax[j]:.4g}, beyond its limits {lo[j]:.3g} to {hi[j]:.3g} "
            "rad"
        )
    else:
        what = f"moves at up to {speed[j]:.4g} rad/s, its limit being {vmax[j]:.3g} rad/s"
    raise LogFormatError(
        f"{source}: joint {name}: positions look like degrees, not radians (it {what}; divided "
        "by 180/π every joint fits the URDF's limits); convert the q_ columns to radians",
        file=source,
        column=f"q_{name}",
        joint=name,
    )
