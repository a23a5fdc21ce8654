"""Derivative estimators: the paper's regressive differential filters and baselines.

All of them implement :class:`~dynid.filters.base.DerivativeFilter`: ``apply(x, axis=0)``
returns the derivatives 0..order of every channel in one array of shape ``(order + 1, *x.shape)``.

The names below are imported on first use (PEP 562), so that ``dynid.filters.spec`` (read by
``dynid identify --help``) does not load numpy and scipy.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from dynid.filters.base import DerivativeFilter
    from dynid.filters.baselines import ButterworthDifference, FiniteDifference, SavitzkyGolay
    from dynid.filters.regression import RegressionFilter
    from dynid.filters.spec import FILTER_SPEC_HELP, parse_filter
    from dynid.filters.windows import WINDOWS, window_weights

#: Exported name → the module that defines it.
_EXPORTS = {
    "FILTER_SPEC_HELP": "dynid.filters.spec",
    "WINDOWS": "dynid.filters.windows",
    "ButterworthDifference": "dynid.filters.baselines",
    "DerivativeFilter": "dynid.filters.base",
    "FiniteDifference": "dynid.filters.baselines",
    "RegressionFilter": "dynid.filters.regression",
    "SavitzkyGolay": "dynid.filters.baselines",
    "parse_filter": "dynid.filters.spec",
    "window_weights": "dynid.filters.windows",
}

__all__ = [
    "FILTER_SPEC_HELP",
    "WINDOWS",
    "ButterworthDifference",
    "DerivativeFilter",
    "FiniteDifference",
    "RegressionFilter",
    "SavitzkyGolay",
    "parse_filter",
    "window_weights",
]


def __getattr__(name: str) -> object:
    """Import an exported name on first use (PEP 562) and keep it in the module."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'dynid.filters' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
