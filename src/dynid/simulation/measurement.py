r"""Measurement model of simulated sensors: N-bit A/D quantisation plus Gaussian noise.

The paper's noisy logs come from a 16-bit A/D converter with additive random noise: "the total
value of the measurement noise will be determined by the sum of random and quantization noise"
(section "Identification and Measurement Noise"). A joint signal x (position [rad] or torque
[N·m]) is measured as

.. math:: \tilde x = \mathrm{lo} + \Delta_q\,\mathrm{clip}\big(\mathrm{round}((x + e - \mathrm{lo})
    / \Delta_q),\ 0,\ 2^b - 1\big), \qquad \Delta_q = (\mathrm{hi} - \mathrm{lo}) / 2^b,
    \quad e \sim \mathcal N(0, \sigma^2)

over the converter range [lo, hi) (default: [−π, π) for joint angles, ± the effort limit for
torques): the noise acts on the analogue signal before conversion, and values outside the range
saturate at the end codes.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dynid.exceptions import DynidWarning, InputError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from dynid.model.robot import Robot

__all__ = ["Measurement"]


def _ranges(name: str, value: ArrayLike, n: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape == (2,):
        arr = np.tile(arr, (n, 1))
    if arr.shape != (n, 2):
        raise InputError(
            f"{name} must be (lo, hi) or one (lo, hi) per joint, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)) or np.any(arr[:, 1] <= arr[:, 0]):
        raise InputError(f"{name} must be finite with lo < hi, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class Measurement:
    """Quantisation and noise of the simulated position and torque sensors.

    Attributes:
        bits: resolution of the A/D converter (paper: 16); 0 = no quantisation.
        position_range: converter range (lo, hi) of the joint positions [rad], or one per joint
            as an (n, 2) array; ``None`` = each joint's position limits (paper: [−π, π)).
        torque_range: converter range of the torques [N·m]; ``None`` = ± each joint's effort
            limit (joints without a usable one, 0 or ≥ 1e12: 1.25 × the largest |τ| of the log).
        noise: σ of the additive Gaussian noise in LSB of the converter (paper's noisy log: 1).
        position_noise: σ of the position noise [rad]; overrides ``noise`` for positions.
        torque_noise: σ of the torque noise [N·m]; overrides ``noise`` for torques.

    ``Measurement(bits=0, noise=0)`` (or :meth:`exact`) measures exactly.
    """

    bits: int = 16
    position_range: ArrayLike | None = (-math.pi, math.pi)
    torque_range: ArrayLike | None = None
    noise: float = 1.0
    position_noise: float | None = None
    torque_noise: float | None = None

    def __post_init__(self) -> None:
        if int(self.bits) != self.bits or not 0 <= self.bits <= 52:
            raise InputError(
                f"bits must be an integer in 0..52 (0 = no quantisation), got {self.bits}"
            )
        for name in ("noise", "position_noise", "torque_noise"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value >= 0):
                raise InputError(f"{name} must be finite and >= 0, got {value}")
        if self.bits == 0 and self.noise > 0:
            explicit = self.position_noise is not None and self.torque_noise is not None
            if not explicit:
                raise InputError(
                    "noise is given in LSB, which needs bits > 0; with bits=0 give position_noise "
                    "[rad] and torque_noise [N·m] (or noise=0 for exact measurements)"
                )

    @classmethod
    def exact(cls) -> Measurement:
        """Measurements equal to the truth (no quantisation, no noise)."""
        return cls(bits=0, noise=0.0)

    @property
    def is_exact(self) -> bool:
        """True if the measurement returns the truth unchanged."""
        return (
            self.bits == 0
            and (self.position_noise or 0.0) == 0.0
            and (self.torque_noise or 0.0) == 0.0
        )

    def resolve(self, robot: Robot, tau: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Converter ranges, LSBs and noise σ per joint for ``robot``.

        Args:
            robot: the :class:`~dynid.model.robot.Robot` (limits).
            tau: true torques (K, n) [N·m], used for joints without an effort limit.

        Returns:
            ``position_range``, ``torque_range`` (n, 2); ``position_lsb``, ``torque_lsb``,
            ``position_sigma``, ``torque_sigma`` (n,) [rad] / [N·m] (LSB = 0 when bits = 0).
        """
        n = robot.nq
        if self.position_range is None:
            lo, hi = robot.lower, robot.upper
            ok = np.isfinite(hi - lo) & (hi > lo) & (hi - lo < 1e6)
            prange = np.column_stack([np.where(ok, lo, -np.pi), np.where(ok, hi, np.pi)])
        else:
            prange = _ranges("position_range", self.position_range, n)
        if self.torque_range is None:
            effort = robot.effort_limit
            # URDFs without a usable limit give 0 (or a huge placeholder): use the data instead.
            ok = np.isfinite(effort) & (effort > 0) & (effort < 1e12)
            if not np.all(ok):
                peak = np.abs(tau).max(axis=0) if tau is not None else np.ones(n)
                effort = np.where(ok, effort, 1.25 * np.maximum(peak, 1e-9))
            trange = np.column_stack([-effort, effort])
        else:
            trange = _ranges("torque_range", self.torque_range, n)
        levels = 2.0**self.bits if self.bits else 0.0
        plsb = (prange[:, 1] - prange[:, 0]) / levels if levels else np.zeros(n)
        tlsb = (trange[:, 1] - trange[:, 0]) / levels if levels else np.zeros(n)
        psig = (
            np.full(n, self.position_noise)
            if self.position_noise is not None
            else self.noise * plsb
        )
        tsig = np.full(n, self.torque_noise) if self.torque_noise is not None else self.noise * tlsb
        return {
            "position_range": prange,
            "torque_range": trange,
            "position_lsb": plsb,
            "torque_lsb": tlsb,
            "position_sigma": psig,
            "torque_sigma": tsig,
        }

    def apply(
        self,
        robot: Robot,
        q: np.ndarray,
        tau: np.ndarray,
        rng: np.random.Generator | int | None = 0,
    ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
        """Measure the true positions and torques.

        Args:
            robot: the :class:`~dynid.model.robot.Robot` (limits, joint names).
            q: true positions (K, n) [rad].
            tau: true torques (K, n) [N·m].
            rng: a numpy ``Generator`` or a seed; positions are drawn before torques.

        Returns:
            Measured positions (K, n) [rad], measured torques (K, n) [N·m], and a JSON-friendly
            description (ranges, LSB, σ, number of saturated samples per joint).

        Warns:
            DynidWarning: if some samples saturate the converter (naming the joints).
        """
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        res = self.resolve(robot, tau)
        info: dict[str, Any] = {  # JSON-able
            "bits": int(self.bits),
            **{k: v.tolist() for k, v in res.items()},
        }
        out = []
        for kind, x in (("position", q), ("torque", tau)):
            x = np.asarray(x, dtype=float)
            sigma = res[f"{kind}_sigma"]
            y = x + rng.standard_normal(x.shape) * sigma if np.any(sigma) else x.copy()
            sat = np.zeros(x.shape[1], dtype=int)
            if self.bits:
                lo = res[f"{kind}_range"][:, 0]
                lsb = res[f"{kind}_lsb"]
                code = np.rint((y - lo) / lsb)
                top = 2.0**self.bits - 1
                sat = ((code < 0) | (code > top)).sum(axis=0)
                y = lo + np.clip(code, 0, top) * lsb
            info[f"{kind}_saturated"] = sat.tolist()
            if np.any(sat):
                joints = [f"{robot.joint_names[j]} ({sat[j]})" for j in np.flatnonzero(sat)]
                warnings.warn(
                    f"{kind} converter saturated: {', '.join(joints)} samples outside "
                    f"the range; widen {kind}_range of the Measurement",
                    DynidWarning,
                    stacklevel=2,
                )
            out.append(y)
        return out[0], out[1], info
