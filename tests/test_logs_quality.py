"""dynid.logs.quality: quantisation, noise, stale samples and clipping, on logs of known truth.

The synthetic logs (tests/_real_logs.py) are sampled like a real 1 kHz arm's: jittered stamps with
dropouts, a smooth motion that comes to a real stop and resumes, injected stale runs.
"""

import json

import numpy as np
import pytest

from _real_logs import DT, ENCODER, STOP, motion, real_log, stamps
from dynid.logs.quality import (
    STILL_RANGE,
    DataQuality,
    find_stale,
    noise_floor,
    quantization_step,
    repeat_runs,
    resolution,
    saturation,
)


def test_the_synthetic_log_is_what_the_docstring_says():
    t, q, stale, _ = real_log("float")
    step = np.diff(t) / DT
    assert 0.7 < step.min() and 8.5 < step.max() < 9.4
    still = (t > STOP[0]) & (t <= STOP[1])
    assert np.all(q[still] == q[still][0]) and still.sum() > 1500
    assert 0.05 < stale.mean() < 0.07


@pytest.mark.parametrize("kind", ["float", "encoder", "noise"])
def test_stale_samples_are_found_exactly_and_the_real_stop_is_left_alone(kind):
    t, q, stale, _ = real_log(kind)
    found = find_stale(t, q)
    np.testing.assert_array_equal(found, stale)
    if kind == "noise":
        return  # noise never repeats a value exactly: the stop is no run
    # The stop is the longest run of repeated positions, and it is not stale.
    start, stop = repeat_runs(q)
    longest = int(np.argmax(stop - start))
    assert stop[longest] - start[longest] > 1500 and not found[start[longest] : stop[longest]].any()


@pytest.mark.parametrize("dither", [0.0, 0.3])
def test_quantised_slow_motion_repeats_values_but_is_not_stale(dither):
    rng = np.random.default_rng(3)
    t = stamps(20.0, rng)
    step = 1e-4  # [rad]: a coarse grid, like the UR10e logs' printed positions
    phase = rng.uniform(0, 2 * np.pi, 6)
    slow = 0.02 * np.sin(2 * np.pi * 0.1 * t[:, None] + phase)  # at most 0.013 rad/s
    q = np.round((slow + rng.normal(0, dither * step, slow.shape)) / step) * step
    start, stop = repeat_runs(q)
    assert (stop - start).sum() > 1000  # many samples repeat the one before
    assert not find_stale(t, q).any()


def test_a_run_lasting_to_the_end_of_the_log_is_never_stale():
    t = np.arange(200) * DT
    q = np.c_[np.sin(t), np.cos(t)]
    q[150:] = q[149]
    assert not find_stale(t, q).any()
    q[100] = q[99]
    assert np.flatnonzero(find_stale(t, q)).tolist() == [100]


def test_quantization_step_finds_a_grid_with_an_offset_and_ignores_fine_motion():
    rng = np.random.default_rng(0)
    k = np.round(np.cumsum(rng.normal(0, 3, 5000))).astype(int)  # repeats values often
    x = np.c_[0.3 + 2e-3 * k, rng.normal(0, 1, 5000)]
    step, offset = quantization_step(x)
    assert step[0] == pytest.approx(2e-3, rel=1e-9) and step[1] == 0
    assert offset[0] == pytest.approx(0.3 % 2e-3, abs=1e-12)


def test_resolution_sees_a_grid_that_fast_motion_never_repeats():
    t = np.arange(20_000) * DT
    q = np.round(np.sin(2 * np.pi * t)[:, None] / ENCODER) * ENCODER
    assert quantization_step(q)[0][0] == 0  # nearly every value is new
    assert resolution(q)[0] == pytest.approx(ENCODER, rel=1e-6)
    assert resolution(np.sin(t)[:, None])[0] == 0


def test_noise_floor_measures_white_noise_under_jitter_and_dropouts():
    rng = np.random.default_rng(1)
    t = stamps(20.0, rng)
    smooth = motion(t)
    assert np.all(noise_floor(t, smooth) < 1e-7)  # the motion itself is no noise
    sigma = np.array([1e-5, 1e-4, 1e-3, 3e-5, 3e-4, 3e-3])
    est = noise_floor(t, smooth + rng.normal(0, 1, smooth.shape) * sigma)
    np.testing.assert_allclose(est, sigma, rtol=0.1)


def test_saturation_counts_the_samples_at_a_clipped_extreme():
    t = np.linspace(0, 10, 10_000)
    tau = np.c_[np.clip(3 * np.sin(t), -2.5, 2.5), np.sin(t), np.full(t.size, 4.0)]
    share = saturation(tau)
    expected = np.mean(np.abs(3 * np.sin(t)) >= 2.5)
    assert share[0] == pytest.approx(expected, abs=2e-4) and share[0] > 0.15
    assert share[1] < 1e-3 and share[2] == 0


def quality(**changes):
    fields = {
        "source": "a.csv",
        "joint_names": ("j1", "j2"),
        "n_samples": 1000,
        "duration": 0.999,
        "rate": 1000.0,
        "dt": 1e-3,
        "jitter_rms": 0.1,
        "jitter_max": 0.3,
        "dropouts": 2,
        "stale": 12,
        "stale_fraction": 0.012,
        "gaps": 0,
        "longest_gap": 0.0,
        "longest_step": 0.004,
        "gap_threshold": 0.05,
        "gap_rule": "motion bandwidth 2.5 Hz, h_max = 1/(8 f_m)",
        "bandwidth": 2.5,
        "segments_kept": 1,
        "segments_dropped": 0,
        "samples_kept_fraction": 0.988,
        "position_step": (1e-4, 0.0),
        "torque_step": (0.0, 0.0),
        "range": (1.2, 0.004),
        "still_joints": ("j2",),
        "saturated": (0.2, 0.002),
    }
    fields.update(changes)
    return DataQuality(**fields)


def test_data_quality_to_dict_is_json_with_joint_keyed_fields_and_no_nan():
    q = quality(bandwidth=float("nan"), jitter_max=float("inf"))
    d = q.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["bandwidth"] is None and d["jitter_max"] is None
    assert d["range"] == {"j1": 1.2, "j2": 0.004} and d["still_joints"] == ["j2"]
    assert set(d) == set(DataQuality.__dataclass_fields__)


def test_data_quality_lines_say_what_is_worth_a_look():
    lines = quality().lines()
    text = "\n".join(lines)
    assert lines[0].startswith("a.csv: 1000 samples") and "1000 Hz" in lines[0]
    assert "12 stale samples (1.2 %" in text and "2 dropouts" in text
    assert f"still joints (range < {STILL_RANGE:g} rad): j2" in text
    assert "clipped?): j1 20 %" in text and "j2" not in text.split("clipped?)")[1]
    quiet = quality(stale=0, stale_fraction=0.0, dropouts=0, still_joints=(), saturated=(0, 0))
    assert len(quiet.lines()) == 4  # sampling, threshold, kept share, resolution
