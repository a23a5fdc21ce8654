"""Derivative estimators: the paper's regressive differential filters and baselines.

All of them implement :class:`~dynid.filters.base.DerivativeFilter`: ``apply(x, axis=0)``
returns the derivatives 0..order of every channel in one array of shape ``(order + 1, *x.shape)``.
"""

from dynid.filters.base import DerivativeFilter
from dynid.filters.baselines import ButterworthDifference, FiniteDifference, SavitzkyGolay
from dynid.filters.regression import RegressionFilter
from dynid.filters.spec import FILTER_SPEC_HELP, parse_filter
from dynid.filters.windows import WINDOWS, window_weights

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
