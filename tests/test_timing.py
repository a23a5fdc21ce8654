"""Timing repair: uniform Δ kept, jitter resampled (checked on analytic signals), gaps split.

The tests of splitting at every missing sample pass ``max_gap=1.5`` explicitly: that was the
default rule, now an override (the default decides gaps from the motion, see
tests/test_logs_prepare_real.py and the tests of gap_threshold below).
"""

import numpy as np
import pytest

from dynid.exceptions import InputError, LogFormatError
from dynid.logs import Log
from dynid.logs.timing import (
    BRIDGE_CYCLES,
    MAX_BRIDGE,
    MIN_BRIDGE,
    find_segments,
    gap_threshold,
    motion_bandwidth,
    nominal_dt,
    repair_timing,
    resample,
)

DT = 1e-3
FREQS = np.array([0.3, 0.7, 1.9])  # [Hz]


def smooth(t):
    """Two joints with a few sinusoids each, and their exact values at any time t [s]."""
    w = 2 * np.pi * FREQS
    a = np.sin(np.outer(t, w) + np.array([0.1, 0.5, 0.9])).sum(axis=1)
    b = np.cos(np.outer(t, w) + np.array([0.2, 0.4, 0.3])).sum(axis=1)
    return np.c_[a, b]


def regularize(log, **options):
    """The segments and notes of :func:`repair_timing`."""
    done = repair_timing(log, **options)
    return list(done.segments), list(done.notes)


def make_log(t, **extra):
    q = smooth(t)
    return Log(t=t, joint_names=("a", "b"), q=q, tau=3 * q, source="test.csv", **extra)


def test_uniform_log_is_kept_sample_for_sample():
    t = np.arange(2000) * DT + np.random.default_rng(0).normal(0, 1e-9, 2000)
    log = make_log(t)
    segments, notes = regularize(log)
    assert notes == [] and len(segments) == 1
    seg = segments[0]
    assert not seg.meta["resampled"] and seg.meta["interpolation"] is None
    np.testing.assert_array_equal(seg.t, log.t)
    np.testing.assert_array_equal(seg.q, log.q)
    assert seg.meta["dt"] == pytest.approx(DT, rel=1e-6)


def test_gaps_split_into_segments_filtered_separately():
    k = np.arange(1000)
    keep = (k != 300) & ((k < 600) | (k >= 650))  # one missing sample, then 50
    t = k[keep] * DT
    log = make_log(t)
    assert find_segments(t) == [(0, 300), (300, 599), (599, 949)]
    segments, notes = regularize(log, max_gap=1.5)
    assert [s.n_samples for s in segments] == [300, 299, 350]
    assert [s.meta["segment"] for s in segments] == [0, 1, 2]
    assert all(s.meta["n_segments"] == 3 for s in segments)
    for seg in segments:
        assert not seg.meta["resampled"]
        assert np.ptp(np.diff(seg.t)) < 1e-12
    assert len(notes) == 1 and "2 gaps longer than 1.5 Δ" in notes[0]
    assert "split into 3 segments" in notes[0] and notes[0].startswith("test.csv: ")


def test_larger_max_gap_bridges_one_missing_sample_by_interpolation():
    k = np.arange(1000)
    t = k[k != 300] * DT
    segments, notes = regularize(make_log(t), max_gap=2.5)
    assert len(segments) == 1
    seg = segments[0]
    assert seg.meta["resampled"] and seg.meta["interpolation"] == "akima"
    np.testing.assert_allclose(seg.t, k * DT, atol=1e-15)
    # Grid points on recorded samples keep their values (the interpolant passes through them);
    # the bridged sample is interpolated, far better than a straight line would.
    others = k != 300
    np.testing.assert_allclose(seg.q[others], smooth(seg.t[others]), rtol=0, atol=1e-12)
    akima = np.max(np.abs(seg.q[300] - smooth(seg.t[300:301])))
    (lin,), _ = regularize(make_log(t), max_gap=2.5, interpolation="linear")
    linear = np.max(np.abs(lin.q[300] - smooth(seg.t[300:301])))
    assert akima < linear / 5
    assert "jitter up to 100 %" in notes[0]


