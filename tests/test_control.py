"""The PD controller's rest pose and gains (dynid.simulation.control) against scipy."""

import numpy as np
import pytest
from scipy.optimize import root

import dynid.simulation.control as control
from dynid import load_robot
from dynid.dynamics.rigid import gravity_torque
from dynid.exceptions import InputError, SimulationError


@pytest.mark.parametrize("name", ["arm4", "ur5"])
def test_rest_pose_is_the_root_scipy_finds(name):
    # Newton with Pinocchio's analytic gravity Jacobian against scipy.optimize.root (Powell's
    # hybrid method with a finite-difference Jacobian), from the same start, at seeded poses.
    robot = load_robot(name)
    rng = np.random.default_rng(3)
    lo, hi = np.maximum(robot.lower, -3.0), np.minimum(robot.upper, 3.0)
    for _ in range(5):
        r = rng.uniform(lo, hi)
        kp, _ = control.default_gains(robot, r)
        q = control.static_equilibrium(robot, r, kp)

        def residual(x, r=r, kp=kp):
            return kp * (r - x) - gravity_torque(robot.model, robot.data, x)

        ref = root(residual, r, method="hybr", options={"xtol": 1e-13}).x
        np.testing.assert_allclose(q, ref, atol=1e-10)
        assert np.max(np.abs(residual(q)) / kp) < 1e-12


def test_weak_gains_sag_far_and_still_balance_gravity():
    robot = load_robot("arm4")
    r = np.full(4, 0.3)
    kp, _ = control.default_gains(robot, r)
    for factor in (0.1, 0.01):
        q = control.static_equilibrium(robot, r, factor * kp)
        np.testing.assert_allclose(
            factor * kp * (r - q), gravity_torque(robot.model, robot.data, q), atol=1e-9
        )
    assert abs(q[1] - r[1]) > 0.5  # gravity pulls the shoulder far from its set-point


def test_no_rest_pose_without_stiffness():
    robot = load_robot("arm4")
    with pytest.raises(SimulationError, match=r"no rest pose.*raise kp"):
        control.static_equilibrium(robot, np.full(4, 0.3), np.zeros(4))


def test_gravity_feedforward_rests_on_the_setpoint():
    robot = load_robot("arm4")
    r = np.array([0.1, 0.2, 0.3, 0.4])
    np.testing.assert_array_equal(
        control.static_equilibrium(robot, r, np.ones(4), gravity_feedforward=True), r
    )


def test_check_gains_broadcasts_and_refuses_bad_values():
    np.testing.assert_array_equal(control.check_gains("kp", 5.0, 3), [5.0, 5.0, 5.0])
    with pytest.raises(InputError, match=r"kp has shape \(2,\), expected a scalar or \(3,\)"):
        control.check_gains("kp", [1.0, 2.0], 3)
    with pytest.raises(InputError, match="kd must be finite and >= 0"):
        control.check_gains("kd", [1.0, -2.0, 3.0], 3)
    with pytest.raises(InputError, match="finite"):
        control.check_gains("kd", [1.0, np.nan, 3.0], 3)


def test_default_gains_refuse_bad_settings():
    robot = load_robot("arm4")
    with pytest.raises(InputError, match="natural frequency must be > 0"):
        control.default_gains(robot, natural_frequency=0.0)
    with pytest.raises(InputError, match="max_sag must be > 0"):
        control.default_gains(robot, max_sag=0.0)


def test_pd_gives_the_default_gains_where_none_are_given():
    robot = load_robot("arm4")
    r = np.full(4, 0.3)
    kp, kd = control.default_gains(robot, r)
    got_kp, got_kd = control.PD().gains(robot, r)
    np.testing.assert_array_equal(got_kp, kp)
    np.testing.assert_array_equal(got_kd, kd)
    # A mapping replaces the named joints' defaults; a scalar is every joint's.
    got_kp, got_kd = control.PD(kp={"joint2": 500.0}, kd=3.0).gains(robot, r)
    np.testing.assert_array_equal(got_kp, [kp[0], 500.0, kp[2], kp[3]])
    np.testing.assert_array_equal(got_kd, [3.0] * 4)
    # With gravity feed-forward the default K_p has no share for the static sag.
    got_kp, _ = control.PD(gravity_feedforward=True, natural_frequency=7.0).gains(robot, r)
    np.testing.assert_array_equal(got_kp, control.default_gains(robot, r, 7.0, max_sag=None)[0])
    assert control.PD().mode == "continuous" and control.PD(held=True).mode == "discrete"
    with pytest.raises(InputError, match="natural frequency must be > 0"):
        control.PD(natural_frequency=0.0).gains(robot, r)
