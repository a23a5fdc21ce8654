"""prepare_logs on logs like real robots': jitter, dropouts, stale samples, gaps, export mistakes.

Synthetic logs of known truth (tests/_real_logs.py: 1 kHz, steps of 0.7–9.3 Δ, ~6 % stale
samples, a real stop) and, where the data are here, the UR10e development logs (~94 Hz, stamps on
a 2 ms grid, steps of 10 and 12 ms) converted by examples/ur10e_dataset.py.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from _real_logs import DT, STOP, motion, real_robot_log, warp
from dynid import load_robot, read_log
from dynid.exceptions import LogFormatError, SignalError
from dynid.logs import Log, prepare_logs
from dynid.logs.timing import GapThreshold, repair_timing

NAMES = tuple(f"j{i}" for i in range(1, 7))


def error_against_truth(segment):
    """Largest |q − truth| over a segment's grid [rad]."""
    return float(np.max(np.abs(segment.q - motion(warp(segment.t)))))


def test_a_jittered_1khz_log_with_stale_samples_is_one_accurate_segment():
    log, stale, _ = real_robot_log()
    prepared = prepare_logs(log, NAMES, min_samples=201)
    assert len(prepared) == 1  # jitter, dropouts of up to 9 Δ and the real stop are bridged
    (seg,) = prepared
    (q,) = prepared.quality
    assert q.stale == stale.sum() and q.stale_fraction == pytest.approx(stale.mean())
    assert q.gaps == 0 and q.segments_kept == 1 and q.segments_dropped == 0
    # Stale samples removed next to a dropout make the longest step (9.3 Δ at most before).
    assert 9e-3 < q.longest_step < 12e-3 < q.gap_threshold
    assert q.dt == pytest.approx(DT, rel=2e-3) and q.rate == pytest.approx(1 / DT, rel=2e-3)
    assert q.dropouts > 50 and 0.1 < q.jitter_rms < 0.2 and 0.25 < q.jitter_max < 0.5
    assert q.samples_kept_fraction == pytest.approx(1 - stale.mean())
    assert 2.0 < q.bandwidth < 8.0  # sines up to 2 Hz; slowing down in 0.5 s adds a little
    assert q.still_joints == () and all(s < 1e-3 for s in q.saturated)
    json.dumps(q.to_dict(), allow_nan=False)
    assert any("stale samples" in n for n in prepared.notes)
    # Removing the stale samples leaves interpolation errors only (Akima's across the longest
    # dropouts, ~1e-4 rad); keeping them leaves each off by a sample's worth of motion.
    gap = GapThreshold(q.gap_threshold, q.gap_rule, q.bandwidth)
    (kept,) = repair_timing(log, dt=prepared.dt, gap=gap).segments
    assert error_against_truth(seg) < 2e-4
    assert error_against_truth(kept) > 20 * error_against_truth(seg)
    # Kept, they would also look like high-frequency motion: the automatic rule would cut.
    assert repair_timing(log, min_samples=201).threshold.seconds < 2.6 * DT


def test_the_former_fixed_rule_cuts_the_same_log_at_every_dropout():
    log, stale, _ = real_robot_log()
    prepared = prepare_logs(log, NAMES, max_gap=1.5, min_samples=201)
    (q,) = prepared.quality
    step = np.diff(log.t)
    assert q.gaps == np.sum(step > 1.5 * np.median(step)) > 50  # the stamps as logged
    assert q.gap_rule.startswith("max_gap = 1.5") and q.segments_dropped > 30
    assert q.samples_kept_fraction < 0.8 and q.stale == stale.sum()


def test_a_given_max_gap_applies_to_the_logged_stamps_stale_holes_are_bridged():
    t = np.arange(5000) * DT
    q = motion(t)
    held = q.copy()
    held[1000:1003] = held[999]  # 3 stale samples: a 4 ms hole once removed
    log = Log(t=t, joint_names=NAMES, q=held, tau=3 * held, source="uniform.csv")
    (seg,) = prepare_logs(log, NAMES, max_gap=1.5)
    assert seg.n_samples == 5000 and np.abs(seg.q - q).max() < 1e-4 < np.abs(held - q).max() / 10
    assert prepare_logs(log, NAMES, max_gap=1.5).quality[0].stale == 3


def test_a_genuine_gap_of_one_second_splits_the_log():
    log, _, _ = real_robot_log(cut=(10.0, 11.0))
    prepared = prepare_logs(log, NAMES, min_samples=201)
    assert len(prepared) == 2
    (q,) = prepared.quality
    assert q.gaps == 1 and q.longest_gap == pytest.approx(1.0, abs=0.02)
    assert prepared[0].t[-1] < 10.0 < 11.0 < prepared[1].t[0]
    assert any("1 gap longer than" in n for n in prepared.notes)


def test_the_real_stop_is_kept_sample_for_sample():
    log, _, _ = real_robot_log()
    (seg,) = prepare_logs(log, NAMES)
    still = (seg.t > STOP[0] + 0.01) & (seg.t < STOP[1] - 0.01)
    assert still.sum() > 1900 and np.ptp(seg.q[still], axis=0).max() == 0


# --- bad input: one line naming the file (and the joint), the likely cause and what to do -------


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


def arm4_log(robot, source="arm4.csv", seconds=4.0):
    t = np.arange(round(seconds / DT)) * DT
    w = 2 * np.pi * np.array([0.3, 0.5, 0.7, 0.4])
    q = 0.6 * np.sin(np.outer(t, w))  # within every limit, at most 2.6 rad/s
    return Log(t=t, joint_names=robot.joint_names, q=q, tau=5 * q + 1, source=source)


