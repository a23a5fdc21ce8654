"""Parametrizations: round trips θ → model → θ, and consistency with Pinocchio's dynamics."""

import numpy as np
import pinocchio as pin
import pytest

from dynid import load_robot
from dynid.dynamics.rigid import inverse_dynamics
from dynid.dynamics.terms import coulomb_sign
from dynid.exceptions import InputError, ModelError
from dynid.model.parametrization import Parametrization, PointMassChain, StandardInertial

PAPER_THETA = [50, 25, 15, 5, 0.4, 0.8, 0.6, 0.2]  # paper, section "Identification"


def random_chain_theta(rng, n=4):
    return np.concatenate([rng.uniform(0.1, 80, n), rng.uniform(0.01, 1.5, n)])


def random_states(n, k, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, (k, n)), rng.normal(0, 2, (k, n)), rng.normal(0, 5, (k, n))


def test_point_mass_chain_reads_the_papers_theta_from_arm4():
    p = PointMassChain(load_robot("arm4"))
    assert p.names == ("m1", "m2", "m3", "m4", "l1", "l2", "l3", "l4")
    assert p.units == ("kg",) * 4 + ("m",) * 4
    assert p.size == 8 and not p.linear
    np.testing.assert_array_equal(p.from_model(load_robot("arm4").model), PAPER_THETA)
    assert np.all(p.lower[:4] == 0) and np.all(p.lower[4:] > 0) and np.all(np.isinf(p.upper))
    assert p.as_dict(PAPER_THETA)["l3"] == 0.6


@pytest.mark.parametrize("seed", range(20))
def test_point_mass_chain_round_trip_is_exact(seed):
    robot = load_robot("arm4")
    p = PointMassChain(robot)
    theta = random_chain_theta(np.random.default_rng(seed))
    p.apply(robot.model, theta)
    np.testing.assert_array_equal(p.from_model(robot.model), theta)
    # A second write of the value read back changes nothing (idempotent).
    p.apply(robot.model, p.from_model(robot.model))
    np.testing.assert_array_equal(p.from_model(robot.model), theta)


