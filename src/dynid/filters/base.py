"""The interface every derivative filter of dynid implements, and its input checks.

An estimator turns uniformly sampled signals into estimates of their derivatives 0..order. The
identification engine only uses this interface, so the regressive filters of the paper and the
baselines (finite differences, Savitzky–Golay, Butterworth + central differences) are
interchangeable.
"""

from __future__ import annotations

import abc
import math
import numbers
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from dynid.exceptions import FilterConfigError, SignalError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["DerivativeFilter", "check_dt", "check_order"]

_E = TypeVar("_E", bound="DerivativeFilter")


def check_order(order: int, *, name: str = "order", minimum: int = 0) -> int:
    """Return ``order`` as an int; raise :class:`FilterConfigError` unless an int >= minimum."""
    if isinstance(order, bool) or not isinstance(order, numbers.Integral):
        raise FilterConfigError(f"{name} must be an integer >= {minimum}, got {order!r}")
    if int(order) < minimum:
        raise FilterConfigError(f"{name} must be an integer >= {minimum}, got {order}")
    return int(order)


def check_dt(dt: float) -> float:
    """Return the sampling period ``dt`` [s] as a float, or raise if it is not finite and > 0."""
    try:
        value = float(dt)
    except (TypeError, ValueError) as err:
        raise FilterConfigError(f"dt must be a positive number of seconds, got {dt!r}") from err
    if not math.isfinite(value) or value <= 0.0:
        raise FilterConfigError(f"dt must be a positive, finite number of seconds, got {dt!r}")
    return value


class DerivativeFilter(abc.ABC):
    """Estimates the derivatives 0..order of uniformly sampled signals.

    Subclasses set :attr:`order`, :attr:`dt` and :attr:`edge_samples` and implement
    :attr:`name`, :meth:`with_dt` and :meth:`_apply_rows`; :meth:`apply` checks the input, lays
    the channels out as rows and restores the caller's layout.

    Attributes:
        order: highest derivative returned.
        dt: sampling period Δ [s].
        edge_samples: samples at each end of a signal whose estimate is degraded (one-sided fits,
            filter transients); the engine may drop them.
    """

    order: int
    dt: float
    edge_samples: int

    @property
    @abc.abstractmethod
    def name(self) -> str:
        """Short label, e.g. ``"regressive-harris(M=80,n=4)"``."""

    @property
    def spec(self) -> str | None:
        """The spec :func:`dynid.filters.spec.parse_filter` builds this filter from, if any."""
        return None

    @property
    def min_samples(self) -> int:
        """Fewest samples a signal must have along the filtered axis."""
        return self.order + 1

    @abc.abstractmethod
    def with_dt(self: _E, dt: float) -> _E:
        """A copy of this estimator with another sampling period ``dt`` [s]."""

    def describe(self) -> dict[str, Any]:
        """JSON-able description: type, name, order, dt [s], edge_samples and the settings."""
        return {
            "type": type(self).__name__,
            "name": self.name,
            "order": self.order,
            "dt": self.dt,
            "edge_samples": self.edge_samples,
            "spec": self.spec,
        }

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name}, dt={self.dt:g} s>"

    def apply(self, x: ArrayLike, axis: int = 0) -> np.ndarray:
        """Estimate the derivatives 0..order of ``x`` along ``axis``.

        Args:
            x: real samples, any shape; the samples of one signal run along ``axis`` with the
                sampling period :attr:`dt`, the other axes are independent channels (e.g. a
                K × n joint matrix with ``axis=0``).
            axis: the time axis of ``x``.

        Returns:
            Array of shape ``(order + 1, *x.shape)``, float64: index i holds the estimate of the
            i-th derivative in physical units ([x]/s^i), as long as the input. Index 0 is the
            smoothed signal (identity for pure finite differences).

        Raises:
            FilterConfigError: ``axis`` out of range.
            SignalError: non-real or non-finite values (the message names the first bad sample
                and its channel), or fewer samples than :attr:`min_samples`.
        """
        arr, axis = self._check_signal(x, axis)
        moved = np.moveaxis(arr, axis, -1)
        n_samples = moved.shape[-1]
        # Channels × samples, a view where possible (strided rows are fine for every estimator).
        rows = moved.reshape(-1, n_samples)
        result = np.empty((self.order + 1, *arr.shape))
        # Write straight into the caller's layout when the channel axes merge into one strided
        # axis (always for 1-D and 2-D input): no transposed copy of the output.
        target = np.moveaxis(result, axis + 1, -1)
        flat = target.reshape(self.order + 1, rows.shape[0], n_samples)
        if np.may_share_memory(flat, result):
            self._apply_rows(rows, flat)
        else:
            self._apply_rows(rows, flat)
            target[...] = flat.reshape(target.shape)
        return result

    @abc.abstractmethod
    def _apply_rows(self, rows: np.ndarray, out: np.ndarray) -> None:
        """Filter float64 ``rows`` (C × N, any strides) into ``out`` (order + 1, C, N), a view."""

    def _check_signal(self, x: ArrayLike, axis: int) -> tuple[np.ndarray, int]:
        if np.iscomplexobj(x):
            raise SignalError("signal is complex; pass real samples (filter .real and .imag apart)")
        try:
            arr = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError) as err:
            raise SignalError(f"signal must be an array of real numbers: {err}") from err
        if arr.ndim == 0:
            raise SignalError("signal is a scalar; pass an array of samples")
        if isinstance(axis, bool) or not isinstance(axis, numbers.Integral):
            raise FilterConfigError(f"axis must be an integer, got {axis!r}")
        if not -arr.ndim <= int(axis) < arr.ndim:
            raise FilterConfigError(
                f"axis {axis} is out of range for a signal with {arr.ndim} dimension(s) "
                f"(shape {arr.shape})"
            )
        axis = int(axis) % arr.ndim
        n_samples = arr.shape[axis]
        if n_samples < self.min_samples:
            raise SignalError(
                f"signal has {n_samples} sample(s) along axis {axis}; {self.name} needs at least "
                f"{self.min_samples}",
                row=n_samples,
            )
        finite = np.isfinite(arr)
        if not finite.all():
            by_sample = np.moveaxis(finite, axis, 0).reshape(n_samples, -1)
            sample = int(np.flatnonzero(~by_sample.all(axis=1))[0])
            flat_channel = int(np.flatnonzero(~by_sample[sample])[0])
            channel_shape = arr.shape[:axis] + arr.shape[axis + 1 :]
            channel_idx = tuple(int(i) for i in np.unravel_index(flat_channel, channel_shape))
            value = np.moveaxis(arr, axis, 0)[(sample, *channel_idx)]
            channel: int | str | None
            if not channel_idx:
                channel, where = None, ""
            elif len(channel_idx) == 1:
                channel, where = channel_idx[0], f" of channel {channel_idx[0]}"
            else:
                channel, where = str(channel_idx), f" of channel {channel_idx}"
            raise SignalError(
                f"signal has a non-finite value ({value}) at sample {sample}{where}; remove or "
                "interpolate the bad samples before filtering",
                row=sample,
                column=channel,
            )
        return arr, axis