def jittered(sigma, k=4000, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(k) * DT + rng.uniform(-sigma, sigma, k) * DT
    return np.sort(t)


@pytest.mark.parametrize("sigma", [0.05, 0.15, 0.25])
def test_jitter_is_resampled_accurately_and_akima_beats_linear(sigma):
    log = make_log(jittered(sigma))
    errors = {}
    for method in ("akima", "linear", "cubic"):
        (seg,), notes = regularize(log, interpolation=method)
        assert seg.meta["resampled"] and seg.meta["interpolation"] == method
        np.testing.assert_allclose(np.diff(seg.t), seg.meta["dt"], rtol=1e-9)
        assert seg.meta["dt"] == pytest.approx(DT, rel=2 * sigma / len(log.t))
        errors[method] = np.sqrt(np.mean((seg.q - smooth(seg.t)) ** 2))
        np.testing.assert_allclose(seg.tau, 3 * seg.q, rtol=1e-12, atol=1e-12)
        assert f"by {method} interpolation" in notes[0]
    # Noise-free smooth data: interpolation error only; benchmarks/log_resampling.py has figures.
    assert errors["akima"] < errors["linear"] / 3
    assert errors["akima"] < 1e-5
    assert errors["cubic"] < errors["akima"] / 10


@pytest.mark.parametrize("method", ["akima", "linear", "cubic"])
def test_every_method_reproduces_straight_lines_exactly(method):
    t = jittered(0.3, k=300, seed=2)
    line = np.c_[2.0 + 3.0 * t, -1.0 + 0.5 * t]
    log = Log(t=t, joint_names=("a", "b"), q=line, tau=line, dq=line)
    out = resample(log, DT, method=method)
    expected = np.c_[2.0 + 3.0 * out.t, -1.0 + 0.5 * out.t]
    for name in ("q", "tau", "dq"):
        np.testing.assert_allclose(getattr(out, name), expected, rtol=0, atol=1e-12)


def test_cubic_spline_reproduces_cubics():
    t = jittered(0.3, k=300, seed=3)
    cubic = np.c_[t**3 - 0.2 * t, 1 - t**2]
    out = resample(Log(t=t, joint_names=("a", "b"), q=cubic, tau=cubic), DT, method="cubic")
    np.testing.assert_allclose(out.q, np.c_[out.t**3 - 0.2 * out.t, 1 - out.t**2], atol=1e-12)


def test_grid_starts_at_the_first_stamp_and_stays_inside():
    t = jittered(0.3, k=500, seed=4)
    out = resample(make_log(t), DT)
    assert out.t[0] == t[0] and out.t[-1] <= t[-1]
    assert t[-1] - out.t[-1] < DT


def test_common_dt_resamples_a_coarser_log_and_says_so():
    t = np.arange(500) * 2e-3
    (seg,), notes = regularize(make_log(t), dt=DT)
    assert seg.n_samples == 999 and seg.meta["dt"] == DT
    assert "sampled every 2 ms: resampled to the common Δ = 1 ms" in notes[0]
    assert np.max(np.abs(seg.q - smooth(seg.t))) < 1e-6


@pytest.mark.parametrize(
    ("stamps", "pattern", "row"),
    [
        ([0, 1e-3, 2e-3, 1.5e-3], "time goes backwards, from 0.002 s to 0.0015 s", 3),
        ([0, 1e-3, 1e-3, 2e-3], "repeats", 2),
    ],
)
def test_time_backwards_or_repeated_is_an_error_naming_the_sample(stamps, pattern, row):
    with pytest.raises(LogFormatError, match=pattern) as info:
        regularize(make_log(np.array(stamps)))
    assert info.value.row == row and f"sample {row}" in str(info.value)


def test_short_logs_and_short_segments():
    with pytest.raises(LogFormatError, match="30 samples, fewer than the 41 needed"):
        regularize(make_log(np.arange(30) * DT), min_samples=41)
    k = np.arange(200)
    t = k[(k < 20) | (k >= 40)] * DT  # a 20-sample stretch, a gap, then 160 samples
    segments, notes = regularize(make_log(t), min_samples=41, max_gap=1.5)
    assert [s.n_samples for s in segments] == [160]
    assert any("dropped 1 segment shorter than 41 samples" in n for n in notes)
    t = np.concatenate([np.arange(30), 100 + np.arange(30)]) * DT
    with pytest.raises(LogFormatError, match="no stretch between gaps has the 41 samples"):
        regularize(make_log(t), min_samples=41, max_gap=1.5)


def test_invalid_options():
    log = make_log(np.arange(10) * DT)
    for kwargs in (
        {"max_gap": 1.0},
        {"uniform_tol": -1},
        {"interpolation": "quintic"},
        {"min_samples": 1},
        {"dt": -1.0},
    ):
        with pytest.raises(InputError):
            regularize(log, **kwargs)
    with pytest.raises(LogFormatError):
        nominal_dt(np.zeros(1))


# --- gaps decided from the motion ---------------------------------------------------------------


def multisine(t, top, n=3, seed=0):
    """Sines at 0.2 Hz .. ``top`` Hz on each of n joints [rad]."""
    rng = np.random.default_rng(seed)
    freqs = np.linspace(0.2, top, 6)
    phase = rng.uniform(0, 2 * np.pi, (6, n))
    return 0.3 * np.sin(2 * np.pi * freqs[None, :, None] * t[:, None, None] + phase).sum(axis=1)


@pytest.mark.parametrize("top", [1.0, 3.0, 8.0])
@pytest.mark.parametrize("noise", [0.0, 1e-4])
def test_motion_bandwidth_is_just_above_the_highest_sine(top, noise):
    t = np.arange(30_000) * DT
    q = multisine(t, top) + np.random.default_rng(1).normal(0, noise, (t.size, 3))
    f_m = motion_bandwidth(t, q)
    assert top < f_m < top + 0.7  # Welch segments of ~16 s, Kaiser main lobe ±4.6 bins


def test_motion_bandwidth_under_ur_like_jitter_and_without_motion():
    steps = np.where(np.random.default_rng(2).random(3000) < 1 / 3, 12e-3, 10e-3)
    t = np.r_[0, np.cumsum(steps)]
    assert 2.0 < motion_bandwidth(t, multisine(t, 2.0)) < 2.7
    assert np.isnan(motion_bandwidth(t, np.full((t.size, 2), 0.3)))


def test_gap_threshold_rules_and_clamps():
    t = np.arange(30_000) * DT
    auto = gap_threshold(t, multisine(t, 2.0))
    assert auto.seconds == pytest.approx(BRIDGE_CYCLES / auto.bandwidth)
    assert auto.rule.startswith("motion bandwidth 2.")
    fast = gap_threshold(t, multisine(t, 80.0))
    assert fast.seconds == pytest.approx(MIN_BRIDGE * DT) and "raised to 2.5 Δ" in fast.rule
    slow = gap_threshold(t, multisine(t, 0.2) * np.linspace(0.5, 1, t.size)[:, None])
    assert slow.seconds == MAX_BRIDGE and "capped at 0.25 s" in slow.rule
    given = gap_threshold(t, max_gap=1.5)
    assert given.seconds == pytest.approx(1.5 * DT) and given.max_gap == 1.5
    assert given.rule == "max_gap = 1.5 Δ, given" and given.bandwidth is None
    still = gap_threshold(t, np.zeros((t.size, 2)))
    assert still.seconds == pytest.approx(MIN_BRIDGE * DT) and still.bandwidth is None
    with pytest.raises(InputError, match="needs the positions"):
        gap_threshold(t)
    with pytest.raises(InputError, match="max_gap must exceed 1"):
        gap_threshold(t, max_gap=0.5)


def test_by_default_dropouts_of_slow_motion_are_bridged_and_long_gaps_split():
    k = np.arange(20_000)
    drop = ((k > 3000) & (k < 3009)) | ((k > 9000) & (k < 10_000))  # 9 ms, then 1 s missing
    t = k[~drop] * DT
    segments, notes = regularize(make_log(t))
    assert [s.n_samples for s in segments] == [9001, 10_000]
    assert "1 gap longer than" in notes[0] and "motion bandwidth" in notes[0]
    # The bridged 9 ms, by Akima on a 1.9 Hz motion:
    err = np.abs(segments[0].q - smooth(segments[0].t)).max()
    assert err < 1e-4
    assert len(regularize(make_log(t), max_gap=1.5)[0]) == 3


def test_nominal_dt_counts_bridged_dropouts_as_several_periods():
    k = np.arange(1000)
    t = k[(k % 50) != 7] * DT  # one sample in 50 missing
    assert nominal_dt(t) == pytest.approx(DT, rel=1e-12)  # the 2 Δ steps are gaps: left out
    assert nominal_dt(t, max_gap=2.5) == pytest.approx(DT, rel=1e-12)  # two periods each
    assert nominal_dt(t, threshold=0.5 * DT) == pytest.approx(DT)  # none regular: 1.5 medians
