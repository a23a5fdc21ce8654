"""Inverse and forward dynamics with friction, checked against Pinocchio's RNEA/ABA/CRBA."""

import numpy as np
import pinocchio as pin
import pytest

from dynid import load_robot
from dynid.dynamics import (
    COULOMB_EPS,
    JointTerms,
    coulomb_sign,
    forward_dynamics,
    gravity_torque,
    inverse_dynamics,
    mass_matrix,
)
from dynid.exceptions import InputError


@pytest.fixture(params=["arm4", "ur5"])
def robot(request):
    return load_robot(request.param)


def random_states(robot, k, seed):
    rng = np.random.default_rng(seed)
    n = robot.nq
    q = rng.uniform(-np.pi, np.pi, (k, n))
    return q, rng.normal(0, 2, (k, n)), rng.normal(0, 5, (k, n))


def with_friction(robot, seed=1):
    rng = np.random.default_rng(seed)
    robot.model.armature = rng.uniform(0.0, 0.5, robot.nq)
    robot.model.damping = rng.uniform(0.0, 3.0, robot.nq)
    robot.model.friction = rng.uniform(0.0, 5.0, robot.nq)
    return robot


def test_rnea_of_aba_is_identity(robot):
    # "Done when": rnea(q, v, aba(q, v, tau)) = tau, armature included.
    with_friction(robot)
    model, data = robot.model, robot.data
    q, v, _ = random_states(robot, 50, 0)
    tau = np.random.default_rng(2).normal(0, 20, q.shape)
    for k in range(q.shape[0]):
        a = pin.aba(model, data, q[k], v[k], tau[k])
        np.testing.assert_allclose(pin.rnea(model, data, q[k], v[k], a), tau[k], atol=1e-9)


def test_inverse_dynamics_adds_viscous_and_coulomb_friction(robot):
    with_friction(robot)
    model, data = robot.model, robot.data
    q, v, a = random_states(robot, 30, 3)
    tau = inverse_dynamics(model, data, q, v, a)
    for k in range(q.shape[0]):
        expected = (
            pin.rnea(model, data, q[k], v[k], a[k])
            + model.damping * v[k]
            + model.friction * np.tanh(v[k] / COULOMB_EPS)
        )
        np.testing.assert_allclose(tau[k], expected, rtol=1e-12, atol=1e-12)


def test_forward_dynamics_inverts_inverse_dynamics(robot):
    # Property: forward(q, v, inverse(q, v, a)) = a for random states, friction included.
    with_friction(robot)
    model, data = robot.model, robot.data
    q, v, a = random_states(robot, 40, 4)
    tau = inverse_dynamics(model, data, q, v, a)
    np.testing.assert_allclose(forward_dynamics(model, data, q, v, tau), a, atol=1e-8)


def test_single_sample_keeps_its_shape(robot):
    q, v, a = (x[0] for x in random_states(robot, 1, 5))
    tau = inverse_dynamics(robot.model, robot.data, q, v, a)
    assert tau.shape == (robot.nq,)
    np.testing.assert_allclose(tau, pin.rnea(robot.model, robot.data, q, v, a))


def test_coulomb_sign_is_smooth_odd_and_bounded():
    v = np.linspace(-1, 1, 2001)
    s = coulomb_sign(v)
    np.testing.assert_allclose(s, -coulomb_sign(-v))
    assert np.all(np.abs(s) <= 1) and np.all(np.diff(s) >= 0)
    # Beyond a few eps it is the sign to better than 0.5 %.
    far = np.abs(v) > 3 * COULOMB_EPS
    np.testing.assert_allclose(s[far], np.sign(v[far]), atol=5e-3)
    np.testing.assert_array_equal(coulomb_sign(v, eps=0), np.sign(v))
    with pytest.raises(InputError, match="eps"):
        coulomb_sign(v, eps=-1.0)


def test_the_terms_of_a_model_without_coulomb_friction_are_viscous():
    robot = load_robot("arm4")
    robot.model.damping = np.array([1.0, 2.0, 3.0, 4.0])
    v = np.array([[0.5, -0.5, 1.0, 0.0]])
    terms = JointTerms.from_model(robot.model)
    assert terms.terms == (("viscous",),) * 4
    np.testing.assert_allclose(terms.torque(v, np.zeros_like(v)), [[0.5, -1.0, 3.0, 0.0]])


def test_mass_matrix_is_symmetric_crba_and_gravity_is_rnea_at_rest(robot):
    model, data = robot.model, robot.data
    q, _, _ = random_states(robot, 5, 6)
    for qk in q:
        m = mass_matrix(model, data, qk)
        np.testing.assert_allclose(m, m.T)
        # Columns of M are RNEA with unit accelerations, without gravity and velocity.
        g = pin.rnea(model, data, qk, np.zeros(robot.nq), np.zeros(robot.nq))
        cols = [pin.rnea(model, data, qk, np.zeros(robot.nq), e) - g for e in np.eye(robot.nq)]
        np.testing.assert_allclose(m, np.array(cols).T, atol=1e-10)
        np.testing.assert_allclose(gravity_torque(model, data, qk), g, atol=1e-12)
    np.testing.assert_allclose(
        gravity_torque(model, data, q),
        [pin.computeGeneralizedGravity(model, data, qk) for qk in q],
    )


def test_wrong_shapes_are_refused():
    robot = load_robot("arm4")
    model, data = robot.model, robot.data
    with pytest.raises(InputError, match=r"q has shape \(3,\)"):
        inverse_dynamics(model, data, np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(InputError, match="samples"):
        inverse_dynamics(model, data, np.zeros((5, 4)), np.zeros((4, 4)), np.zeros((5, 4)))
    with pytest.raises(InputError, match="tau has shape"):
        forward_dynamics(model, data, np.zeros(4), np.zeros(4), np.zeros((2, 2, 4)))
    with pytest.raises(InputError, match="one configuration"):
        mass_matrix(model, data, np.zeros((2, 4)))
