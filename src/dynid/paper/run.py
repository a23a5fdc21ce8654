r"""The paper end to end: its filter figures and its arm4 identification, with ours side by side.

:func:`run_paper` builds everything ``dynid paper`` prints, writes and plots:

1. **Filters** (section "Regressive Differential Filters"): the relative approximation errors of
   eq. (18) at ω = 10 rad/s, Harris window, M = 100, n = 3, Δ = 1 ms (the paper: 0.0533604 %,
   0.0442875 %, 3.11234 %, 2.84098 %), and the second derivative of a 16-bit sin(10 t)
   (section "Differentiaton Results"), both from :mod:`dynid.paper.experiments`.
2. **Identification** (sections "Identification" and "Identification and Measurement Noise"): the
   paper's arm4, θ = [m1..m4, l1..l4] = [50, 25, 15, 5, 0.4, 0.8, 0.6, 0.2] (kg, m)
   (:class:`~dynid.model.parametrization.PointMassChain`), simulated in closed loop under the PD law
   of eq. (24), then identified by the inverse-model method of eq. (25)
   (:func:`dynid.identification.engine.identify`) from three logs of the same motion — exact, 16-bit
   quantised, and quantised with Gaussian noise of σ = 1 LSB added before conversion — with every
   derivative method, for two excitations. Each row holds θ̂, its largest relative parameter
   error max_o |θ̂_o − θ_o| / θ_o and the wall time of the identification.

Setup, chosen to be fair to every method (the README's "Reproducing the paper" gives the reasons):

- One simulation per excitation (:func:`dynid.simulation.simulator.simulate`, exact); the three logs
are its
  truth measured by :class:`~dynid.simulation.measurement.Measurement` with the noise seed ``seed``,
  exactly as ``dynid simulate --seed`` would.
- The identifying model starts 30 % off on every parameter (``start_factor`` = 1.3): the robot
  handed to :func:`~dynid.identification.engine.identify` holds the start values, not the truth.
- Every row uses at most :data:`MAX_SAMPLES` samples after decimation, and the nonlinear solver
  the same cap :data:`MAX_EVALUATIONS` on its function evaluations (scipy's ``max_nfev``, which
  does not count those of its finite-difference Jacobian). The full table never reaches it: the
  converging rows take 30–45 residual passes (Jacobian included); finite differences 27–171,
  while the solver runs away to a wrong point, often on the bounds.
- ``regressive-harris`` is the engine's automatic choice (``filter="auto"``) on each log;
  ``regressive-rectangular`` is fixed (:data:`RECTANGULAR`); ``savgol`` (cubic, the usual choice)
  and ``butterworth`` (4th-order zero-phase low-pass, then central differences) have their one
  setting tuned per excitation with the truth known, on a calibration log with another noise draw
  (:func:`tune_baselines`; the result is frozen in :data:`SAVGOL` and :data:`BUTTERWORTH_HZ`) —
  an advantage the automatic choice does not get.
"""

from __future__ import annotations

import dataclasses
import json
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np

from dynid._util.workers import Workers
from dynid.exceptions import InputError
from dynid.filters import ButterworthDifference, FiniteDifference, RegressionFilter, SavitzkyGolay
from dynid.identification.engine import identify
from dynid.identification.fitting import FitOptions
from dynid.logs.base import Log
from dynid.model.parametrization import PointMassChain
from dynid.model.robot import Robot, load_robot
from dynid.paper.experiments import (
    PAPER_APPROXIMATION_ERRORS,
    DifferentiationExperiment,
    approximation_errors,
    run_differentiation_experiment,
)
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import RK4, default_setpoint, simulate

if TYPE_CHECKING:
    from dynid.filters.base import DerivativeFilter
    from dynid.model.robot import JointValues
    from dynid.simulation.setpoints import Setpoint

