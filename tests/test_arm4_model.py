"""models/arm4.urdf: the paper's manipulator, read back by Pinocchio and checked analytically."""

import numpy as np
import pinocchio as pin
import pytest

from dynid import load_robot
from dynid.dynamics.rigid import gravity_torque, mass_matrix
from dynid.model.parametrization import PointMassChain

# Paper, section "Identification": θ = [m1, m2, m3, m4, l1, l2, l3, l4].
MASSES = np.array([50.0, 25.0, 15.0, 5.0])
LENGTHS = np.array([0.4, 0.8, 0.6, 0.2])
G = 9.81


def mass_positions(q, lengths=LENGTHS):
    """Analytic positions of the four masses (our geometry, README): (4, 3) [m]."""
    q1, q2, q3, q4 = q
    l1, l2, l3, l4 = lengths
    # Joints 2-4 turn about horizontal parallel axes: radius ρ and height z in the vertical plane
    # of joint 1 (positive angles lower the arm: a rotation about +y takes +x towards -z).
    a2, a3, a4 = q2, q2 + q3, q2 + q3 + q4
    rho = np.cumsum([l1, l2 * np.cos(a2), l3 * np.cos(a3), l4 * np.cos(a4)])
    z = np.cumsum([0.0, -l2 * np.sin(a2), -l3 * np.sin(a3), -l4 * np.sin(a4)])
    return np.column_stack([rho * np.cos(q1), rho * np.sin(q1), z])


