r"""Joint set-points φ_r(t) for the closed-loop simulation, evaluated at any time (analytically).

The simulator evaluates the set-point at every Runge–Kutta stage time, not once per sample: a PD
law acting continuously on a set-point held constant over each sample makes the sampled torque
disagree with the sampled motion once both are filtered, which biased the arm4 identification by
about 10 % in a prototype (DESIGN.md). Every set-point here is therefore a function of continuous
time:

- :class:`StepSetpoint`: the paper's delayed steps through a first-order low-pass filter of limit
  frequency ω_g (section "Simulation"; 0.025 rad per sample, i.e. 25 rad/s at Δ = 1 ms), in
  closed form.
- :class:`FourierSetpoint`: a band-limited multisine (finite Fourier series) per joint.
- :class:`TrajectorySetpoint`: samples ``t, q[, dq, ddq]`` (e.g. a CSV from ``dynid excite``),
  interpolated by cubic or quintic Hermite splines.

All positions are in [rad] ([m] for prismatic joints), times in [s].
"""

from __future__ import annotations

import abc
import csv
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dynid.dynamics.rigid import gravity_torque, inverse_dynamics
from dynid.exceptions import ConstraintError, InputError, JointMismatchError, LogFormatError
from dynid.simulation.control import default_gains

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from dynid.model.robot import JointValues, Robot

__all__ = [
    "DEFAULT_CUTOFF",
    "FourierSetpoint",
    "Setpoint",
    "StepSetpoint",
    "TrajectorySetpoint",
]

#: The paper's limit frequency of the set-point low-pass: ω_g = 0.025 rad per sample, i.e.
#: 25 rad/s at Δ = 1 ms (section "Simulation").
DEFAULT_CUTOFF = 25.0


