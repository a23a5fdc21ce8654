"""The design problem: exact gradients and Jacobians, the criteria, the random starts.

dynid.excite.problem with its pieces: criterion, conditioning, limits, basis.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynid import load_robot
from dynid.dynamics.rigid import inverse_dynamics
from dynid.dynamics.terms import terms_from_flags
from dynid.excite import CRITERIA, SOFT_POWER, Criterion, Limits, condition_number
from dynid.excite.basis import FourierBasis
from dynid.excite.conditioning import base_parameters_for
from dynid.excite.information import InformationReference
from dynid.excite.limits import design_limits
from dynid.excite.problem import DesignProblem
from dynid.identification.regressor import joint_torque_regressor


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


def _problem(
    robot, harmonics=3, frequency=0.1, rest=True, armature=False, friction="none", criterion="cond"
):
    limits = design_limits(robot, Limits(margin=0.1, torque_fraction=0.8))
    terms = terms_from_flags(robot.joint_names, armature, friction)
    base = base_parameters_for(robot, terms=terms)
    weight = np.linspace(10.0, 30.0, robot.nq)  # 1/σ per joint, unequal on purpose
    region = (limits.lower, limits.upper, limits.velocity, 3.0 * limits.velocity)
    ref = InformationReference.build(robot, base.rank, weight, region, terms=terms, count=40)
    return DesignProblem(
        robot,
        FourierBasis(harmonics, 2 * np.pi * frequency, rest),
        limits,
        base,
        terms=terms,
        criterion=Criterion(criterion, min_motion=0.2),
        objective_points=36,
        grid_points=12,
        weight=None if criterion in ("cond", "logdet") else weight,
        test=ref.standard_test[:, base.independent],
    )


def test_torque_jacobian_matches_finite_differences():
    robot = load_robot("arm4")
    model = robot.model
    # Friction and armature exercise the terms added to Pinocchio's RNEA derivatives.
    model.armature[:] = [0.1, 0.2, 0.05, 0.01]
    model.damping[:] = [2.0, 1.0, 0.5, 0.1]
    model.friction[:] = [1.0, 0.5, 0.2, 0.1]
    try:
        prob = _problem(robot)
        z = prob.random_start(np.random.default_rng(4))
        tau, _ = prob.torque_terms(z)
        q, dq, ddq = prob.states(z, prob.torque_grid)
        ref = inverse_dynamics(model, robot.data, q, dq, ddq) / prob.limits.torque
        np.testing.assert_allclose(tau, ref, rtol=1e-10, atol=1e-12)
        jac = prob.torque_jac(z)
        h = 1e-6
        num = np.array(
            [(prob.torque(z + h * e) - prob.torque(z - h * e)) / (2 * h) for e in np.eye(z.size)]
        ).T
        np.testing.assert_allclose(jac, num, atol=1e-6 * np.abs(jac).max())
    finally:
        model.armature[:] = 0.0
        model.damping[:] = 0.0
        model.friction[:] = 0.0


@pytest.mark.parametrize("criterion", list(CRITERIA))
@pytest.mark.parametrize(
    ("armature", "friction", "rest"),
    [(False, "none", True), (True, "viscous+coulomb", True), (False, "viscous", False)],
)
def test_objective_gradient_matches_central_differences(arm4, criterion, armature, friction, rest):
    # The exact gradient: eigen-decomposition and regressor derivatives along q, q̇, q̈, with the
    # armature (linear in q̈) and friction (viscous: linear, Coulomb: tanh in q̇) columns too.
    prob = _problem(arm4, armature=armature, friction=friction, rest=rest, criterion=criterion)
    z = prob.random_start(np.random.default_rng(5))
    g = prob.gradient(z)
    h = 1e-5
    num = np.array(
        [
            (prob.values((z + h * e)[None])[0] - prob.values((z - h * e)[None])[0]) / (2 * h)
            for e in np.eye(z.size)
        ]
    )
    np.testing.assert_allclose(g, num, atol=2e-4 * np.abs(num).max())
    # The value the gradient call caches is the objective's.
    assert prob.objective(z) == pytest.approx(prob.values(z[None])[0], rel=1e-12)


def test_motion_jacobian_matches_finite_differences(arm4):
    prob = _problem(arm4)
    z = prob.random_start(np.random.default_rng(6))
    h = 1e-6
    num = np.array(
        [(prob.motion(z + h * e) - prob.motion(z - h * e)) / (2 * h) for e in np.eye(z.size)]
    ).T
    np.testing.assert_allclose(prob.motion_jac(z), num, atol=1e-7)


def test_criteria_against_numpy(arm4):
    prob = _problem(arm4)
    z = prob.random_start(np.random.default_rng(7))
    q, dq, ddq = prob.states(z, prob.objective_grid)
    y = prob.base.columns(joint_torque_regressor(arm4.model, arm4.data, q, dq, ddq))
    r = prob.base.rank
    flat = y.reshape(-1, r)
    cond = np.linalg.cond(flat / np.linalg.norm(flat, axis=0))  # numpy's SVD
    assert np.exp(prob.log_condition_number(z)) == pytest.approx(cond, rel=1e-8)
    # The optimiser's smooth condition number: an upper bound within (log r)/p of log cond (up
    # to rounding: the SVD and the eigenvalues of the Gram matrix agree to ~1e-12 here).
    soft = prob.values(z[None], "cond")[0]
    assert np.log(cond) - 1e-9 <= soft <= np.log(cond) + np.log(r) / SOFT_POWER + 1e-9
    prob.set_power(1e4)
    assert prob.values(z[None], "cond")[0] == pytest.approx(np.log(cond), abs=1e-3)
    assert condition_number(arm4, q, dq, ddq) == pytest.approx(cond, rel=1e-8)
    weighted = (y * prob.weight[:, None]).reshape(-1, r)
    _, logdet = np.linalg.slogdet(weighted.T @ weighted / q.shape[0])
    assert prob.values(z[None], "logdet")[0] == pytest.approx(-logdet / r)


def test_random_starts_are_feasible(arm4):
    prob = _problem(arm4)
    for s in range(5):
        z = prob.random_start(np.random.default_rng([0, s]))
        # The starts fill 90 % of the limits: feasible with room, not to rounding.
        assert prob.violation(z) == 0.0
        assert prob.linear(z).min() > 0.05 * prob.rho


def test_setpoint_of_the_variables_matches_the_sampled_states(arm4):
    prob = _problem(arm4)
    z = prob.random_start(np.random.default_rng(8))
    sp = prob.setpoint(z, arm4.joint_names)
    q, dq, ddq = prob.states(z, prob.constraint_grid)
    t = prob.t_constraint
    np.testing.assert_allclose(sp.position(t), q, atol=1e-12)
    np.testing.assert_allclose(sp.velocity(t), dq, atol=1e-12)
    np.testing.assert_allclose(sp.acceleration(t), ddq, atol=1e-12)
    assert sp.joint_names == tuple(arm4.joint_names)


def test_i_criterion_against_numpy(arm4):
    # log of the mean prediction variance tr(Y_t M⁻¹ Y_tᵀ)/N_t with M = YᵀW²Y/K, by numpy's inv.
    prob = _problem(arm4, criterion="iopt")
    z = prob.random_start(np.random.default_rng(9))
    q, dq, ddq = prob.states(z, prob.objective_grid)
    y = prob.base.columns(joint_torque_regressor(arm4.model, arm4.data, q, dq, ddq))
    w = (y * prob.weight[:, None]).reshape(-1, prob.base.rank)
    m = w.T @ w / q.shape[0]
    var = np.trace(prob.test @ np.linalg.inv(m) @ prob.test.T) / prob.test.shape[0]
    assert prob.values(z[None])[0] == pytest.approx(np.log(var), rel=1e-7)
    _, logdet = np.linalg.slogdet(m)
    assert prob.values(z[None], "dopt")[0] == pytest.approx(-logdet / prob.base.rank, rel=1e-9)
