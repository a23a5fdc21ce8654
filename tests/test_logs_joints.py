"""Joint names of a log onto the URDF's: mapping, reordering, locked and ignored joints, errors."""

import numpy as np
import pytest

from dynid.exceptions import InputError, JointMismatchError
from dynid.logs import Log, match_joints, parse_joint_map, parse_lock

ROBOT = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint")


def make_log(names, k=5):
    n = len(names)
    q = np.arange(k * n, dtype=float).reshape(k, n)
    return Log(t=np.arange(k) * 0.01, joint_names=names, q=q, tau=-q, dq=2 * q, source="run.csv")


def test_columns_are_reordered_as_the_robot_by_name():
    log = make_log(("elbow_joint", "shoulder_pan_joint", "shoulder_lift_joint"))
    out = match_joints(log, ROBOT)
    assert out.joint_names == ROBOT
    for name in ROBOT:
        i, j = log.joint_names.index(name), out.joint_names.index(name)
        np.testing.assert_array_equal(out.q[:, j], log.q[:, i])
        np.testing.assert_array_equal(out.tau[:, j], log.tau[:, i])
        np.testing.assert_array_equal(out.dq[:, j], log.dq[:, i])


def test_joint_map_renames_log_joints():
    log = make_log(("pan", "lift", "elbow_joint"))
    out = match_joints(
        log, ROBOT, joint_map={"pan": "shoulder_pan_joint", "lift": "shoulder_lift_joint"}
    )
    assert out.joint_names == ROBOT
    np.testing.assert_array_equal(out.q[:, 0], log.q[:, 0])
    assert out.meta["joint_map"] == {"pan": "shoulder_pan_joint", "lift": "shoulder_lift_joint"}


def test_mismatch_lists_every_missing_and_extra_joint_and_suggests_a_map():
    log = make_log(("ur5_shoulder_pan_joint", "shoulder_lift_joint", "gripper"))
    with pytest.raises(JointMismatchError) as info:
        match_joints(log, ROBOT)
    message = str(info.value)
    assert message.startswith("run.csv: joint names do not match the URDF")
    assert "URDF joints missing from the log: shoulder_pan_joint, elbow_joint" in message
    assert "log joints not in the URDF: ur5_shoulder_pan_joint, gripper" in message
    assert "perhaps map ur5_shoulder_pan_joint=shoulder_pan_joint" in message
    assert "\n" not in message and info.value.joint == "shoulder_pan_joint"


def test_locked_and_ignored_joints_are_dropped():
    names = (*ROBOT, "finger_1", "camera")
    log = make_log(names)
    out = match_joints(log, ROBOT, lock={"finger_1": 0.0}, ignore=["camera"])
    assert out.joint_names == ROBOT and out.meta["dropped_joints"] == ["finger_1", "camera"]
    # The logged finger moves (0..) away from its lock value: said, not silently ignored.
    assert any("finger_1 is locked at 0" in n for n in out.meta["notes"])
    with pytest.raises(JointMismatchError, match="log joints not in the URDF: camera"):
        match_joints(log, ROBOT, lock=["finger_1"])


def test_locked_joint_missing_from_the_log_is_fine_and_robot_names_may_include_it():
    log = make_log(ROBOT[:2])
    out = match_joints(log, ROBOT, lock={"elbow_joint": 0.3})
    assert out.joint_names == ROBOT[:2]


def test_bad_maps():
    log = make_log(("a", "b", "elbow_joint"))
    with pytest.raises(
        JointMismatchError, match="joint map names typo, which the log does not have"
    ):
        match_joints(log, ROBOT, joint_map={"typo": "elbow_joint"})
    with pytest.raises(
        JointMismatchError,
        match="several log joints map onto one URDF joint: shoulder_pan_joint ← a and b",
    ):
        match_joints(log, ROBOT, joint_map={"a": "shoulder_pan_joint", "b": "shoulder_pan_joint"})


def test_parse_joint_map_and_lock():
    assert parse_joint_map(["a=b", "c = d,e=f"]) == {"a": "b", "c": "d", "e": "f"}
    assert parse_lock("finger1=0.0, finger2=0.04") == {"finger1": 0.0, "finger2": 0.04}
    for bad in ("a", "a=", "=b"):
        with pytest.raises(InputError, match="is not NAME=VALUE"):
            parse_joint_map(bad)
    with pytest.raises(InputError, match="mapped twice"):
        parse_joint_map("a=b,a=c")
    with pytest.raises(InputError, match="'x' is not a number"):
        parse_lock("f=x")
    with pytest.raises(InputError, match="finite"):
        parse_lock("f=nan")
