"""dynid.cli.options: the one per-joint syntax and --lock of every command, and its errors."""

import argparse
import math

import pytest

from dynid.cli.options import (
    add_lock_option,
    add_per_joint_option,
    joint_value,
    lock_option,
    per_joint,
    per_joint_pairs,
)
from dynid.exceptions import InputError, JointMismatchError

JOINTS = ("shoulder", "elbow", "wrist")


def parse(*argv):
    parser = argparse.ArgumentParser(exit_on_error=False)
    add_per_joint_option(parser, "--kp", "gains [N·m/rad]")
    add_per_joint_option(parser, "--range", "limits [rad]")
    add_lock_option(parser)
    return parser.parse_args(argv)


def test_joint_value_splits_entries_and_keeps_text():
    assert joint_value("50") == [(None, "50")]
    assert joint_value(" shoulder = 80 , elbow=60") == [("shoulder", "80"), ("elbow", "60")]
    assert joint_value("1,2,,3") == [(None, "1"), (None, "2"), (None, "3")]
    for bad in ("=5", "shoulder=", " , "):
        with pytest.raises(argparse.ArgumentTypeError):
            joint_value(bad)


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        ([], None),
        (["--kp", "50"], {"shoulder": 50.0, "elbow": 50.0, "wrist": 50.0}),
        (["--kp", "80,60,40"], {"shoulder": 80.0, "elbow": 60.0, "wrist": 40.0}),
        (["--kp", "elbow=60"], {"elbow": 60.0}),
        (["--kp", "shoulder=80", "--kp", "wrist=1e-3"], {"shoulder": 80.0, "wrist": 0.001}),
        # a bare value for every joint, the named joint overriding it (in either order)
        (["--kp", "50", "--kp", "elbow=60"], {"shoulder": 50.0, "elbow": 60.0, "wrist": 50.0}),
        (["--kp", "elbow=60,50"], {"shoulder": 50.0, "elbow": 60.0, "wrist": 50.0}),
        (["--kp", "-2.5"], {"shoulder": -2.5, "elbow": -2.5, "wrist": -2.5}),
    ],
)
def test_every_syntax(argv, expected):
    assert per_joint("kp", parse(*argv).kp, JOINTS) == expected


def test_a_single_unappended_value_works_too():
    assert per_joint("kp", joint_value("elbow=3"), JOINTS) == {"elbow": 3.0}


@pytest.mark.parametrize(
    ("argv", "error", "message"),
    [
        (["--kp", "hand=5"], JointMismatchError, "--kp: no joint 'hand' in the robot (joints: "),
        (["--kp", "elbow=5", "--kp", "elbow=6"], InputError, "--kp: joint elbow is given twice"),
        (["--kp", "nan"], InputError, "--kp nan: the value must be finite"),
        (["--kp", "elbow=inf"], InputError, "--kp elbow=inf: the value must be finite"),
        (["--kp", "elbow=fast"], InputError, "--kp elbow=fast: 'fast' is not a number"),
        (["--kp", "1,2"], InputError, "--kp has 2 bare values; give 1 (every joint), 3 (one per"),
        (["--kp", "1,2,3,4"], InputError, "in the order shoulder, elbow, wrist) or JOINT=VALUE"),
    ],
)
def test_errors_name_the_option_and_the_joint(argv, error, message):
    with pytest.raises(error) as err:
        per_joint("kp", parse(*argv).kp, JOINTS)
    assert message in str(err.value) and "\n" not in str(err.value)
    if error is JointMismatchError:
        assert err.value.joint == "hand"


def test_unknown_joint_is_reported_before_bad_numbers():
    with pytest.raises(JointMismatchError):
        per_joint("kp", parse("--kp", "hand=x").kp, JOINTS)


def test_pairs():
    args = parse("--range", "elbow=-1,2", "--range", "wrist=0,0.5")
    assert per_joint_pairs("range", args.range, JOINTS) == {
        "elbow": (-1.0, 2.0),
        "wrist": (0.0, 0.5),
    }
    assert per_joint_pairs("range", None, JOINTS) is None


@pytest.mark.parametrize(
    ("argv", "error", "message"),
    [
        (["--range", "elbow=2,1"], InputError, "--range elbow=2,1: LO must be below HI"),
        (["--range", "elbow=1,1"], InputError, "LO must be below HI"),
        (["--range", "elbow=1"], InputError, "--range elbow=1: expected JOINT=LO,HI"),
        (["--range", "1,2"], InputError, "--range 1: expected JOINT=LO,HI"),
        (["--range", "hand=1,2"], JointMismatchError, "--range: no joint 'hand'"),
        (["--range", "elbow=0,1", "--range", "elbow=1,2"], InputError, "elbow is given twice"),
        (["--range", "elbow=0,nan"], InputError, "the value must be finite"),
    ],
)
def test_pair_errors(argv, error, message):
    with pytest.raises(error) as err:
        per_joint_pairs("range", parse(*argv).range, JOINTS)
    assert message in str(err.value)


def test_lock():
    args = parse("--lock", "finger1=0.01,finger2=0.03", "--lock", "wrist=-1")
    assert lock_option(args.lock) == {"finger1": 0.01, "finger2": 0.03, "wrist": -1.0}
    assert lock_option(parse().lock) is None
    for bad, message in [
        ("finger1", "'finger1' is not NAME=VALUE"),
        ("finger1=open", "'open' is not a number"),
        ("finger1=nan", "must be finite"),
        ("finger1=0,finger1=1", "finger1 is given twice"),
    ]:
        with pytest.raises(InputError, match=message):
            lock_option(parse("--lock", bad).lock)


def test_help_texts_state_the_syntax():
    parser = argparse.ArgumentParser()
    add_per_joint_option(parser, "--kd", "derivative gains [N·m·s/rad]")
    add_lock_option(parser, "from the model")
    text = " ".join(parser.format_help().split())
    assert "--kd [JOINT=]VALUE derivative gains [N·m·s/rad]: VALUE for every joint" in text
    assert "--lock JOINT=VALUE remove a joint from the model, locked at VALUE" in text


def test_values_are_floats():
    got = per_joint("kp", parse("--kp", "1e2").kp, JOINTS)
    assert all(isinstance(v, float) and math.isclose(v, 100.0) for v in got.values())
