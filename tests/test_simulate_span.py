"""RK4 steps spanning several samples (``simulate(samples_per_step=N)``): accuracy and consistency.

References: scipy's DOP853 at tight tolerances, and the 1 ms RK4 with 4 substeps. Tolerances are
stated against one LSB of the paper's 16-bit position converter (2π / 2¹⁶ ≈ 9.6e-5 rad).
"""

import numpy as np
import pinocchio as pin
import pytest

from _pd_reference import KD, KP, dop853_reference, steps4
from dynid import load_robot
from dynid.dynamics.rigid import inverse_dynamics
from dynid.exceptions import InputError, SimulationError
from dynid.simulation._rk4 import Integrator, span_steps
from dynid.simulation.control import PD, default_gains, fastest_mode
from dynid.simulation.measurement import Measurement
from dynid.simulation.setpoints import FourierSetpoint, StepSetpoint
from dynid.simulation.simulator import RK4, STABLE_BOUND, STEP_BOUND, default_setpoint, simulate

EXACT = Measurement.exact()
LSB = 2 * np.pi / 2**16  # [rad], 16-bit position converter over [-π, π)


@pytest.fixture
def arm4():
    return load_robot("arm4")


def test_two_sample_step_matches_scipy(arm4):
    sp = steps4()
    ref = dop853_reference(arm4, sp)
    errors = {}
    for span in (1, 2, 3):
        log = simulate(
            arm4,
            sp,
            1.0,
            controller=PD(kp=KP, kd=KD),
            measurement=EXACT,
            q0=np.zeros(4),
            integrator=RK4(samples_per_step=span),
        )
        assert log.meta["samples_per_step"] == span
        errors[span] = np.abs(log.q_true - ref[:, :4]).max(), np.abs(log.dq - ref[:, 4:]).max()
    # Two samples per step: a thousandth of an LSB, the 1 ms RK4's error times about 2⁴
    # (fourth order), the interpolated samples included.
    assert errors[2][0] < 1e-3 * LSB
    assert 4 < errors[2][0] / errors[1][0] < 64
    assert errors[2][1] < 1e-4  # [rad/s]
    # Three (stages 2-3 between two samples): still a hundredth of an LSB on this stiff loop.
    assert errors[3][0] < 1e-2 * LSB


@pytest.mark.parametrize("span", [2, 3])
def test_every_sample_satisfies_inverse_dynamics_and_the_pd_law(arm4, span):
    # 1.001 s: 1001 steps, not a multiple of 2 or 3 (a shorter last RK4 step).
    sp = FourierSetpoint.default(arm4, 1.001, max_frequency=10.0)
    log = simulate(
        arm4,
        sp,
        1.001,
        controller=PD(kp=KP, kd=KD),
        measurement=EXACT,
        integrator=RK4(samples_per_step=span),
    )
    assert log.n_samples == 1002
    tau = inverse_dynamics(arm4.model, arm4.data, log.q_true, log.dq, log.ddq)
    scale = np.abs(log.tau_true).max()
    np.testing.assert_allclose(tau, log.tau_true, atol=1e-11 * scale)
    law = KP * (sp.position(log.t) - log.q_true) - KD * log.dq
    np.testing.assert_allclose(log.tau_true, law, atol=1e-9)


@pytest.mark.parametrize("name", ["arm4", "ur5"])
@pytest.mark.parametrize("excitation", ["steps", "fourier"])
def test_default_logs_match_the_substepped_reference(name, excitation):
    # Default gains and excitations, 4 s: against RK4 with 4 substeps per 1 ms sample.
    robot = load_robot(name)
    sp = default_setpoint(robot, excitation, 4.0)
    lsb = Measurement().resolve(robot)["torque_lsb"]
    ref = simulate(robot, sp, 4.0, integrator=RK4(substeps=4), measurement=EXACT)
    one = simulate(robot, sp, 4.0, integrator=RK4(samples_per_step=1), measurement=EXACT)
    two = simulate(robot, sp, 4.0, integrator=RK4(samples_per_step=2), measurement=EXACT)
    q_err = [np.abs(log.q_true - ref.q_true).max() for log in (one, two)]
    tau_err = [np.abs(log.tau_true - ref.tau_true).max(axis=0) for log in (one, two)]
    # Far below an LSB (UR5's steps: 0.016 LSB in q, 0.47 LSB in τ, both, at the steps' kinks,
    # where the steps are split to one sample), and no worse than twice the 1 ms RK4's error
    # beyond a thousandth of a position LSB and 0.05 of a torque LSB (arm4: 0.03).
    assert q_err[1] < 0.05 * LSB
    assert q_err[1] < 2 * q_err[0] + 1e-3 * LSB
    assert np.all(tau_err[1] < np.maximum(2 * tau_err[0], 0.05 * lsb))


