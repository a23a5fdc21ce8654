"""Motor currents in logs and drive gains applied to them: τ = K ⊙ i (dynid.logs.drive_gains).

Logs of every format carry currents (CSV/NPZ ``i_<joint>``, ROS ``effort="current"``); a log of
currents only needs gains before identification; gains (or gear ratio × torque constant) turn
currents into torques, checked against the product they must equal.
"""

import argparse
import re

import numpy as np
import pytest

from dynid.cli import main as dynid
from dynid.cli.gains import add_drive_gain_options, drive_gain_values
from dynid.exceptions import InputError, JointMismatchError, LogFormatError
from dynid.logs import Log, apply_drive_gains, motor_gains, prepare_logs, read_log, write_log
from dynid.logs.formats.rosbag import read_rosbag

JOINTS = ("j1", "j2", "j3")
GAINS = {"j1": 10.0, "j2": 8.5, "j3": 9.25}


def current_log(n=400, *, tau=False, source="cur.csv"):
    t = np.arange(n) * 2e-3
    q = np.column_stack([np.sin((k + 1) * t) for k in range(3)])
    i = np.column_stack([0.3 * np.cos((k + 2) * t) + 0.01 * k for k in range(3)])
    return Log(t=t, joint_names=JOINTS, q=q, current=i, tau=5.0 * i if tau else None, source=source)


def test_a_log_needs_torques_or_currents():
    with pytest.raises(LogFormatError, match=r"no torques .* and no motor currents"):
        Log(t=[0.0, 1.0], joint_names=["a"], q=[0.0, 1.0])


def test_csv_of_currents_only_reads_back(tmp_path):
    log = current_log()
    path = write_log(log, tmp_path / "cur.csv")
    header = path.read_text().splitlines()[0]
    assert header == "t,q_j1,q_j2,q_j3,i_j1,i_j2,i_j3"
    back = read_log(path)
    assert back.tau is None and back.meta["ignored_columns"] == []
    np.testing.assert_array_equal(back.current, log.current)