__all__ = [
    "BUTTERWORTH_HZ",
    "EXCITATIONS",
    "LOGS",
    "MAX_EVALUATIONS",
    "MAX_SAMPLES",
    "METHODS",
    "PAPER_ESTIMATES",
    "PAPER_FILTER_ERRORS",
    "RECTANGULAR",
    "SAVGOL",
    "THETA_TRUE",
    "ExcitationSpec",
    "PaperResult",
    "PaperRow",
    "PaperSettings",
    "TuningRow",
    "excitation_spec",
    "filter_for",
    "identify_log",
    "make_logs",
    "run_paper",
    "tune_baselines",
]

#: True parameters of the paper's arm, [m1, m2, m3, m4 (kg), l1, l2, l3, l4 (m)].
THETA_TRUE = (50.0, 25.0, 15.0, 5.0, 0.4, 0.8, 0.6, 0.2)
#: The paper's four approximation errors [%] (Harris, M = 100, n = 3, Δ = 1 ms, ω = 10 rad/s).
PAPER_FILTER_ERRORS = tuple(round(100 * e, 9) for e in PAPER_APPROXIMATION_ERRORS)
#: The paper's published estimates of θ (sections "Identification" and "Identification and
#: Measurement Noise"); all three from its delayed-step excitation.
PAPER_ESTIMATES: Mapping[str, tuple[float, ...]] = {
    "filters, no noise": (46.6791, 25.0535, 14.8852, 5.0470, 0.4096, 0.8005, 0.6011, 0.1992),
    "filters, noise": (46.311, 25.0531, 14.8745, 5.0558, 0.4111, 0.8005, 0.6011, 0.1991),
    "finite differences, noise": (
        47.7121,
        24.6767,
        15.1828,
        5.08051,
        0.00819064,
        0.799134,
        0.595849,
        0.200085,
    ),
}

LOGS = ("exact", "quantized", "quantized+noise")
EXCITATIONS = ("steps", "fourier")
METHODS = (
    "exact-derivatives",
    "regressive-harris",
    "regressive-rectangular",
    "finite-difference",
    "savgol",
    "butterworth",
)

#: Cap on the samples each identification uses after decimation (the engine's ``max_samples``).
MAX_SAMPLES = 2000
#: Cap on the nonlinear solver's function evaluations (``max_nfev``), the same for every row.
MAX_EVALUATIONS = 100
#: Fixed regressive filter with the rectangular window (eq. (21)): the paper's M = 100, with n = 4
#: because n = 3 (the paper's) biases q̈ (|G₂(10)| is 2.84 % low) and so breaks eq. (26).
RECTANGULAR = (100, 4)
#: Savitzky–Golay (cubic) half-width M [samples] per excitation, tuned by :func:`tune_baselines`.
SAVGOL: Mapping[str, tuple[int, int]] = {"steps": (25, 3), "fourier": (35, 3)}
#: Butterworth cut-off [Hz] per excitation, tuned by :func:`tune_baselines`.
BUTTERWORTH_HZ: Mapping[str, float] = {"steps": 5.0, "fourier": 7.0}
#: Grids searched by :func:`tune_baselines`.
SAVGOL_GRID = (5, 8, 12, 17, 25, 35, 50, 70)
BUTTERWORTH_GRID = (2.0, 3.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0)


@dataclass(frozen=True)
class ExcitationSpec:
    """How one excitation of the table is made.

    Attributes:
        name: ``"steps"`` or ``"fourier"``.
        duration: log length [s].
        options: keyword arguments of :func:`dynid.simulation.simulator.default_setpoint`.
        description: one line for the report.
    """

    name: str
    duration: float
    options: Mapping[str, JointValues | None]
    description: str


