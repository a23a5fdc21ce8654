r"""Automatic choice of the regressive filter's half-width M and order n from the data.

The paper notes that the filter parameters must be re-selected for every waveform; this module does
it for the user. Every candidate filter F (Harris window by default, orders 3 and 4, half-widths on
a
geometric grid from a few milliseconds to about half a second) is scored by the **excess held-out
torque residual**:

1. filter the logs with F and build the base regressor (standard inertial parameters, plus the
   requested friction/armature columns), decimated to at most ``max_samples`` samples;
2. two-fold cross-validation over interleaved time blocks: fit by ordinary least squares on one
   fold, predict the other, for each joint j the held-out mean square residual :math:`e_j(F)`;
3. subtract the part of it that is plain torque noise passed by F's output-0 filter,
   :math:`\hat\sigma_j^2 \sum_m h_0[m]^2`, with :math:`\hat\sigma_j` the white-noise level of joint
   j's raw torque (from its second differences, :math:`\operatorname{var}(\Delta^2\tau) =
   6\sigma^2`);
4. score = mean over joints of the excess divided by the variance of :math:`\tau^f_j`.

What remains is what biases the estimates: noise in the regressors (positions differentiated twice:
large for small M, it attenuates least squares) and the filter's distortion of the signal band
(large for large M, it breaks eq. (26)). The smallest score wins. The torque-noise estimate assumes
white torque noise; on torques that were already low-pass filtered it underestimates the noise and
the
choice leans toward wider filters.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from dynid.identify.base import base_parameters, structural_regressor
from dynid.identify.linear import fit_linear
from dynid.identify.regressor import joint_torque_regressor
from dynid.identify.result import FilterSelection
from dynid.identify.samples import auto_stride, filter_logs
from dynid.logs.base import Log
from dynid.robot import Robot

__all__ = ["CRITERION", "candidate_filters", "choose_filter", "torque_noise"]

CRITERION = "excess held-out torque residual (2-fold CV), relative to torque variance"
DEFAULT_ORDERS = (3, 4)
# Half-widths span about 4 ms .. 0.5 s of window, 12 steps, at the log's sampling period.
DEFAULT_SECONDS = (0.004, 0.5)


def candidate_filters(
    dt: float,
    shortest: int,
    *,
    window: str = "harris",
    orders: Sequence[int] = DEFAULT_ORDERS,
    seconds: tuple[float, float] = DEFAULT_SECONDS,
    steps: int = 12,
) -> list[Any]:
    """Regressive filters to try for logs at period ``dt`` [s].

    ``shortest`` is the number of samples of the shortest segment: a filter must leave at least
    half of it after edge trimming.
    """
    from dynid.filters import RegressionFilter

    m_max = min(round(seconds[1] / dt), max((shortest - 1) // 4, 1))
    out = []
    for n in orders:
        m_min = max(round(seconds[0] / dt), n, 2)
        if m_max < m_min:
            m_grid = [m_min]
        else:
            m_grid = np.unique(np.round(np.geomspace(m_min, m_max, steps)).astype(int)).tolist()
        for m in m_grid:
            try:
                out.append(RegressionFilter(int(m), int(n), window=window, dt=dt))
            except ValueError:
                continue
    return out


def torque_noise(logs: Sequence[Log]) -> np.ndarray:
    """White-noise standard deviation of each joint's raw torque (n,) [N·m].

    From second differences: var(Δ²τ) = 6σ² for white noise on a smooth signal.
    """
    d2 = np.concatenate([np.diff(log.tau, 2, axis=0) for log in logs if log.n_samples > 2])
    return np.sqrt(np.mean(d2**2, axis=0) / 6.0)


def _folds(samples_t: np.ndarray, segment: np.ndarray, blocks: int) -> np.ndarray:
    fold = np.zeros(samples_t.size, dtype=int)
    for s in np.unique(segment):
        idx = np.flatnonzero(segment == s)
        t = samples_t[idx]
        span = max(t.max() - t.min(), 1e-12)
        fold[idx] = np.minimum((t - t.min()) / span * blocks, blocks - 1).astype(int) % 2
    return fold


def choose_filter(
    robot: Robot,
    logs: Sequence[Log],
    *,
    candidates: Sequence[Any] | None = None,
    trim_edges: bool = True,
    armature: bool = False,
    friction: str = "none",
    max_samples: int = 4000,
    blocks: int = 10,
) -> tuple[Any, FilterSelection]:
    """Pick the candidate filter with the smallest excess held-out torque residual.

    Args:
        robot: the robot (its kinematics build the regressor).
        logs: uniform-period logs with the robot's joints in order.
        candidates: filters to compare (default :func:`candidate_filters`).
        trim_edges: as in :func:`dynid.identify.samples.filter_logs`.
        armature: include armature columns in the scoring model.
        friction: friction columns of the scoring model.
        max_samples: samples per candidate (decimation beyond the default stride keeps it cheap).
        blocks: time blocks per log for the 2-fold cross-validation.

    Returns:
        The chosen filter and a :class:`FilterSelection` with every candidate's score.
    """
    dt = logs[0].dt
    if candidates is None:
        candidates = candidate_filters(dt, min(log.n_samples for log in logs))
    model = robot.model
    data = model.createData()
    ref = structural_regressor(model, armature=armature, friction=friction)
    base = base_parameters(ref, [str(i) for i in range(ref.shape[1])])
    sigma2 = torque_noise(logs) ** 2
    total = sum(log.n_samples for log in logs)
    scores = []
    for cand in candidates:
        stride = max(auto_stride(cand), int(np.ceil(total / max_samples)))
        try:
            s = filter_logs(logs, cand, stride=stride, trim_edges=trim_edges)
        except ValueError:
            scores.append(np.inf)
            continue
        y = base.columns(
            joint_torque_regressor(
                model, data, s.q, s.dq, s.ddq, armature=armature, friction=friction
            )
        )
        fold = _folds(s.t, s.segment, blocks)
        err = np.zeros(s.tau.shape[1])
        for f in (0, 1):
            train, test = fold == f, fold != f
            if train.sum() < 2 or test.sum() < 2:
                continue
            fit = fit_linear(y[train], s.tau[train])
            r = s.tau[test] - np.einsum("knr,r->kn", y[test], fit.beta)
            err += np.sum(r**2, axis=0)
        err /= s.n_samples
        gain = float(np.sum(np.asarray(cand.kernels)[0] ** 2))
        var = np.var(s.tau, axis=0)
        excess = (err - sigma2 * gain) / np.where(var > 0, var, 1.0)
        scores.append(float(np.mean(excess)))
    best = int(np.argmin(scores))
    chosen = candidates[best]
    return chosen, FilterSelection(
        chosen=chosen.name,
        candidates=tuple(c.name for c in candidates),
        scores=tuple(scores),
        criterion=CRITERION,
    )