def test_csv_with_torques_and_currents_reads_both(tmp_path):
    path = tmp_path / "both.csv"
    path.write_text("t,q_a,tau_a,i_a,qd_a\n0,0.1,2.0,0.2,0\n0.01,0.2,3.0,0.3,0\n")
    log = read_log(path)
    np.testing.assert_array_equal(log.tau[:, 0], [2.0, 3.0])
    np.testing.assert_array_equal(log.current[:, 0], [0.2, 0.3])
    assert log.meta["ignored_columns"] == ["qd_a"]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (b"t,q_a,q_b\n0,1,2\n", r"no torque columns tau_<joint> \[N·m\] nor motor currents i_"),
        (b"t,q_a,q_b,i_a\n0,1,2,3\n", r"no current column for q_b"),
        (b"t,q_a,i_a,i_b\n0,1,2,3\n", r"no position column for i_b"),
    ],
)
def test_csv_column_errors_name_the_columns(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_bytes(text)
    with pytest.raises(LogFormatError, match=match):
        read_log(path)


def test_npz_layouts_carry_currents(tmp_path):
    log = current_log()
    back = read_log(write_log(log, tmp_path / "cur.npz"))  # matrix layout
    assert back.tau is None
    np.testing.assert_array_equal(back.current, log.current)
    columns = {"t": log.t, **{f"q_{j}": log.q[:, k] for k, j in enumerate(JOINTS)}}
    columns.update({f"i_{j}": log.current[:, k] for k, j in enumerate(JOINTS)})
    np.savez(tmp_path / "cols.npz", **columns)
    back = read_log(tmp_path / "cols.npz")
    np.testing.assert_array_equal(back.current, log.current)
    np.savez(tmp_path / "none.npz", t=log.t, joint_names=np.array(JOINTS), q=log.q)
    with pytest.raises(LogFormatError, match="no array 'tau'"):
        read_log(tmp_path / "none.npz")


@pytest.mark.parametrize("storage", ["mcap", "ros1"])
def test_ros_effort_as_current(tmp_path, storage):
    log = current_log(50)
    suffix = ".bag" if storage == "ros1" else ".mcap"
    path = write_log(log, tmp_path / f"cur{suffix}")  # a log of currents writes them as effort
    as_current = read_log(path, effort="current")
    assert as_current.tau is None
    np.testing.assert_allclose(as_current.current, log.current)
    assert any("effort read as motor currents" in n for n in as_current.meta["notes"])
    as_torque = read_rosbag(path)
    assert as_torque.current is None
    np.testing.assert_allclose(as_torque.tau, log.current)
    with pytest.raises(LogFormatError, match="effort must be 'torque' or 'current'"):
        read_log(path, effort="amps")


def test_apply_drive_gains_to_currents():
    log = current_log()
    out = apply_drive_gains(log, GAINS)
    np.testing.assert_allclose(out.tau, log.current * [GAINS[j] for j in JOINTS], rtol=1e-15)
    np.testing.assert_array_equal(out.current, log.current)
    assert out.meta["drive_gains"] == GAINS
    assert (
        "torques = drive gain × motor current (j1=10, j2=8.5, j3=9.25 N·m/A)"
        in (out.meta["notes"][-1])
    )


def test_given_gains_override_logged_torques_joint_by_joint():
    log = current_log(tau=True)
    out = apply_drive_gains(log, {"j2": 7.0})
    np.testing.assert_allclose(out.tau[:, 1], 7.0 * log.current[:, 1])
    np.testing.assert_array_equal(out.tau[:, [0, 2]], log.tau[:, [0, 2]])
    assert (
        "the log's torques of j2 replaced by drive gain × motor current" in (out.meta["notes"][-1])
    )


@pytest.mark.parametrize(
    ("gains", "error", "match"),
    [
        ({**GAINS, "j2": 0.0}, InputError, "drive gain of joint j2 is 0.0: it must be a finite"),
        ({**GAINS, "j3": -2}, InputError, "drive gain of joint j3 is -2"),
        ({**GAINS, "j1": float("nan")}, InputError, "drive gain of joint j1 is nan"),
        ({**GAINS, "j1": "ten"}, InputError, "drive gain of joint j1: 'ten' is not a number"),
        ({**GAINS, "elbow": 3.0}, JointMismatchError, "drive gain for joint elbow, which the log"),
        ({"j1": 10.0}, LogFormatError, "no drive gain for joints j2, j3; the log has motor"),
    ],
)
def test_bad_gains_are_one_line_errors(gains, error, match):
    with pytest.raises(error, match=match) as info:
        apply_drive_gains(current_log(), gains)
    assert "\n" not in str(info.value)


def test_gains_need_currents():
    t = np.arange(10) * 0.01
    log = Log(t=t, joint_names=["a"], q=t, tau=t, source="torque.csv")
    with pytest.raises(LogFormatError, match=r"torque\.csv: drive gains given, but the log has no"):
        apply_drive_gains(log, {"a": 2.0})


def test_prepare_logs_applies_gains_after_mapping_joints():
    log = current_log()
    with pytest.raises(LogFormatError, match=r"cur.csv: motor currents .* --drive-gain JOINT=K"):
        prepare_logs(log, JOINTS)
    renamed = {"j1": "a", "j2": "b", "j3": "c"}
    urdf_gains = {renamed[j]: k for j, k in GAINS.items()}
    prepared = prepare_logs(log, ("a", "b", "c"), joint_map=renamed, drive_gains=urdf_gains)
    np.testing.assert_allclose(prepared[0].tau, log.current * list(GAINS.values()))
    assert any("drive gain × motor current" in n for n in prepared.notes)
    with pytest.raises(JointMismatchError, match="drive gain for joint j9, which the robot"):
        prepare_logs(log, JOINTS, drive_gains={**GAINS, "j9": 1.0})


def test_gear_ratio_times_torque_constant():
    assert motor_gains({"a": 101.0, "b": 50.0}, {"a": 0.1, "b": 0.2}) == pytest.approx(
        {"a": 10.1, "b": 10.0}
    )
    with pytest.raises(InputError, match="joint b has a gear ratio but no torque constant"):
        motor_gains({"a": 101.0, "b": 50.0}, {"a": 0.1})
    with pytest.raises(InputError, match="joint a has a torque constant but no gear ratio"):
        motor_gains({}, {"a": 0.1})
    with pytest.raises(InputError, match="gear ratio of joint a is -1"):
        motor_gains({"a": -1}, {"a": 0.1})


def _options(*argv):
    parser = argparse.ArgumentParser()
    add_drive_gain_options(parser)
    return parser.parse_args(argv)


def test_cli_drive_gain_options():
    assert drive_gain_values(_options(), JOINTS) is None
    assert drive_gain_values(_options("--drive-gain", "9"), JOINTS) == dict.fromkeys(JOINTS, 9.0)
    args = _options("--drive-gain", "9", "--drive-gain", "j2=8")
    assert drive_gain_values(args, JOINTS) == {"j1": 9.0, "j2": 8.0, "j3": 9.0}
    args = _options("--gear-ratio", "100", "--torque-constant", "j1=0.1,j2=0.09,j3=0.08")
    assert drive_gain_values(args, JOINTS) == pytest.approx({"j1": 10.0, "j2": 9.0, "j3": 8.0})
    args = _options("--drive-gain", "j1=9", "--gear-ratio", "j2=100", "--torque-constant", "j2=.1")
    assert drive_gain_values(args, JOINTS) == pytest.approx({"j1": 9.0, "j2": 10.0})
    bad = [
        (("--drive-gain", "0"), InputError, "drive gain of joint j1 is 0.0"),
        (("--drive-gain", "elbow=9"), JointMismatchError, "--drive-gain: no joint 'elbow'"),
        (("--gear-ratio", "100"), InputError, "--torque-constant is missing"),
        (
            ("--drive-gain", "9", "--gear-ratio", "100", "--torque-constant", "0.1"),
            InputError,
            "joint j1 has both --drive-gain and --gear-ratio",
        ),
    ]
    for argv, error, match in bad:
        with pytest.raises(error, match=match):
            drive_gain_values(_options(*argv), JOINTS)


def test_dynid_gains_refuses_bad_input_in_one_line(tmp_path, capsys):
    path = write_log(current_log(), tmp_path / "cur.csv")
    base = ["gains", "--urdf", "ur5", "--unloaded", str(path), "--loaded", str(path)]
    cases = [
        (["--payload-mass", "2", "--link", "nowhere"], "payload link 'nowhere' is not a link"),
        (["--payload-mass", "0", "--link", "tool0"], "payload mass must be a finite number"),
        (["--payload-mass", "2", "--link", "base_link"], "is fixed to the robot's base"),
        (
            ["--payload-mass", "2", "--link", "tool0"],
            "joints missing from the log|no joints|do not match",
        ),
    ]
    for extra, match in cases:
        assert dynid([*base, *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith("dynid gains: error: ")
        assert re.search(match, err), err
