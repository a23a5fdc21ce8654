"""The random baseline a design is rated against: random Fourier trajectories of the same spans."""

from __future__ import annotations

import numpy as np

from dynid.excite.basis import FourierBasis, period_grid
from dynid.setpoints import FourierSetpoint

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
    """
    n, h, w = like.n_joints, like.harmonics, like.base_frequency
    basis = FourierBasis(h, w, rest)
    rng = np.random.default_rng(seed)
    t = period_grid(2 * np.pi / w, points)
    p0 = basis.matrices(t)[0]
    out = []
    for _ in range(count):
        x = rng.standard_normal((n, basis.m))
        x[:, 0] = 0.0
        q = p0 @ x.T  # (K, n), unit half-width
        lo, hi = q.min(0), q.max(0)
        scale = np.where(hi > lo, span / np.where(hi > lo, hi - lo, 1.0), 0.0)
        sp = basis.setpoint(x, center - scale * 0.5 * (lo + hi), scale, like.joint_names or ())
        out.append(FourierSetpoint(sp.center, sp.sine, sp.cosine, w, joint_names=like.joint_names))
    return out
