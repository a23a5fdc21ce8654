"""Monte Carlo on the fleet's engine: N noise draws of one case, identified with each method.

The paper compares derivative methods on one noise draw; :func:`run_montecarlo` runs the same
comparison on ``draws`` draws of the sensor and reports the distribution of the errors (median
and interquartile range) per method. The case is the paper's arm4
(:class:`~dynid.fleet.paper_case.PaperCase`: max relative error of the masses and lengths) for
``robot="arm4"``, and any other robot otherwise (:class:`~dynid.fleet.robot_case.RobotCase`:
relative error of the torques predicted on a held-out motion, standard parameters and joint
terms identified as ``dynid identify`` does by default).

- The case's exact simulation is made once and sent to every worker once (``Client.scatter``);
  draw ``d`` measures it with the noise seed derived from ``(seed, d)``, so a draw is the same
  whichever worker runs it, and whichever order.
- ``perturb`` > 0 also perturbs the robot for each draw and simulates it anew on the worker;
  errors are then relative to that draw's robot.
- ``workers=0`` runs every draw in this process, in order, without Dask: the serial reference.

One task per draw (all methods), on the Dask cluster of :mod:`dynid.fleet.cluster`.
"""

from __future__ import annotations

import csv
import math
import os
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from dynid._util.io import atomic_path
from dynid._util.progress import terminal_bar
from dynid._util.threads import serial_blas
from dynid.exceptions import InputError
from dynid.fleet.cluster import dask_client, run_tasks
from dynid.fleet.draws import DrawRow, MethodSummary, MonteCarloCase, check_methods, summarise
from dynid.fleet.paper_case import PaperCase
from dynid.fleet.robot_case import RobotCase

if TYPE_CHECKING:
    from tqdm import tqdm as Bar

__all__ = [
    "DEFAULT_METHODS",
    "ROBOT_METHODS",
    "MonteCarloResult",
    "make_case",
    "run_draw",
    "run_montecarlo",
]

#: The arm4 case's methods: the fixed regressive filter (the paper's M = 100, rectangular
#: window) and the tuned Butterworth + central-difference baseline.
DEFAULT_METHODS = ("regressive-rectangular", "butterworth")
#: Any other robot's: dynid's default (the automatic filter choice) and the Butterworth baseline
#: with the paper's setting for the excitation.
ROBOT_METHODS = ("auto", "butterworth")