def changed(log, **fields):
    return Log(**{"t": log.t, "joint_names": log.joint_names, "q": log.q, "tau": log.tau,
                  "source": log.source, **fields})  # fmt: skip


def test_a_log_in_radians_within_the_limits_passes(arm4):
    prepared = prepare_logs(arm4_log(arm4), arm4)
    assert len(prepared) == 1 and prepared.quality[0].stale == 0


@pytest.mark.parametrize(
    ("edit", "error", "pattern"),
    [
        (
            lambda g: changed(g, t=g.t * 1e3),
            LogFormatError,
            r"^arm4\.csv: column t: samples are 1 s apart .* in milliseconds .* convert them",
        ),
        (
            lambda g: changed(g, q=np.ones_like(g.q)),
            SignalError,
            r"^arm4\.csv: the positions never change \(4000 samples .*stale",
        ),
        (
            lambda g: changed(g, q=0.6 + 1e-3 * g.q),
            SignalError,
            r"^arm4\.csv: the robot never moved: every joint spans less than 0\.01 rad",
        ),
        (
            lambda g: changed(g, q=np.degrees(g.q)),
            LogFormatError,
            r"^arm4\.csv: joint joint\d: positions look like degrees, not radians .*convert",
        ),
        (
            lambda g: changed(g, tau=np.zeros_like(g.tau)),
            SignalError,
            r"^arm4\.csv: every torque is exactly 0 \(a driver publishing effort 0",
        ),
        (
            lambda g: changed(g, tau=np.where(np.arange(4) == 2, 0.0, g.tau)),
            SignalError,
            r"^arm4\.csv: joint joint3: the torque stays at 0 N·m while the joint moves .*tau_j",
        ),
    ],
    ids=["ms", "never-change", "never-moved", "degrees", "zero-torque", "stuck-torque"],
)
def test_export_mistakes_are_one_line_errors_naming_file_and_joint(arm4, edit, error, pattern):
    with pytest.raises(error, match=pattern) as info:
        prepare_logs(edit(arm4_log(arm4)), arm4)
    message = str(info.value)
    assert "\n" not in message and info.value.file == "arm4.csv"


def test_degrees_are_caught_from_speed_when_positions_stay_inside_the_limits(arm4):
    t = np.arange(4000) * DT
    q = 0.04 * np.sin(2 * np.pi * 1.5 * t[:, None] + np.arange(4))  # 0.38 rad/s at most
    log = Log(t=t, joint_names=arm4.joint_names, q=q, tau=5 * q + 1, source="fast.csv")
    deg = changed(log, q=np.degrees(q))  # ≤ 2.3 "rad": inside every limit, but 22 "rad/s"
    with pytest.raises(LogFormatError, match=r"joint joint1: .*moves at up to 21.* rad/s, its"):
        prepare_logs(deg, arm4)
    prepare_logs(log, arm4)
    prepare_logs(deg, list(arm4.joint_names))  # joint names only: no limits, no check


def test_a_radian_log_beyond_a_limit_that_degrees_do_not_fit_is_not_refused():
    # panda_joint4 lies in [-3.07, -0.07] rad: 0 or positive degrees/57 would not fit it.
    panda = load_robot("panda", lock={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0})
    t = np.arange(2000) * DT
    q = np.sin(np.outer(t, np.arange(1, 8)))
    prepare_logs(Log(t=t, joint_names=panda.joint_names, q=q, tau=5 * q), panda)


# --- the UR10e development logs (converted by examples/ur10e_dataset.py) ----------------------

UR10E = Path(os.environ.get("DYNID_UR10E_LOGS", "/work/data/ur10e_dynid"))
needs_ur10e = pytest.mark.skipif(
    not (UR10E / "ur10e.urdf").is_file(),
    reason="UR10e logs not converted: run examples/ur10e_dataset.py and set DYNID_UR10E_LOGS",
)
MAIN_RUNS = (
    "ur-20_02_10-30sec_12harm",
    "ur-20_01_17-ptp_10_points",
    "ur-20_02_12-40sec_12harm",
    "ur-20_02_19_15harm50secLoad",
    "ur-20_02_05-20sec_12harm",  # has a 34 ms step
)


@pytest.fixture(scope="module")
def ur10e():
    return load_robot(str(UR10E / "ur10e.urdf"))


@needs_ur10e
@pytest.mark.parametrize("run", MAIN_RUNS)
def test_ur10e_runs_stay_whole_with_the_expected_sampling(ur10e, run):
    log = read_log(UR10E / f"{run}.csv")
    prepared = prepare_logs(log, ur10e, min_samples=41)
    assert len(prepared) == 1
    (q,) = prepared.quality
    assert 93 < q.rate < 96 and q.gaps == 0 and q.stale == 0  # repeats are quantised slow motion
    assert 0.07 < q.jitter_rms < 0.1 and 0.1 < q.jitter_max < 0.35  # steps of 10, 12 (8) ms
    assert q.samples_kept_fraction == 1.0 and q.gap_threshold >= 0.034
    assert 0.5 < q.bandwidth < 3.0  # excitation trajectories of a few harmonics
    assert all(r > 1.0 for r in q.range) and q.still_joints == ()


@needs_ur10e
def test_ur10e_logs_of_a_robot_standing_still_are_refused(ur10e):
    with pytest.raises(SignalError, match=r"ur-20_01_17-p1\.csv: the robot never moved"):
        prepare_logs(read_log(UR10E / "ur-20_01_17-p1.csv"), ur10e)
