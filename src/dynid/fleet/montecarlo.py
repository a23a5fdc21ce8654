"""Monte Carlo on the fleet's engine: the paper's arm4 identification over N noise draws.

The paper compares derivative methods on one noise draw; :func:`run_montecarlo` runs the same
identification (:func:`dynid.paper.identify_log`: θ = masses and lengths of the point-mass
chain, started 30 % off) on ``draws`` draws of the sensor (16-bit A/D, σ = 1 LSB by default,
:class:`~dynid.measurement.Measurement`), each with every method, and reports the distribution
of the errors (median and interquartile range) per method.

- The exact simulation is made once (:func:`dynid.paper.make_logs`) and sent to every worker
  once (``Client.scatter``); draw ``d`` measures it with the noise seed derived from
  ``(seed, d)``, so a draw is the same whichever worker runs it, and whichever order.
- ``perturb`` > 0 also perturbs the arm for each draw (θ_d = θ (1 + perturb·N(0, 1)), clipped
  to ≥ 10 % of θ) and simulates it anew on the worker; errors are then relative to θ_d.
- ``workers=0`` runs every draw in this process, in order, without Dask: the serial reference.

One task per draw (all methods), on the Dask cluster of :mod:`dynid.fleet.cluster`.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from dynid._io import atomic_path
from dynid._threads import serial_blas
from dynid.exceptions import InputError
from dynid.fleet.item import one_line

if TYPE_CHECKING:
    from dynid.logs import Log

__all__ = [
    "DEFAULT_METHODS",
    "PARAMETERS",
    "DrawRow",
    "MethodSummary",
    "MonteCarloResult",
    "run_draw",
    "run_montecarlo",
]

#: The fixed regressive filter (the paper's M = 100, rectangular window) and the tuned
#: Butterworth + central-difference baseline.
DEFAULT_METHODS = ("regressive-rectangular", "butterworth")
#: arm4's parameters, in θ order.
PARAMETERS = ("m1", "m2", "m3", "m4", "l1", "l2", "l3", "l4")
#: Smallest perturbed parameter, as a share of the nominal one.
_FLOOR = 0.1


@dataclass(frozen=True)
class DrawRow:
    """One identification of one draw with one method.

    Attributes:
        draw: the draw's index.
        method: the method.
        status: ``"ok"`` or ``"error"``.
        error: why it failed, on one line.
        estimator: the derivative estimator used.
        max_rel_error: max_o |θ̂_o − θ_o| / θ_o (fraction; NaN on error).
        rel_errors: (θ̂ − θ)/θ per parameter (:data:`PARAMETERS`).
        theta: θ̂ [kg, m].
        truth: the θ of the simulated arm [kg, m].
        seconds: wall time of the identification [s].
    """

    draw: int
    method: str
    status: str
    error: str
    estimator: str
    max_rel_error: float
    rel_errors: tuple[float, ...]
    theta: tuple[float, ...]
    truth: tuple[float, ...]
    seconds: float


@dataclass(frozen=True)
class MethodSummary:
    """The error distribution of one method over the draws (errors are fractions).

    Attributes:
        method: the method.
        draws: draws identified without error.
        failed: draws that failed.
        median: median of the max relative error.
        q25: its first quartile.
        q75: its third quartile.
        parameter_median: median |relative error| per parameter (:data:`PARAMETERS`).
        seconds: median wall time of one identification [s].
    """

    method: str
    draws: int
    failed: int
    median: float
    q25: float
    q75: float
    parameter_median: tuple[float, ...]
    seconds: float

    @property
    def iqr(self) -> float:
        """Interquartile range of the max relative error."""
        return self.q75 - self.q25


def _quantiles(values: Sequence[float]) -> tuple[float, float, float]:
    if not values:
        return math.nan, math.nan, math.nan
    if len(values) == 1:
        return values[0], values[0], values[0]
    q = statistics.quantiles(values, n=4, method="inclusive")
    return q[0], statistics.median(values), q[2]


def summarise(rows: Sequence[DrawRow], method: str) -> MethodSummary:
    """The distribution of ``method``'s errors over ``rows``."""
    mine = [r for r in rows if r.method == method]
    ok = [r for r in mine if r.status == "ok"]
    q25, median, q75 = _quantiles([r.max_rel_error for r in ok])
    per = tuple(
        statistics.median(abs(r.rel_errors[i]) for r in ok) if ok else math.nan
        for i in range(len(PARAMETERS))
    )
    return MethodSummary(
        method=method,
        draws=len(ok),
        failed=len(mine) - len(ok),
        median=median,
        q25=q25,
        q75=q75,
        parameter_median=per,
        seconds=statistics.median(r.seconds for r in ok) if ok else math.nan,
    )


