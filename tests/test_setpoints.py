"""Set-points: closed forms against scipy, band limits, joint limits, trajectory files."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dynid import load_robot
from dynid.dynamics.rigid import inverse_dynamics
from dynid.exceptions import ConstraintError, InputError, JointMismatchError, LogFormatError
from dynid.simulation.setpoints import (
    DEFAULT_CUTOFF,
    FourierSetpoint,
    StepSetpoint,
    TrajectorySetpoint,
)


def test_paper_cutoff_is_25_rad_per_s():
    # Paper, section "Simulation": ω_g = 0.025 rad per sample, i.e. 25 rad/s at Δ = 1 ms.
    assert DEFAULT_CUTOFF == pytest.approx(0.025 / 1e-3)


def test_step_closed_form_matches_the_low_pass_ode():
    # φ̇_r = ω_g (s(t) - φ_r) integrated by scipy, with s the delayed steps.
    sp = StepSetpoint(
        [0.1, -0.2],
        times=[[0.2, 0.5], [0.7, np.inf]],
        levels=[[0.6, 0.3], [-0.4, 9.0]],
        cutoff=[25, 10],
    )
    t = np.linspace(0, 1.2, 241)

    def step_input(tt):
        s = sp.initial.copy()
        for i in range(sp.times.shape[0]):
            s = np.where(tt >= sp.times[i], sp.levels[i], s)
        return s

    def rhs(tt, r):
        return sp.cutoff * (step_input(tt) - r)

    ref = np.empty((t.size, 2))
    r = sp.initial.copy()
    ref[0] = r
    for k in range(1, t.size):  # integrate piecewise: the input jumps on the grid points
        sol = solve_ivp(rhs, (t[k - 1], t[k]), r, rtol=1e-11, atol=1e-13, method="DOP853")
        r = sol.y[:, -1]
        ref[k] = r
    np.testing.assert_allclose(sp.position(t), ref, atol=1e-9)
    # The padded (inf) step changes nothing; levels reached after many time constants.
    assert sp.position([50.0])[0] == pytest.approx([-0.4, 0.3])
    np.testing.assert_array_equal(sp.position([0.0, 0.2])[:, 0], [0.1, 0.1])


def test_step_velocity_is_the_derivative():
    sp = StepSetpoint([0.0, 0.0], [0.1, 0.3], [1.0, -0.5])
    t = np.linspace(0.0, 0.6, 50) + 1e-3  # off the step times
    h = 1e-6
    fd = (sp.position(t + h) - sp.position(t - h)) / (2 * h)
    np.testing.assert_allclose(sp.velocity(t), fd, atol=1e-5)


def test_step_setpoint_bad_input():
    with pytest.raises(InputError, match="must both have shape"):
        StepSetpoint([0, 0], [[0.1, 0.2]], [[1.0]])
    with pytest.raises(InputError, match="not finite"):
        StepSetpoint([0, 0], [0.1, 0.2], [np.nan, 1.0], joint_names=("a", "b"))
    with pytest.raises(InputError, match="cutoff must be > 0"):
        StepSetpoint([0], [0.1], [1.0], cutoff=0.0)
    with pytest.raises(InputError, match="non-finite times"):
        StepSetpoint([0], [0.1], [1.0]).position([np.nan])


@pytest.mark.parametrize("name", ["arm4", "ur5"])
def test_default_steps_stay_within_limits_and_budget(name):
    robot = load_robot(name)
    sp = StepSetpoint.default(robot, 20.0, seed=3)
    assert sp.joint_names == robot.joint_names
    dev = np.where(np.isfinite(sp.times), np.abs(sp.levels - sp.initial), 0.0)
    assert dev.max() <= 0.5 + 1e-12
    r = sp.position(np.linspace(0, 20, 4001))
    assert np.all(r >= robot.lower) and np.all(r <= robot.upper)
    # Every joint steps, at staggered times ("different delay for every part").
    first = sp.times[0]
    assert np.all(np.diff(first) > 0) and np.all(np.isfinite(first))


def test_fourier_derivatives_are_analytic():
    rng = np.random.default_rng(0)
    sp = FourierSetpoint(rng.normal(size=3), rng.normal(size=(3, 4)), rng.normal(size=(3, 4)), 0.7)
    t = np.linspace(0, 10, 101)
    h = 1e-5
    for order in (1, 2, 3):
        fd = (sp.derivative(t + h, order - 1) - sp.derivative(t - h, order - 1)) / (2 * h)
        np.testing.assert_allclose(sp.derivative(t, order), fd, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(sp.position([0.0])[0], sp.center + sp.cosine.sum(axis=1))


@pytest.mark.parametrize("name", ["arm4", "ur5"])
def test_default_fourier_is_band_limited_and_within_limits(name):
    robot = load_robot(name)
    duration = 20.0
    sp = FourierSetpoint.default(robot, duration, seed=1)
    assert sp.max_frequency <= 6.0 + 1e-9
    assert sp.base_frequency == pytest.approx(2 * np.pi / duration)
    # One period sampled: the spectrum holds only the harmonics 1..H (FFT bins).
    k = 4000
    t = np.arange(k) * duration / k
    spec = np.abs(np.fft.rfft(sp.position(t) - sp.center, axis=0))
    assert np.all(spec[sp.harmonics + 1 :] < 1e-9 * spec.max())
    dense = np.linspace(0, duration, 20001)
    r, v = sp.position(dense), sp.velocity(dense)
    assert np.all(np.abs(r - sp.center) <= 0.8 + 1e-9)
    assert np.all(r > robot.lower) and np.all(r < robot.upper)
    assert np.all(np.abs(v) <= 0.5 * robot.velocity_limit * 1.01)
    tau = inverse_dynamics(robot.model, robot.data, r[::10], v[::10], sp.acceleration(dense[::10]))
    assert np.all(np.abs(tau) <= 0.6 * robot.effort_limit * 1.01)


def test_fourier_bad_input():
    with pytest.raises(InputError, match="expected"):
        FourierSetpoint([0, 0], np.zeros((2, 3)), np.zeros((2, 2)), 1.0)
    with pytest.raises(InputError, match="base frequency"):
        FourierSetpoint([0], np.zeros((1, 1)), np.zeros((1, 1)), 0.0)
    with pytest.raises(InputError, match="not finite"):
        FourierSetpoint([0], [[np.inf]], np.zeros((1, 1)), 1.0)
    with pytest.raises(ConstraintError, match="no harmonic"):
        FourierSetpoint.default(load_robot("arm4"), 0.5, max_frequency=6.0)
    with pytest.raises(ConstraintError, match="outside its limits"):
        FourierSetpoint.default(load_robot("arm4"), 20.0, center=[0, 3.0, 0, 0])


def test_quintic_trajectory_reproduces_a_quintic_exactly():
    # Quintic Hermite interpolation from q, q̇, q̈ is exact for degree-5 polynomials.
    rng = np.random.default_rng(2)
    coef = rng.normal(size=(6, 2))
    t = np.linspace(0, 2, 9)
    p = np.polynomial.polynomial

    def deriv(x, m):
        return np.column_stack([p.polyval(x, p.polyder(coef[:, j], m)) for j in range(2)])

    traj = TrajectorySetpoint(t, deriv(t, 0), deriv(t, 1), deriv(t, 2), joint_names=("a", "b"))
    dense = np.linspace(0, 2, 301)
    np.testing.assert_allclose(traj.position(dense), deriv(dense, 0), atol=1e-12)
    # Held outside the samples.
    np.testing.assert_allclose(traj.position([-1.0, 5.0]), deriv(np.array([0.0, 2.0]), 0))
    assert traj.duration == 2.0
    assert traj.describe()["interpolation"] == "quintic"


def test_trajectory_csv_round_trip_and_reorder(tmp_path):
    robot = load_robot("arm4")
    sp = FourierSetpoint.default(robot, 4.0, max_frequency=8.0)
    t = np.arange(0, 4.0001, 0.01)
    q, dq, ddq = sp.position(t), sp.velocity(t), sp.acceleration(t)
    path = tmp_path / "traj.csv"
    names = list(reversed(robot.joint_names))  # columns in another order than the robot's
    header = ["t"] + [f"{p}{j}" for p in ("q_", "dq_", "ddq_") for j in names]
    data = np.column_stack([t, q[:, ::-1], dq[:, ::-1], ddq[:, ::-1]])
    np.savetxt(path, data, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    traj = TrajectorySetpoint.from_csv(path, robot.joint_names)
    assert traj.joint_names == robot.joint_names
    dense = np.linspace(0, 4, 1001)
    np.testing.assert_allclose(traj.position(dense), sp.position(dense), atol=1e-9)
    # Positions only: a cubic spline, still close for a smooth trajectory.
    only_q = tmp_path / "q.csv"
    np.savetxt(only_q, data[:, :5], delimiter=",", header=",".join(header[:5]), comments="")
    cubic = TrajectorySetpoint.from_csv(only_q, robot.joint_names)
    np.testing.assert_allclose(cubic.position(dense), sp.position(dense), atol=1e-5)


def write_csv(path, text):
    path.write_text(text)
    return path


def test_trajectory_csv_errors_name_file_row_and_column(tmp_path):
    robot = load_robot("arm4")
    head = "t,q_joint1,q_joint2,q_joint3,q_joint4\n"
    with pytest.raises(LogFormatError, match="no such set-point file"):
        TrajectorySetpoint.from_csv(tmp_path / "none.csv")
    bad = write_csv(tmp_path / "a.csv", head + "0,0,0,0,0\n0.1,0,abc,0,0\n")
    with pytest.raises(LogFormatError, match=r"row 3, column q_joint2: 'abc' is not a number"):
        TrajectorySetpoint.from_csv(bad)
    nan = write_csv(tmp_path / "b.csv", head + "0,0,0,0,0\n0.1,0,0,nan,0\n")
    with pytest.raises(LogFormatError, match="row 3, column q_joint3: value nan is not finite"):
        TrajectorySetpoint.from_csv(nan)
    back = write_csv(tmp_path / "c.csv", head + "0,0,0,0,0\n0.1,0,0,0,0\n0.1,0,0,0,0\n")
    with pytest.raises(InputError, match="increase strictly"):
        TrajectorySetpoint.from_csv(back)
    unknown = write_csv(tmp_path / "d.csv", "t,q_joint1,q_elbow\n0,0,0\n1,0,0\n")
    with pytest.raises(JointMismatchError, match="unknown joints elbow") as err:
        TrajectorySetpoint.from_csv(unknown, robot.joint_names)
    assert "no columns for joints joint2, joint3, joint4" in str(err.value)
    partial = write_csv(tmp_path / "e.csv", head.strip() + ",dq_joint1\n0,0,0,0,0,0\n1,0,0,0,0,0\n")
    with pytest.raises(LogFormatError, match="dq_joint2, dq_joint3, dq_joint4 missing"):
        TrajectorySetpoint.from_csv(partial)
    short = write_csv(tmp_path / "f.csv", head + "0,0,0,0\n")
    with pytest.raises(LogFormatError, match="row 2 has 4 fields"):
        TrajectorySetpoint.from_csv(short)
    no_t = write_csv(tmp_path / "g.csv", "time,q_joint1\n0,0\n")
    with pytest.raises(LogFormatError, match="no column 't'"):
        TrajectorySetpoint.from_csv(no_t)


def test_default_excitations_take_per_joint_mappings():
    from dynid import load_robot

    robot = load_robot("arm4")
    full = StepSetpoint.default(robot, 6.0)
    part = StepSetpoint.default(robot, 6.0, center={"joint2": 0.2}, amplitude={"joint4": 0.0})
    expected = full.initial.copy()
    expected[1] = 0.2
    np.testing.assert_array_equal(part.initial, expected)
    np.testing.assert_array_equal(part.levels[:, 3], expected[3])  # no amplitude: no step
    # Gains named for one joint: the other joints keep the default gains' step sizes.
    kp = StepSetpoint.default(robot, 6.0, kp={"joint1": 1e9})
    np.testing.assert_array_equal(kp.levels[:, 1:], full.levels[:, 1:])
    assert np.all(np.abs(kp.levels[:, 0] - kp.initial[0]) < 1e-3)  # stiff: tiny steps
    four = FourierSetpoint.default(robot, 6.0, center={"joint1": -0.1})
    assert four.center[0] == -0.1
