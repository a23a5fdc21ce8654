"""Runs of consecutive True values in a boolean array."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["true_runs"]


def true_runs(mask: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop indices of each run of True in ``mask`` (1-D).

    Run k covers ``mask[start[k]:stop[k]]``; ``stop[k]`` is the first False after it (the
    length of ``mask`` if it ends in the run).
    """
    edges = np.diff(np.concatenate(([0], np.asarray(mask, dtype=np.int8), [0])))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
