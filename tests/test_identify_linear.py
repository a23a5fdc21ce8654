"""The linear machinery of identification: regressor, base parameters, OLS/WLS, consistent LS.

References: the regressor must reproduce Pinocchio's RNEA (τ = Y π); base parameters must leave
torques unchanged (Y π = Y_b β, Gautier 1990); UR5 has 36 base inertial parameters (no friction), a
figure reported for UR5 in the identification literature (e.g. FIGAROH's UR10/UR5 examples).
"""

import numpy as np
import pinocchio as pin
import pytest

from dynid import load_robot
from dynid.dynamics.terms import coulomb_sign
from dynid.identification.base import base_parameters, structural_regressor
from dynid.identification.consistent import (
    fit_consistent,
    log_cholesky_from_standard,
    nearest_consistent,
    standard_from_log_cholesky,
)
from dynid.identification.linear import fit_linear, joint_weights
from dynid.identification.regressor import joint_torque_regressor, regressor_width


def _standard(model):
    return np.concatenate(
        [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
    )


def _names(model):
    keys = "m mx my mz ixx ixy iyy ixz iyz izz".split()
    return [f"{model.names[i]}.{k}" for i in range(1, model.njoints) for k in keys]


@pytest.fixture(scope="module")
def ur5_data():
    from conftest import sine_trajectory

    robot = load_robot("ur5")
    model = robot.model
    data = model.createData()
    _, q, dq, ddq = sine_trajectory(6, duration=2.0, dt=2e-3)
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, dq, ddq, strict=True)])
    return robot, q, dq, ddq, tau


@pytest.mark.parametrize("name", ["ur5", "panda", "arm4"])
def test_regressor_times_standard_parameters_is_rnea(name, sines):
    robot = load_robot(name)
    model = robot.model.copy()
    rng = np.random.default_rng(1)
    model.armature = rng.uniform(0.01, 0.1, model.nv)
    _, q, dq, ddq = sines(model.nv, duration=0.2)
    data = model.createData()
    fv = rng.uniform(0.1, 1.0, model.nv)
    fc = rng.uniform(0.1, 1.0, model.nv)
    y = joint_torque_regressor(model, data, q, dq, ddq, armature=True, friction="viscous+coulomb")
    assert y.shape == (
        q.shape[0],
        model.nv,
        regressor_width(model, armature=True, friction="viscous+coulomb"),
    )
    theta = np.concatenate([_standard(model), model.armature, fv, fc])
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, dq, ddq, strict=True)])
    tau += fv * dq + fc * coulomb_sign(dq)
    np.testing.assert_allclose(np.einsum("knp,p->kn", y, theta), tau, atol=1e-9)


def test_base_parameters_leave_torques_unchanged(ur5_data):
    robot, q, dq, ddq, _ = ur5_data
    model = robot.model
    y = joint_torque_regressor(model, model.createData(), q, dq, ddq)
    base = base_parameters(structural_regressor(model), _names(model))
    assert base.rank == 36
    rng = np.random.default_rng(2)
    for _ in range(5):
        pi = rng.standard_normal(y.shape[-1])
        np.testing.assert_allclose(
            base.columns(y) @ base.from_standard(pi), y @ pi, rtol=1e-9, atol=1e-9
        )
    np.testing.assert_allclose(base.matrix @ pi, base.from_standard(pi))
    # Expressions name the regrouped parameters (Khalil's convention: onto the proximal body).
    assert any("shoulder_lift_joint.mz + 0.425*elbow_joint.m" in e for e in base.expressions())


def test_ols_recovers_base_parameters_exactly(ur5_data):
    robot, q, dq, ddq, tau = ur5_data
    model = robot.model
    y = joint_torque_regressor(model, model.createData(), q, dq, ddq)
    base = base_parameters(structural_regressor(model), _names(model))
    fit = fit_linear(base.columns(y), tau)
    beta = base.from_standard(_standard(model))
    np.testing.assert_allclose(fit.beta, beta, rtol=1e-8, atol=1e-10)
    assert fit.data_rank == base.rank
    assert np.isfinite(fit.condition_number)


