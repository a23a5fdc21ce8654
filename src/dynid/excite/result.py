"""The outcome of a design: the trajectory, the figures that judge it, and every start."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from dynid.excite.passband import PASSBAND_TOLERANCE
from dynid.simulation.setpoints import FourierSetpoint

if TYPE_CHECKING:
    from dynid.excite.collision import CollisionReport
    from dynid.excite.transition import Transition

__all__ = ["ExcitationResult", "StartResult"]


@dataclass(frozen=True)
class StartResult:
    """One start of the optimiser.

    Attributes:
        candidate: index c of the screened random trajectory the start came from (drawn with
            the seed sequence [seed, c]).
        condition_number: condition number reached (objective grid).
        objective: the criterion's value reached.
        feasible: whether the limits hold on the constraint grid.
        iterations: SLSQP iterations.
        seconds: wall time [s].
        message: SLSQP's exit message.
    """

    candidate: int
    condition_number: float
    objective: float
    feasible: bool
    iterations: int
    seconds: float
    message: str


@dataclass(frozen=True)
class ExcitationResult:
    """A designed excitation trajectory and the figures that judge it.

    Attributes:
        setpoint: the trajectory, a :class:`~dynid.simulation.setpoints.FourierSetpoint` with the
            robot's joint names (``.position``, ``.velocity``, ``.acceleration`` at any time).
        duration: length of the excitation [s] (a whole number of periods).
        period: period T [s].
        harmonics: number of harmonics H.
        base_frequency: 1/T [Hz].
        bandwidth: limit on the highest harmonic used for the design [Hz].
        passband: edge of the filter's accurate passband [Hz] (see
            :func:`~dynid.excite.passband.passband_edge`).
        filter_name: the filter the passband refers to.
        rest: whether the trajectory starts and ends at rest.
        criterion: the criterion's name in :data:`~dynid.excite.criterion.CRITERIA`.
        condition_number: condition number of the column-normalised base regressor over one
            period (``evaluation_points`` samples).
        log_det: mean log eigenvalue of the normalised information matrix ŶᵀŶ (≤ 0).
        baseline_condition_numbers: the same figure for random Fourier trajectories with the
            same harmonics and per-joint span (see :func:`~dynid.excite.baseline.random_fourier`).
        base_names: names of the base parameters (their leading standard parameter).
        information: det(M)^(1/r) of the information per sample M = YᵀΣ⁻¹Y/K over one period,
            rows weighted by the torque noise, in the orthonormal basis of the identifiable
            parameters (:mod:`dynid.excite.information`): independent of the base chosen.
        prediction_variance: mean variance of the predicted torque tr(Y_t M⁻¹ Y_tᵀ)/N_t at
            test states of the working region (units of σ²; independent of the base).
        baseline_information: ``information`` of every random trajectory.
        baseline_prediction_variance: ``prediction_variance`` of every random trajectory.
        notes: what the user should know (collision checks skipped or pairs excluded, ...).
        collision: the collision check of the design (``None``: not checked).
        terms: the joint terms designed for (``{joint: [terms]}``).
        payload: the link of the payload designed for (``None``: the whole robot).
        transitions: the moves (to the excitation's first pose, back to the start pose) that
            :meth:`execution` puts around the excitation (``None``: no start pose given).
        usage: peak share of each limit per joint on the output grid (every ``dt``):
            ``"position"`` (of the range within the margins, or of the fixed window around
            ``center``), ``"span"`` (peak-to-peak of the allowed span), ``"velocity"``,
            ``"acceleration"`` (of the given limits; 0 when none), ``"torque"`` (of the allowed
            torque, ``torque_fraction`` × effort limit).
        span: peak-to-peak motion of every joint [rad].
        center: middle of the motion of every joint [rad].
        starts: one :class:`StartResult` per start.
        seconds: wall time of the whole design [s].
        evaluations: objective evaluations (trajectories whose regressor was built).
        dt: sampling period of :meth:`sample` by default [s].
        joint_names: the robot's joints, in column order.
        passband_tolerance: relative error defining the passband.
    """

    setpoint: FourierSetpoint
    duration: float
    period: float
    harmonics: int
    base_frequency: float
    bandwidth: float
    passband: float
    filter_name: str
    rest: bool
    criterion: str
    condition_number: float
    log_det: float
    baseline_condition_numbers: np.ndarray
    base_names: tuple[str, ...]
    usage: dict[str, np.ndarray]
    span: np.ndarray
    center: np.ndarray
    starts: tuple[StartResult, ...]
    seconds: float
    evaluations: int
    dt: float
    joint_names: tuple[str, ...] = field(default=())
    passband_tolerance: float = PASSBAND_TOLERANCE
    information: float = float("nan")
    prediction_variance: float = float("nan")
    baseline_information: np.ndarray = field(default_factory=lambda: np.zeros(0))
    baseline_prediction_variance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    notes: tuple[str, ...] = ()
    collision: CollisionReport | None = None
    terms: dict[str, list[str]] = field(default_factory=dict)
    payload: str | None = None
    transitions: tuple[Transition, Transition] | None = None

    @property
    def information_ratio(self) -> float:
        """det^(1/r) of the design over the random median (> 1: more information)."""
        b = self.baseline_information
        return self.information / float(np.median(b)) if b.size else float("nan")

    @property
    def variance_ratio(self) -> float:
        """Prediction variance of the design over the random median (< 1: better)."""
        b = self.baseline_prediction_variance
        return self.prediction_variance / float(np.median(b)) if b.size else float("nan")

    @property
    def baseline_median(self) -> float:
        """Median condition number of the random trajectories (nan without any)."""
        b = self.baseline_condition_numbers
        return float(np.median(b)) if b.size else float("nan")

    @property
    def improvement(self) -> float:
        """Baseline median / achieved condition number (> 1: the design is better)."""
        return self.baseline_median / self.condition_number

    def sample(self, dt: float | None = None) -> tuple[np.ndarray, ...]:
        """(t, q, q̇, q̈) every ``dt`` [s] from 0 to the duration inclusive; arrays (K,), (K, n)."""
        dt = self.dt if dt is None else float(dt)
        t = dt * np.arange(round(self.duration / dt) + 1)
        sp = self.setpoint
        return t, sp.position(t), sp.velocity(t), sp.acceleration(t)

    def execution(self, dt: float | None = None) -> tuple[np.ndarray, ...]:
        """(t, q, q̇, q̈) of the whole executed trajectory every ``dt`` [s].

        The move from the start pose, the excitation (:meth:`sample`), the move back; without a
        start pose, the excitation alone. Every sample of the moves is at the same ``dt``, so a
        move's duration is a whole number of samples.
        """
        t, q, dq, ddq = self.sample(dt)
        if self.transitions is None:
            return t, q, dq, ddq
        dt = self.dt if dt is None else float(dt)
        # Each move stretched to a whole number of samples (never faster than planned).
        steps = int(np.ceil(self.transitions[0].duration / dt - 1e-9))
        move_in, move_out = (replace(m, duration=steps * dt) for m in self.transitions)
        ti = dt * np.arange(steps)
        qi, dqi, ddqi = move_in.states(ti)
        to = dt * np.arange(1, steps + 1)
        qo, dqo, ddqo = move_out.states(to)
        shift = ti.size * dt
        return (
            np.concatenate([ti, t + shift, t[-1] + shift + to]),
            np.vstack([qi, q, qo]),
            np.vstack([dqi, dq, dqo]),
            np.vstack([ddqi, ddq, ddqo]),
        )

    def summary(self) -> str:
        """A few lines for the terminal."""
        feasible = [s for s in self.starts if s.feasible]
        best = min(feasible, key=lambda s: s.objective) if feasible else None
        lines = [
            f"{len(self.joint_names)} joints, {self.harmonics} harmonics of "
            f"{self.base_frequency:.4g} Hz (period {self.period:.4g} s, highest "
            f"{self.harmonics * self.base_frequency:.4g} Hz; {self.filter_name} accurate to "
            f"{self.passband_tolerance * 100:g} % up to {self.passband:.4g} Hz), "
            f"{self.duration:g} s" + (", starts and ends at rest" if self.rest else ""),
            f"information det^(1/r) {self.information:.4g}, torque-prediction variance "
            f"{self.prediction_variance:.4g} σ² (independent of the base)"
            + (
                f"; random multisines with the same harmonics, spans and limits: median "
                f"{np.median(self.baseline_information):.4g} and "
                f"{np.median(self.baseline_prediction_variance):.4g} "
                f"({self.information_ratio:.2f}x the information, {self.variance_ratio:.2f}x "
                "the variance)"
                if self.baseline_information.size
                else ""
            ),
            f"condition number {self.condition_number:.4g} (column-normalised base regressor, "
            f"{len(self.base_names)} base parameters)"
            + (
                f"; random Fourier trajectories with the same harmonics and spans: median "
                f"{self.baseline_median:.4g} ({self.improvement:.1f}x higher)"
                if self.baseline_condition_numbers.size
                else ""
            ),
            f"optimised by {self.criterion} from {len(self.starts)} starts in "
            f"{self.seconds:.1f} s ({self.evaluations} trajectory evaluations)"
            + (f"; best start: candidate {best.candidate}" if best else ""),
            "peak use of the limits: "
            + ", ".join(
                f"{k} {float(np.max(v)):.0%}" for k, v in self.usage.items() if np.max(v) > 0
            ),
        ]
        if self.collision is not None:
            lines.append(self.collision.summary())
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly figures."""
        return {
            "joint_names": list(self.joint_names),
            "duration": self.duration,
            "period": self.period,
            "harmonics": self.harmonics,
            "base_frequency": self.base_frequency,
            "bandwidth": self.bandwidth,
            "passband": self.passband,
            "filter": self.filter_name,
            "rest": self.rest,
            "criterion": self.criterion,
            "condition_number": self.condition_number,
            "log_det": self.log_det,
            "baseline_condition_numbers": self.baseline_condition_numbers.tolist(),
            "baseline_median": self.baseline_median,
            "improvement": self.improvement,
            "information": self.information,
            "prediction_variance": self.prediction_variance,
            "baseline_information_median": _median(self.baseline_information),
            "baseline_prediction_variance_median": _median(self.baseline_prediction_variance),
            "information_ratio": self.information_ratio,
            "variance_ratio": self.variance_ratio,
            "terms": self.terms,
            "payload": self.payload,
            "collision": None if self.collision is None else self.collision.to_dict(),
            "notes": list(self.notes),
            "start": None if self.transitions is None else self.transitions[0].start.tolist(),
            "transition_seconds": None
            if self.transitions is None
            else self.transitions[0].duration,
            "usage": {k: v.tolist() for k, v in self.usage.items()},
            "span": self.span.tolist(),
            "center": self.center.tolist(),
            "seconds": self.seconds,
            "setpoint": self.setpoint.describe(),
        }


def _median(values: np.ndarray) -> float | None:
    return float(np.median(values)) if values.size else None
