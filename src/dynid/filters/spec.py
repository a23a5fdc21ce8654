"""Derivative estimators from short text specifications (the CLI's ``--filter``).

Grammar: ``harris:M:n``, ``rectangular:M:n`` (or any window name of :mod:`dynid.filters.windows`,
M = half-width [samples], n = order), ``savgol:M:n``, ``butterworth:HZ`` (cut-off [Hz]) and
``finite``. ``auto`` is handled by the identification engine, not here.
"""

from __future__ import annotations

from dynid.exceptions import FilterConfigError
from dynid.filters.base import DerivativeFilter
from dynid.filters.baselines import ButterworthDifference, FiniteDifference, SavitzkyGolay
from dynid.filters.regression import RegressionFilter
from dynid.filters.windows import WINDOWS

__all__ = ["AUTO", "FILTER_SPEC_HELP", "is_auto", "parse_filter"]

FILTER_SPEC_HELP = (
    "auto | harris:M:n | rectangular:M:n | <window>:M:n | savgol:M:n | butterworth:HZ | finite"
)


#: The spec of the automatic filter choice (resolved by the identification engine).
AUTO = "auto"


def is_auto(spec: str) -> bool:
    """Whether ``spec`` asks for the automatic filter choice (any case, blanks around)."""
    return spec.strip().lower() == AUTO


def _ints(spec: str, parts: list[str], count: int) -> list[int]:
    if len(parts) != count:
        raise FilterConfigError(f"filter {spec!r}: expected {FILTER_SPEC_HELP}")
    try:
        return [int(p) for p in parts]
    except ValueError:
        raise FilterConfigError(
            f"filter {spec!r}: half-width and order must be integers ({FILTER_SPEC_HELP})"
        ) from None


def parse_filter(spec: str, *, dt: float = 1.0) -> DerivativeFilter:
    """Build the derivative filter described by ``spec`` at sampling period ``dt`` [s].

    Raises:
        FilterConfigError: an unknown kind or malformed numbers (the message lists the grammar).
    """
    text = spec.strip().lower()
    kind, *parts = text.split(":")
    if kind in ("finite", "finite-difference", "fd") and not parts:
        return FiniteDifference(2, dt)
    if kind in ("savgol", "savitzky-golay"):
        m, n = _ints(spec, parts, 2)
        return SavitzkyGolay(m, n, dt)
    if kind in ("butterworth", "butter"):
        if len(parts) != 1:
            raise FilterConfigError(f"filter {spec!r}: expected butterworth:HZ")
        try:
            hz = float(parts[0])
        except ValueError:
            raise FilterConfigError(f"filter {spec!r}: cut-off must be a number of Hz") from None
        return ButterworthDifference(hz, dt)
    if kind in WINDOWS:
        m, n = _ints(spec, parts, 2)
        return RegressionFilter(m, n, window=kind, dt=dt)
    if kind == AUTO:
        raise FilterConfigError(
            "filter 'auto' is the identification's automatic choice, not a filter of its own"
        )
    raise FilterConfigError(f"unknown filter {spec!r}; expected {FILTER_SPEC_HELP}")
