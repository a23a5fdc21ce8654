"""Closed-loop simulation: against scipy's integrators, energy, RNEA, PD statics, excitation."""

import warnings
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from _pd_reference import KD, KP, dop853_reference, steps4
from dynid import load_robot
from dynid.dynamics.rigid import forward_dynamics, gravity_torque, inverse_dynamics, mass_matrix
from dynid.exceptions import (
    ConstraintError,
    InputError,
    JointMismatchError,
    SimulationError,
)
from dynid.model.parametrization import PointMassChain
from dynid.simulation.control import PD, default_gains, static_equilibrium
from dynid.simulation.measurement import Measurement
from dynid.simulation.setpoints import FourierSetpoint, Setpoint, StepSetpoint, TrajectorySetpoint
from dynid.simulation.simulator import RK4, default_setpoint, simulate

EXACT = Measurement.exact()


@pytest.fixture
def arm4():
    return load_robot("arm4")


def add_friction(robot, coulomb=True):
    robot.model.damping = np.array([5.0, 4, 3, 0.5])
    robot.model.friction = np.array([10.0, 8, 4, 0.5]) * coulomb
    robot.model.armature = np.array([0.5, 0.5, 0.2, 0.05])


@pytest.mark.parametrize("controller", ["continuous", "discrete"])
@pytest.mark.parametrize("gravity_feedforward", [False, True])
@pytest.mark.parametrize("friction", [False, True])
def test_ground_truth_satisfies_inverse_dynamics(arm4, controller, gravity_feedforward, friction):
    # "Done when": the truth columns satisfy RNEA (+ friction) to rounding.
    if friction:
        add_friction(arm4)
    log = simulate(
        arm4,
        StepSetpoint.default(arm4, 2.0, period=0.5),
        2.0,
        controller=PD(held=controller == "discrete", gravity_feedforward=gravity_feedforward),
        integrator=RK4(substeps=2 if friction else 1),
    )
    tau = inverse_dynamics(arm4.model, arm4.data, log.q_true, log.dq, log.ddq)
    scale = np.abs(log.tau_true).max()
    np.testing.assert_allclose(tau, log.tau_true, atol=1e-11 * scale)
    assert log.n_samples == 2001 and log.t[-1] == pytest.approx(2.0)


def test_continuous_log_matches_scipy_and_rk4_order(arm4):
    # Reference: the same closed loop (set-point evaluated at every time) by scipy's DOP853.
    sp = steps4()
    ref = dop853_reference(arm4, sp)
    errors = []
    for substeps in (1, 2):
        log = simulate(
            arm4,
            sp,
            1.0,
            controller=PD(kp=KP, kd=KD),
            measurement=EXACT,
            q0=np.zeros(4),
            integrator=RK4(substeps=substeps, samples_per_step=1),
        )
        errors.append(np.abs(log.q_true - ref[:, :4]).max())
    assert errors[0] < 1e-8  # [rad]
    assert errors[0] / errors[1] > 10  # fourth order: 16 in the limit
    # The default step length (here 4 samples per RK4 step) stays far below a 16-bit LSB
    # (2π / 65536 = 9.6e-5 rad).
    log = simulate(arm4, sp, 1.0, controller=PD(kp=KP, kd=KD), measurement=EXACT, q0=np.zeros(4))
    assert log.meta["samples_per_step"] > 1
    assert np.abs(log.q_true - ref[:, :4]).max() < 1e-6


