"""prepare_logs: several raw logs → uniform, gap-free segments with the URDF's joints."""

import numpy as np
import pytest

from dynid import load_robot
from dynid.exceptions import InputError, JointMismatchError, LogFormatError
from dynid.logs import Log, PreparedLogs, prepare_logs, read_log, write_log

PANDA_ARM = tuple(f"panda_joint{i}" for i in range(1, 8))
FINGERS = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}


def panda_log(t, names=(*PANDA_ARM, *FINGERS), source="panda.csv"):
    q = np.sin(np.outer(t, np.arange(1, len(names) + 1)))
    q[:, [i for i, n in enumerate(names) if "finger" in n]] = 0.0  # held closed, as locked
    return Log(t=t, joint_names=names, q=q, tau=5 * q, source=source)


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda", lock=FINGERS)


def test_panda_log_with_fingers_locked(panda, tmp_path):
    path = write_log(panda_log(np.arange(300) * 1e-3), tmp_path / "panda.csv")
    prepared = prepare_logs(read_log(path), panda, min_samples=41)
    assert isinstance(prepared, PreparedLogs) and len(prepared) == 1
    seg = prepared[0]
    assert seg.joint_names == PANDA_ARM == prepared.joint_names
    assert seg.meta["dropped_joints"] == list(FINGERS)
    assert prepared.dt == pytest.approx(1e-3)
    assert prepared.notes == ()


def test_several_logs_stay_separate_and_share_one_dt(panda):
    a = panda_log(np.arange(500) * 1e-3, source="a.csv")
    k = np.arange(400)
    b = panda_log(10 + k[(k < 150) | (k > 160)] * 1e-3, source="b.csv")  # 10 samples missing
    c = panda_log(np.arange(200) * 2e-3, source="c.csv")  # half the rate
    # max_gap = 1.5 (the former default, now an override): any missing sample splits.
    prepared = prepare_logs([a, b, c], panda, max_gap=1.5)
    assert [s.source for s in prepared] == ["a.csv", "b.csv", "b.csv", "c.csv"]
    assert [s.n_samples for s in prepared] == [500, 150, 239, 399]
    assert prepared.n_samples == 1288 and prepared.shortest == 150
    assert all(s.meta["dt"] == prepared.dt for s in prepared)
    assert prepared.dt == pytest.approx(1e-3)
    notes = " | ".join(prepared.notes)
    assert "b.csv: 1 gap longer than 1.5 Δ" in notes and "c.csv: sampled every 2 ms" in notes
    assert [q.source for q in prepared.quality] == ["a.csv", "b.csv", "c.csv"]
    assert [q.gaps for q in prepared.quality] == [0, 1, 0]
    # The default decides from the motion (at most 1.4 Hz here): 11 ms are bridged.
    auto = prepare_logs([a, b, c], panda)
    assert [s.n_samples for s in auto] == [500, 400, 399]
    assert auto.quality[1].gaps == 0 and auto.quality[1].dropouts == 1
    assert auto.quality[1].gap_threshold > 0.011


def test_the_first_error_names_the_file(panda):
    good = panda_log(np.arange(100) * 1e-3)
    bad = panda_log(np.arange(100) * 1e-3, names=PANDA_ARM[:6], source="short_of_a_joint.csv")
    with pytest.raises(
        JointMismatchError, match=r"short_of_a_joint\.csv: .*missing from the log: panda_joint7"
    ):
        prepare_logs([good, bad], panda)
    with pytest.raises(LogFormatError, match=r"panda\.csv: 100 samples, fewer than the 101 needed"):
        prepare_logs(good, panda, min_samples=101)


def test_non_finite_values_in_memory_logs_are_caught(panda):
    log = panda_log(np.arange(50) * 1e-3)
    tau = log.tau.copy()
    tau[7, 2] = np.inf
    bad = Log(t=log.t, joint_names=log.joint_names, q=log.q, tau=tau, source="mem")
    with pytest.raises(LogFormatError, match=r"mem: sample 7, column tau\[panda_joint3\]: \+Inf"):
        prepare_logs(bad, panda)
    t = log.t.copy()
    t[10] = t[9]
    with pytest.raises(LogFormatError, match=r"sample 10, column t: time stamp .* repeats"):
        prepare_logs(Log(t=t, joint_names=log.joint_names, q=log.q, tau=log.tau), panda)


def test_joint_names_and_explicit_options():
    log = panda_log(np.arange(100) * 1e-3, names=("a", "b"))
    prepared = prepare_logs(log, ["b", "x"], joint_map={"a": "x"}, dt=1e-3)
    assert prepared.joint_names == ("b", "x")
    np.testing.assert_array_equal(prepared[0].q[:, 1], log.q[:, 0])
    with pytest.raises(InputError, match="no logs"):
        prepare_logs([], ["a"])
    with pytest.raises(InputError, match="dt must be a positive"):
        prepare_logs(log, ["a", "b"], dt=0.0)
    with pytest.raises(InputError, match="not a path"):
        prepare_logs(log, "robot.urdf")
