r"""Fast ``'%.17g'`` text of float arrays, vectorised with numpy (the CSV writer's number format).

Python formats a double with 17 significant digits in about 1 µs; a simulated log of 20 s holds
half a million numbers. Here the 17 digits of every value come from numpy arithmetic instead:

1. :math:`E = \lfloor\log_{10}|x|\rfloor` (corrected by one where the logarithm rounds across a
   power of ten), so that :math:`y = |x|\cdot 10^{16-E} \in [10^{16}, 10^{17})`;
2. :math:`y` in double-double arithmetic: :math:`10^{16-E}` as a sum of two doubles (a table
   built with exact integer arithmetic), the product by Dekker's error-free two-product (Veltkamp
   splitting; no fused multiply-add needed), so that :math:`y = p + t` with an error of a few 1e-15;
3. :math:`D = p + \mathrm{rint}(t)` (p is an even integer, as every double above 2⁵³, so
   rounding half to even on t is rounding half to even on y): the 17 digits of ``'%.17g'``,
   kept as two exact doubles of 9 and 8 digits, split into groups of 4 digits whose ASCII text
   comes from a table;
4. the text laid out as ``%g`` does (fixed notation for :math:`-4 \le E < 17`, else exponential,
   trailing zeros dropped) in 40 bytes per value, five uint64 lanes built with integer masks and
   shifts, and the unused bytes removed (a boolean mask).

Blocks of rows are formatted in up to four threads (numpy releases the GIL in the array
operations). On this project's 2-core machine a 20 s simulated log (500 000 values) takes
0.13 s, against 0.23 s in one thread and about 0.55 s with ``numpy.savetxt`` (Python's
formatting per value).

**Exactness.** ``D`` is the correctly rounded 17-digit decimal (the text equals Python's
``'%.17g' % x``) unless the exact :math:`y` lies within a few 1e-15 of a half-integer that is not a
tie; the exact ties (possible only when :math:`10^{16-E}` is an exact double) are rounded exactly,
as the product error is then exact. Either way the text reads back as ``x``: the 17-digit grid
spacing :math:`10^{E-16}` is at most 0.9 ulp(x), so the error stays below 0.46 ulp, inside the
half-ulp that any correctly rounded parser (Python's ``float``, numpy's ``loadtxt``) maps back to
``x``. Values outside [1e-200, 1e200] in magnitude (the double-double table's range), NaN and
infinities are formatted by Python.
"""

from __future__ import annotations

import os
import sys
from functools import lru_cache

import numpy as np

__all__ = ["format_rows"]

_SPLIT = 134217729.0  # 2**27 + 1 (Veltkamp)
_K_MIN, _K_MAX = -190, 220  # exponents 16 - E of the power-of-ten table, E in [-204, 206]
_FAST_MIN, _FAST_MAX = 1e-200, 1e200
_CHUNK = 1 << 15  # values formatted at a time (the work arrays stay in cache)
_MAX_THREADS = 4  # threads formatting chunks (the GIL-held part limits what more would give)