def test_wls_weights_and_covariance_match_theory():
    # Linear model with known noise per "joint": WLS weights ~ 1/sigma_j, covariance ~ Monte Carlo.
    rng = np.random.default_rng(3)
    k, n, r = 4000, 2, 3
    y = rng.standard_normal((k, n, r))
    beta = np.array([1.0, -2.0, 0.5])
    sigma = np.array([0.1, 1.0])
    tau = np.einsum("knr,r->kn", y, beta) + sigma * rng.standard_normal((k, n))
    ols = fit_linear(y, tau)
    w = joint_weights(ols.residual)
    np.testing.assert_allclose(w, 1 / sigma, rtol=0.05)
    wls = fit_linear(y, tau, weights=w)
    # Theoretical WLS covariance: (sum_j Y_j^T Y_j / sigma_j^2)^-1.
    info = sum(y[:, j].T @ y[:, j] / sigma[j] ** 2 for j in range(n))
    np.testing.assert_allclose(wls.cov, np.linalg.inv(info), rtol=0.1)
    assert np.all(np.abs(wls.beta - beta) < 5 * np.sqrt(np.diag(wls.cov)))
    assert np.all(np.diag(wls.cov) < np.diag(ols.cov))


def test_rank_deficient_data_flags_unidentified_direction():
    rng = np.random.default_rng(4)
    y = rng.standard_normal((200, 2, 3))
    y[..., 2] = y[..., 0]  # column 2 duplicates column 0 in the data
    tau = np.einsum("knr,r->kn", y, [1.0, 2.0, 3.0])
    fit = fit_linear(y, tau)
    assert fit.data_rank == 2
    assert set(fit.unidentified.tolist()) == {0, 2}
    assert np.isinf(fit.cov[0, 0]) and np.isfinite(fit.cov[1, 1])


def test_log_cholesky_round_trip_and_jacobian():
    rng = np.random.default_rng(5)
    for _ in range(10):
        theta = rng.standard_normal(10)
        pi, jac = standard_from_log_cholesky(theta)
        np.testing.assert_allclose(log_cholesky_from_standard(pi), theta, atol=1e-9)
        h = 1e-6
        num = np.column_stack(
            [
                (
                    standard_from_log_cholesky(theta + h * e)[0]
                    - standard_from_log_cholesky(theta - h * e)[0]
                )
                / (2 * h)
                for e in np.eye(10)
            ]
        )
        np.testing.assert_allclose(jac, num, rtol=1e-5, atol=1e-7)


def test_nearest_consistent_makes_point_mass_valid():
    pi = pin.Inertia(2.0, np.array([0.3, 0.0, 0.0]), np.zeros((3, 3))).toDynamicParameters()
    fixed = nearest_consistent(pi)
    ev = np.linalg.eigvalsh(pin.PseudoInertia.FromDynamicParameters(fixed).toMatrix())
    assert ev.min() > 0
    np.testing.assert_allclose(fixed, pi, atol=1e-5)


def test_consistent_fit_is_physical_and_matches_ols(ur5_data):
    robot, q, dq, ddq, tau = ur5_data
    model = robot.model
    y = joint_torque_regressor(model, model.createData(), q, dq, ddq)
    rng = np.random.default_rng(6)
    tau_noisy = tau + 0.05 * rng.standard_normal(tau.shape)
    truth = _standard(model)
    prior = truth * (1 + 0.3 * rng.standard_normal(truth.size))
    base = base_parameters(structural_regressor(model), _names(model))
    ols = fit_linear(base.columns(y), tau_noisy)
    # Start as the engine does: the unconstrained estimate, dependent parameters from the prior.
    start = prior.copy()
    start[base.independent] = ols.beta - base.K @ prior[base.dependent]
    fit = fit_consistent(y, tau_noisy, model.njoints - 1, prior, start=start)
    for b in range(model.njoints - 1):
        j = pin.PseudoInertia.FromDynamicParameters(fit.pi[10 * b : 10 * b + 10]).toMatrix()
        assert np.linalg.eigvalsh(j).min() > 0
    rms_c = np.sqrt(np.mean(fit.residual**2))
    rms_o = np.sqrt(np.mean(ols.residual**2))
    # UR5's URDF is physical, so the constraint costs (almost) nothing in residual.
    assert rms_c <= rms_o * 1.001
    err = np.abs(base.from_standard(fit.pi) - base.from_standard(truth))
    assert np.all(err <= 6 * np.sqrt(np.diag(ols.cov)) + 1e-6)
