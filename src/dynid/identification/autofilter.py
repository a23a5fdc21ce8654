r"""Automatic choice of the regressive filter's half-width M and order n, by parametric bootstrap.

The paper notes that the filter parameters must be re-selected for every waveform; this module does
it for the user. What makes a filter good for identification is the error it causes in the
*parameters*: noise left in the differentiated positions biases least squares (errors in variables,
worst for small M), and distortion of the signal band breaks eq. (26) (worst for large M). How much
each matters depends on the motion, the noise and how weakly each parameter is excited — the
paper's m1 shows up only through m1·l1², so small regressor errors move it a lot. Residual-based
criteria do not see this (a flexible model absorbs distortion with little extra residual), so the
choice is made by rehearsing the whole identification on a synthetic copy of the log whose truth is
known:

1. **Surrogate motion**: a quintic spline through each joint's positions, smoothed by a narrow
   filter and sampled every ~8 ms (:func:`surrogate`), with exact derivatives s, ṡ, s̈.
2. **Pilot estimate** θ_p: one identification with a middle-of-the-range filter (Harris, n = 4,
   ``pilot_seconds`` of half-width).
3. **Synthetic log**: positions s and torques τ(θ_p; s, ṡ, s̈) measured like the real ones: white
   noise of the measured level (from second differences of the raw signal, var(Δ²x) = 6σ² for white
   noise on a smooth signal), then, where the log's values lie on a grid (an A/D converter's LSB,
   detected per channel), quantised to that grid. Quantisation must be reproduced, not replaced by
   noise of the same variance: slow motion turns it into a staircase whose steps are impulses in
   q̈, far worse for narrow filters than white noise.
4. **Rehearsal**: every candidate filter (Harris window, orders 4 and 6, half-widths on a
   geometric grid from ~10 ms to ~0.3 s, then the two geometric midpoints around the best)
   identifies θ from the synthetic log; its score is the error with respect to θ_p — the largest
   relative parameter error for nonlinear (physical) parametrizations, and for linear ones the
   relative torque error the estimate makes on random motions (the structural regressor of
   :mod:`dynid.identification.base`: positions within the limits, unit-variance velocities and
   accelerations), averaged over joints.
5. **Successive halving over noise draws**: all candidates are rehearsed on one noise draw, the
   four best on two more, and the best mean wins (a single draw lets a filter win by luck).

Every candidate's score is reported. On the paper's arm4 this ranking follows the true parameter
errors closely (see the README's figures). It assumes white measurement noise, apart from the
quantisation it reproduces.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.interpolate

from dynid.exceptions import SignalError
from dynid.filters.regression import RegressionFilter
from dynid.identification.fitting import FitOptions, fit
from dynid.identification.predict import predict_at
from dynid.identification.result import FilterSelection, IdentificationResult
from dynid.identification.structure import LinearStructure
from dynid.logs.base import Log
from dynid.logs.quality import quantization_step
from dynid.model.parametrization import Parametrization
from dynid.model.robot import Robot

__all__ = [
    "CRITERION",
    "Bootstrap",
    "candidate_filters",
    "choose_filter",
    "excerpt",
    "noise_level",
    "quantization_step",
    "smallest_half_width",
    "surrogate",
    "window_bound",
]

CRITERION = (
    "parametric bootstrap: parameter error of each filter on a synthetic copy of the log "
    "(spline surrogate of the motion, pilot parameters, measured noise levels)"
)
DEFAULT_ORDERS = (4, 6)
# Half-widths span about 10 ms .. 0.3 s at the log's sampling period.
DEFAULT_SECONDS = (0.01, 0.3)
DEFAULT_STEPS = 7
PILOT_SECONDS = 0.08
KNOT_SECONDS = 0.008
# Samples per candidate rehearsal: the default stride (M/8) decimates further when possible.
REHEARSAL_SAMPLES = 1500
# Nonlinear solver evaluations per rehearsal: a poor filter's estimate is poor long before its
# solver converges, and its score only needs to be poor.
REHEARSAL_EVALUATIONS = 40
REPLICATES = 3
#: A joint whose pilot residual on the logs exceeds that on a synthetic copy (where the model is
#: right) this many times carries its own residual into the synthetic copies
#: (Bootstrap.keep_residuals).
MISMATCH = 3.0
# Candidates rehearsed on every noise draw (the others on the first only).
FINALISTS = 4
#: Raw samples of the synthetic copies: longer logs are rehearsed on this many samples, in
#: REHEARSAL_BLOCKS blocks spread over the whole log (the synthetic copy costs time and memory
#: in proportion to its length: an inverse-dynamics pass, three noise draws).
REHEARSAL_BUDGET = 120_000
REHEARSAL_BLOCKS = 8


def candidate_filters(
    dt: float,
    shortest: int,
    *,
    window: str = "harris",
    orders: Sequence[int] = DEFAULT_ORDERS,
    seconds: tuple[float, float] = DEFAULT_SECONDS,
    steps: int = DEFAULT_STEPS,
) -> list[RegressionFilter]:
    """Regressive filters to try for logs at period ``dt`` [s].

    ``shortest`` is the number of samples of the segment that bounds the window: a candidate
    must leave at least half of it after trimming its edges (2M <= shortest / 2).
    """
    m_max = min(round(seconds[1] / dt), max(shortest // 4, 1))
    out = []
    for n in orders:
        m_min = max(round(seconds[0] / dt), smallest_half_width(n, window))
        if m_max < m_min:
            continue
        grid = np.unique(np.round(np.geomspace(m_min, m_max, steps)).astype(int))
        for m in grid.tolist():
            try:
                out.append(RegressionFilter(m, n, window=window, dt=dt))
            except ValueError:
                continue
    return out


def smallest_half_width(order: int, window: str = "harris") -> int:
    """The smallest half-width M of a valid ``window`` filter of ``order`` (truncated edges).

    With truncated edges the one-sided fit at the first sample has only the M + 1 samples of
    half a window, of which the window's own end weights may be zero: at controller rates
    (100 Hz) the ~10 ms the automatic choice starts from is a single sample, far too few.
    """
    for m in range(max(order, 1), 4 * order + 8):
        try:
            RegressionFilter(m, order, window=window)
        except ValueError:
            continue
        return m
    raise ValueError(f"no {window} filter of order {order} is valid")


#: Share of the samples that the widest candidate filter must be able to use: the window is bound
#: by the shortest segment among the longest ones that hold this share of the samples, so a few
#: short pieces (left by gaps) cannot cap the filter; they are dropped when they are too short.
WINDOW_SHARE = 0.8


def window_bound(logs: Sequence[Log]) -> int:
    """Samples of the segment that bounds the candidate window (see :data:`WINDOW_SHARE`)."""
    lengths = np.sort([log.n_samples for log in logs])[::-1]
    covered = np.cumsum(lengths) / lengths.sum()
    return int(lengths[int(np.searchsorted(covered, WINDOW_SHARE - 1e-12))])


def excerpt(logs: Sequence[Log], budget: int, blocks: int, min_block: int) -> list[Log]:
    """At most ``budget`` samples of ``logs`` in ``blocks`` blocks spread evenly over them.

    Logs within the budget are returned whole. Blocks are at least ``min_block`` samples
    (fewer blocks then) and never cross a segment boundary.
    """
    total = sum(log.n_samples for log in logs)
    if total <= budget:
        return list(logs)
    count = max(1, min(blocks, budget // max(min_block, 1)))
    length = max(min_block, budget // count)
    starts = np.cumsum([0] + [log.n_samples for log in logs])
    out = []
    for i in range(count):
        centre = (i + 0.5) * total / count
        j = int(np.searchsorted(starts, centre, side="right") - 1)
        log = logs[j]
        local = int(centre - starts[j])
        a = int(np.clip(local - length // 2, 0, max(log.n_samples - length, 0)))
        out.append(log.slice(a, min(a + length, log.n_samples)))
    return out


def _torques(log: Log) -> np.ndarray:
    """The torques of a prepared log (preparation turns motor currents into torques)."""
    assert log.tau is not None
    return log.tau


def _measure(x: np.ndarray, like: np.ndarray, draw: np.ndarray) -> np.ndarray:
    """``x`` measured like ``like``: white noise of its level, then its quantisation grid if any.

    ``draw`` holds standard normal samples of ``x``'s shape (fixed: common random numbers).
    """
    step, offset = quantization_step(like)
    sigma2 = noise_level(like) ** 2
    # Quantisation contributes δ²/12 of the measured level; add only the rest as noise.
    extra = np.sqrt(np.maximum(sigma2 - step**2 / 12.0, 0.0))
    y = x + extra * draw
    grid = step > 0
    if np.any(grid):
        y[:, grid] = offset[grid] + step[grid] * np.round((y[:, grid] - offset[grid]) / step[grid])
    return y


def _neighbours(
    candidates: Sequence[RegressionFilter], best: RegressionFilter, shortest: int
) -> list[RegressionFilter]:
    """Filters of the best one's order at the geometric midpoints to its grid neighbours."""
    same = sorted({c.half_width for c in candidates if c.order == best.order})
    i = same.index(best.half_width)
    out = []
    for j in (i - 1, i + 1):
        if 0 <= j < len(same):
            m = round(float(np.sqrt(same[i] * same[j])))
            if m not in same and best.order < m <= shortest // 4:
                try:
                    out.append(RegressionFilter(m, best.order, window=best.window, dt=best.dt))
                except ValueError:
                    continue
    return out