def analytic_mass_matrix(q, masses=MASSES, lengths=LENGTHS, h=1e-6):
    """M = Σ m_i J_iᵀ J_i with J_i the Jacobian of the analytic mass positions (central FD)."""
    jac = np.empty((4, 3, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        jac[:, :, j] = (mass_positions(q + e, lengths) - mass_positions(q - e, lengths)) / (2 * h)
    return np.einsum("i,iaj,iak->jk", masses, jac, jac)


@pytest.fixture
def arm4():
    return load_robot("arm4")


def test_joints_axes_and_gravity(arm4):
    model = arm4.model
    assert arm4.joint_names == ("joint1", "joint2", "joint3", "joint4")
    kinds = [model.joints[j].shortname() for j in range(1, 5)]
    assert kinds == ["JointModelRZ", "JointModelRY", "JointModelRY", "JointModelRY"]
    np.testing.assert_array_equal(model.parents.tolist(), [0, 0, 1, 2, 3])
    np.testing.assert_allclose(model.gravity.linear, [0, 0, -G])


def test_masses_distances_and_joint_placements_match_theta(arm4):
    model = arm4.model
    for o in range(4):
        inertia = model.inertias[o + 1]
        assert inertia.mass == MASSES[o]
        np.testing.assert_array_equal(inertia.lever, [LENGTHS[o], 0, 0])
        np.testing.assert_array_equal(inertia.inertia, np.zeros((3, 3)))  # point masses
        placement = model.jointPlacements[o + 1]
        np.testing.assert_array_equal(placement.rotation, np.eye(3))
        expected = [0, 0, 0] if o == 0 else [LENGTHS[o - 1], 0, 0]
        np.testing.assert_array_equal(placement.translation, expected)
    np.testing.assert_array_equal(PointMassChain(arm4).from_model(model), [*MASSES, *LENGTHS])


@pytest.mark.parametrize("seed", range(5))
def test_kinematics_inertia_and_gravity_match_the_analytic_model(arm4, seed):
    model, data = arm4.model, arm4.data
    q = np.random.default_rng(seed).uniform(arm4.lower, arm4.upper)
    pin.forwardKinematics(model, data, q)
    pos = np.array([data.oMi[j].act(model.inertias[j].lever) for j in range(1, 5)])
    np.testing.assert_allclose(pos, mass_positions(q), atol=1e-12)
    np.testing.assert_allclose(mass_matrix(model, data, q), analytic_mass_matrix(q), atol=1e-7)
    # g = ∂U/∂q with U = Σ m_i g z_i; joint 4 in closed form: -m4 g l4 cos(q2 + q3 + q4).
    g = gravity_torque(model, data, q)
    assert g[0] == pytest.approx(0.0, abs=1e-12)
    assert g[3] == pytest.approx(-MASSES[3] * G * LENGTHS[3] * np.cos(q[1:].sum()), rel=1e-12)
    h = 1e-6
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        du = MASSES @ (mass_positions(q + e)[:, 2] - mass_positions(q - e)[:, 2]) * G / (2 * h)
        assert g[j] == pytest.approx(du, abs=1e-6)


def test_aba_stays_regular_over_the_workspace(arm4):
    # Every body o carries m_o at l_o from its own joint axis, perpendicular to it, so each
    # articulated inertia about a joint is >= m_o l_o² > 0 and M(q) is positive definite. Checked
    # on 2000 poses within the limits, also for θ scaled by 0.5..1.5.
    model, data = arm4.model, arm4.data
    chain = PointMassChain(arm4)
    rng = np.random.default_rng(0)
    smallest = np.inf
    for k in range(2000):
        if k % 500 == 0:
            chain.apply(model, np.concatenate([MASSES, LENGTHS]) * rng.uniform(0.5, 1.5, 8))
        q = rng.uniform(arm4.lower, arm4.upper)
        v = rng.normal(0, 2, 4)
        m = mass_matrix(model, data, q)
        smallest = min(smallest, np.linalg.eigvalsh(m)[0])
        # Joint 4 moves only m4, at distance l4 from its axis.
        theta = chain.from_model(model)
        assert m[3, 3] == pytest.approx(theta[3] * theta[7] ** 2, rel=1e-12)
        a = rng.normal(0, 5, 4)
        tau = pin.rnea(model, data, q, v, a)
        np.testing.assert_allclose(pin.aba(model, data, q, v, tau), a, atol=1e-8)
        if k % 100 == 0:
            np.testing.assert_allclose(
                np.triu(pin.computeMinverse(model, data, q)),
                np.triu(np.linalg.inv(m)),
                rtol=1e-8,
                atol=1e-10,
            )
    assert smallest > 0.02  # [kg·m²]; the nominal arm's smallest is about 0.12


def test_limits_are_sensible(arm4):
    assert np.all(arm4.lower < 0) and np.all(arm4.upper > 0)
    assert np.all(arm4.upper - arm4.lower > 5.0)
    assert np.all(arm4.velocity_limit >= 3.0)
    # Gravity alone needs at most a third of any joint's effort, anywhere in the workspace.
    rng = np.random.default_rng(1)
    q = rng.uniform(arm4.lower, arm4.upper, (500, 4))
    q[0] = 0.0  # arm stretched horizontally: the largest gravity load
    load = np.abs(gravity_torque(arm4.model, arm4.data, q)).max(axis=0)
    assert np.all(load[1:] < arm4.effort_limit[1:] / 3)


def test_visual_geometry_is_cylinders_and_spheres_sized_by_mass(arm4):
    geom = arm4.visual_model
    spheres = {}
    cylinders = {}
    for obj in geom.geometryObjects:
        kind = type(obj.geometry).__name__
        if kind == "Sphere":
            spheres[obj.parentJoint] = obj
        elif kind == "Cylinder" and obj.parentJoint > 0:
            cylinders[obj.parentJoint] = obj
    assert sorted(spheres) == sorted(cylinders) == [1, 2, 3, 4]
    for o in range(4):
        sphere, cyl = spheres[o + 1], cylinders[o + 1]
        np.testing.assert_allclose(sphere.placement.translation, [LENGTHS[o], 0, 0])
        assert sphere.geometry.radius == pytest.approx(0.05 * (MASSES[o] / 5) ** (1 / 3), abs=1e-4)
        # Link o: a thin cylinder from the joint to the mass, along x.
        assert 2 * cyl.geometry.halfLength == pytest.approx(LENGTHS[o])
        np.testing.assert_allclose(cyl.placement.translation, [LENGTHS[o] / 2, 0, 0])
        np.testing.assert_allclose(cyl.placement.rotation @ [0, 0, 1], [1, 0, 0], atol=1e-12)