def test_steps_with_a_kink_inside_are_split():
    # Kinks at 2.5 ms (inside the step 2-4) and 6 ms (a step boundary); 7 samples, 2 per step.
    starts, lengths = span_steps(7, 2, 1e-3, np.array([0.0025, 0.006]))
    assert starts.tolist() == [0, 2, 3, 4, 6]
    assert lengths.tolist() == [2, 1, 1, 2, 1]
    sp = StepSetpoint(np.zeros(2), [[0.0025, np.inf], [0.006, 0.0025]], [[1.0, 0.0], [2.0, 2.0]])
    assert sp.kinks().tolist() == [0.0025, 0.006]  # the second joint's 0.0025 s step: no jump


def test_hermite_interpolation_is_exact_for_quintics(arm4):
    # q(t) = quintic per joint: the interpolant from q, q̇, q̈ at the ends reproduces it.
    n, dt, span, count = 4, 1e-3, 4, 3
    rng = np.random.default_rng(1)
    c = rng.normal(size=(6, n))
    t = np.arange(span * count + 1) * dt
    powers = np.arange(6)
    q = (t[:, None, None] ** powers[:, None]) * c
    q, v, a = (
        q.sum(axis=1),
        (powers[1:, None] * t[:, None, None] ** (powers[1:, None] - 1) * c[1:]).sum(axis=1),
        (
            (powers[2:] * (powers[2:] - 1))[:, None]
            * t[:, None, None] ** (powers[2:, None] - 2)
            * c[2:]
        ).sum(axis=1),
    )
    zero = np.zeros(n)
    integ = Integrator(arm4.model, arm4.data, dt, KP, KD, zero, arm4.terms)
    zlog = np.zeros((t.size, 9 * n))
    ends = np.arange(0, t.size, span)
    zlog[ends, :n], zlog[ends, n : 2 * n], zlog[ends, 2 * n : 3 * n] = q[ends], v[ends], a[ends]
    rows = integ._interpolate(zlog, 0, span, count)
    assert sorted(rows.tolist()) == sorted(set(range(t.size)) - set(ends.tolist()))
    np.testing.assert_allclose(zlog[rows, :n], q[rows], rtol=0, atol=1e-12 * np.abs(q).max())
    np.testing.assert_allclose(zlog[rows, n : 2 * n], v[rows], rtol=0, atol=1e-9 * np.abs(v).max())


def test_settings_outside_the_fast_path(arm4):
    sp = steps4()
    # Default: the span where it applies, 1 elsewhere; meta records the value used.
    for controller, steps in (
        (PD(kp=KP, kd=KD, held=True), {}),
        (PD(kp=KP, kd=KD, gravity_feedforward=True), {}),
        (PD(kp=KP, kd=KD), {"substeps": 2}),
    ):
        log = simulate(arm4, sp, 0.2, controller=controller, integrator=RK4(**steps))
        assert log.meta["samples_per_step"] == 1 and log.meta["integrator"] == "rk4"
        with pytest.raises(InputError, match="samples_per_step=2 needs the continuous"):
            simulate(
                arm4, sp, 0.2, controller=controller, integrator=RK4(samples_per_step=2, **steps)
            )
    arm4.model.friction = np.array([1.0, 1, 1, 0.1])
    with pytest.raises(InputError, match="not with joint terms other than viscous friction"):
        simulate(arm4, sp, 0.2, controller=PD(kp=KP, kd=KD), integrator=RK4(samples_per_step=2))
    assert simulate(arm4, sp, 0.2, controller=PD(kp=KP, kd=KD)).meta["samples_per_step"] == 1
    for bad in (0, -1, 1.5, "2"):
        with pytest.raises(InputError, match="samples_per_step must be an integer"):
            RK4(samples_per_step=bad)