def test_discrete_controller_holds_the_torque_and_matches_scipy(arm4):
    # Viscous friction acts continuously within the period while the motor torque is held.
    # (Coulomb friction's steep tanh near q̇ = 0 limits RK4's accuracy at 1 ms: not used here.)
    add_friction(arm4, coulomb=False)
    sp = steps4()
    log = simulate(
        arm4, sp, 0.3, controller=PD(kp=KP, kd=KD, held=True), measurement=EXACT, q0=np.zeros(4)
    )
    # The logged torque is the PD law on the state sampled at t_k.
    held = KP * (sp.position(log.t) - log.q_true) - KD * log.dq
    np.testing.assert_allclose(log.tau_true, held, atol=1e-9)
    x = np.zeros(8)
    for k in range(300):
        u = held[k]

        def rhs(t, x, u=u):
            return np.concatenate([x[4:], forward_dynamics(arm4.model, arm4.data, x[:4], x[4:], u)])

        x = solve_ivp(rhs, (0, 1e-3), x, "DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
        if k % 50 == 49:
            np.testing.assert_allclose(log.q_true[k + 1], x[:4], atol=1e-7)


def test_continuous_torque_follows_the_setpoint_at_every_sample(arm4):
    sp = FourierSetpoint.default(arm4, 3.0, max_frequency=10.0)
    log = simulate(arm4, sp, 3.0, controller=PD(kp=KP, kd=KD), measurement=EXACT)
    law = KP * (sp.position(log.t) - log.q_true) - KD * log.dq
    np.testing.assert_allclose(log.tau_true, law, atol=1e-9)


def test_energy_is_conserved_in_free_motion(arm4):
    # No control (K_p = K_d = 0), no friction: E = T + U constant up to RK4's O(h⁴) error.
    model, data = arm4.model, arm4.data
    q0 = np.array([0.3, -0.4, 0.8, -0.5])
    dq0 = np.array([1.0, -0.5, 0.7, 1.5])

    def energy(log):
        e = [
            pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)
            for q, v in zip(log.q_true, log.dq, strict=True)
        ]
        return np.array(e)

    drift = []
    for substeps in (1, 2):
        log = simulate(
            arm4,
            steps4(),
            2.0,
            controller=PD(kp=0, kd=0),
            q0=q0,
            dq0=dq0,
            measurement=EXACT,
            integrator=RK4(substeps=substeps, samples_per_step=1),
        )
        e = energy(log)
        drift.append(np.abs(e - e[0]).max())
    kinetic = pin.computeKineticEnergy(model, data, q0, dq0)
    assert drift[0] < 1e-7 * kinetic  # [J]
    assert drift[0] / drift[1] > 8


def test_pd_steady_state_matches_gravity_over_kp(arm4):
    # At rest K_p (φ_r - q) = g(q) (eq. 24 with q̇ = q̈ = 0): q = φ_r - g(q)/K_p, solved by fsolve.
    r = np.array([0.3, 0.2, -0.4, 0.5])
    sp = StepSetpoint(r, [np.inf] * 4, r)
    kp = np.array([2000.0, 3000, 800, 50])
    kd = 2.0 * np.sqrt(kp * np.diag(mass_matrix(arm4.model, arm4.data, r)))
    log = simulate(arm4, sp, 6.0, controller=PD(kp=kp, kd=kd), q0=r, measurement=EXACT)
    expected = fsolve(
        lambda q: kp * (r - q) - gravity_torque(arm4.model, arm4.data, q), r, xtol=1e-13
    )
    np.testing.assert_allclose(log.q_true[-1], expected, atol=1e-7)
    np.testing.assert_allclose(
        log.tau_true[-1], gravity_torque(arm4.model, arm4.data, expected), rtol=1e-6, atol=1e-6
    )
    assert np.abs(log.dq[-1]).max() < 1e-6
    np.testing.assert_allclose(static_equilibrium(arm4, r, kp), expected, atol=1e-10)
    # With gravity feed-forward the arm rests on the set-point itself.
    log = simulate(
        arm4,
        sp,
        6.0,
        controller=PD(kp=kp, kd=kd, gravity_feedforward=True),
        q0=np.zeros(4),
        measurement=EXACT,
    )
    np.testing.assert_allclose(log.q_true[-1], r, atol=1e-7)


def test_default_start_is_at_rest_before_the_first_step(arm4):
    sp = StepSetpoint.default(arm4, 3.0)
    log = simulate(arm4, sp, 3.0, measurement=EXACT)
    before = log.t < sp.times.min()
    assert np.abs(log.dq[before]).max() < 1e-9 and np.abs(log.ddq[before]).max() < 1e-6
    kp = np.array(log.meta["kp"])
    np.testing.assert_allclose(
        kp * (sp.initial - log.q_true[0]),
        gravity_torque(arm4.model, arm4.data, log.q_true[0]),
        atol=1e-8,
    )


@pytest.mark.parametrize("name", ["arm4", "ur5"])
def test_default_gains_scale_with_the_robot(name):
    robot = load_robot(name)
    q = np.zeros(robot.nq)
    kp, kd = default_gains(robot, q)
    mjj = np.diag(mass_matrix(robot.model, robot.data, q))
    assert np.all(kp >= 25.0 * mjj) and np.all(kd > 0)
    # The static sag under gravity stays below 0.2 rad, and ζ = 0.5 with the full K_p.
    assert np.all(np.abs(gravity_torque(robot.model, robot.data, q)) / kp <= 0.2 + 1e-12)
    np.testing.assert_allclose(kd / (2 * np.sqrt(kp * mjj)), 0.5)
    kp2, _ = default_gains(robot, q, natural_frequency=10.0, max_sag=None)
    np.testing.assert_allclose(kp2, 100.0 * mjj)


