"""``dynid excite``: the trajectory it writes, its per-joint options, one-line errors."""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

import dynid.excite as ex
from dynid import load_robot, read_log
from dynid.cli import excite as command
from dynid.cli import main
from dynid.dynamics.terms import terms_from_flags

FAST = ["--starts", "1", "--iterations", "5"]


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


def test_cli_writes_the_trajectory(tmp_path, capsys):
    out = tmp_path / "traj.csv"
    code = main(
        ["excite", "--urdf", "arm4", "--duration", "10", "--harmonics", "3", "--starts", "1",
         "--iterations", "10", "--baseline", "3", "--out", str(out), "--json",
         str(tmp_path / "fig.json"), "--margin", "0.2", "--margin", "joint4=0.3"]
    )  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "condition number" in captured.out and f"wrote {out}" in captured.out
    assert "10001 samples x 4 joints" in captured.out
    log = read_log(out)
    assert np.all(log.q[:, 3] <= 2.6 - 0.3 + 1e-9) and np.all(log.q[:, 0] <= np.pi - 0.2 + 1e-9)
    assert (tmp_path / "fig.json").is_file()


def _design_options(monkeypatch, argv):
    """The option objects ``dynid excite argv`` passes to design_excitation (the design not run)."""
    seen = {}

    class Stop(Exception):
        pass

    def fake(robot, duration, **options):
        seen.update(options, duration=duration, joints=robot.joint_names)
        raise Stop

    monkeypatch.setattr(command, "design_excitation", fake)
    with pytest.raises(Stop):
        main(["excite", "--out", "unused.csv", *argv])
    return seen


def test_per_joint_options_accept_one_value_one_joint_or_a_list(monkeypatch):
    opts = _design_options(
        monkeypatch,
        ["--span", "1.5", "--span", "joint1=1.0", "--margin", "0.1,0.2,0.3,0.4",
         "--position-limit", "joint1=-1.5,1.5", "--position-limit", "joint2=-1,1",
         "--velocity-limit", "joint3=2,joint4=1", "--center", "0"],
    )  # fmt: skip
    limits = opts["limits"]
    assert limits.span == {"joint1": 1.0, "joint2": 1.5, "joint3": 1.5, "joint4": 1.5}
    assert limits.margin == {"joint1": 0.1, "joint2": 0.2, "joint3": 0.3, "joint4": 0.4}
    assert limits.position_limits == {"joint1": (-1.5, 1.5), "joint2": (-1.0, 1.0)}
    assert limits.velocity_limit == {"joint3": 2.0, "joint4": 1.0}
    assert limits.center == dict.fromkeys(opts["joints"], 0.0)
    assert limits.torque_limit is None and limits.acceleration_limit is None


def test_cli_defaults_are_the_librarys(monkeypatch):
    # No flag: every option object is the library's default one (harmonics, filter, criterion,
    # starts, iterations, baseline, grid points, motion floor, torque fraction, margins, ...).
    opts = _design_options(monkeypatch, [])
    defaults = {"series": ex.Series(), "limits": ex.Limits(), "criterion": ex.Criterion(),
                "search": ex.Search(), "environment": ex.Environment(),
                "execution": ex.Execution()}  # fmt: skip
    for name, default in defaults.items():
        assert opts[name] == default, name
    signature = inspect.signature(ex.design_excitation).parameters
    assert set(opts) - {"duration", "joints"} == set(signature) - {"robot", "duration"}
    assert opts["terms"] is None and opts["payload"] is None and opts["series"].rest is True


def test_armature_and_friction_flags_are_joint_terms(monkeypatch):
    opts = _design_options(monkeypatch, ["--armature", "--friction", "viscous+coulomb"])
    assert opts["terms"] == terms_from_flags(opts["joints"], True, "viscous+coulomb")
    assert _design_options(monkeypatch, ["--terms", "viscous"])["terms"] == "viscous"


def test_span_may_be_infinite_the_whole_range(monkeypatch):
    assert _design_options(monkeypatch, ["--span", "inf"])["limits"].span == dict.fromkeys(
        ("joint1", "joint2", "joint3", "joint4"), np.inf
    )


def test_the_command_defaults_are_the_librarys():
    from dynid.excite.collision import DEFAULT_COLLISION_MARGIN

    assert command.DEFAULT_HARMONICS == ex.DEFAULT_HARMONICS
    assert command.DEFAULT_COLLISION_MARGIN == DEFAULT_COLLISION_MARGIN


# -- bad input -------------------------------------------------------------------------------