def excitation_spec(name: str, quick: bool = False) -> ExcitationSpec:
    """The excitation ``"steps"`` (the paper's) or ``"fourier"`` (band-limited multisine).

    The steps are :meth:`dynid.simulation.setpoints.StepSetpoint.default` over 20 s (delayed steps
    through the paper's first-order low-pass, ω_g = 25 rad/s). The multisine is
    :meth:`dynid.simulation.setpoints.FourierSetpoint.default` over 30 s (harmonics of 2π/30 s up to
    6 rad/s) scaled to ±2 rad (≤ 80 % of each joint's range) and 90 % of the velocity limits: the
    default ±0.8 rad, 50 % moves joint 1 too little for m1, which shows only through m1·l1²
    (about 7 % of the joint-1 inertia); with it the automatic filter's worst error on the noisy
    log was 1.4–4.3 % over three noise draws, against 0.06–0.12 % with this one.
    ``quick`` halves the durations (tests).
    """
    if name == "steps":
        spec = ExcitationSpec(
            "steps", 20.0, {}, "the paper's delayed steps through a first-order low-pass"
        )
    elif name == "fourier":
        spec = ExcitationSpec(
            "fourier",
            30.0,
            {"amplitude": 2.0, "velocity_fraction": 0.9},
            "multisine, harmonics of 2π/T up to 6 rad/s, ±2 rad, 90 % of the velocity limits",
        )
    else:
        raise InputError(f"unknown excitation {name!r}; use one of: {', '.join(EXCITATIONS)}")
    if quick:
        spec = dataclasses.replace(spec, duration=spec.duration / 2)
    return spec


@dataclass(frozen=True)
class PaperRow:
    """One identification of the table.

    Attributes:
        log: ``"exact"``, ``"quantized"`` or ``"quantized+noise"``.
        excitation: ``"steps"`` or ``"fourier"``.
        method: one of :data:`METHODS`.
        theta: θ̂ (8,) [kg, m].
        max_rel_error: max_o |θ̂_o − θ_o| / θ_o (a fraction).
        seconds: wall time of the identification [s] (the automatic filter choice included).
        filter_name: the derivative filter actually used (e.g. the one ``auto`` chose).
        notes: the engine's warnings (solver stopped, poorly identified parameters).
        evaluations: residual evaluations of the nonlinear solver.
    """

    log: str
    excitation: str
    method: str
    theta: tuple[float, ...]
    max_rel_error: float
    seconds: float
    filter_name: str
    notes: tuple[str, ...] = ()
    evaluations: int | None = None

    @property
    def label(self) -> str:
        """Method and setting for tables and legends, e.g. ``regressive-harris auto M=128,n=6``."""
        name = self.filter_name
        inner = name[name.find("(") + 1 : name.find(")")] if "(" in name else ""
        if self.method == "regressive-harris":
            inner = f"auto {inner}"
        return f"{self.method} {inner}".strip()

    def rel_errors(self, truth: Sequence[float] | np.ndarray = THETA_TRUE) -> np.ndarray:
        """Signed relative errors (θ̂ − θ)/θ (8,)."""
        t = np.asarray(truth, dtype=float)
        return (np.asarray(self.theta) - t) / t

    def to_dict(self) -> dict[str, Any]:
        """The row in the JSON schema of ``dynid paper --json``."""
        return {
            "log": self.log,
            "excitation": self.excitation,
            "method": self.method,
            "theta": [float(v) for v in self.theta],
            "max_rel_error": float(self.max_rel_error),
            "seconds": float(self.seconds),
        }


class PaperSettings(TypedDict):
    """What :func:`run_paper` held fixed (:attr:`PaperResult.settings`).

    Attributes:
        seed: seed of the set-points and of the measurement noise.
        start_factor: the solver started at ``start_factor`` × θ.
        quick: half-length logs.
        max_samples: :data:`MAX_SAMPLES`.
        max_evaluations: :data:`MAX_EVALUATIONS`.
        rectangular: ``{"half_width": M, "order": n}`` of :data:`RECTANGULAR`.
        savgol: per excitation, ``{"half_width": M, "order": n}`` of :data:`SAVGOL`.
        butterworth_hz: per excitation, the cut-off of :data:`BUTTERWORTH_HZ` [Hz].
        jobs: worker processes.
    """

    seed: int
    start_factor: float
    quick: bool
    max_samples: int
    max_evaluations: int
    rectangular: dict[str, int]
    savgol: dict[str, dict[str, int]]
    butterworth_hz: dict[str, float]
    jobs: int