@dataclass(frozen=True)
class MonteCarloResult:
    """What :func:`run_montecarlo` computed.

    Attributes:
        rows: every (draw, method), by draw then method order.
        methods: the methods, in the order given.
        summaries: one per method.
        title: what the error measures, for which robot (the case's title).
        metric: the error measure's column name.
        breakdown_names: column names of its parts.
        parameter_names: names of the parameters in the rows' ``theta`` and ``truth``.
        settings: what was fixed (robot, draws, excitation, duration, seed, noise, perturb,
            workers).
        seconds: wall time of the run [s] (the simulation included).
    """

    rows: tuple[DrawRow, ...]
    methods: tuple[str, ...]
    summaries: tuple[MethodSummary, ...]
    title: str
    metric: str
    breakdown_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    settings: dict[str, float | int | str]
    seconds: float

    def summary(self) -> str:
        """The error distributions as a terminal table."""
        head = ("method", "draws", "failed", "median", "IQR", "q25..q75", "start", "s/fit")
        lines = [head]
        for s in self.summaries:
            starts = [r.start_metric for r in self.rows if r.method == s.method]
            start = statistics.median(starts) if starts else math.nan
            lines.append(
                (
                    s.method,
                    str(s.draws),
                    str(s.failed),
                    f"{100 * s.median:.3g} %",
                    f"{100 * s.iqr:.3g} %",
                    f"{100 * s.q25:.3g}..{100 * s.q75:.3g} %",
                    f"{100 * start:.3g} %",
                    f"{s.seconds:.2f}",
                )
            )
        widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
        text = [
            "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in lines
        ]
        text.insert(1, "  ".join("-" * w for w in widths))
        text.insert(0, self.title)
        text.append(
            f"{len(self.rows)} identifications in {self.seconds:.1f} s "
            "(start: the same error of the model each identification started from)"
        )
        return "\n".join(text)

    def write(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Write ``DIRECTORY/draws.csv`` and ``DIRECTORY/summary.csv`` atomically."""
        directory = Path(directory)
        params = self.parameter_names
        draws = directory / "draws.csv"
        with atomic_path(draws) as tmp, tmp.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(
                [
                    "draw",
                    "method",
                    "status",
                    "error",
                    "filter",
                    "seconds",
                    self.metric,
                    f"start_{self.metric}",
                    *self.breakdown_names,
                    *(f"theta_{p}" for p in params),
                    *(f"truth_{p}" for p in params),
                ]
            )
            for r in self.rows:
                writer.writerow(
                    [
                        r.draw,
                        r.method,
                        r.status,
                        r.error,
                        r.filter_name,
                        repr(r.seconds),
                        repr(r.metric),
                        repr(r.start_metric),
                        *map(repr, r.breakdown or [math.nan] * len(self.breakdown_names)),
                        *map(repr, r.theta or [math.nan] * len(params)),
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
                    *(f"median_abs_{b}" for b in self.breakdown_names),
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
                        *map(repr, s.breakdown_median),
                    ]
                )
        return [draws, summary]


@serial_blas
def run_draw(
    case: MonteCarloCase, shared: object, draw: int, methods: Sequence[str]
) -> list[DrawRow]:
    """Draw ``draw`` of ``case`` identified with every method (runs on a worker)."""
    return case.draw(shared, draw, methods)


def make_case(
    robot: str = "arm4",
    *,
    excitation: str | None = None,
    duration: float | None = None,
    seed: int = 0,
    perturb: float = 0.0,
    noise: float = 1.0,
    bits: int = 16,
) -> MonteCarloCase:
    """The case of ``robot``: the paper's for ``"arm4"``, :meth:`RobotCase.of` for any other.

    ``excitation`` defaults to the paper's steps for the arm4 and a Fourier motion otherwise.
    """
    if robot == "arm4":
        return PaperCase(excitation or "steps", duration, seed, perturb, noise, bits)
    return RobotCase.of(
        robot, excitation=excitation or "fourier", duration=duration, seed=seed, perturb=perturb,
        noise=noise, bits=bits,
    )  # fmt: skip


def _run_draws(
    case: MonteCarloCase,
    draws: int,
    methods: tuple[str, ...],
    workers: int,
    scheduler: str | None,
    bar: Bar | None,
) -> tuple[DrawRow, ...]:
    """Every draw's rows, in draw order: here (``workers=0``, no scheduler) or on Dask."""
    exact = case.shared()
    results: dict[int, list[DrawRow]] = {}

    def keep(index: int, rows: list[DrawRow]) -> None:
        results[index] = rows
        if bar is not None:
            bar.update(1)

    if workers == 0 and scheduler is None:
        for d in range(draws):
            keep(d, run_draw(case, exact, d, methods))
    else:
        with dask_client(max(workers, 1), scheduler) as client:
            shared = None if exact is None else client.scatter(exact, broadcast=True)
            calls = [(case, shared, d, methods) for d in range(draws)]
            run_tasks(client, run_draw, calls, on_result=keep)
    return tuple(r for d in range(draws) for r in results[d])


def run_montecarlo(
    draws: int,
    methods: Sequence[str] | None = None,
    *,
    robot: str = "arm4",
    excitation: str | None = None,
    duration: float | None = None,
    seed: int = 0,
    perturb: float = 0.0,
    noise: float = 1.0,
    bits: int = 16,
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = False,
) -> MonteCarloResult:
    """Identify ``draws`` noise draws of a robot's case with each method (see the module).

    Args:
        draws: number of noise draws.
        methods: methods of :data:`dynid.paper.run.METHODS` (``regressive-rectangular``: the fixed
            regressive filter; ``regressive-harris``: the automatic choice; ``butterworth``,
            ``savgol``, ``finite-difference``: baselines with the paper's settings;
            ``exact-derivatives``) or filter specs (``auto``, ``harris:M:n``,
            ``butterworth:HZ``, ...). Default :data:`DEFAULT_METHODS` for the arm4,
            :data:`ROBOT_METHODS` otherwise.
        robot: ``"arm4"`` (the paper's case) or any robot :func:`dynid.model.robot.load_robot`
            reads.
        excitation: ``"steps"`` (the paper's, default for the arm4) or ``"fourier"`` (default
            otherwise).
        duration: log length [s] (default: 20 s).
        seed: seed of the set-point and of every draw's noise (and perturbation).
        perturb: per-draw perturbation of the robot (0: none): the arm4's θ × (1 + perturb·N(0, 1));
            another robot's bodies by :func:`dynid.model.parametrization.perturb_bodies`.
        noise: sensor noise before quantisation [LSB].
        bits: A/D resolution.
        workers: local Dask worker processes; 0 runs every draw here, in order (no Dask).
        scheduler: an existing Dask scheduler instead of a local cluster.
        progress: a progress bar over the draws (on a terminal).

    Returns:
        The :class:`MonteCarloResult`.

    Raises:
        InputError: bad draws, workers, methods, excitation or perturbation.
        ModelError: a robot that cannot be loaded.
    """
    t0 = time.perf_counter()
    if not (isinstance(draws, int) and draws >= 1):
        raise InputError(f"draws must be an integer >= 1, not {draws!r}")
    if not (isinstance(workers, int) and workers >= 0):
        raise InputError(f"workers must be an integer >= 0, not {workers!r}")
    if not math.isfinite(perturb):
        raise InputError(f"perturb must be a finite number, not {perturb}")
    if methods is None:
        methods = DEFAULT_METHODS if robot == "arm4" else ROBOT_METHODS
    methods = tuple(methods)
    check_methods(methods)
    case = make_case(
        robot,
        excitation=excitation,
        duration=duration,
        seed=seed,
        perturb=perturb,
        noise=noise,
        bits=bits,
    )
    bar = terminal_bar(progress, total=draws, desc="dynid benchmark", unit="draw")
    try:
        rows = _run_draws(case, draws, methods, workers, scheduler, bar)
    finally:
        if bar is not None:
            bar.close()
    parts = len(case.breakdown_names)
    return MonteCarloResult(
        rows=rows,
        methods=methods,
        summaries=tuple(summarise(rows, m, parts) for m in methods),
        title=case.title,
        metric=case.metric,
        breakdown_names=case.breakdown_names,
        parameter_names=case.parameter_names,
        settings={**case.settings(), "draws": draws, "workers": workers},
        seconds=time.perf_counter() - t0,
    )