def _cli_error(capsys, tmp_path, *argv):
    out = tmp_path / "traj.csv"
    code = main(["excite", "--out", str(out), *FAST, *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert not out.exists()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dynid excite: error: ")
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--span", "joint2=6"], "span 6 rad of joint joint2 is wider than its range"),
        (["--margin", "joint3=3"], "margin 3 rad of joint joint3 leaves no room"),
        (["--margin", "joint3=3"], "or keep the joint still with --lock joint3=0"),
        (["--duration", "5", "--base-frequency", "0.1"], "duration 5 s is too short"),
        (["--duration", "10", "--base-frequency", "0.15"], "does not divide the duration"),
        (["--duration", "1", "--bandwidth", "2"], "duration 1 s is too short for 6 harmonics"),
        (["--bandwidth", "10"], "beyond the accurate passband"),
        (["--margin", "elbow=0.1"], "--margin: no joint 'elbow' in the robot"),
        (["--velocity-limit", "wrist=1"], "--velocity-limit: no joint 'wrist' in the robot"),
        (["--position-limit", "joint1=1"], "--position-limit joint1=1: expected JOINT=LO,HI"),
        (["--position-limit", "joint1=1,-1"], "LO must be below HI"),
        (["--span", "joint1=abc"], "'abc' is not a number"),
        (["--span", "nan"], "must be finite"),
        (["--margin", "0.1,0.2"], "--margin has 2 bare values; give 1 (every joint), 4"),
        (["--harmonics", "1"], "at least 2 harmonics"),
        (["--filter", "harris:80:1"], "order 2"),
        (["--center", "joint1=4"], "centre 4 rad of joint joint1 is outside its range"),
        (["--torque-fraction", "0.01"], "gravity alone needs"),
        (["--start", "joint1=0"], "start pose: give every joint (missing: joint2, joint3, joint4)"),
        (["--start", "elbow=0"], "--start: no joint 'elbow' in the robot"),
        (["--start", "0,0,0,3"], "start pose 3 rad of joint joint4 is outside its limits"),
        (["--obstacle", "1,2,3"], "expected six numbers x,y,z,sx,sy,sz"),
        (["--obstacle", "1,2,3,0.1,-1,0.1"], "sizes sx,sy,sz must be > 0"),
        (["--rate", "0"], "--rate must be > 0"),
        (["--floor", "0", "--no-collision"], "need the collision checks"),
        (["--terms", "armature,grease"], "unknown joint term 'grease'"),
        (["--terms", "viscous", "--armature"], "not both"),
        (["--payload", "hand"], "no link 'hand'"),
        (["--torque-noise", "0"], "torque noise must be > 0"),
    ],
)
def test_bad_input_is_one_line_naming_the_constraint(capsys, tmp_path, argv, expected):
    assert expected in _cli_error(capsys, tmp_path, *argv)


def test_robot_without_limits(capsys, tmp_path, arm4):
    text = arm4.model_path.read_text()
    nolimits = re.sub(r'<limit[^>]*/>', '<limit effort="0" velocity="0" lower="0" upper="0"/>',
                      text)  # fmt: skip
    urdf = tmp_path / "nolimits.urdf"
    urdf.write_text(nolimits)
    line = _cli_error(capsys, tmp_path, "--urdf", str(urdf))
    assert "joint joint1 has no position limits" in line and "--position-limit" in line
    positions = ["--position-limit", "joint1=-1,1,joint2=-1,1", "--position-limit",
                 "joint3=-1,1", "--position-limit", "joint4=-1,1"]  # fmt: skip
    line = _cli_error(capsys, tmp_path, "--urdf", str(urdf), *positions)
    assert "joint joint1 has no velocity limit" in line
    line = _cli_error(capsys, tmp_path, "--urdf", str(urdf), *positions, "--velocity-limit", "2")
    assert "joint joint1 has no effort limit" in line


def test_output_must_be_csv_and_not_the_urdf(capsys, tmp_path, arm4):
    code = main(["excite", "--out", str(tmp_path / "traj.npz")])
    assert code == 2 and "use a .csv file" in capsys.readouterr().err
    urdf = tmp_path / "arm4.urdf"
    urdf.write_text(arm4.model_path.read_text())
    before = urdf.read_bytes()
    code = main(["excite", "--urdf", str(urdf), "--out", str(urdf)])
    assert code == 2 and "would overwrite the input" in capsys.readouterr().err
    assert urdf.read_bytes() == before


def test_obstacle_touching_the_start_pose_is_one_line(capsys, tmp_path):
    line = _cli_error(
        capsys, tmp_path, "--urdf", "ur5", "--start", "0,-1.57,1.57,0,1.57,0",
        "--obstacle", "0.4,0.1,0.4,0.3,0.3,0.3",
    )  # fmt: skip
    assert "obstacle 1 (0.4,0.1,0.4,0.3,0.3,0.3) are in contact at the start pose" in line


def test_cli_writes_the_execution_at_a_controller_rate(tmp_path, capsys):
    out = tmp_path / "run.csv"
    start = [0.3, -0.5, 0.4, 0.2]
    code = main(
        ["excite", "--duration", "10", "--harmonics", "3", "--starts", "1", "--iterations",
         "10", "--baseline", "3", "--out", str(out), "--rate", "250",
         "--start", ",".join(map(str, start)), "--json", str(tmp_path / "f.json")]
    )  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "at 250 Hz" in captured.out and "no collision geometry" in captured.out
    assert "information det^(1/r)" in captured.out
    log = read_log(out)
    np.testing.assert_allclose(np.diff(log.t), 0.004, atol=1e-9)
    # Starts and ends at rest at the given pose; the excitation in between lasts 10 s.
    np.testing.assert_allclose(log.q[[0, -1]], [start, start], atol=1e-9)
    np.testing.assert_allclose(log.dq[[0, -1]], 0.0, atol=1e-9)
    assert log.t[-1] > 10.0 + 2 * 1.0 - 1e-9  # two moves of at least a second each
    # Continuous: no jump between samples beyond what the velocity limit allows.
    assert np.abs(np.diff(log.q, axis=0)).max() <= 3.0 * 0.004 * (1 + 1e-6)
    import json

    fig = json.loads((tmp_path / "f.json").read_text())
    assert fig["criterion"] == "dopt" and fig["start"] == start
    assert fig["information_ratio"] > 0 and fig["variance_ratio"] > 0