@dataclass(frozen=True)
class MonteCarloResult:
    """What :func:`run_montecarlo` computed.

    Attributes:
        rows: every (draw, method), by draw then method order.
        methods: the methods, in the order given.
        summaries: one per method.
        settings: what was fixed (draws, excitation, duration, seed, noise, perturb, workers).
        seconds: wall time of the run [s] (the simulation included).
    """

    rows: tuple[DrawRow, ...]
    methods: tuple[str, ...]
    summaries: tuple[MethodSummary, ...]
    settings: dict[str, float | int | str]
    seconds: float

    def summary(self) -> str:
        """The error distributions as a terminal table."""
        head = ("method", "draws", "failed", "median", "IQR", "q25..q75", "s/fit")
        lines = [head]
        for s in self.summaries:
            lines.append(
                (
                    s.method,
                    str(s.draws),
                    str(s.failed),
                    f"{100 * s.median:.3g} %",
                    f"{100 * s.iqr:.3g} %",
                    f"{100 * s.q25:.3g}..{100 * s.q75:.3g} %",
                    f"{s.seconds:.2f}",
                )
            )
        widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
        text = [
            "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in lines
        ]
        text.insert(1, "  ".join("-" * w for w in widths))
        text.insert(0, "max relative parameter error over the draws (arm4, θ = masses and lengths)")
        text.append(f"{len(self.rows)} identifications in {self.seconds:.1f} s")
        return "\n".join(text)

    def write(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Write ``DIRECTORY/draws.csv`` and ``DIRECTORY/summary.csv`` atomically."""
        directory = Path(directory)
        draws = directory / "draws.csv"
        with atomic_path(draws) as tmp, tmp.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(
                [
                    "draw",
                    "method",
                    "status",
                    "error",
                    "estimator",
                    "seconds",
                    "max_rel_error",
                    *(f"rel_error_{p}" for p in PARAMETERS),
                    *(f"theta_{p}" for p in PARAMETERS),
                    *(f"truth_{p}" for p in PARAMETERS),
                ]
            )
            for r in self.rows:
                nan = [math.nan] * len(PARAMETERS)
                writer.writerow(
                    [
                        r.draw,
                        r.method,
                        r.status,
                        r.error,
                        r.estimator,
                        repr(r.seconds),
                        repr(r.max_rel_error),
                        *map(repr, r.rel_errors or nan),
                        *map(repr, r.theta or nan),
                        *map(repr, r.truth),
                    ]
                )
        summary = directory / "summary.csv"
        with atomic_path(summary) as tmp, tmp.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(
                [
                    "method",
                    "draws",
                    "failed",
                    "median",
                    "q25",
                    "q75",
                    "iqr",
                    "seconds",
                    *(f"median_abs_error_{p}" for p in PARAMETERS),
                ]
            )
            for s in self.summaries:
                writer.writerow(
                    [
                        s.method,
                        s.draws,
                        s.failed,
                        repr(s.median),
                        repr(s.q25),
                        repr(s.q75),
                        repr(s.iqr),
                        repr(s.seconds),
                        *map(repr, s.parameter_median),
                    ]
                )
        return [draws, summary]


def _seed(seed: int, draw: int, stream: int) -> int:
    import numpy as np

    return int(np.random.SeedSequence([seed, draw, stream]).generate_state(1)[0])


def _truth(seed: int, draw: int, perturb: float) -> tuple[float, ...]:
    from dynid.paper import THETA_TRUE

    if perturb == 0.0:
        return tuple(THETA_TRUE)
    import numpy as np

    rng = np.random.default_rng(_seed(seed, draw, 1))
    nominal = np.asarray(THETA_TRUE)
    theta = nominal * (1.0 + perturb * rng.standard_normal(nominal.size))
    return tuple(float(v) for v in np.maximum(theta, _FLOOR * nominal))


def simulate_case(
    excitation: str, duration: float | None, seed: int, truth: Sequence[float]
) -> Log:
    """The exact log of the arm4 with parameters ``truth`` under the paper's ``excitation``."""
    from dynid.paper import excitation_spec, make_logs
    from dynid.parametrization import PointMassChain
    from dynid.robot import load_robot

    spec = excitation_spec(excitation)
    if duration is not None:
        spec = dataclasses.replace(spec, duration=duration)
    robot = load_robot("arm4")
    PointMassChain(robot).apply(robot.model, list(truth))
    return make_logs(robot, spec, seed=seed, logs=("exact",))["exact"]


@serial_blas
def run_draw(
    exact: Log | None,
    draw: int,
    methods: Sequence[str],
    excitation: str,
    duration: float | None,
    seed: int,
    perturb: float,
    noise: float,
    bits: int,
) -> list[DrawRow]:
    """Draw ``draw``: measure (after simulating, when perturbed) and identify with each method.

    Runs on a worker (module-level, importable). ``exact`` is the shared exact log (``None``
    when ``perturb`` > 0: each draw simulates its own arm).
    """
    import numpy as np

    from dynid.measurement import Measurement
    from dynid.paper import identify_log
    from dynid.robot import load_robot

    truth = _truth(seed, draw, perturb)
    if exact is None:
        exact = simulate_case(excitation, duration, seed, truth)
    sensor = Measurement(bits=bits, noise=noise)
    assert exact.q_true is not None and exact.tau_true is not None
    q, tau, info = sensor.apply(
        load_robot("arm4"), exact.q_true, exact.tau_true, _seed(seed, draw, 0)
    )
    log = dataclasses.replace(
        exact, q=q, tau=tau, meta={**exact.meta, "measurement": info}, source=f"draw {draw}"
    )
    rows = []
    for method in methods:
        t0 = time.perf_counter()
        try:
            row = identify_log(log, method, excitation, truth=truth, label=f"draw {draw}")
        except Exception as err:
            rows.append(
                DrawRow(
                    draw=draw,
                    method=method,
                    status="error",
                    error=one_line(err),
                    estimator="",
                    max_rel_error=math.nan,
                    rel_errors=(),
                    theta=(),
                    truth=truth,
                    seconds=time.perf_counter() - t0,
                )
            )
            continue
        rel = row.rel_errors(truth)
        rows.append(
            DrawRow(
                draw=draw,
                method=method,
                status="ok",
                error="",
                estimator=row.estimator,
                max_rel_error=float(np.max(np.abs(rel))),
                rel_errors=tuple(float(v) for v in rel),
                theta=tuple(float(v) for v in row.theta),
                truth=truth,
                seconds=row.seconds,
            )
        )
    return rows


def _check(methods: Sequence[str], excitation: str, draws: int, perturb: float) -> None:
    from dynid.paper import EXCITATIONS, METHODS

    if not (isinstance(draws, int) and draws >= 1):
        raise InputError(f"draws must be an integer >= 1, not {draws!r}")
    if not methods:
        raise InputError("no methods given")
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise InputError(f"unknown method {unknown[0]!r}; use some of: {', '.join(METHODS)}")
    if excitation not in EXCITATIONS:
        raise InputError(f"unknown excitation {excitation!r}; use one of: {', '.join(EXCITATIONS)}")
    if not (math.isfinite(perturb) and 0.0 <= perturb < 1.0):
        raise InputError(f"perturb must be a relative standard deviation in [0, 1), not {perturb}")


def run_montecarlo(
    draws: int,
    methods: Sequence[str] = DEFAULT_METHODS,
    *,
    excitation: str = "steps",
    duration: float | None = None,
    seed: int = 0,
    perturb: float = 0.0,
    noise: float = 1.0,
    bits: int = 16,
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = False,
) -> MonteCarloResult:
    """Identify the arm4 paper case on ``draws`` noise draws with each method (see the module).

    Args:
        draws: number of noise draws.
        methods: methods of :data:`dynid.paper.METHODS` (``regressive-rectangular``: the fixed
            regressive filter; ``regressive-harris``: the automatic choice; ``butterworth``,
            ``savgol``, ``finite-difference``: baselines; ``exact-derivatives``).
        excitation: ``"steps"`` (the paper's) or ``"fourier"``.
        duration: log length [s] (default: the excitation's, 20 s for the steps).
        seed: seed of the set-point and of every draw's noise (and perturbation).
        perturb: relative standard deviation of a per-draw perturbation of θ (0: none).
        noise: sensor noise before quantisation [LSB].
        bits: A/D resolution.
        workers: local Dask worker processes; 0 runs every draw here, in order (no Dask).
        scheduler: an existing Dask scheduler instead of a local cluster.
        progress: a progress bar over the draws (on a terminal).

    Returns:
        The :class:`MonteCarloResult`.
    """
    t0 = time.perf_counter()
    methods = tuple(methods)
    _check(methods, excitation, draws, perturb)
    if not (isinstance(workers, int) and workers >= 0):
        raise InputError(f"workers must be an integer >= 0, not {workers!r}")
    fixed = (excitation, duration, seed, perturb, noise, bits)
    exact = None if perturb > 0 else simulate_case(excitation, duration, seed, _truth(seed, 0, 0.0))
    results: dict[int, list[DrawRow]] = {}
    bar = None
    import sys

    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=draws, desc="dynid benchmark", unit="draw", file=sys.stderr)

    def keep(index: int, rows: list[DrawRow]) -> None:
        results[index] = rows
        if bar is not None:
            bar.update(1)

    try:
        if workers == 0 and scheduler is None:
            for d in range(draws):
                keep(d, run_draw(exact, d, methods, *fixed))
        else:
            from dynid.fleet.cluster import dask_client, run_tasks

            with dask_client(max(workers, 1), scheduler) as client:
                shared = None if exact is None else client.scatter(exact, broadcast=True)
                run_tasks(
                    client,
                    run_draw,
                    [(shared, d, methods, *fixed) for d in range(draws)],
                    on_result=keep,
                )
    finally:
        if bar is not None:
            bar.close()
    rows = tuple(r for d in range(draws) for r in results[d])
    return MonteCarloResult(
        rows=rows,
        methods=methods,
        summaries=tuple(summarise(rows, m) for m in methods),
        settings={
            "draws": draws,
            "excitation": excitation,
            "duration": math.nan if duration is None else duration,
            "seed": seed,
            "perturb": perturb,
            "noise": noise,
            "bits": bits,
            "workers": workers,
        },
        seconds=time.perf_counter() - t0,
    )
