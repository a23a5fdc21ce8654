"""``dynid simulate``: the documented CSV, NPZ, set-point files and bad input (exit code 2)."""

import numpy as np
import pytest

from dynid import load_robot, read_log
from dynid.cli import main
from dynid.dynamics import inverse_dynamics
from dynid.setpoints import FourierSetpoint


def run(capsys, *argv):
    code = main(["simulate", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_writes_the_documented_csv(tmp_path, capsys):
    out = tmp_path / "log.csv"
    code, stdout, stderr = run(
        capsys, "--urdf", "arm4", "--out", str(out), "--duration", "2", "--excitation", "steps",
        "--bits", "16", "--noise", "1", "--seed", "0",
    )  # fmt: skip
    assert code == 0 and stderr == ""
    assert "wrote" in stdout and "2001 samples x 4 joints" in stdout
    header = out.read_text().splitlines()[0].split(",")
    joints = ["joint1", "joint2", "joint3", "joint4"]
    expected = ["t"] + [
        f"{p}{j}" for p in ("q_", "tau_", "dq_", "ddq_", "qtrue_", "tautrue_") for j in joints
    ]
    assert header == expected
    log = read_log(out)
    assert log.n_samples == 2001 and log.dt == pytest.approx(1e-3)
    lsb = 2 * np.pi / 2**16
    assert np.all(np.abs(log.q - log.q_true) < 7 * lsb)
    robot = load_robot("arm4")
    tau = inverse_dynamics(robot.model, robot.data, log.q_true, log.dq, log.ddq)
    np.testing.assert_allclose(tau, log.tau_true, atol=1e-8)


def test_exact_npz_and_same_seed_same_log(tmp_path, capsys):
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    for path in (a, b):
        code, _, _ = run(capsys, "--out", str(path), "--duration", "2", "--excitation",
                         "fourier", "--bits", "0", "--noise", "0")  # fmt: skip
        assert code == 0
    la, lb = read_log(a), read_log(b)
    np.testing.assert_array_equal(la.q, la.q_true)
    np.testing.assert_array_equal(la.tau, lb.tau)


def test_setpoint_file_ur5_and_controller_options(tmp_path, capsys):
    robot = load_robot("ur5")
    sp = FourierSetpoint.default(robot, 1.0, max_frequency=20.0)
    t = np.arange(0, 1.0001, 0.01)
    traj = tmp_path / "traj.csv"
    cols = ["t"] + [f"{p}{j}" for p in ("q_", "dq_", "ddq_") for j in robot.joint_names]
    data = np.column_stack([t, sp.position(t), sp.velocity(t), sp.acceleration(t)])
    np.savetxt(traj, data, delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
    out = tmp_path / "ur5.csv"
    code, stdout, stderr = run(
        capsys, "--urdf", "ur5", "--setpoint", str(traj), "--out", str(out),
        "--controller", "discrete", "--gravity-feedforward", "--substeps", "2",
    )  # fmt: skip
    assert code == 0, stderr
    assert "1001 samples x 6 joints" in stdout and "discrete PD" in stdout
    log = read_log(out)
    # With gravity feed-forward the loop rests on the set-point: the log starts on it.
    np.testing.assert_allclose(log.q_true[0], sp.position([0.0])[0], atol=1e-12)
    assert np.ptp(log.q_true, axis=0).min() > 0.01


def test_gains_and_excitation_options(tmp_path, capsys):
    out = tmp_path / "g.csv"
    code, _, stderr = run(
        capsys, "--out", str(out), "--duration", "1", "--kp", "3000,4000,900,60", "--kd", "50",
        "--amplitude", "0.2", "--cutoff", "10", "--period", "0.5", "--position-range=-4,4",
    )  # fmt: skip
    assert code == 0, stderr
    assert read_log(out).n_samples == 1001


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--kp", "1,2"], "--kp has 2 values; give 1 or 4"),
        (["--urdf", "nowhere.urdf"], "no such URDF"),
        (["--bits", "0", "--noise", "1"], "needs bits > 0"),
        (["--kp", "1e8", "--kd", "0", "--controller", "discrete"], "diverged at t = "),
        (["--position-range", "1"], "needs two values LO,HI"),
        (["--excitation", "fourier", "--duration", "0.2"], "no harmonic"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, argv, message):
    out = tmp_path / "log.csv"
    code, stdout, stderr = run(capsys, "--out", str(out), "--duration", "1", *argv)
    assert code == 2 and stdout == ""
    assert message in stderr and stderr.count("\n") == 1 and "Traceback" not in stderr
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_unknown_setpoint_joint_and_protected_input(tmp_path, capsys):
    traj = tmp_path / "traj.csv"
    traj.write_text("t,q_joint1,q_joint2,q_joint3,q_wrist\n0,0,0,0,0\n1,0,0,0,0\n")
    code, _, stderr = run(capsys, "--setpoint", str(traj), "--out", str(tmp_path / "o.csv"))
    assert (
        code == 2 and "unknown joints wrist" in stderr and "no columns for joints joint4" in stderr
    )
    before = traj.read_text()
    code, _, stderr = run(capsys, "--setpoint", str(traj), "--out", str(traj))
    assert code == 2 and "would overwrite the input" in stderr
    assert traj.read_text() == before
    code, _, stderr = run(capsys, "--out", str(tmp_path / "log.txt"))
    assert code == 2 and "use a .csv or .npz" in stderr