# One value's text is 40 bytes, 5 little-endian uint64 lanes (byte 0 = lowest), where 0 bytes
# are no character and are removed at the end:
#   lane 0: the sign, then "0." and up to 3 zeros (-4 <= E < 0);
#   lanes 1-3, the digit block: bytes 0-2 unused, digit i at byte 3 + i, the decimal point
#   inserted by shifting the digits after it by one byte;
#   lane 4: "e", the exponent's sign and 2 or 3 digits (exponential notation), the separator.
_LEAD = 3  # byte of the first digit in the block
_NUMBERS = np.arange(10_000)
# "0000".."9999" as 4 ASCII bytes in one uint32 (one gather gives 4 digits); the leading digit
# (1-9, or 0 for a zero value) alone in the last byte of its uint32.
_QUADS = (
    (_NUMBERS[:, None] // np.array([1000, 100, 10, 1]) % 10 + ord("0")).astype(np.uint8).view("<u4")
).ravel()
_FIRST = (np.arange(10, dtype=np.uint32) + ord("0")) << 24
# Trailing decimal zeros of 0..9999 written with 4 digits (4 for 0).
_TRAILING = sum((_NUMBERS % 10**k == 0).astype(np.int8) for k in range(1, 5))
_MINUS = np.uint64(ord("-"))
_SEP_SHIFT = np.uint64(40)  # the separator: byte 5 of lane 4
_EXP_OFFSET = 400  # exponents -400..400 in the table of exponent texts


def _lane(text: str) -> int:
    return int.from_bytes(text.encode("ascii").ljust(8, b"\0"), "little")


# Lane 0 for -E = 0..4: nothing, or "0." and -E - 1 zeros (after the sign byte).
_PREFIXES = np.array([0] + [_lane("\0" + "0." + "0" * k) for k in range(4)], dtype="<u8")
# Lane 4 of exponential notation for E = -400..400: "e-05", "e+100", ... as %g writes them.
_EXPONENTS = np.array(
    [_lane(f"e{e:+03d}") for e in range(-_EXP_OFFSET, _EXP_OFFSET + 1)], dtype="<u8"
)


def _byte_masks() -> tuple[np.ndarray, np.ndarray]:
    """Per byte count k = 0..24 of the block: the lanes keeping bytes < k; "." at byte k."""
    k = np.arange(25)[:, None]
    byte = np.arange(24)
    keep = np.where(byte < k, 0xFF, 0).astype(np.uint8)
    dot = np.where(byte == k, ord("."), 0).astype(np.uint8)
    return keep.view("<u8").T.copy(), dot.view("<u8").T.copy()


_KEEP, _DOT = _byte_masks()  # (3 lanes, 25)


@lru_cache(maxsize=1)
def _powers_of_ten() -> tuple[np.ndarray, np.ndarray]:
    """10^k = hi + lo for k in [_K_MIN, _K_MAX]: hi the nearest double, lo its rounding error.

    Exact integer arithmetic: Python's ``int / int`` and ``float(int)`` round correctly, and
    hi = a / b exactly (``as_integer_ratio``), so lo = 10^k − a/b is one correctly rounded
    quotient of integers.
    """
    hi, lo = [], []
    for k in range(_K_MIN, _K_MAX + 1):
        num, den = (10**k, 1) if k >= 0 else (1, 10**-k)
        h = num / den
        a, b = h.as_integer_ratio()
        hi.append(h)
        lo.append((num * b - a * den) / (den * b))
    return np.array(hi), np.array(lo)


def _split(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Veltkamp split: v = big + small, each with at most 26 significant bits."""
    c = _SPLIT * v
    big = c - (c - v)
    return big, v - big


def _scaled(a: np.ndarray, exp10: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The scaled value y = a·10^(16 - exp10) as p + t (p rounded, t the rest, a few 1e-15 off)."""
    hi, lo = _powers_of_ten()
    k = 16 - _K_MIN - exp10
    ph, pl = hi[k], lo[k]
    p = a * ph
    ab, as_ = _split(a)
    pb, ps = _split(ph)
    err = ((ab * pb - p) + ab * ps + as_ * pb) + as_ * ps  # exact: a·ph = p + err (Dekker)
    return p, err + a * pl


def _digits(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 17 digits D = high·10^8 + low and the decimal exponent E: a ≈ D·10^(E-16).

    For 1e-200 ≤ a ≤ 1e200; high (9 digits) and low (8 digits) are integer-valued doubles.
    """
    exp10 = np.floor(np.log10(a)).astype(np.int64)
    p, t = _scaled(a, exp10)
    for _ in range(3):
        # y must round to 17 digits at this exponent. Just below 1e16 (within 0.05) and just
        # below 1e17 (within 0.25) both exponents give the same text; the margins keep a y
        # within rounding error of a threshold from switching back and forth.
        low = (p - 1e16) + t < -0.05
        high = (p - 1e17) + t >= -0.25
        redo = np.flatnonzero(low | high)
        if not redo.size:
            break
        exp10[redo] += np.where(high[redo], 1, -1)
        p[redo], t[redo] = _scaled(a[redo], exp10[redo])
    else:  # pragma: no cover - log10 is never off by more than one
        raise AssertionError("decimal exponent did not settle")
    # D = p + rint(t) exceeds 2**53: keep it as high·1e8 + low, both exact doubles (p and
    # high·1e8 are integers with at most 53 significant bits, their difference is exact).
    high = np.floor(p / 1e8)
    low = (p - high * 1e8) + np.rint(t)
    under = low < 0
    high -= under
    low += under * 1e8
    over = low >= 1e8
    high += over
    low -= over * 1e8
    carry = high >= 1e9  # D rounded up to 1e17: 1.0000000000000000e(E + 1)
    high[carry] = 1e8
    exp10[carry] += 1
    return high, low, exp10


def format_rows(values: np.ndarray, delimiter: str = ",") -> bytes:
    """Rows of a 2-D float array as text, as ``numpy.savetxt(..., fmt="%.17g")`` writes them.

    ``'%.17g'`` per value, ``delimiter`` between the values of a row, a newline after each row.

    Args:
        values: (rows, columns) array of floats.
        delimiter: one ASCII character between the values of a row.

    Returns:
        The ASCII text, encoded.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2:
        raise ValueError(f"values must be 2-D, got shape {values.shape}")
    rows, cols = values.shape
    if values.size == 0:
        return b"\n" * rows if cols == 0 else b""
    if sys.byteorder != "little":  # pragma: no cover - the digit block assumes little-endian lanes
        line = delimiter.join(["%.17g"] * cols) + "\n"
        return "".join(line % tuple(r) for r in values.tolist()).encode("ascii")
    sep = np.full(cols, ord(delimiter), dtype=np.uint8)
    sep[-1] = ord("\n")
    step = max(1, _CHUNK // cols)
    starts = range(0, rows, step)

    def chunk(a: int) -> bytes:
        return _format_flat(values[a : a + step].ravel(), np.tile(sep, min(step, rows - a)))

    # numpy releases the GIL in the chunk's array operations: chunks format in parallel threads.
    workers = min(_MAX_THREADS, os.cpu_count() or 1, len(starts))
    if workers < 2:
        return b"".join(map(chunk, starts))
    # Imported here: concurrent.futures brings logging (~15 ms), which reading a CSV never needs.
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(workers, thread_name_prefix="dynid-format") as pool:
        return b"".join(pool.map(chunk, starts))


def _format_flat(x: np.ndarray, sep: np.ndarray) -> bytes:
    """``'%.17g'`` of every value of ``x``, each followed by its byte of ``sep``."""
    n = x.size
    a = np.abs(x)
    zero = a == 0
    fast = (a >= _FAST_MIN) & (a <= _FAST_MAX)
    if fast.all():
        high, low, exp10 = _digits(a)
    else:
        high, low = np.zeros(n), np.zeros(n)
        exp10 = np.zeros(n, dtype=np.int64)
        high[fast], low[fast], exp10[fast] = _digits(a[fast])
    # The 17 digits as 1 + 4 groups of 4, most significant first (exact float division: the
    # quotients are integers or at least 1e-4 away from one).
    lead = np.floor(high / 1e8)
    high -= lead * 1e8
    g1, g3 = np.floor(high / 1e4), np.floor(low / 1e4)
    groups = tuple(g.astype(np.int32) for g in (g1, high - g1 * 1e4, g3, low - g3 * 1e4))
    # Significant digits: up to the last non-zero one (at least one, for zero).
    nsig = 17 - _trailing_zeros(groups)
    nsig[zero] = 1
    fixed = (exp10 >= 0) & (exp10 < 17)
    small = (exp10 < 0) & (exp10 >= -4)
    expo = ~(fixed | small)
    # Digits written: in fixed notation the integer part is always written in full.
    shown = np.where(fixed, np.maximum(nsig, exp10 + 1), nsig)
    # The digit block as three little-endian uint64 lanes, digits from the fourth byte on.
    quads = [_FIRST[lead.astype(np.int32)], *(_QUADS[g] for g in groups)]
    lanes = [
        quads[0].astype(np.uint64) | (quads[1].astype(np.uint64) << np.uint64(32)),
        quads[2].astype(np.uint64) | (quads[3].astype(np.uint64) << np.uint64(32)),
        quads[4].astype(np.uint64),
    ]
    keep = [table[_LEAD + shown] for table in _KEEP]
    # The decimal point goes before digit `point`: after digit E (fixed) or after the first
    # digit (exponential), when digits follow it; the digits from there on move one byte up.
    point = np.where(fixed, exp10 + 1, 1)
    has_point = (fixed & (nsig > exp10 + 1)) | (expo & (nsig > 1))
    at = np.where(has_point, _LEAD + point, 24)
    before = [table[at] for table in _KEEP]
    dot = [table[at] for table in _DOT]
    kept = [lane & mask for lane, mask in zip(lanes, keep, strict=True)]
    low_part = [lane & mask for lane, mask in zip(kept, before, strict=True)]
    high_part = [lane & ~mask for lane, mask in zip(kept, before, strict=True)]
    eight, carry = np.uint64(8), np.uint64(56)
    out = np.empty((n, 5), dtype="<u8")
    out[:, 0] = _PREFIXES[np.where(small, -exp10, 0)] | (np.signbit(x) * _MINUS)
    out[:, 1] = low_part[0] | (high_part[0] << eight) | dot[0]
    out[:, 2] = low_part[1] | (high_part[1] << eight) | (high_part[0] >> carry) | dot[1]
    out[:, 3] = low_part[2] | (high_part[2] << eight) | (high_part[1] >> carry) | dot[2]
    exponent = _EXPONENTS[np.clip(exp10, -_EXP_OFFSET, _EXP_OFFSET) + _EXP_OFFSET]
    out[:, 4] = (expo * exponent) | (sep.astype("<u8") << _SEP_SHIFT)
    # NaN, infinities, and magnitudes outside the table: Python's own formatting.
    text_bytes = out.view(np.uint8)
    for i in np.flatnonzero(~(fast | zero)):
        text = f"{x[i]:.17g}".encode("ascii")
        text_bytes[i, :37] = 0
        text_bytes[i, : len(text)] = np.frombuffer(text, dtype=np.uint8)
    # The unused bytes removed with a mask (numpy, without the GIL; bytes.translate holds it).
    flat = text_bytes.reshape(-1)
    return flat[flat != 0].tobytes()


def _trailing_zeros(groups: tuple[np.ndarray, ...]) -> np.ndarray:
    """Trailing decimal zeros of four 4-digit groups (most significant first; 16 if all zero)."""
    _, g2, g3, g4 = groups
    t1, t2, t3, t4 = (_TRAILING[g] for g in groups)
    return t4 + (g4 == 0) * (t3 + (g3 == 0) * (t2 + (g2 == 0) * t1))
