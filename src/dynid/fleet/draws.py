"""What one Monte Carlo draw produces, and what a Monte Carlo case must provide.

A *case* (:class:`MonteCarloCase`) is a robot, a way of simulating it and a measure of how wrong
an identification is: the paper's arm4 (:mod:`dynid.fleet.paper_case`: max relative error of the
masses and lengths) or any robot (:mod:`dynid.fleet.robot_case`: relative error of the torques
predicted on a held-out motion). The runner (:mod:`dynid.fleet.montecarlo`) knows only this
interface: it makes the case's shared data once, runs :meth:`MonteCarloCase.draw` for every draw
on Dask, and summarises the rows.

A method is one of the paper's (:data:`dynid.paper.run.METHODS`, with that excitation's settings) or
any filter spec of ``dynid identify --filter`` (:data:`dynid.filters.spec.FILTER_SPEC_HELP`).
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, TypeVar

from dynid.exceptions import FilterConfigError, InputError
from dynid.filters.spec import FILTER_SPEC_HELP, is_auto, parse_filter
from dynid.fleet.item import one_line
from dynid.paper.run import METHODS, filter_for

if TYPE_CHECKING:
    from dynid.filters.base import DerivativeFilter

__all__ = [
    "EXACT",
    "Attempt",
    "DrawRow",
    "MethodSummary",
    "MonteCarloCase",
    "check_methods",
    "method_filter",
    "method_rows",
    "summarise",
]

#: The method that uses the simulation's true derivatives (no filter): the floor of the case.
EXACT = "exact-derivatives"


@dataclass(frozen=True)
class DrawRow:
    """One identification of one draw with one method.

    Attributes:
        draw: the draw's index.
        method: the method.
        status: ``"ok"`` or ``"error"``.
        error: why it failed, on one line.
        filter_name: the derivative filter used.
        metric: the case's error measure (:attr:`MonteCarloCase.metric`; fraction, NaN on error).
        breakdown: its parts (:attr:`MonteCarloCase.breakdown_names`; empty on error).
        start_metric: the same measure for the model the identification started from.
        theta: identified parameters (:attr:`MonteCarloCase.parameter_names`; empty on error).
        truth: those parameters of the simulated robot.
        seconds: wall time of the identification [s].
    """

    draw: int
    method: str
    status: str
    error: str
    filter_name: str
    metric: float
    breakdown: tuple[float, ...]
    start_metric: float
    theta: tuple[float, ...]
    truth: tuple[float, ...]
    seconds: float

    @classmethod
    def succeeded(
        cls,
        draw: int,
        method: str,
        estimator: str,
        errors: tuple[float, Iterable[float], float],
        theta: Iterable[float],
        truth: tuple[float, ...],
        seconds: float,
    ) -> DrawRow:
        """The row of an identification: ``errors`` = (metric, its parts, the start's metric)."""
        metric, parts, start = errors
        return cls(
            draw=draw,
            method=method,
            status="ok",
            error="",
            filter_name=estimator,
            metric=float(metric),
            breakdown=tuple(float(v) for v in parts),
            start_metric=float(start),
            theta=tuple(float(v) for v in theta),
            truth=truth,
            seconds=float(seconds),
        )

    @classmethod
    def failed(
        cls,
        draw: int,
        method: str,
        error: str,
        truth: tuple[float, ...],
        start_metric: float,
        seconds: float,
    ) -> DrawRow:
        """The row of an identification that raised ``error``."""
        return cls(
            draw=draw,
            method=method,
            status="error",
            error=error,
            filter_name="",
            metric=math.nan,
            breakdown=(),
            start_metric=start_metric,
            theta=(),
            truth=truth,
            seconds=seconds,
        )


#: One method's identification of a draw: the estimator's name, (metric, its parts, the start's
#: metric), the estimate, and its seconds (the arguments of :meth:`DrawRow.succeeded`).
Attempt = tuple[str, tuple[float, Iterable[float], float], Iterable[float], float]

_R = TypeVar("_R")


def method_rows(
    draw: int,
    methods: Sequence[str],
    identify: Callable[[str], _R],
    score: Callable[[_R, float], Attempt],
    truth: tuple[float, ...],
    start_metric: float,
) -> list[DrawRow]:
    """One row per method: ``score(identify(method), seconds)``, or the error ``identify`` raised.

    ``seconds`` is the time ``identify`` took. A failure of one method's identification (a filter
    too long for the log, a singular fit) does not end the draw: its row carries the error and
    the seconds until it was raised.
    """
    rows = []
    for method in methods:
        t0 = time.perf_counter()
        try:
            result = identify(method)
        except Exception as err:
            elapsed = time.perf_counter() - t0
            rows.append(DrawRow.failed(draw, method, one_line(err), truth, start_metric, elapsed))
            continue
        estimator, errors, estimate, seconds = score(result, time.perf_counter() - t0)
        rows.append(DrawRow.succeeded(draw, method, estimator, errors, estimate, truth, seconds))
    return rows


@dataclass(frozen=True)
class MethodSummary:
    """The error distribution of one method over the draws (errors are fractions).

    Attributes:
        method: the method.
        draws: draws identified without error.
        failed: draws that failed.
        median: median of the case's error measure.
        q25: its first quartile.
        q75: its third quartile.
        breakdown_median: median |part| of the measure, per part (the case's breakdown).
        seconds: median wall time of one identification [s].
    """

    method: str
    draws: int
    failed: int
    median: float
    q25: float
    q75: float
    breakdown_median: tuple[float, ...]
    seconds: float

    @property
    def iqr(self) -> float:
        """Interquartile range of the error measure."""
        return self.q75 - self.q25


def _quantiles(values: Sequence[float]) -> tuple[float, float, float]:
    if not values:
        return math.nan, math.nan, math.nan
    if len(values) == 1:
        return values[0], values[0], values[0]
    q = statistics.quantiles(values, n=4, method="inclusive")
    return q[0], statistics.median(values), q[2]


def summarise(rows: Sequence[DrawRow], method: str, parts: int) -> MethodSummary:
    """The distribution of ``method``'s errors over ``rows`` (``parts`` breakdown entries)."""
    mine = [r for r in rows if r.method == method]
    ok = [r for r in mine if r.status == "ok"]
    q25, median, q75 = _quantiles([r.metric for r in ok])
    per = tuple(
        statistics.median(abs(r.breakdown[i]) for r in ok) if ok else math.nan for i in range(parts)
    )
    return MethodSummary(
        method=method,
        draws=len(ok),
        failed=len(mine) - len(ok),
        median=median,
        q25=q25,
        q75=q75,
        breakdown_median=per,
        seconds=statistics.median(r.seconds for r in ok) if ok else math.nan,
    )


def method_filter(method: str, excitation: str, dt: float) -> DerivativeFilter | str | None:
    """The derivative filter of ``method``: a filter, ``"auto"``, or ``None`` (exact).

    Args:
        method: one of :data:`dynid.paper.run.METHODS` (that excitation's settings) or a filter
            spec.
        excitation: ``"steps"`` or ``"fourier"``, for the paper's methods' settings.
        dt: the log's sampling period [s].

    Raises:
        InputError: neither a paper method nor a valid filter spec.
    """
    if method == EXACT:
        return None
    if method in METHODS:
        return filter_for(method, excitation, dt)
    if is_auto(method):
        return "auto"
    try:
        return parse_filter(method, dt=dt)
    except FilterConfigError:
        raise InputError(
            f"unknown method {method!r}; use one of: {', '.join(METHODS)}, or a filter spec "
            f"({FILTER_SPEC_HELP})"
        ) from None


def check_methods(methods: Sequence[str]) -> None:
    """Raise :class:`InputError` for an empty list or a method :func:`method_filter` refuses."""
    if not methods:
        raise InputError("no methods given")
    for m in methods:
        method_filter(m, "steps", 1e-3)


class MonteCarloCase(Protocol):
    """A robot, how it is simulated and measured, and how an identification's error is measured.

    Implementations are frozen dataclasses of plain settings: they travel to Dask workers.
    """

    @property
    def title(self) -> str:
        """One line above the summary table: the robot and what the error measures."""
        ...

    @property
    def metric(self) -> str:
        """Column name of the error measure (e.g. ``max_rel_error``)."""
        ...

    @property
    def breakdown_names(self) -> tuple[str, ...]:
        """Column names of the measure's parts."""
        ...

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the parameters in :attr:`DrawRow.theta` and :attr:`DrawRow.truth`."""
        ...

    def settings(self) -> dict[str, float | int | str]:
        """What the case fixes (robot, excitation, duration, seed, noise, perturbation)."""
        ...

    def shared(self) -> object:
        """Data made once and sent to every worker (exact logs); ``None`` for none."""
        ...

    def draw(self, shared: object, draw: int, methods: Sequence[str]) -> list[DrawRow]:
        """The rows of draw ``draw``, one per method in order.

        Measures the shared exact logs (or simulates the draw's own robot first, when it is
        perturbed) and identifies the measured log with every method.
        """
        ...