def chain_jacobian(robot, log, stride=10):
    """∂τ/∂θ·θ (relative sensitivities) by central differences through PointMassChain.apply."""
    chain = PointMassChain(robot)
    theta = chain.from_model(robot.model)
    q, dq, ddq = log.q_true[::stride], log.dq[::stride], log.ddq[::stride]
    cols = []
    for i in range(theta.size):
        e = np.zeros_like(theta)
        e[i] = 1e-6 * theta[i]
        chain.apply(robot.model, theta + e)
        plus = inverse_dynamics(robot.model, robot.data, q, dq, ddq)
        chain.apply(robot.model, theta - e)
        minus = inverse_dynamics(robot.model, robot.data, q, dq, ddq)
        cols.append(((plus - minus) / 2e-6).ravel())
    chain.apply(robot.model, theta)
    return np.array(cols).T


@pytest.mark.parametrize("excitation", ["steps", "fourier"])
def test_default_excitations_identify_all_eight_arm4_parameters(arm4, excitation):
    # The paper's θ = [m1..m4, l1..l4] must be identifiable from the default 20 s log: full rank
    # and a moderate condition number of the relative-sensitivity Jacobian of the torques.
    log = simulate(arm4, default_setpoint(arm4, excitation, 20.0), 20.0, measurement=EXACT)
    jac = chain_jacobian(arm4, log)
    s = np.linalg.svd(jac, compute_uv=False)
    assert np.linalg.matrix_rank(jac) == 8
    assert s[0] / s[-1] < 1e4


