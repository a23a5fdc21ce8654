"""Run numerical sections with single-threaded BLAS.

The identification's linear algebra is on tall, thin matrices (K·n × p, p ≤ a few hundred), which
multi-threaded OpenBLAS barely speeds up on an idle machine and slows down badly on a busy one: on
this project's 2-core machine with other jobs running, a UR5 identification took 38 s with
OpenBLAS's default threads and 5 s with one (QR, SVD and least squares spinning on contended cores).
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from typing import ParamSpec, TypeVar

from threadpoolctl import threadpool_limits

__all__ = ["serial_blas"]

_P = ParamSpec("_P")
_R = TypeVar("_R")
_state = threading.local()


def serial_blas(func: Callable[_P, _R]) -> Callable[_P, _R]:
    """Decorate ``func`` so that BLAS/LAPACK run on one thread while it runs (re-entrant)."""

    @functools.wraps(func)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        if getattr(_state, "depth", 0):
            return func(*args, **kwargs)
        _state.depth = 1
        try:
            with threadpool_limits(limits=1, user_api="blas"):
                return func(*args, **kwargs)
        finally:
            _state.depth = 0

    return wrapper