def test_point_mass_chain_moves_masses_and_next_joints():
    robot = load_robot("arm4")
    model = robot.model
    p = PointMassChain(robot)
    theta = np.array([10.0, 20, 30, 40, 0.5, 0.7, 0.9, 1.1])
    p.apply(model, theta)
    for o in range(4):
        inertia = model.inertias[o + 1]
        assert inertia.mass == theta[o]
        np.testing.assert_array_equal(inertia.lever, [theta[4 + o], 0, 0])
        np.testing.assert_array_equal(inertia.inertia, np.zeros((3, 3)))
        if o < 3:
            np.testing.assert_array_equal(
                model.jointPlacements[o + 2].translation, [theta[4 + o], 0, 0]
            )
    # The model written in place is the one a fresh URDF of these values would give: check the
    # gravity torque of joint 2 at the stretched pose, m2 l2 + m3 (l2 + l3) + m4 (l2 + l3 + l4).
    g = pin.computeGeneralizedGravity(model, robot.data, np.zeros(4))
    expected = 9.81 * (20 * 0.7 + 30 * (0.7 + 0.9) + 40 * (0.7 + 0.9 + 1.1))
    assert g[1] == pytest.approx(-expected, rel=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_standard_parameters_match_the_model_and_the_regressor(seed):
    robot = load_robot("arm4")
    model, data = robot.model, robot.data
    p = PointMassChain(robot)
    theta = random_chain_theta(np.random.default_rng(seed))
    p.apply(model, theta)
    pi = p.standard_parameters(theta)
    assert pi.shape == (4, 10)
    np.testing.assert_allclose(
        pi, [model.inertias[j].toDynamicParameters() for j in range(1, 5)], rtol=1e-13, atol=1e-14
    )
    # Y(q, v, a) π = RNEA: the product the identification engine forms.
    q, v, a = random_states(4, 10, seed)
    for k in range(q.shape[0]):
        y = pin.computeJointTorqueRegressor(model, data, q[k], v[k], a[k])
        np.testing.assert_allclose(
            y @ pi.ravel(), pin.rnea(model, data, q[k], v[k], a[k]), rtol=1e-10, atol=1e-9
        )


def test_standard_parameters_are_linear_in_the_masses():
    p = PointMassChain(load_robot("arm4"))
    rng = np.random.default_rng(7)
    lengths = rng.uniform(0.1, 1, 4)
    m1, m2 = rng.uniform(1, 10, 4), rng.uniform(1, 10, 4)
    a, b = 2.5, -0.75

    def pi(m):
        return p.standard_parameters(np.concatenate([m, lengths]))

    np.testing.assert_allclose(pi(a * m1 + b * m2), a * pi(m1) + b * pi(m2), rtol=1e-12)


def test_point_mass_chain_on_a_sub_chain_keeps_other_bodies():
    robot = load_robot("arm4")
    p = PointMassChain(robot, bodies=["joint3", "joint4"])
    assert p.names == ("m1", "m2", "l1", "l2")
    np.testing.assert_array_equal(p.from_model(robot.model), [15, 5, 0.6, 0.2])
    pi = p.standard_parameters([1.0, 2.0, 0.3, 0.4])
    np.testing.assert_array_equal(pi[0], robot.model.inertias[1].toDynamicParameters())
    np.testing.assert_allclose(pi[3], [2.0, 0.8, 0, 0, 0, 0, 0.32, 0, 0, 0.32])


def test_point_mass_chain_refuses_other_models():
    with pytest.raises(ModelError, match="not a point mass"):
        PointMassChain(load_robot("ur5"))
    with pytest.raises(ModelError, match="no joint 'elbow'"):
        PointMassChain(load_robot("arm4"), bodies=["elbow"])
    with pytest.raises(ModelError, match="off the link axis"):
        PointMassChain(load_robot("arm4"), axis=(0, 1, 0))


def test_theta_shape_and_finiteness_are_checked():
    robot = load_robot("arm4")
    p = PointMassChain(robot)
    with pytest.raises(InputError, match=r"shape \(7,\), expected \(8,\)"):
        p.apply(robot.model, np.ones(7))
    with pytest.raises(InputError, match=r"theta\[l2\] = nan"):
        p.apply(robot.model, [1, 1, 1, 1, 1, np.nan, 1, 1])


def test_standard_inertial_names_units_and_layout():
    robot = load_robot("ur5")
    s = StandardInertial(robot, armature=True, friction="viscous+coulomb")
    assert s.size == 6 * 10 + 3 * 6 and s.linear
    assert s.names[:10] == tuple(
        f"shoulder_link.{k}"
        for k in ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
    )
    assert s.names[60] == "shoulder_pan_joint.armature"
    assert s.names[66] == "shoulder_pan_joint.fv" and s.names[-1] == "wrist_3_joint.fc"
    assert s.units[0] == "kg" and s.units[1] == "kg·m" and s.units[4] == "kg·m²"
    assert s.units[66] == "N·m·s/rad" and s.units[-1] == "N·m"
    assert s.lower[0] == 0 and np.isinf(s.lower[1]) and np.all(s.lower[60:] == 0)
    assert StandardInertial(robot).size == 60
    assert StandardInertial(robot, friction="coulomb").names[-1] == "wrist_3_joint.fc"


@pytest.mark.parametrize("seed", range(10))
def test_standard_inertial_round_trip(seed):
    robot = load_robot("ur5")
    s = StandardInertial(robot, armature=True, friction="viscous+coulomb")
    rng = np.random.default_rng(seed)
    theta = s.from_model(robot.model) * rng.uniform(0.5, 1.5, s.size) + rng.uniform(0, 0.1, s.size)
    s.apply(robot.model, theta)
    back = s.from_model(robot.model)
    np.testing.assert_allclose(back, theta, rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(robot.model.damping, theta[66:72])
    np.testing.assert_array_equal(robot.model.friction, theta[72:])


def test_standard_inertial_with_regressor_reproduces_inverse_dynamics():
    # The linear model the engine assembles: Y π + armature·q̈ + f_v q̇ + f_c sgn(q̇).
    robot = load_robot("ur5")
    model, data = robot.model, robot.data
    s = StandardInertial(robot, armature=True, friction="viscous+coulomb")
    rng = np.random.default_rng(3)
    theta = s.from_model(model)
    theta[60:] = rng.uniform(0.1, 2.0, 18)
    s.apply(model, theta)
    q, v, a = random_states(6, 10, 8)
    tau = inverse_dynamics(model, data, q, v, a)
    for k in range(q.shape[0]):
        y = pin.computeJointTorqueRegressor(model, data, q[k], v[k], a[k])
        cols = np.hstack([y, np.diag(a[k]), np.diag(v[k]), np.diag(coulomb_sign(v[k]))])
        np.testing.assert_allclose(cols @ theta, tau[k], rtol=1e-10, atol=1e-10)


def test_standard_inertial_massless_bodies_and_bad_input():
    robot = load_robot("arm4")
    s = StandardInertial(robot)
    theta = s.from_model(robot.model)
    theta[30:40] = [0, 0, 0, 0, 0.1, 0, 0.2, 0, 0, 0.3]  # massless body with rotor-like inertia
    s.apply(robot.model, theta)
    np.testing.assert_allclose(s.from_model(robot.model), theta, atol=1e-15)
    theta[31] = 1.0
    with pytest.raises(InputError, match="zero mass with a non-zero first moment"):
        s.apply(robot.model, theta)
    with pytest.raises(InputError, match="unknown friction model 'dry'"):
        StandardInertial(robot, friction="dry")


def test_parametrization_is_abstract():
    with pytest.raises(TypeError):
        Parametrization()
