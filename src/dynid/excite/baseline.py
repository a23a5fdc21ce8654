"""The random baseline a design is rated against: random Fourier trajectories of the same spans."""

from __future__ import annotations

import numpy as np

from dynid.excite.basis import FourierBasis, period_grid
from dynid.simulation.setpoints import FourierSetpoint

__all__ = ["random_fourier"]


def random_fourier(
    like: FourierSetpoint,
    span: np.ndarray,
    center: np.ndarray,
    *,
    count: int,
    seed: int = 0,
    rest: bool = True,
    points: int = 400,
    velocity_limit: np.ndarray | None = None,
    acceleration_limit: np.ndarray | None = None,
) -> list[FourierSetpoint]:
    """Random Fourier trajectories with the harmonics of ``like`` and given spans.

    Every coefficient of every free harmonic is drawn from N(0, 1/k²) (equal expected velocity
    per harmonic), the rest conditions are imposed as in the design, and every joint is then
    shifted and scaled so that its peak-to-peak motion over a period (``points`` samples) is
    ``span`` and its mid-range is ``center``.

    Args:
        like: the designed set-point (harmonics, base frequency, joint names).
        span: peak-to-peak motion per joint (n,) [rad].
        center: mid-range per joint (n,) [rad].
        count: number of trajectories.
        seed: seed of the draws.
        rest: start and end at rest.
        points: samples per period used to measure the span.
        velocity_limit: if given, a joint whose peak velocity exceeds it (n,) [rad/s] is scaled
            down about its centre until it does not (its span shrinks): random multisines within
            the same limits as the design.
        acceleration_limit: the same for the accelerations [rad/s²] (inf: none).
    """
    n, h, w = like.n_joints, like.harmonics, like.base_frequency
    basis = FourierBasis(h, w, rest)
    rng = np.random.default_rng(seed)
    t = period_grid(2 * np.pi / w, points)
    p0, p1, p2 = basis.matrices(t)
    out = []
    for _ in range(count):
        x = rng.standard_normal((n, basis.m))
        x[:, 0] = 0.0
        q = p0 @ x.T  # (K, n), unit half-width
        lo, hi = q.min(0), q.max(0)
        scale = np.where(hi > lo, span / np.where(hi > lo, hi - lo, 1.0), 0.0)
        for limit, p in ((velocity_limit, p1), (acceleration_limit, p2)):
            if limit is not None:
                peak = np.abs(p @ x.T).max(0) * scale
                with np.errstate(divide="ignore", invalid="ignore"):
                    shrink = np.where(peak > limit, limit / peak, 1.0)
                scale = scale * shrink
        sp = basis.setpoint(x, center - scale * 0.5 * (lo + hi), scale, like.joint_names or ())
        out.append(FourierSetpoint(sp.center, sp.sine, sp.cosine, w, joint_names=like.joint_names))
    return out