@pytest.mark.parametrize("name", ["arm4", "ur5"])
@pytest.mark.parametrize("excitation", ["steps", "fourier"])
def test_default_logs_stay_inside_the_converter_ranges(name, excitation):
    robot = load_robot(name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a saturated converter warns
        log = simulate(robot, default_setpoint(robot, excitation, 10.0), 10.0)
    assert np.all(np.abs(log.tau_true) < 0.9 * robot.effort_limit)
    assert np.all(log.q_true > robot.lower) and np.all(log.q_true < robot.upper)
    # Informative: every joint moves.
    assert np.all(np.ptp(log.q_true, axis=0) > 0.1)


def test_measured_columns_follow_the_measurement_model(arm4):
    log = simulate(arm4, steps4(), 1.0, controller=PD(kp=KP, kd=KD), seed=5)
    info = log.meta["measurement"]
    lsb_q = np.array(info["position_lsb"])
    lsb_t = np.array(info["torque_lsb"])
    assert np.all(np.abs(log.q - log.q_true) <= lsb_q * (0.5 + 6.0))
    assert np.all(np.abs(log.tau - log.tau_true) <= lsb_t * (0.5 + 6.0))
    assert np.std((log.tau - log.tau_true) / lsb_t) == pytest.approx(1.04, rel=0.05)
    again = simulate(arm4, steps4(), 1.0, controller=PD(kp=KP, kd=KD), seed=5)
    np.testing.assert_array_equal(again.q, log.q)
    exact = simulate(arm4, steps4(), 1.0, controller=PD(kp=KP, kd=KD), measurement=EXACT)
    np.testing.assert_array_equal(exact.q, exact.q_true)
    np.testing.assert_array_equal(exact.q_true, log.q_true)


def test_meta_records_the_settings(arm4):
    log = simulate(
        arm4,
        steps4(),
        0.5,
        controller=PD(kp=KP, kd=KD, held=True),
        integrator=RK4(substeps=3),
        seed=7,
    )
    meta = log.meta
    assert meta["controller"] == "discrete" and meta["substeps"] == 3 and meta["seed"] == 7
    assert meta["kp"] == KP.tolist() and meta["dt"] == 1e-3 and meta["integrator"] == "rk4"
    assert meta["setpoint"]["type"] == "StepSetpoint" and meta["measurement"]["bits"] == 16
    assert meta["real_time_factor"] > 0 and log.source == "simulation"


def test_trajectory_setpoint_gives_its_own_duration(arm4):
    t = np.linspace(0, 1.5, 16)
    q = 0.2 * np.sin(np.outer(t, [1.0, 2.0, 3.0, 4.0]))
    names = list(reversed(arm4.joint_names))
    traj = TrajectorySetpoint(t, q[:, ::-1], joint_names=names)
    log = simulate(arm4, traj, controller=PD(kp=KP, kd=KD), measurement=EXACT)
    assert log.t[-1] == pytest.approx(1.5)
    law = KP * (q[-1] - log.q_true[-1]) - KD * log.dq[-1]  # reordered to the robot's joints
    np.testing.assert_allclose(log.tau_true[-1], law, atol=1e-9)


def test_ur5_simulates_with_scaled_gains():
    robot = load_robot("ur5")
    log = simulate(robot, default_setpoint(robot, "fourier", 2.0, max_frequency=12.0), 2.0)
    assert log.q.shape == (2001, 6)
    tau = inverse_dynamics(robot.model, robot.data, log.q_true, log.dq, log.ddq)
    np.testing.assert_allclose(tau, log.tau_true, atol=1e-10)


class NanAfter(Setpoint):
    joint_names = None

    @property
    def n_joints(self):
        return 4

    def position(self, t):
        t = np.asarray(t, dtype=float)
        out = np.zeros((t.size, 4))
        out[t >= 0.5, 1] = np.nan
        return out


def test_bad_input_raises_clear_errors(arm4):
    sp = steps4()
    with pytest.raises(InputError, match=r"set-point of joint joint2 is nan at t = 0\.5 s"):
        simulate(arm4, NanAfter(), 1.0)
    with pytest.raises(ConstraintError, match=r"joint joint2 .* outside the joint limits"):
        simulate(arm4, StepSetpoint(np.zeros(4), [0.1] * 4, [0, 3.0, 0, 0]), 1.0)
    with pytest.raises(InputError, match="set-point has 3 joints, the robot 4"):
        simulate(arm4, StepSetpoint(np.zeros(3), [0.1] * 3, [0.1] * 3), 1.0)
    ur5_names = load_robot("ur5").joint_names[:4]
    with pytest.raises(JointMismatchError, match="do not match"):
        simulate(arm4, StepSetpoint(np.zeros(4), [0.1] * 4, [0.1] * 4, joint_names=ur5_names))
    with pytest.raises(JointMismatchError, match="unknown joints elbow"):
        simulate(
            arm4,
            TrajectorySetpoint(
                [0, 1], np.zeros((2, 4)), joint_names=("joint1", "joint2", "joint3", "elbow")
            ),
        )
    with pytest.raises(InputError, match=r"kp has shape \(2,\)"):
        simulate(arm4, sp, 1.0, controller=PD(kp=[1.0, 2.0]))
    with pytest.raises(InputError, match="kd must be finite and >= 0"):
        simulate(arm4, sp, 1.0, controller=PD(kp=KP, kd=-1.0))
    with pytest.raises(InputError, match="controller must be a PD, got str 'pid'"):
        simulate(arm4, sp, 1.0, controller="pid")
    with pytest.raises(InputError, match="integrator must be a RK4"):
        simulate(arm4, sp, 1.0, integrator={"substeps": 2})
    with pytest.raises(InputError, match="substeps must be an integer >= 1, got 0"):
        RK4(substeps=0)
    with pytest.raises(InputError, match="duration must be > 0"):
        simulate(arm4, sp, -1.0)
    with pytest.raises(InputError, match="no own duration"):
        simulate(arm4, sp)
    with pytest.raises(InputError, match=r"q0 must be a finite vector of shape \(4,\)"):
        simulate(arm4, sp, 1.0, q0=[0.0, np.nan, 0, 0])
    discontinuous = arm4.with_terms(replace(arm4.terms, eps=0.0))
    with pytest.raises(InputError, match="eps must be > 0"):
        simulate(discontinuous, sp, 1.0)
    with pytest.raises(InputError, match="measurement must be a Measurement"):
        simulate(arm4, sp, 1.0, measurement="16 bits")


@pytest.mark.parametrize("controller", ["continuous", "discrete"])
def test_divergence_names_time_and_joint(arm4, controller):
    # Far too stiff for the step: RK4 (continuous) or the sampled loop (discrete) is unstable.
    # (One RK4 step per sample asked for: by default the continuous loop takes substeps.)
    with pytest.raises(SimulationError, match=r"diverged at t = [0-9.]+ s: joint joint\d") as err:
        simulate(
            arm4,
            steps4(),
            2.0,
            controller=PD(kp=1e8, kd=0.0, held=controller == "discrete"),
            q0=np.zeros(4),
            integrator=RK4(substeps=1),
        )
    t = float(str(err.value).split("t = ")[1].split(" s")[0])
    assert 0.0 < t < 0.5


def test_work_rows_need_no_initialisation(arm4, monkeypatch):
    # The integrator writes every row of its log; memory left over from elsewhere (here NaN)
    # must not leak into the products that read the slots not yet computed.
    import dynid.simulation.simulator

    log = simulate(arm4, steps4(), 0.5, controller=PD(kp=KP, kd=KD), measurement=EXACT)
    nan_empty = lambda shape, *args, **kwargs: np.full(shape, np.nan)  # noqa: E731
    monkeypatch.setattr(dynid.simulation.simulator.np, "empty", nan_empty)
    again = simulate(arm4, steps4(), 0.5, controller=PD(kp=KP, kd=KD), measurement=EXACT)
    np.testing.assert_array_equal(again.q_true, log.q_true)
