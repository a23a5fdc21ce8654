"""``dynid simulate``: the documented CSV, NPZ, set-point files and bad input (exit code 2)."""

import numpy as np
import pytest

from dynid import load_robot, read_log
from dynid.cli import main
from dynid.dynamics.rigid import inverse_dynamics
from dynid.simulation.control import default_gains
from dynid.simulation.setpoints import FourierSetpoint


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
        (["--kp", "1,2"], "--kp has 2 bare values; give 1 (every joint), 4 (one per joint"),
        (["--kp", "wrist=1"], "--kp: no joint 'wrist' in the robot (joints: joint1, joint2"),
        (["--kd", "joint1=1", "--kd", "joint1=2"], "--kd: joint joint1 is given twice"),
        (["--center", "nan"], "--center nan: the value must be finite"),
        (["--amplitude", "joint2=big"], "--amplitude joint2=big: 'big' is not a number"),
        (["--lock", "joint9=0"], "cannot lock unknown joints joint9"),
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


@pytest.fixture
def captured(monkeypatch):
    """The logs ``dynid simulate`` simulates (their meta holds the gains and the set-point)."""
    import dynid.cli.simulate

    logs = []
    real = dynid.cli.simulate.simulate

    def spy(*args, **kwargs):
        logs.append(real(*args, **kwargs))
        return logs[-1]

    monkeypatch.setattr(dynid.cli.simulate, "simulate", spy)
    return logs


@pytest.mark.parametrize(
    ("argv", "kp"),
    [
        (["--kp", "3000"], [3000.0] * 4),  # a bare value: every joint
        (["--kp", "3000,4000,900,60"], [3000.0, 4000, 900, 60]),  # a list in joint order
        (["--kp", "joint2=5000", "--kp", "3000"], [3000.0, 5000, 3000, 3000]),  # name wins
        (["--kp", "joint2=5000,joint4=70"], [None, 5000.0, None, 70]),  # others: default
    ],
)
def test_per_joint_gains_in_every_syntax(tmp_path, capsys, captured, argv, kp):
    code, _, stderr = run(capsys, "--out", str(tmp_path / "g.npz"), "--duration", "0.5", *argv)
    assert code == 0, stderr
    meta = captured[-1].meta
    r0 = np.array(meta["setpoint"]["initial"])
    default_kp, default_kd = default_gains(load_robot("arm4"), r0)
    want = [default_kp[j] if v is None else v for j, v in enumerate(kp)]
    np.testing.assert_allclose(meta["kp"], want, rtol=1e-12)
    if None in kp:  # kd not given: the default gains' kd
        np.testing.assert_allclose(meta["kd"], default_kd, rtol=1e-12)


def test_per_joint_centre_and_amplitude(tmp_path, capsys, captured):
    code, _, stderr = run(
        capsys, "--out", str(tmp_path / "c.npz"), "--duration", "0.5", "--center", "joint1=0.3",
        "--amplitude", "joint3=0", "--period", "0.2",
    )  # fmt: skip
    assert code == 0, stderr
    sp = captured[-1].meta["setpoint"]
    robot = load_robot("arm4")
    mid = np.clip(0.5 * (robot.lower + robot.upper), -np.pi / 2, np.pi / 2)
    np.testing.assert_allclose(sp["initial"], [0.3, *mid[1:]])
    levels = np.array(sp["levels"])
    np.testing.assert_array_equal(levels[:, 2], mid[2])  # amplitude 0: joint3 never steps
    assert np.all(np.abs(levels[:, [0, 1, 3]] - np.array(sp["initial"])[[0, 1, 3]]) > 0)


def test_lock_removes_a_joint(tmp_path, capsys):
    out = tmp_path / "l.csv"
    code, stdout, stderr = run(
        capsys, "--out", str(out), "--duration", "0.2", "--lock", "joint4=0.1", "--kp", "joint3=500"
    )  # fmt: skip
    assert code == 0, stderr
    assert "x 3 joints (joint1, joint2, joint3)" in stdout
    assert read_log(out).joint_names == ("joint1", "joint2", "joint3")


def test_malformed_per_joint_entry_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        main(["simulate", "--out", str(tmp_path / "x.csv"), "--kp", "=5"])
    assert err.value.code == 2
    assert "'=5' is not JOINT=VALUE or VALUE" in capsys.readouterr().err


def test_samples_per_step_option(tmp_path, capsys):
    # Two samples per RK4 step: the same log as one to well below an LSB; with the discrete
    # controller it is an error (exit code 2), not a silent fallback.
    logs = []
    for n in ("1", "2"):
        out = tmp_path / f"s{n}.npz"
        code, _, stderr = run(capsys, "--out", str(out), "--duration", "1", "--bits", "0",
                              "--noise", "0", "--samples-per-step", n)  # fmt: skip
        assert code == 0, stderr
        logs.append(read_log(out))
    lsb = 2 * np.pi / 2**16
    assert np.abs(logs[0].q_true - logs[1].q_true).max() < 1e-3 * lsb
    code, _, stderr = run(capsys, "--out", str(tmp_path / "d.csv"), "--duration", "1",
                          "--controller", "discrete", "--samples-per-step", "2")  # fmt: skip
    assert code == 2 and "samples_per_step=2 needs the continuous controller" in stderr


def test_a_stiff_robot_is_simulated_with_substeps_by_default(tmp_path, capsys):
    # Unitree Z1's light gripper under the default gains: Δ·|λ|max ≈ 3.4 at 1 kHz, past RK4's
    # stability limit (2.78). With one step per sample the loop diverges (exit code 2, the time and
    # the joint named); by default the command takes substeps and says so.
    out = tmp_path / "z1.npz"
    code, _, stderr = run(capsys, "--urdf", "z1", "--out", str(out), "--duration", "0.3",
                          "--substeps", "1")  # fmt: skip
    assert code == 2 and "diverged at t = " in stderr and not out.exists()
    code, stdout, stderr = run(capsys, "--urdf", "z1", "--out", str(out), "--duration", "0.3")
    assert code == 0, stderr
    log = read_log(out)
    assert np.all(np.isfinite(log.q_true)) and np.abs(log.dq).max() < 10.0
    assert "substeps per sample (stiffest closed-loop mode" in stdout
