"""Synthetic logs sampled like a real 1 kHz arm's, with a known truth (tests of dynid.logs).

Stamps jittered by ±15 % of Δ with 3 % of the samples dropped in runs of 1–8 (steps of 0.7–9.3
Δ); a smooth multisine motion (0.2–2 Hz) that slows to a real stop (positions exactly constant for
2 s) and resumes; stale runs of 1–3 samples injected where the motion is not slow, each repeating
the whole sample before it (positions and torques), as a driver republishing its last state does.
"""

import numpy as np

from dynid.logs import Log

DT = 1e-3
FREQS = np.array([0.2, 0.45, 0.8, 1.3, 2.0])  # [Hz]
STOP = (6.0, 8.0)  # the robot stands still in between [s]
RAMP = 0.5  # it slows down and speeds up over this long [s]
ENCODER = 2 * np.pi / 2**20  # a 20-bit encoder's step [rad]


def motion(t, n=6, seed=0):
    """A smooth multisine per joint [rad]."""
    rng = np.random.default_rng(seed)
    amp = rng.uniform(0.1, 0.4, (FREQS.size, n))
    phase = rng.uniform(0, 2 * np.pi, (FREQS.size, n))
    arg = 2 * np.pi * FREQS[None, :, None] * t[:, None, None] + phase[None]
    return np.einsum("fn,tfn->tn", amp, np.sin(arg))


def warp(t, stop=STOP, ramp=RAMP):
    """Motion time τ(t): dτ/dt falls from 1 to 0 by a quintic smoothstep, stays 0, rises again."""

    def integral(s):  # ∫₀ˢ (10u³ - 15u⁴ + 6u⁵) du
        return 2.5 * s**4 - 3 * s**5 + s**6

    a, (t1, t2) = stop[0] - ramp, stop
    tau = t.copy()
    down = (t > a) & (t <= t1)
    s = (t[down] - a) / ramp
    tau[down] = a + ramp * (s - integral(s))
    tau[(t > t1) & (t <= t2)] = a + 0.5 * ramp
    up = (t > t2) & (t <= t2 + ramp)
    tau[up] = a + 0.5 * ramp + ramp * integral((t[up] - t2) / ramp)
    late = t > t2 + ramp
    tau[late] = t[late] - (t2 - t1) - ramp
    return tau


def stamps(duration, rng, jitter=0.3, dropout=0.03, longest=8):
    """Jittered 1 kHz sampling instants with runs of 1..longest samples dropped [s]."""
    k = np.arange(round(duration / DT))
    t = (k + rng.uniform(-jitter / 2, jitter / 2, k.size)) * DT
    keep = np.ones(k.size, dtype=bool)
    starts = np.sort(rng.choice(k.size, int(dropout * k.size / (longest / 2 + 0.5)), False))
    end = 0
    for s in starts:
        if s > end + 1:  # runs never merge into longer ones
            end = s + int(rng.integers(1, longest + 1))
            keep[s:end] = False
    keep[:5] = keep[-5:] = True
    return t[keep]


def inject_stale(q, share, rng, avoid):
    """Repeat the previous row of ``q`` in runs of 1-3 (a share of the rows below ``share``)."""
    q = q.copy()
    stale = np.zeros(len(q), dtype=bool)
    k = 10
    while True:
        k += int(rng.geometric(share / 2)) + 2
        n = int(rng.integers(1, 4))
        if k + n >= len(q) - 5:
            return q, stale
        if avoid[k - 1 : k + n + 1].any():
            continue
        q[k : k + n] = q[k - 1]
        stale[k : k + n] = True
        k += n


def real_log(kind, seed=0, duration=14.0):
    """Stamps, positions with injected stale runs, the stale mask and the positions' truth."""
    rng = np.random.default_rng(seed)
    t = stamps(duration, rng)
    truth = motion(warp(t))
    q = truth.copy()
    if kind == "encoder":
        q = np.round(q / ENCODER) * ENCODER
    elif kind == "noise":
        q = q + rng.normal(0, 1e-5, q.shape)
    slow = (t > STOP[0] - RAMP - 0.05) & (t < STOP[1] + RAMP + 0.05)
    q, stale = inject_stale(q, 0.08, rng, slow)
    return t, q, stale, truth


def real_robot_log(kind="encoder", seed=0, duration=14.0, cut=None, source="arm.csv"):
    """A :class:`Log` like :func:`real_log`'s, torques included; ``cut`` = (t0, t1) drops samples.

    Returns:
        The log, its stale mask and the true positions at its stamps.
    """
    rng = np.random.default_rng(seed)
    t = stamps(duration, rng)
    if cut is not None:
        t = t[(t < cut[0]) | (t > cut[1])]
    truth = motion(warp(t))
    q = truth.copy()
    if kind == "encoder":
        q = np.round(q / ENCODER) * ENCODER
    elif kind == "noise":
        q = q + rng.normal(0, 1e-5, q.shape)
    tau = 20 * truth + 3 * np.cos(truth)  # [N·m]: any smooth function of the motion
    slow = (t > STOP[0] - RAMP - 0.05) & (t < STOP[1] + RAMP + 0.05)
    both, stale = inject_stale(np.hstack([q, tau]), 0.08, rng, slow)
    names = tuple(f"j{i}" for i in range(1, 7))
    log = Log(t=t, joint_names=names, q=both[:, :6], tau=both[:, 6:], source=source)
    return log, stale, truth