def _vector(name: str, value: ArrayLike, n: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0 and n is not None:
        arr = np.full(n, float(arr))
    if arr.ndim != 1 or (n is not None and arr.size != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise InputError(f"{name} has shape {np.shape(value)}, expected {want} (one per joint)")
    return arr


def _check_finite(name: str, arr: np.ndarray, joint_names: Sequence[str] | None = None) -> None:
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        idx = tuple(int(i) for i in bad[0])
        j = idx[-1]
        joint = joint_names[j] if joint_names is not None and j < len(joint_names) else None
        where = f" (joint {joint})" if joint else ""
        raise InputError(
            f"set-point {name}{list(idx)} = {arr[tuple(bad[0])]} is not finite{where}; "
            "give finite values",
            joint=joint,
        )


class Setpoint(abc.ABC):
    """A joint set-point φ_r(t), defined for every time t [s].

    Attributes:
        joint_names: the joints in column order, if the set-point knows them (``None``: the
            robot's joints in the robot's order).
    """

    joint_names: tuple[str, ...] | None = None

    @property
    @abc.abstractmethod
    def n_joints(self) -> int:
        """Number of joints n."""

    @abc.abstractmethod
    def position(self, t: ArrayLike) -> np.ndarray:
        """Set-point positions at times ``t`` (K,) [s] → (K, n) [rad]."""

    @property
    def duration(self) -> float | None:
        """Natural duration of the set-point [s] (``None`` if it has none)."""
        return None

    def describe(self) -> dict[str, Any]:
        """JSON-friendly description (stored in the simulated log's ``meta``)."""
        return {"type": type(self).__name__}

    def kinks(self) -> np.ndarray:
        """Sorted times [s] where the set-point's rate jumps (none here: a smooth set-point).

        The simulator does not let an RK4 step of several samples straddle one
        (``simulate(..., integrator=RK4(samples_per_step=N))``): Runge–Kutta's order drops there.
        """
        return np.empty(0)

    @staticmethod
    def _times(t: ArrayLike) -> np.ndarray:
        arr = np.asarray(t, dtype=float).reshape(-1)
        if not np.all(np.isfinite(arr)):
            raise InputError("set-point evaluated at non-finite times")
        return arr


class StepSetpoint(Setpoint):
    r"""Steps per joint through a first-order low-pass filter (the paper's set-point).

    Joint j starts at ``initial[j]`` and steps to ``levels[i, j]`` at ``times[i, j]``; the steps
    pass through :math:`\dot\varphi_r = \omega_g(s(t) - \varphi_r)`, whose response is evaluated
    in closed form:

    .. math:: \varphi_{rj}(t) = \varphi_{rj}(0) + \sum_i \Delta_{ij}
        \left(1 - e^{-\omega_{gj}\,\max(t - t_{ij},\, 0)}\right)

    with :math:`\Delta_{ij}` the jump of step i. The paper's set-point is one delayed step per
    joint (1-D ``times`` and ``levels``).

    Args:
        initial: set-point before the first step, (n,) [rad].
        times: step times, (m, n) or (n,) [s]; ``inf`` pads joints with fewer steps.
        levels: level after each step, same shape [rad].
        cutoff: limit frequency ω_g of the low-pass, scalar or (n,) [rad/s] (default 25 rad/s).

    Raises:
        InputError: shapes that do not match, non-finite levels, non-positive cutoff.
    """

    def __init__(
        self,
        initial: ArrayLike,
        times: ArrayLike,
        levels: ArrayLike,
        cutoff: ArrayLike = DEFAULT_CUTOFF,
        joint_names: Sequence[str] | None = None,
    ) -> None:
        self.initial = _vector("initial", initial)
        n = self.initial.size
        times = np.asarray(times, dtype=float)
        levels = np.asarray(levels, dtype=float)
        if times.ndim == 1:
            times = times[None, :]
        if levels.ndim == 1:
            levels = levels[None, :]
        if times.ndim != 2 or times.shape[1] != n or levels.shape != times.shape:
            raise InputError(
                f"step times {np.shape(times)} and levels {np.shape(levels)} must both have shape "
                f"(m, {n}) (m steps per joint)"
            )
        self.joint_names = tuple(joint_names) if joint_names is not None else None
        _check_finite("initial", self.initial, self.joint_names)
        _check_finite("levels", levels, self.joint_names)
        if np.any(np.isnan(times)) or np.any(times == -np.inf):
            raise InputError("step times must be finite (or +inf for no step)")
        order = np.argsort(times, axis=0, kind="stable")
        self.times = np.take_along_axis(times, order, axis=0)
        self.levels = np.take_along_axis(levels, order, axis=0)
        self.cutoff = _vector("cutoff", cutoff, n)
        if np.any(~np.isfinite(self.cutoff)) or np.any(self.cutoff <= 0):
            raise InputError(f"low-pass cutoff must be > 0 [rad/s], got {self.cutoff.tolist()}")
        prev = np.vstack([self.initial[None, :], self.levels[:-1]])
        # A padded (inf) step must not change the level.
        self._jumps = np.where(np.isfinite(self.times), self.levels - prev, 0.0)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.initial.size)

    def position(self, t: ArrayLike) -> np.ndarray:
        """Set-point at times ``t`` (K,) [s] → (K, n) [rad]."""
        t = self._times(t)
        out = np.empty((t.size, self.n_joints))
        chunk = max(1, 2_000_000 // max(1, self._jumps.size))
        for a in range(0, t.size, chunk):
            tt = t[a : a + chunk, None, None]
            elapsed = np.maximum(tt - self.times[None], 0.0)
            response = -np.expm1(-self.cutoff * elapsed)
            out[a : a + chunk] = self.initial + np.einsum("kmn,mn->kn", response, self._jumps)
        return out

    def kinks(self) -> np.ndarray:
        """The step times [s] (every joint's): the low-passed set-point's rate jumps there."""
        t = np.sort(self.times[np.isfinite(self.times) & (self._jumps != 0)])
        return t[np.concatenate([[True], np.diff(t) > 0])] if t.size else t

    def velocity(self, t: ArrayLike) -> np.ndarray:
        """Set-point rate at times ``t`` (K,) [s] → (K, n) [rad/s] (right derivative at steps)."""
        t = self._times(t)
        elapsed = t[:, None, None] - self.times[None]
        active = elapsed >= 0
        rate = np.where(
            active, self.cutoff * np.exp(-self.cutoff * np.where(active, elapsed, 0)), 0
        )
        return np.einsum("kmn,mn->kn", rate, self._jumps)

    def describe(self) -> dict[str, Any]:
        """Description for the log's ``meta``."""
        return {
            "type": "StepSetpoint",
            "initial": self.initial.tolist(),
            "times": np.where(np.isfinite(self.times), self.times, -1.0).tolist(),
            "levels": self.levels.tolist(),
            "cutoff": self.cutoff.tolist(),
        }

    @classmethod
    def default(
        cls,
        robot: Robot,
        duration: float,
        *,
        center: JointValues | None = None,
        amplitude: JointValues | None = None,
        period: float | None = None,
        cutoff: float = DEFAULT_CUTOFF,
        kp: JointValues | None = None,
        natural_frequency: float | None = None,
        torque_fraction: float = 0.6,
        seed: int = 0,
    ) -> StepSetpoint:
        r"""The default step excitation: delayed, staggered steps on every joint.

        Every joint steps every ``period`` seconds (default: ``min(4, duration / 3)``) between
        levels drawn (seeded) from ``center ± amplitude`` on alternating sides of the centre,
        joint j delayed by j·period/n so that the joints start moving at different times (the
        paper's "different delay for every part") and the arm passes through many
        configurations.

        The PD torque right after a step is about :math:`K_{pj} A_j`, so each amplitude is also
        limited to ``torque_fraction`` of the torque the effort limit leaves beyond gravity at
        the centre: :math:`A_j \le f (\tau_{max,j} - |g_j|) / K_{pj}`.

        Args:
            robot: the :class:`~dynid.model.robot.Robot` (joint and effort limits).
            duration: length of the excitation [s].
            center: centre of the levels, (n,) or {joint: value} [rad] (default: mid-range of
                each joint, limited to ±π/2; a mapping sets only the joints it names).
            amplitude: largest deviation of the levels from the centre, scalar, (n,) or
                {joint: value} [rad] (default: 0.5 rad, within 80 % of the distance to the joint
                limits and the torque budget).
            period: time between two steps of a joint [s].
            cutoff: limit frequency ω_g of the low-pass [rad/s].
            kp: the proportional gains the steps are meant for, (n,) or {joint: value}
                [N·m/rad] (default: :func:`dynid.simulation.control.default_gains` at the centre,
                also for the joints a mapping leaves out).
            natural_frequency: ω_n of those default gains [rad/s] (default: the simulator's).
            torque_fraction: share of the torque budget a step may use.
            seed: seed of the level draws.

        Raises:
            ConstraintError: if the centre is outside the joint limits or gravity alone exceeds
                an effort limit there.
        """
        n = robot.nq
        if not duration > 0:
            raise InputError(f"duration must be > 0 [s], got {duration}")
        center, amplitude = _center_amplitude(robot, center, amplitude, 0.5)
        if kp is None or isinstance(kp, Mapping):
            if natural_frequency is None:
                kp_default, _ = default_gains(robot, center)
            else:
                kp_default, _ = default_gains(robot, center, natural_frequency)
            kp = kp_default if kp is None else robot.joint_vector(kp, "kp", kp_default)
        kp = _vector("kp", kp, n)
        budget = _torque_budget(robot, center)
        with np.errstate(divide="ignore"):
            amplitude = np.minimum(amplitude, torque_fraction * budget / kp)
        if period is None:
            period = min(4.0, duration / 3.0)
        if not period > 0:
            raise InputError(f"step period must be > 0 [s], got {period}")
        delays = period * np.arange(n) / n
        m = max(1, math.ceil(duration / period))
        times = 0.25 + delays[None, :] + period * np.arange(m)[:, None]
        rng = np.random.default_rng(seed)
        # Alternate above and below the centre so that successive steps are large.
        signs = np.where(np.arange(m) % 2 == 0, 1.0, -1.0)[:, None] * np.where(
            np.arange(n) % 2 == 0, 1.0, -1.0
        )
        levels = center + amplitude * signs * rng.uniform(0.5, 1.0, size=(m, n))
        times = np.where(times < duration, times, np.inf)
        return cls(center, times, levels, cutoff, joint_names=robot.joint_names)


def _torque_budget(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Effort limit minus |gravity torque| at ``q``, per joint [N·m] (inf without a limit)."""
    effort = np.where(robot.effort_limit > 0, robot.effort_limit, np.inf)
    budget = effort - np.abs(gravity_torque(robot.model, robot.data, q))
    if np.any(budget <= 0):
        j = int(np.flatnonzero(budget <= 0)[0])
        raise ConstraintError(
            f"gravity alone exceeds the effort limit of joint {robot.joint_names[j]} at the "
            f"excitation centre {np.round(q, 4).tolist()}; choose another centre",
            joint=robot.joint_names[j],
        )
    return budget


def _center_amplitude(
    robot: Robot,
    center: JointValues | None,
    amplitude: JointValues | None,
    default_amplitude: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Centre and amplitude of a default excitation, kept inside 80 % of the joint ranges.

    A mapping joint → value sets those joints; the others keep the default.
    """
    n = robot.nq
    lower, upper = robot.lower, robot.upper
    finite = np.isfinite(lower) & np.isfinite(upper)
    mid = np.where(finite, 0.5 * (lower + upper), 0.0)
    default_center = np.clip(mid, -np.pi / 2, np.pi / 2)
    if center is None:
        center = default_center
    elif isinstance(center, Mapping):
        center = robot.joint_vector(center, "center", default_center)
    center = _vector("center", center, n)
    _check_finite("center", center, robot.joint_names)
    outside = (center <= lower) | (center >= upper)
    if np.any(outside):
        j = int(np.flatnonzero(outside)[0])
        raise ConstraintError(
            f"excitation centre {center[j]:.4g} of joint {robot.joint_names[j]} is outside its "
            f"limits [{lower[j]:.4g}, {upper[j]:.4g}]",
            joint=robot.joint_names[j],
        )
    room = 0.8 * np.minimum(center - lower, upper - center)
    if amplitude is None:
        amplitude = default_amplitude
    elif isinstance(amplitude, Mapping):
        amplitude = robot.joint_vector(amplitude, "amplitude", default_amplitude)
    amplitude = _vector("amplitude", amplitude, n)
    if np.any(~np.isfinite(amplitude)) or np.any(amplitude < 0):
        raise InputError(f"amplitudes must be finite and >= 0 [rad], got {amplitude.tolist()}")
    return center, np.minimum(amplitude, room)


class FourierSetpoint(Setpoint):
    r"""A finite Fourier series (multisine) per joint: band-limited, analytic.

    .. math:: \varphi_{rj}(t) = c_j + \sum_{k=1}^{H} a_{jk}\sin(k\omega_f t)
        + b_{jk}\cos(k\omega_f t)

    The spectrum holds exactly the harmonics kω_f, so the set-point is band-limited to Hω_f — the
    paper insists that the set-point spectrum be limited for inverse-model identification
    (section "Identification").

    Args:
        center: offsets c, (n,) [rad].
        sine: sine coefficients a, (n, H) [rad].
        cosine: cosine coefficients b, (n, H) [rad].
        base_frequency: ω_f [rad/s] (period 2π/ω_f).

    Raises:
        InputError: shapes that do not match, non-finite coefficients, ω_f <= 0.
    """

    def __init__(
        self,
        center: ArrayLike,
        sine: ArrayLike,
        cosine: ArrayLike,
        base_frequency: float,
        joint_names: Sequence[str] | None = None,
    ) -> None:
        self.center = _vector("center", center)
        n = self.center.size
        self.sine = np.asarray(sine, dtype=float)
        self.cosine = np.asarray(cosine, dtype=float)
        if self.sine.ndim != 2 or self.sine.shape[0] != n or self.cosine.shape != self.sine.shape:
            raise InputError(
                f"Fourier coefficients have shapes {np.shape(sine)} and {np.shape(cosine)}, "
                f"expected ({n}, H) each"
            )
        self.joint_names = tuple(joint_names) if joint_names is not None else None
        for name, arr in (("center", self.center), ("sine", self.sine), ("cosine", self.cosine)):
            _check_finite(name, arr.T if arr.ndim == 2 else arr, self.joint_names)
        if not (np.isfinite(base_frequency) and base_frequency > 0):
            raise InputError(f"base frequency must be > 0 [rad/s], got {base_frequency}")
        self.base_frequency = float(base_frequency)
        self._k = np.arange(1, self.sine.shape[1] + 1, dtype=float)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.center.size)

    @property
    def harmonics(self) -> int:
        """Number of harmonics H."""
        return int(self._k.size)

    @property
    def max_frequency(self) -> float:
        """Highest frequency in the set-point, Hω_f [rad/s]."""
        return self.harmonics * self.base_frequency

    def derivative(self, t: ArrayLike, order: int = 0) -> np.ndarray:
        r"""Derivative of the given order at times ``t`` (K,) [s] → (K, n) [rad/s^order].

        With :math:`a\sin\theta + b\cos\theta = \mathrm{Re}((b - ia)e^{i\theta})`, the series
        and its derivatives are :math:`\mathrm{Re}\sum_k (ik\omega_f)^p (b_k - ia_k)
        e^{ik\omega_f t}`: one complex matrix product.
        """
        t = self._times(t)
        w = self._k * self.base_frequency  # (H,) [rad/s]
        coef = ((1j * w) ** order)[:, None] * (self.cosine - 1j * self.sine).T  # (H, n)
        out = np.empty((t.size, self.n_joints))
        chunk = 50_000
        for a in range(0, t.size, chunk):
            # e^{ikω_f t} as powers of e^{iω_f t}: one complex product per harmonic instead of a
            # sine and a cosine (rounding grows like k·1e-16, negligible for H in the hundreds).
            base = np.exp(1j * self.base_frequency * t[a : a + chunk])
            power = np.cumprod(np.broadcast_to(base[:, None], (base.size, w.size)), axis=1)
            out[a : a + chunk] = (power @ coef).real
        if order == 0:
            out += self.center
        return out

    def position(self, t: ArrayLike) -> np.ndarray:
        """Set-point at times ``t`` (K,) [s] → (K, n) [rad]."""
        return self.derivative(t, 0)

    def velocity(self, t: ArrayLike) -> np.ndarray:
        """Set-point rate (K, n) [rad/s]."""
        return self.derivative(t, 1)

    def acceleration(self, t: ArrayLike) -> np.ndarray:
        """Set-point acceleration (K, n) [rad/s²]."""
        return self.derivative(t, 2)

    def describe(self) -> dict[str, Any]:
        """Description for the log's ``meta``."""
        return {
            "type": "FourierSetpoint",
            "center": self.center.tolist(),
            "sine": self.sine.tolist(),
            "cosine": self.cosine.tolist(),
            "base_frequency": self.base_frequency,
        }

    @classmethod
    def default(
        cls,
        robot: Robot,
        duration: float,
        *,
        center: JointValues | None = None,
        amplitude: JointValues | None = None,
        harmonics: int | None = None,
        max_frequency: float = 6.0,
        velocity_fraction: float = 0.5,
        torque_fraction: float = 0.6,
        seed: int = 0,
    ) -> FourierSetpoint:
        r"""The default Fourier excitation: a random-phase multisine per joint, within limits.

        Period = ``duration`` (the log holds one full period and the harmonics fall on its
        frequency grid), ω_f = 2π/duration, harmonics up to ``max_frequency`` (default 6 rad/s,
        inside the accurate passband of the regressive filters that identification uses). Each
        harmonic k gets the amplitude ∝ 1/k (equal velocity amplitudes) and a seeded random
        phase. Every joint is then scaled, on a grid of 40 points per period of the highest
        harmonic, so that its peak deviation from ``center`` is at most ``amplitude``, its peak
        rate at most ``velocity_fraction`` of the velocity limit, and the torque that tracks the
        set-point exactly (RNEA along it) at most ``torque_fraction`` of the effort limit.

        Args:
            robot: the :class:`~dynid.model.robot.Robot` (joint, velocity and effort limits).
            duration: period of the series [s].
            center: centre, (n,) or {joint: value} [rad] (default: mid-range, limited to ±π/2;
                a mapping sets only the joints it names).
            amplitude: peak deviation from the centre, scalar, (n,) or {joint: value} [rad]
                (default 0.8 rad, within 80 % of the distance to the joint limits).
            harmonics: number of harmonics H (default: as many as fit below ``max_frequency``).
            max_frequency: highest harmonic frequency [rad/s] when ``harmonics`` is None.
            velocity_fraction: share of the velocity limit the set-point rate may use.
            torque_fraction: share of the effort limit the tracking torque may use.
            seed: seed of the phases.

        Raises:
            ConstraintError: no harmonic below ``max_frequency`` for this duration, or gravity
                alone exceeds an effort limit at the centre.
        """
        n = robot.nq
        if not duration > 0:
            raise InputError(f"duration must be > 0 [s], got {duration}")
        center, amplitude = _center_amplitude(robot, center, amplitude, 0.8)
        wf = 2 * np.pi / duration
        if harmonics is None:
            harmonics = int(np.floor(max_frequency / wf + 1e-9))
        if harmonics < 1:
            raise ConstraintError(
                f"no harmonic of 2π/{duration:g} s = {wf:.3g} rad/s fits below the maximum "
                f"frequency {max_frequency:g} rad/s; use a longer duration or a higher maximum"
            )
        rng = np.random.default_rng(seed)
        k = np.arange(1, harmonics + 1)
        phase = rng.uniform(0, 2 * np.pi, size=(n, harmonics))
        sine, cosine = np.cos(phase) / k, np.sin(phase) / k
        grid = np.linspace(0, duration, int(40 * harmonics) + 1)
        shape = cls(np.zeros(n), sine, cosine, wf)
        # A signal band-limited to ω_H peaks at most 1/cos(ω_H Δ/2) above its largest sample on a
        # grid of spacing Δ (here π/40 per highest harmonic): the bounds hold between samples too.
        margin = np.cos(0.5 * harmonics * wf * (grid[1] - grid[0]))
        peak = np.abs(shape.position(grid)).max(axis=0) / margin
        peak_rate = np.abs(shape.velocity(grid)).max(axis=0) / margin
        vlim = robot.velocity_limit
        vmax = velocity_fraction * np.where(vlim > 0, vlim, np.inf)
        scale = np.minimum(amplitude / peak, vmax / peak_rate)
        effort = torque_fraction * np.where(robot.effort_limit > 0, robot.effort_limit, np.inf)
        _torque_budget(robot, center)
        model, data = robot.model, robot.data
        # The tracking torque is not linear in the scale (gravity, Coriolis): shrink the joints
        # that exceed their share and re-check, a few times.
        for _ in range(20):
            sp = cls(center, sine * scale[:, None], cosine * scale[:, None], wf)
            tau = inverse_dynamics(
                model, data, sp.position(grid), sp.velocity(grid), sp.acceleration(grid)
            )
            ratio = np.abs(tau).max(axis=0) / effort
            if np.all(ratio <= 1.0):
                break
            scale = scale * np.where(ratio > 1.0, 0.9 / ratio, 1.0)
        else:
            j = int(np.argmax(ratio))
            raise ConstraintError(
                f"cannot keep the Fourier excitation within {torque_fraction:.0%} of the effort "
                f"limit of joint {robot.joint_names[j]}; lower the amplitude or the frequency",
                joint=robot.joint_names[j],
            )
        return cls(
            center,
            sine * scale[:, None],
            cosine * scale[:, None],
            wf,
            joint_names=robot.joint_names,
        )


class TrajectorySetpoint(Setpoint):
    """A sampled trajectory used as the set-point, interpolated between samples.

    With positions only: a cubic spline; with velocities: cubic Hermite; with velocities and
    accelerations: quintic Hermite (exact for the samples of ``dynid excite``). Before the first
    and after the last sample the end positions are held.

    Args:
        t: sample times (K,) [s], strictly increasing.
        q: positions (K, n) [rad].
        dq: velocities (K, n) [rad/s], optional.
        ddq: accelerations (K, n) [rad/s²], optional (needs ``dq``).
        joint_names: joint of each column.
        source: file the samples came from (for messages).

    Raises:
        InputError: shapes, non-finite values, times not increasing.
    """

    def __init__(
        self,
        t: ArrayLike,
        q: ArrayLike,
        dq: ArrayLike | None = None,
        ddq: ArrayLike | None = None,
        joint_names: Sequence[str] | None = None,
        source: str | None = None,
    ) -> None:
        # Imported here, for trajectories only: at module top scipy.interpolate would add about
        # a third of a second to every `dynid simulate` (its ≥ 20× real time is for the whole
        # command, and the default set-points need no spline).
        from scipy.interpolate import BPoly, CubicHermiteSpline, CubicSpline, PPoly

        where = f"{source}: " if source else ""
        self.t = np.asarray(t, dtype=float).reshape(-1)
        self.q = np.asarray(q, dtype=float)
        if self.q.ndim == 1:
            self.q = self.q[:, None]
        if self.q.ndim != 2 or self.q.shape[0] != self.t.size:
            raise InputError(
                f"{where}positions have shape {np.shape(q)}, expected ({self.t.size}, n)"
            )
        if self.t.size < 2:
            raise InputError(f"{where}a trajectory set-point needs at least 2 samples")
        self.source = source
        self.joint_names = tuple(joint_names) if joint_names is not None else None
        if self.joint_names is not None and len(self.joint_names) != self.q.shape[1]:
            raise InputError(
                f"{where}{len(self.joint_names)} joint names for {self.q.shape[1]} columns"
            )
        if ddq is not None and dq is None:
            raise InputError(f"{where}accelerations given without velocities")
        self.dq = None if dq is None else np.asarray(dq, dtype=float).reshape(self.q.shape)
        self.ddq = None if ddq is None else np.asarray(ddq, dtype=float).reshape(self.q.shape)
        _check_finite("t", self.t)
        for name in ("q", "dq", "ddq"):
            arr = getattr(self, name)
            if arr is not None:
                _check_finite(name, arr, self.joint_names)
        steps = np.diff(self.t)
        if np.any(steps <= 0):
            k = int(np.flatnonzero(steps <= 0)[0]) + 1
            raise InputError(
                f"{where}times must increase strictly (sample {k}: {self.t[k]} after "
                f"{self.t[k - 1]})",
                file=source,
                row=k,
            )
        self._spline: BPoly | PPoly
        if self.ddq is not None:
            assert self.dq is not None  # accelerations without velocities are refused above
            self._spline = BPoly.from_derivatives(self.t, np.stack([self.q, self.dq, self.ddq], 1))
        elif self.dq is not None:
            self._spline = CubicHermiteSpline(self.t, self.q, self.dq, axis=0)
        else:
            self._spline = CubicSpline(self.t, self.q, axis=0)

    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return int(self.q.shape[1])

    @property
    def duration(self) -> float:
        """Time of the last sample [s] (the simulation starts at t = 0)."""
        return float(self.t[-1])

    def position(self, t: ArrayLike) -> np.ndarray:
        """Set-point at times ``t`` (K,) [s] → (K, n) [rad]."""
        t = np.clip(self._times(t), self.t[0], self.t[-1])
        return np.asarray(self._spline(t), dtype=float).reshape(t.size, self.n_joints)

    def reorder(self, joint_names: Sequence[str]) -> TrajectorySetpoint:
        """The same trajectory with columns in the order of ``joint_names``.

        Raises:
            JointMismatchError: if the trajectory lacks some of the joints or has others.
        """
        if self.joint_names is None:
            raise JointMismatchError("trajectory has no joint names to reorder by")
        mine, want = set(self.joint_names), set(joint_names)
        if mine != want:
            where = f"{self.source}: " if self.source else "trajectory: "
            missing = [j for j in joint_names if j not in mine]
            extra = [j for j in self.joint_names if j not in want]
            parts = []
            if missing:
                parts.append(f"no columns for joints {', '.join(missing)}")
            if extra:
                parts.append(f"unknown joints {', '.join(extra)}")
            raise JointMismatchError(
                f"{where}{'; '.join(parts)} (robot joints: {', '.join(joint_names)})",
                file=self.source,
                joint=(missing or extra)[0],
            )
        idx = [self.joint_names.index(j) for j in joint_names]
        return TrajectorySetpoint(
            self.t,
            self.q[:, idx],
            None if self.dq is None else self.dq[:, idx],
            None if self.ddq is None else self.ddq[:, idx],
            joint_names=tuple(joint_names),
            source=self.source,
        )

    def describe(self) -> dict[str, Any]:
        """Description for the log's ``meta``."""
        kind = (
            "quintic"
            if self.ddq is not None
            else "cubic-hermite"
            if self.dq is not None
            else "cubic"
        )
        return {
            "type": "TrajectorySetpoint",
            "source": self.source,
            "samples": int(self.t.size),
            "interpolation": kind,
            "t_end": self.duration,
        }

    @classmethod
    def from_csv(
        cls, path: str | os.PathLike[str], joint_names: Sequence[str] | None = None
    ) -> TrajectorySetpoint:
        """Read a trajectory CSV: header ``t, q_<joint>...[, dq_<joint>...][, ddq_<joint>...]``.

        Args:
            path: the CSV file (as written by ``dynid excite``).
            joint_names: reorder the columns to these joints (and check that they match).

        Raises:
            LogFormatError: missing file or columns, text in a number (naming row and column).
            JointMismatchError: joints of the file that do not match ``joint_names``.
        """
        path = Path(path)
        src = str(path)
        if not path.is_file():
            raise LogFormatError(f"{path}: no such set-point file", file=src)
        with open(path, encoding="utf-8", newline="") as fh:
            rows = list(csv.reader(fh))
        if not rows:
            raise LogFormatError(f"{path}: empty file", file=src)
        header = [h.strip() for h in rows[0]]
        if "t" not in header:
            raise LogFormatError(f"{path}: no column 't' (found: {', '.join(header)})", file=src)
        joints = [h[2:] for h in header if h.startswith("q_")]
        if not joints:
            raise LogFormatError(
                f"{path}: no q_<joint> columns (found: {', '.join(header)})", file=src
            )
        values = np.empty((len(rows) - 1, len(header)))
        for r, row in enumerate(rows[1:], start=1):
            if len(row) != len(header):
                raise LogFormatError(
                    f"{path}: row {r + 1} has {len(row)} fields, the header has {len(header)}",
                    file=src,
                    row=r + 1,
                )
            for c, cell in enumerate(row):
                try:
                    values[r - 1, c] = float(cell)
                except ValueError:
                    raise LogFormatError(
                        f"{path}: row {r + 1}, column {header[c]}: {cell!r} is not a number",
                        file=src,
                        row=r + 1,
                        column=header[c],
                    ) from None
        bad = np.argwhere(~np.isfinite(values))
        if bad.size:
            r, c = (int(i) for i in bad[0])
            raise LogFormatError(
                f"{path}: row {r + 2}, column {header[c]}: value {values[r, c]} is not finite",
                file=src,
                row=r + 2,
                column=header[c],
            )

        def block(prefix: str) -> np.ndarray | None:
            cols = [f"{prefix}{j}" for j in joints]
            present = [c in header for c in cols]
            if not any(present):
                return None
            if not all(present):
                missing = [c for c, p in zip(cols, present, strict=True) if not p]
                raise LogFormatError(
                    f"{path}: columns {', '.join(missing)} missing ({prefix}<joint> must be given "
                    "for every joint or none)",
                    file=src,
                    column=missing[0],
                )
            return values[:, [header.index(c) for c in cols]]

        q, dq, ddq = block("q_"), block("dq_"), block("ddq_")
        assert q is not None  # the joints are those of the q_ columns
        if ddq is not None and dq is None:
            ddq = None
        traj = cls(values[:, header.index("t")], q, dq, ddq, joints, source=src)
        return traj.reorder(joint_names) if joint_names is not None else traj