@dataclass(frozen=True)
class PaperResult:
    """Everything ``dynid paper`` reports.

    Attributes:
        theta_true: θ (8,).
        names: parameter names.
        filter_errors: our four approximation errors [%] (compare :data:`PAPER_FILTER_ERRORS`).
        differentiation: the sin(10 t) experiment
            (:class:`~dynid.paper.experiments.DifferentiationExperiment`).
        rows: the identifications, by excitation, then log, then method.
        excitations: the excitations used, by name.
        logs: the quantised + noise log of each excitation (for Fig. 4).
        settings: what was fixed (seed, start factor, caps, baseline settings).
        seconds: wall time of the whole run [s].
    """

    theta_true: tuple[float, ...]
    names: tuple[str, ...]
    filter_errors: tuple[float, ...]
    differentiation: DifferentiationExperiment
    rows: tuple[PaperRow, ...]
    excitations: Mapping[str, ExcitationSpec]
    logs: Mapping[str, Log] = field(repr=False)
    settings: PaperSettings
    seconds: float

    def row(self, log: str, excitation: str, method: str) -> PaperRow:
        """The row of this log, excitation and method (``KeyError`` if absent)."""
        for r in self.rows:
            if (r.log, r.excitation, r.method) == (log, excitation, method):
                return r
        raise KeyError((log, excitation, method))

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``dynid paper --json``: ``theta_true``, ``filter_errors``, ``rows``."""
        return {
            "theta_true": [float(v) for v in self.theta_true],
            "filter_errors": [float(v) for v in self.filter_errors],
            "rows": [r.to_dict() for r in self.rows],
        }

    def to_json(self) -> str:
        """:meth:`to_dict` as the text of ``dynid paper --json`` (indented, ending in a newline)."""
        return json.dumps(self.to_dict(), indent=2) + "\n"


def _load_arm4() -> Robot:
    return load_robot("arm4")


def setpoint(robot: Robot, spec: ExcitationSpec, *, seed: int = 0) -> Setpoint:
    """The set-point of excitation ``spec`` for ``robot`` (seeded levels / phases)."""
    return default_setpoint(robot, spec.name, spec.duration, seed=seed, **spec.options)


def make_logs(
    robot: Robot, spec: ExcitationSpec, *, seed: int = 0, logs: Sequence[str] = LOGS
) -> dict[str, Log]:
    """Simulate ``spec`` once on ``robot`` and measure it three ways.

    Args:
        robot: the true arm4 :class:`~dynid.model.robot.Robot`.
        spec: the excitation.
        seed: seed of the set-point levels / phases and of the measurement noise.
        logs: which of :data:`LOGS` to return.

    Returns:
        ``{log name: Log}``; every log keeps the simulation's truth (``q_true``, ``dq``, ``ddq``,
        ``tau_true``). ``"quantized"`` is 16-bit A/D over [−π, π) for angles and ± the effort
        limits for torques; ``"quantized+noise"`` adds Gaussian noise of σ = 1 LSB before the
        conversion — the same as ``simulate(..., measurement=Measurement(), seed=seed,
        integrator=RK4(samples_per_step=1))``: the table keeps one RK4 step per sample.
    """
    unknown = [name for name in logs if name not in LOGS]
    if unknown:
        raise InputError(f"unknown log {unknown[0]!r}; use one of: {', '.join(LOGS)}")
    # One RK4 step per sample: the table's digits are those of this simulation (the default
    # step length gives the same table to within a unit of its last digit).
    exact = simulate(
        robot,
        setpoint(robot, spec, seed=seed),
        spec.duration,
        measurement=Measurement.exact(),
        seed=seed,
        integrator=RK4(samples_per_step=1, substeps=1),
    )
    out: dict[str, Log] = {}
    sensors = {
        "exact": None,
        "quantized": Measurement(bits=16, noise=0.0),
        "quantized+noise": Measurement(bits=16, noise=1.0),
    }
    for name in logs:
        sensor = sensors[name]
        if sensor is None:
            out[name] = dataclasses.replace(exact, source=f"arm4 {spec.name}, exact")
            continue
        assert exact.q_true is not None and exact.tau_true is not None  # a simulated log
        q, tau, info = sensor.apply(robot, exact.q_true, exact.tau_true, seed)
        meta = {**exact.meta, "measurement": info}
        out[name] = dataclasses.replace(
            exact, q=q, tau=tau, meta=meta, source=f"arm4 {spec.name}, {name}"
        )
    return out


def filter_for(method: str, excitation: str, dt: float) -> DerivativeFilter | str:
    """The derivative filter of paper method ``method`` at period ``dt`` [s].

    The baselines get the settings of ``excitation`` (tuned for the arm4 by
    :func:`tune_baselines`); ``"auto"`` stands for the automatic choice. Not for the exact
    derivatives, which use no filter.
    """
    if method == "regressive-harris":
        return "auto"
    if method == "regressive-rectangular":
        return RegressionFilter(*RECTANGULAR, window="rectangular", dt=dt)
    if method == "finite-difference":
        return FiniteDifference(2, dt)
    if method == "savgol":
        return SavitzkyGolay(*SAVGOL[excitation], dt)
    if method == "butterworth":
        return ButterworthDifference(BUTTERWORTH_HZ[excitation], dt)
    raise InputError(f"unknown method {method!r}; use one of: {', '.join(METHODS)}")


def _identify_row(
    robot: Robot,
    param: PointMassChain,
    log: Log,
    log_name: str,
    excitation: str,
    method: str,
    derivative_filter: DerivativeFilter | str | None,
    start: np.ndarray,
    truth: np.ndarray,
) -> PaperRow:
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = identify(
            robot,
            log,
            parametrization=param,
            # None: the exact derivatives (truth=True), where no filter is used.
            filter="auto" if derivative_filter is None else derivative_filter,
            options=FitOptions(
                max_samples=MAX_SAMPLES,
                truth=derivative_filter is None,
                start=start,
                max_evaluations=MAX_EVALUATIONS,
            ),
        )
    seconds = time.perf_counter() - t0
    theta = np.asarray(result.theta, dtype=float)
    notes = tuple(result.warnings) + tuple(str(w.message) for w in caught)
    return PaperRow(
        log=log_name,
        excitation=excitation,
        method=method,
        theta=tuple(float(v) for v in theta),
        max_rel_error=float(np.max(np.abs(theta - truth) / np.abs(truth))),
        seconds=seconds,
        filter_name=result.filter_name,
        notes=notes,
        evaluations=result.solver_evaluations,
    )


def _identification_robot(start: np.ndarray) -> tuple[Robot, PointMassChain]:
    """A fresh arm4 whose model holds ``start``, and its parametrization."""
    robot = _load_arm4()
    param = PointMassChain(robot)
    param.apply(robot.model, start)
    return robot, param


def _plan(logs: Sequence[str], methods: Sequence[str]) -> list[tuple[str, str]]:
    """The (log, method) rows of one excitation, in table order."""
    # The exact derivatives are the logs' ground truth, identical for the three logs: shown once.
    return [
        (log, method)
        for log in logs
        for method in methods
        if method != "exact-derivatives" or log == "exact"
    ]


def _simulate(name: str, quick: bool, seed: int, logs: Sequence[str]) -> dict[str, Log]:
    return make_logs(_load_arm4(), excitation_spec(name, quick), seed=seed, logs=logs)


def _row(start_factor: float, log: Log, log_name: str, excitation: str, method: str) -> PaperRow:
    """One row of the table, identified from ``start_factor`` × θ."""
    truth = np.asarray(THETA_TRUE)
    start = start_factor * truth
    robot, param = _identification_robot(start)
    derivative_filter = (
        None if method == "exact-derivatives" else filter_for(method, excitation, log.dt)
    )
    return _identify_row(
        robot, param, log, log_name, excitation, method, derivative_filter, start, truth
    )


def identify_log(
    log: Log,
    method: str | DerivativeFilter,
    excitation: str = "steps",
    *,
    start_factor: float = 1.3,
    truth: Sequence[float] = THETA_TRUE,
    label: str = "log",
) -> PaperRow:
    """One identification as in the table: arm4's θ from ``log``, started at ``start_factor`` θ.

    Args:
        log: a log of the arm4 (e.g. a noise draw of :func:`make_logs`).
        method: one of :data:`METHODS` (its setting for ``excitation``), or a derivative
            filter (the row's ``method`` is then its name).
        excitation: which excitation's baseline settings to use (``"steps"``, ``"fourier"``).
        start_factor: the solver starts at ``start_factor`` × ``truth``.
        truth: the true θ of the arm that made the log (errors are relative to it).
        label: the row's ``log``.
    """
    t = np.asarray(truth, dtype=float)
    start = start_factor * t
    robot, param = _identification_robot(start)
    if isinstance(method, str):
        name = method
        derivative_filter = (
            None if method == "exact-derivatives" else filter_for(method, excitation, log.dt)
        )
    else:
        name, derivative_filter = type(method).__name__, method
    return _identify_row(robot, param, log, label, excitation, name, derivative_filter, start, t)


def _shown(measured: Mapping[str, Log]) -> Log:
    """The log of an excitation that Fig. 4 shows: the noisy one if it was made."""
    return measured.get("quantized+noise") or next(iter(measured.values()))


def _chosen(kind: str, given: Sequence[str], allowed: Sequence[str]) -> tuple[str, ...]:
    """The names of ``given`` in the order of ``allowed``; an unknown name or none is refused."""
    bad = [g for g in given if g not in allowed]
    if bad or not given:
        raise InputError(
            f"unknown {kind} {bad[0]!r}; use one of: {', '.join(allowed)}"
            if bad
            else f"give at least one {kind} ({', '.join(allowed)})"
        )
    return tuple(name for name in allowed if name in given)


def run_paper(
    *,
    excitations: Sequence[str] = EXCITATIONS,
    logs: Sequence[str] = LOGS,
    methods: Sequence[str] = METHODS,
    seed: int = 0,
    start_factor: float = 1.3,
    quick: bool = False,
    jobs: int = 1,
    progress: Callable[[PaperRow], None] | None = None,
    on_filters: Callable[[tuple[float, ...], DifferentiationExperiment], None] | None = None,
) -> PaperResult:
    """Reproduce the paper's results (see the module docstring).

    Args:
        excitations: subset of :data:`EXCITATIONS`, in this order in the table.
        logs: subset of :data:`LOGS`.
        methods: subset of :data:`METHODS`.
        seed: seed of the set-point and of the measurement noise.
        start_factor: the solver starts at ``start_factor`` × θ on every parameter (> 0).
        quick: half-length logs (for tests; the README reports the full run).
        jobs: processes sharing out the simulations and the rows, this one included
            (:class:`dynid._util.workers.Workers`; the rows of the automatic filter choice first); 1
            runs everything here. The rows are the same either way (each is computed alone).
        progress: called with every row in table order, as soon as it and the rows before it
            are computed.
        on_filters: called with the filter errors [%] and the sin(10 t) experiment as soon as
            they are computed, before the identifications.

    Returns:
        The :class:`PaperResult`.

    Raises:
        InputError: unknown excitation, log or method names, or a bad ``start_factor``/``jobs``.
    """
    t0 = time.perf_counter()
    excitations = _chosen("excitation", excitations, EXCITATIONS)
    logs = _chosen("log", logs, LOGS)
    methods = _chosen("method", methods, METHODS)
    if not (np.isfinite(start_factor) and start_factor > 0):
        raise InputError(f"start factor must be > 0, got {start_factor!r}")
    if not (isinstance(jobs, int) and jobs >= 1):
        raise InputError(f"jobs must be an integer >= 1, got {jobs!r}")
    filter_errors: tuple[float, ...] = ()
    experiment: DifferentiationExperiment | None = None

    def filters() -> None:
        nonlocal filter_errors, experiment
        filter_errors = tuple(100.0 * float(v) for v in approximation_errors())
        experiment = run_differentiation_experiment(duration=5.0 if quick else 10.0)
        if on_filters is not None:
            on_filters(filter_errors, experiment)

    plan = [(e, log, m) for e in excitations for log, m in _plan(logs, methods)]
    with Workers(jobs) as workers:
        sims = [(e, quick, seed, logs) for e in excitations]
        measured = dict(zip(excitations, workers.map(_simulate, sims, before=filters), strict=True))
        calls = [(start_factor, measured[e][log], log, e, m) for e, log, m in plan]
        # The rows of the automatic filter choice cost several times any other: first.
        costly = sorted(range(len(plan)), key=lambda i: plan[i][2] != "regressive-harris")
        rows = tuple(
            workers.map(
                _row,
                calls,
                order=costly,
                on_result=None if progress is None else lambda _, row: progress(row),
            )
        )
    assert experiment is not None
    settings: PaperSettings = {
        "seed": seed,
        "start_factor": start_factor,
        "quick": quick,
        "max_samples": MAX_SAMPLES,
        "max_evaluations": MAX_EVALUATIONS,
        "rectangular": {"half_width": RECTANGULAR[0], "order": RECTANGULAR[1]},
        "savgol": {e: {"half_width": SAVGOL[e][0], "order": SAVGOL[e][1]} for e in excitations},
        "butterworth_hz": {e: BUTTERWORTH_HZ[e] for e in excitations},
        "jobs": jobs,
    }
    return PaperResult(
        theta_true=THETA_TRUE,
        names=tuple(PointMassChain(_load_arm4()).names),
        filter_errors=filter_errors,
        differentiation=experiment,
        rows=rows,
        excitations={e: excitation_spec(e, quick) for e in excitations},
        logs={e: _shown(measured[e]) for e in excitations},
        settings=settings,
        seconds=time.perf_counter() - t0,
    )


@dataclass(frozen=True)
class TuningRow:
    """One baseline setting tried by :func:`tune_baselines`.

    Attributes:
        excitation: ``"steps"`` or ``"fourier"``.
        method: ``"savgol"`` or ``"butterworth"``.
        setting: half-width M [samples] or cut-off [Hz].
        max_rel_error: worst relative parameter error on the calibration log (a fraction).
    """

    excitation: str
    method: str
    setting: float
    max_rel_error: float


def tune_baselines(
    *,
    excitations: Sequence[str] = EXCITATIONS,
    seed: int = 0,
    start_factor: float = 1.3,
    quick: bool = False,
) -> tuple[TuningRow, ...]:
    """The sweep behind :data:`SAVGOL` and :data:`BUTTERWORTH_HZ`.

    For each excitation, the quantised + noise log of the table's motion with another noise draw
    (seed ``seed + 1``) is identified with cubic Savitzky–Golay filters of half-widths
    :data:`SAVGOL_GRID` and Butterworth cut-offs :data:`BUTTERWORTH_GRID`; the setting with the
    smallest worst parameter error (the truth is known) is the one a tuned baseline would use.

    Returns:
        One :class:`TuningRow` per excitation and setting.
    """
    truth = np.asarray(THETA_TRUE)
    start = start_factor * truth
    robot, param = _identification_robot(start)
    truth_robot = _load_arm4()
    out = []
    for name in excitations:
        spec = excitation_spec(name, quick)
        setpoint = default_setpoint(truth_robot, name, spec.duration, seed=seed, **spec.options)
        log = simulate(
            truth_robot,
            setpoint,
            spec.duration,
            measurement=Measurement(),
            seed=seed + 1,
            integrator=RK4(samples_per_step=1, substeps=1),
        )
        trials: list[tuple[str, float, DerivativeFilter]] = [
            ("savgol", m, SavitzkyGolay(m, 3, log.dt)) for m in SAVGOL_GRID
        ] + [("butterworth", hz, ButterworthDifference(hz, log.dt)) for hz in BUTTERWORTH_GRID]
        for method, setting, est in trials:
            row = _identify_row(
                robot, param, log, "quantized+noise", name, method, est, start, truth
            )
            out.append(TuningRow(name, method, float(setting), row.max_rel_error))
    return tuple(out)