def test_span_meta_and_divergence(arm4):
    log = simulate(
        arm4, steps4(), 0.2, controller=PD(kp=KP, kd=KD), integrator=RK4(samples_per_step=2)
    )
    assert log.meta["samples_per_step"] == 2 and log.meta["integrator"] == "rk4+hermite"
    with pytest.raises(SimulationError, match=r"diverged at t = [0-9.]+ s: joint joint\d") as err:
        simulate(
            arm4,
            steps4(),
            2.0,
            controller=PD(kp=1e8, kd=0.0),
            q0=np.zeros(4),
            integrator=RK4(samples_per_step=2),
        )
    t = float(str(err.value).split("t = ")[1].split(" s")[0])
    assert 0.0 < t < 0.5


def test_span_longer_than_the_log(arm4):
    # 3 samples with 4 per step: one shorter step covers them all.
    log = simulate(
        arm4,
        steps4(),
        0.003,
        controller=PD(kp=KP, kd=KD),
        measurement=EXACT,
        integrator=RK4(samples_per_step=4),
    )
    ref = simulate(
        arm4,
        steps4(),
        0.003,
        controller=PD(kp=KP, kd=KD),
        measurement=EXACT,
        integrator=RK4(substeps=4),
    )
    assert log.n_samples == 4
    assert np.abs(log.q_true - ref.q_true).max() < 1e-6 * LSB


def test_energy_drift_in_free_motion_is_fourth_order(arm4):
    # No control, no friction: E = T + U drifts as RK4's O(H⁴), H = 2 ms against 1 ms: ~16x.
    model, data = arm4.model, arm4.data
    q0 = np.array([0.3, -0.4, 0.8, -0.5])
    dq0 = np.array([1.0, -0.5, 0.7, 1.5])
    drift = []
    for span in (1, 2):
        log = simulate(
            arm4,
            steps4(),
            2.0,
            controller=PD(kp=0, kd=0),
            q0=q0,
            dq0=dq0,
            measurement=EXACT,
            integrator=RK4(samples_per_step=span),
        )
        e = np.array(
            [
                pin.computeKineticEnergy(model, data, q, v)
                + pin.computePotentialEnergy(model, data, q)
                for q, v in zip(log.q_true, log.dq, strict=True)
            ]
        )
        drift.append((np.abs(e - e[0]).max(), np.abs(e[::2] - e[0]).max()))
    kinetic = pin.computeKineticEnergy(model, data, q0, dq0)
    assert drift[1][0] < 1e-6 * kinetic  # [J], interpolated samples included
    assert 8 < drift[1][1] / drift[0][1] < 32  # at the ends of the RK4 steps


def _closed_loop_jacobian(robot, q, kp, kd, eps=1e-6):
    """Central differences of x ↦ [q̇, ABA(q, q̇, K_p(q* - q) - K_d q̇)] at rest at q."""
    n = robot.nq
    model, data = robot.model, robot.data
    hold = pin.computeGeneralizedGravity(model, data, q) + kp * q  # K_p q* that holds q at rest

    def f(x):
        qq, vv = x[:n], x[n:]
        tau = hold - kp * qq - kd * vv - model.damping * vv
        return np.concatenate([vv, pin.aba(model, data, qq, vv, tau)])

    x0 = np.concatenate([q, np.zeros(n)])
    cols = [(f(x0 + eps * e) - f(x0 - eps * e)) / (2 * eps) for e in np.eye(2 * n)]
    return np.array(cols).T


@pytest.mark.parametrize("name", ["arm4", "ur5"])
def test_fastest_mode_matches_a_numerical_linearisation(name):
    robot = load_robot(name)
    robot.model.damping = np.linspace(0.5, 1.5, robot.nq)
    q = np.linspace(-0.6, 0.9, robot.nq)
    kp, kd = default_gains(robot, q)
    expected = np.abs(np.linalg.eigvals(_closed_loop_jacobian(robot, q, kp, kd))).max()
    assert fastest_mode(robot, q, kp, kd) == pytest.approx(expected, rel=1e-5)


def test_default_step_length_follows_the_stiffest_mode(arm4):
    # N·Δ·|λ|max ≤ 0.35 with N ≤ 4 samples per step: arm4's default gains give |λ|max ≈ 60 rad/s,
    # so 4 samples per step at 1 kHz, 2 at 500 Hz, 1 at 200 Hz (there Δ·|λ|max = 0.3).
    sp = default_setpoint(arm4, "steps", 1.0)
    used = {}
    for dt in (1e-3, 2e-3, 5e-3):
        log = simulate(arm4, sp, 1.0, dt=dt, measurement=EXACT)
        lam = log.meta["fastest_mode"]
        assert 30 < lam < 120
        assert log.meta["samples_per_step"] * dt * lam <= STEP_BOUND
        assert log.meta["substeps"] == 1
        used[dt] = log.meta["samples_per_step"]
    assert used == {1e-3: 4, 2e-3: 2, 5e-3: 1}
    # Ten times the gains: |λ|max ≈ 10× larger, one sample per step.
    kp, kd = default_gains(arm4, sp.position(np.zeros(1))[0])
    log = simulate(arm4, sp, 0.2, controller=PD(kp=100 * kp, kd=10 * kd), measurement=EXACT)
    assert log.meta["samples_per_step"] == 1 and log.meta["substeps"] == 1