def noise_level(x: np.ndarray) -> np.ndarray:
    """White-noise standard deviation of each column of ``x`` (K, n), from second differences."""
    d2 = np.diff(np.asarray(x, dtype=float), 2, axis=0)
    return np.sqrt(np.mean(d2**2, axis=0) / 6.0)


def surrogate(log: Log, knot_samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smooth surrogate of a log's positions: a quintic spline and its exact derivatives.

    The positions are smoothed by a narrow regressive filter (Harris, n = 4, M = ``knot_samples``)
    and sampled every ``knot_samples`` samples; the interpolating quintic spline through those
    points is the surrogate. (A least-squares spline through all samples is equivalent and was
    measured 10x slower on a 60 s, 1 kHz UR5 log.)

    Returns:
        s [rad], ṡ [rad/s], s̈ [rad/s²], each (K, n), at the log's sample times.
    """
    t = log.t
    k = max(int(knot_samples), 1)
    # At least the smallest valid order-4 window (at 100 Hz a knot every sample, smoothed over
    # ±5 samples); at most a quarter of the log.
    m = max(min(k, (log.n_samples - 1) // 4), smallest_half_width(4))
    smooth = RegressionFilter(m, 4, dt=log.dt).apply(log.q)[0]
    idx = np.unique(np.r_[np.arange(0, t.size, k), t.size - 1])
    spline = scipy.interpolate.make_interp_spline(t[idx], smooth[idx], k=5)
    return spline(t), spline.derivative(1)(t), spline.derivative(2)(t)


class _Score:
    """Distance of an estimate from the synthetic truth (see the module docstring)."""

    def __init__(
        self,
        robot: Robot,
        param: Parametrization,
        truth: np.ndarray,
        structure: LinearStructure | None,
    ) -> None:
        self.truth = truth
        self.linear = structure is not None
        if structure is not None:
            model = robot.model
            y = structure.reference
            self.y = y.reshape(-1, model.nv, y.shape[-1])
            ref = np.einsum("knp,p->kn", self.y, truth)
            rms = np.sqrt(np.mean(ref**2, axis=0))
            self.rms = np.where(rms > 0, rms, 1.0)

    def __call__(self, theta: np.ndarray) -> float:
        if self.linear:
            err = np.einsum("knp,p->kn", self.y, theta - self.truth)
            return float(np.mean(np.sqrt(np.mean(err**2, axis=0)) / self.rms))
        scale = np.maximum(np.abs(self.truth), 1e-12)
        return float(np.max(np.abs(theta - self.truth) / scale))


class Bootstrap:
    """Synthetic copies of a set of logs, for rehearsing identifications whose truth is known.

    The surrogate motion and the noise draws are made once (common random numbers), so that
    rehearsals with different filters or different true parameters differ only by what changed.

    Args:
        robot: the robot.
        logs: uniform-period logs with the robot's joints in order.
        param: the parametrization the identification uses.
        seed: seed of the synthetic noise.
        knot_seconds: knot spacing of the surrogate spline [s].
        trim_edges: as in :func:`dynid.identification.samples.filter_logs`.
        replicates: independent noise draws.
    """

    def __init__(
        self,
        robot: Robot,
        logs: Sequence[Log],
        param: Parametrization,
        *,
        seed: int = 0,
        knot_seconds: float = KNOT_SECONDS,
        trim_edges: bool = True,
        replicates: int = 1,
        structure: LinearStructure | None = None,
    ) -> None:
        self.robot = robot
        self.logs = list(logs)
        self.param = param
        self.structure = structure
        if param.linear and structure is None:
            self.structure = LinearStructure.of(robot.model, param)
        self.trim_edges = trim_edges
        self.method = "ols" if param.linear else None
        dt = self.logs[0].dt
        knots = max(1, round(knot_seconds / dt))
        self.surrogates = [surrogate(log, knots) for log in self.logs]
        self._torques: tuple[bytes, list[np.ndarray]] = (b"", [])
        self.residuals: list[np.ndarray] | None = None
        self.mismatch: np.ndarray | None = None
        rng = np.random.default_rng(seed)
        self.replicates = int(replicates)
        self.q_draws = [
            [rng.standard_normal(log.q.shape) for log in self.logs] for _ in range(replicates)
        ]
        self.tau_draws = [
            [rng.standard_normal(_torques(log).shape) for log in self.logs]
            for _ in range(replicates)
        ]

    def synthetic(self, theta: np.ndarray, replicate: int = 0) -> list[Log]:
        """The logs as they would be measured if the robot had parameters ``theta``.

        ``replicate`` selects one of the independent noise draws.
        """
        key = np.asarray(theta, dtype=float).tobytes()
        if self._torques[0] != key:
            # The noise-free torques are the same for every noise draw: compute them once.
            self._torques = (
                key,
                [predict_at(self.robot, self.param, theta, *s) for s in self.surrogates],
            )
        out = []
        for i, (log, s, tau, dq_, dt_) in enumerate(
            zip(
                self.logs,
                self.surrogates,
                self._torques[1],
                self.q_draws[replicate],
                self.tau_draws[replicate],
                strict=True,
            )
        ):
            measured = _measure(tau, _torques(log), dt_)
            if self.residuals is not None and self.mismatch is not None:
                # Joints the model cannot explain: their own residual, not white noise.
                mis = self.mismatch
                measured[:, mis] = tau[:, mis] + self.residuals[i][:, mis]
            out.append(
                Log(
                    t=log.t,
                    joint_names=log.joint_names,
                    q=_measure(s[0], log.q, dq_),
                    tau=measured,
                    source=f"synthetic copy of {log.source or 'log'}",
                )
            )
        return out

    def keep_residuals(self, theta: np.ndarray, joints: np.ndarray) -> None:
        """Carry the logs' own residual into the synthetic torques of ``joints``.

        Where the model class misses effects (stick-slip, unmodelled drive effects) the
        residual of ``theta`` on the logs (measured torque minus the torque of the surrogate
        motion) is larger than white noise and structured, and a white-noise copy would hide
        from the rehearsals what the filter must cope with: spikes that a narrow filter passes
        into the estimate. :func:`choose_filter` decides which joints (see MISMATCH).
        """
        self._torques = (b"", [])
        tau = [predict_at(self.robot, self.param, theta, *s) for s in self.surrogates]
        self.residuals = [log.tau - t for log, t in zip(self.logs, tau, strict=True)]
        self.mismatch = np.asarray(joints, dtype=int)

    def fit(
        self,
        logs: Sequence[Log],
        filter: RegressionFilter,
        start: np.ndarray,
        *,
        max_samples: int | None = REHEARSAL_SAMPLES,
        max_evaluations: int | None = REHEARSAL_EVALUATIONS,
    ) -> IdentificationResult:
        """The identification of ``logs`` with ``filter`` (OLS for linear models)."""
        # Rehearsals of poor filters are expected to identify poorly: no warnings.
        options = FitOptions(
            max_samples=max_samples,
            trim_edges=self.trim_edges,
            start=start,
            max_evaluations=max_evaluations,
        )
        return fit(
            self.robot,
            logs,
            self.param,
            filter,
            method=self.method,
            prior=start,
            options=options,
            structure=self.structure,
            warn=False,
        )

    def estimate(
        self,
        logs: Sequence[Log],
        filter: RegressionFilter,
        start: np.ndarray,
        *,
        max_samples: int | None = REHEARSAL_SAMPLES,
        max_evaluations: int | None = REHEARSAL_EVALUATIONS,
    ) -> np.ndarray:
        """θ̂ from ``logs`` with ``filter`` (ordinary least squares for linear models)."""
        options = {"max_samples": max_samples, "max_evaluations": max_evaluations}
        return self.fit(logs, filter, start, **options).theta


def _too_short(logs: Sequence[Log], dt: float) -> SignalError:
    """The error for logs too short for every candidate filter."""
    longest = max(logs, key=lambda log: log.n_samples)
    need = 4 * max(round(DEFAULT_SECONDS[0] / dt), min(DEFAULT_ORDERS) + 1, 2)
    return SignalError(
        f"{longest.source or 'log'}: {longest.n_samples} samples "
        f"({longest.n_samples * dt:.3g} s at {1 / dt:.4g} Hz), too short for the automatic "
        f"filter choice (its narrowest candidate needs {need} samples, {need * dt:.3g} s); "
        "record a longer log or give a filter (--filter harris:M:n)",
        file=longest.source,
    )


def choose_filter(
    robot: Robot,
    logs: Sequence[Log],
    param: Parametrization,
    *,
    start: np.ndarray,
    candidates: Sequence[RegressionFilter] | None = None,
    trim_edges: bool = True,
    seed: int = 0,
    knot_seconds: float = KNOT_SECONDS,
    pilot_seconds: float = PILOT_SECONDS,
    structure: LinearStructure | None = None,
) -> tuple[RegressionFilter, FilterSelection]:
    """Pick the candidate filter that identifies a synthetic copy of the logs best.

    Args:
        robot: the robot.
        logs: uniform-period logs with the robot's joints in order.
        param: the parametrization the identification will use.
        start: prior / starting parameters of that parametrization.
        candidates: filters to compare (default :func:`candidate_filters`).
        trim_edges: as in :func:`dynid.identification.samples.filter_logs`.
        seed: seed of the synthetic noise.
        knot_seconds: knot spacing of the surrogate spline [s].
        pilot_seconds: half-width of the pilot filter [s].
        structure: the base parameters of a linear ``param`` (default: computed here).

    Returns:
        The chosen filter and a :class:`FilterSelection` with every candidate's score.
    """
    if param.linear and structure is None:
        structure = LinearStructure.of(robot.model, param)
    dt = logs[0].dt
    shortest = window_bound(logs)
    explicit = candidates
    if candidates is None:
        candidates = candidate_filters(dt, shortest)
    if not candidates:
        raise _too_short(logs, dt)
    # Segments too short for even the narrowest candidate take no part in the rehearsals (the
    # identification leaves them out too).
    narrowest = min(int(c.half_width) for c in candidates)
    widest = max(int(c.half_width) for c in candidates)
    logs = [log for log in logs if log.n_samples > 2 * narrowest + 1] or list(logs)
    rehearsed = excerpt(logs, REHEARSAL_BUDGET, REHEARSAL_BLOCKS, 16 * widest)
    boot = Bootstrap(
        robot,
        rehearsed,
        param,
        seed=seed,
        knot_seconds=knot_seconds,
        trim_edges=trim_edges,
        replicates=REPLICATES,
        structure=structure,
    )
    pilot_m = int(np.clip(round(pilot_seconds / dt), 5, max(shortest // 4, 5)))
    pilot_filter = RegressionFilter(pilot_m, 4, dt=dt)
    real = boot.fit(logs, pilot_filter, start, max_evaluations=None)
    pilot = real.theta
    # Model mismatch: the pilot's residual on the real logs against its residual on a synthetic
    # copy where the model is right by construction (white noise, the same filter's distortion).
    copy = boot.fit(boot.synthetic(pilot, 0), pilot_filter, pilot, max_evaluations=None)
    floor = np.where(copy.residual_rms > 0, copy.residual_rms, np.inf)
    mismatch = np.flatnonzero(real.residual_rms > MISMATCH * floor)
    if mismatch.size:
        boot.keep_residuals(pilot, mismatch)
    synthetic = [boot.synthetic(pilot, r) for r in range(boot.replicates)]
    score = _Score(robot, param, pilot, structure)

    def rehearse(cand: RegressionFilter, replicate: int) -> float:
        try:
            return score(boot.estimate(synthetic[replicate], cand, pilot))
        except ValueError:
            return float("inf")

    # Successive halving: every candidate on the first noise draw, then the FINALISTS best ones
    # on the other draws too; the winner has the best mean (one draw alone lets a filter win by
    # luck: on the paper's steps, single-draw choices missed m1 by up to 28 %, three-draw ones by
    # at most 4.2 % over five seeds).
    candidates = list(candidates)
    draws = [[rehearse(c, 0)] for c in candidates]
    if explicit is None:
        best = int(np.argmin([d[0] for d in draws]))
        for cand in _neighbours(candidates, candidates[best], shortest):
            candidates.append(cand)
            draws.append([rehearse(cand, 0)])
    finalists = np.argsort([d[0] for d in draws])[:FINALISTS]
    for i in finalists:
        draws[i] += [rehearse(candidates[i], r) for r in range(1, boot.replicates)]
    scores = [float(np.mean(d)) for d in draws]
    best = int(finalists[np.argmin([scores[i] for i in finalists])])
    chosen = candidates[best]
    selection = FilterSelection(
        chosen=chosen.name,
        candidates=tuple(c.name for c in candidates),
        scores=tuple(scores),
        criterion=CRITERION,
    )
    return chosen, selection