@pytest.mark.parametrize("excitation", ["steps", "fourier"])
def test_default_step_length_is_far_below_one_lsb(excitation):
    # UR5 (|λ|max ≈ 80 rad/s: 4 samples per step) against RK4 at Δ/4: measured 8e-3 LSB at most
    # over 20 s; bounded at 0.05 LSB over 4 s.
    robot = load_robot("ur5")
    sp = default_setpoint(robot, excitation, 4.0)
    ref = simulate(robot, sp, 4.0, integrator=RK4(substeps=4), measurement=EXACT)
    log = simulate(robot, sp, 4.0, measurement=EXACT)
    assert log.meta["samples_per_step"] == 4
    assert np.abs(log.q_true - ref.q_true).max() < 0.05 * LSB
    tau = inverse_dynamics(robot.model, robot.data, log.q_true, log.dq, log.ddq)
    np.testing.assert_allclose(tau, log.tau_true, atol=1e-9 * np.abs(log.tau_true).max())


def test_default_substeps_keep_a_stiff_loop_stable(arm4):
    # Gains 1e6 times the default: Δ·|λ|max ≈ 60 at 1 kHz, far past RK4's limit (2.78). Asked for
    # one step per sample the loop diverges; by default it takes S substeps with
    # (Δ/S)·|λ|max ≤ 1 and holds the set-point (the static error g/K_p is below 1e-4 rad).
    sp = default_setpoint(arm4, "steps", 0.2)
    r0 = sp.position(np.zeros(1))[0]
    kp, kd = default_gains(arm4, r0)
    kp, kd = 1e6 * kp, 1e3 * kd
    with pytest.raises(SimulationError, match="diverged"):
        simulate(
            arm4,
            sp,
            0.2,
            controller=PD(kp=kp, kd=kd),
            integrator=RK4(substeps=1),
            measurement=EXACT,
        )
    log = simulate(arm4, sp, 0.2, controller=PD(kp=kp, kd=kd), measurement=EXACT)
    lam = log.meta["fastest_mode"]
    assert log.meta["substeps"] == int(np.ceil(1e-3 * lam / STABLE_BOUND)) > 1
    assert np.all(np.isfinite(log.q_true))
    ref = sp.position(log.t)
    assert np.abs(log.q_true - ref).max() < 1e-3


def test_one_sample_steps_of_the_span_loop_equal_the_general_loop(arm4):
    # One RK4 step per sample in the default case runs in the inlined loop of run_span; the
    # general loop integrates the same steps: the work vectors agree to rounding.
    n, dt, steps = 4, 1e-3, 500
    sp = steps4()
    integ = Integrator(arm4.model, arm4.data, dt, KP, KD, np.full(n, 0.5), arm4.terms)
    b = KP * sp.position(np.arange(2 * steps + 1) * (0.5 * dt))
    x0 = np.concatenate([sp.position([0.0])[0], np.zeros(n)])
    general, spanned = np.empty((steps + 1, 9 * n)), np.empty((steps + 1, 9 * n))
    integ.run(x0, b, steps, 1, general, lambda k0, k1: None)
    starts, lengths = span_steps(steps, 1, dt, sp.kinks())
    assert lengths.tolist() == [1] * steps
    integ.run_span(x0, b[::2], b[1::2], starts, lengths, spanned, lambda k0, k1: None)
    # [q, q̇, four stage accelerations, K_p φ_r at the sample] of every step; the last sample
    # has only [q, q̇, q̈].
    a, e = spanned[:-1, : 7 * n], general[:-1, : 7 * n]
    np.testing.assert_allclose(a, e, rtol=1e-12, atol=1e-12 * np.abs(e).max())
    np.testing.assert_allclose(spanned[-1, : 3 * n], general[-1, : 3 * n], rtol=1e-12)
    assert np.ptp(e[:, :n], axis=0).min() > 0.01  # the arm moved
