"""The point-mass chain's nonlinear fit: the closed-form columns against Pinocchio, and fallbacks.

References: Pinocchio's ``computeJointTorqueRegressor`` (through
:func:`dynid.identification.regressor.joint_torque_regressor`) times the standard parameters per
unit mass of :meth:`PointMassChain.standard_parameters` is the definition the closed form of
:mod:`dynid.identification.chain` must reproduce; derivatives are checked against central
differences; exact torques (Pinocchio's RNEA at the true θ) must give back θ.
"""

import numpy as np
import pinocchio as pin
import pytest

from dynid import load_robot
from dynid.identification import nonlinear
from dynid.identification.chain import PointMassColumns, revolute_axes
from dynid.identification.nonlinear import identify_nonlinear
from dynid.identification.regressor import joint_torque_regressor
from dynid.identification.samples import Samples
from dynid.model.parametrization import PointMassChain

LINK_AXIS = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])


def random_rotation(rng):
    return pin.Quaternion(*rng.normal(size=4)).normalized().matrix()


def skewed_chain(seed=0, kinds=None, branch=False):
    """A serial chain of point masses on ``LINK_AXIS`` with non-parallel joint axes, rotated joint
    placements, an offset first joint and a tilted gravity; θ order differs from chain order.

    Returns (model, masses, lengths) in chain order.
    """
    rng = np.random.default_rng(seed)
    if kinds is None:
        unaligned = pin.JointModelRevoluteUnaligned(*(rng.normal(size=3) / 2.0))
        kinds = [pin.JointModelRZ(), pin.JointModelRX(), unaligned, pin.JointModelRY()]
        kinds.append(pin.JointModelRevoluteUnaligned(np.array([0.0, 0.6, 0.8])))
    n = len(kinds)
    masses = rng.uniform(1.0, 10.0, n)
    lengths = rng.uniform(0.2, 1.0, n)
    model = pin.Model()
    model.gravity.linear = np.array([0.7, -1.2, -9.6])
    parent = 0
    for j, kind in enumerate(kinds):
        # With ``branch``, the last joint hangs from the first body too (a tree).
        if branch and j == n - 1:
            parent = 1
        offset = rng.normal(size=3) if parent == 0 else lengths[parent - 1] * LINK_AXIS
        jid = model.addJoint(parent, kind, pin.SE3(random_rotation(rng), offset), f"j{j + 1}")
        body = pin.Inertia(masses[j], lengths[j] * LINK_AXIS, np.zeros((3, 3)))
        model.appendBodyToJoint(jid, body, pin.SE3.Identity())
        parent = jid
    return model, masses, lengths


def random_samples(n, k, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (k, n))
    dq = rng.normal(0, 2, (k, n))
    ddq = rng.normal(0, 5, (k, n))
    tau = rng.normal(0, 10, (k, n))
    return Samples(q, dq, ddq, tau, np.zeros(k, dtype=int), np.arange(k) * 1e-3)


def pinocchio_columns(model, param, samples, lengths):
    """Y(l) C(l) (K, n, masses): the regressor of the model placed by ``lengths`` times the
    standard parameters per unit mass (the definition of the mass columns)."""
    model = model.copy()
    nm = len(param.joint_ids)
    zero = np.concatenate([np.zeros(nm), lengths])
    param.apply(model, zero)
    y = joint_torque_regressor(model, model.createData(), samples.q, samples.dq, samples.ddq)
    c = [
        param.standard_parameters(np.concatenate([np.eye(nm)[i], lengths])).reshape(-1)
        for i in range(nm)
    ]
    return y @ np.column_stack(c)


def chain_cases():
    arm4 = load_robot("arm4").model
    yield "arm4", arm4, PointMassChain(arm4)
    model, _, _ = skewed_chain()
    yield "skewed", model, PointMassChain(model, axis=LINK_AXIS)
    # θ order other than chain order: masses and lengths of j3, j1, j5, j2, j4.
    bodies = ["j3", "j1", "j5", "j2", "j4"]
    yield "permuted", model, PointMassChain(model, bodies=bodies, axis=LINK_AXIS)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["arm4", "skewed", "permuted"])
@pytest.mark.parametrize("seed", range(3))
def test_closed_form_columns_match_pinocchios_regressor(case, seed):
    _, model, param = next(c for c in chain_cases() if c[0] == case)
    n = model.nv
    samples = random_samples(n, 40, seed)
    form = PointMassColumns.of(model, param, samples)
    assert form is not None
    rng = np.random.default_rng(100 + seed)
    for _ in range(3):
        lengths = rng.uniform(0.05, 1.5, n)
        expect = pinocchio_columns(model, param, samples, lengths)
        got = form.columns(lengths)
        assert got.shape == expect.shape == (40, n, n)
        np.testing.assert_allclose(got, expect, rtol=0, atol=1e-12 * np.abs(expect).max())


def test_closed_form_torques_are_rnea_at_the_true_parameters():
    model, masses, lengths = skewed_chain(seed=3)
    param = PointMassChain(model, axis=LINK_AXIS)
    samples = random_samples(model.nv, 25, 4)
    data = model.createData()
    rnea = np.array(
        [pin.rnea(model, data, *s) for s in zip(samples.q, samples.dq, samples.ddq, strict=True)]
    )
    got = PointMassColumns.of(model, param, samples).columns(lengths) @ masses
    np.testing.assert_allclose(got, rnea, rtol=0, atol=1e-11 * np.abs(rnea).max())


@pytest.mark.parametrize("case", ["arm4", "permuted"])
def test_length_jacobian_matches_central_differences(case):
    _, model, param = next(c for c in chain_cases() if c[0] == case)
    n = model.nv
    samples = random_samples(n, 30, 5)
    form = PointMassColumns.of(model, param, samples)
    rng = np.random.default_rng(6)
    lengths, masses = rng.uniform(0.2, 1.0, n), rng.uniform(1.0, 20.0, n)
    h = 1e-5
    diff = [
        (form.columns(lengths + h * e) - form.columns(lengths - h * e)) @ masses / (2 * h)
        for e in np.eye(n)
    ]
    expect = np.column_stack([d.reshape(-1) for d in diff])
    # The columns are quadratic in the lengths: central differences are exact up to rounding.
    got = form.jacobian(lengths, masses)
    np.testing.assert_allclose(got, expect, rtol=0, atol=1e-8 * np.abs(expect).max())


def test_reduced_problem_keeps_the_residual_norm():
    model, _, _ = skewed_chain(seed=1)
    param = PointMassChain(model, axis=LINK_AXIS)
    samples = random_samples(model.nv, 60, 7)
    form = PointMassColumns.of(model, param, samples)
    form.reduce(samples.tau)
    rows = form.reduced(np.ones(model.nv)).shape[0]
    assert rows == 5 * 6 // 2 + 5 + 1  # pairs k ≤ k', lengths, the torques
    rng = np.random.default_rng(8)
    for _ in range(5):
        lengths, masses = rng.uniform(0.1, 1.2, model.nv), rng.uniform(0.0, 30.0, model.nv)
        full = np.linalg.norm(form.columns(lengths) @ masses - samples.tau)
        small = np.linalg.norm(form.reduced(lengths) @ masses - form.r_target)
        assert small == pytest.approx(full, rel=1e-10)


@pytest.mark.parametrize("seed", range(4))
def test_projected_jacobian_matches_differences_with_and_without_active_bounds(seed):
    robot = load_robot("arm4")
    param = PointMassChain(robot)
    samples = random_samples(4, 80, 10 + seed)
    start = np.array([50, 25, 15, 5, 0.4, 0.8, 0.6, 0.2])
    mm = nonlinear._MassLengthModel(robot, samples, param, start)
    assert mm.reduce(samples.tau)
    rng = np.random.default_rng(seed)
    active = 0
    for _ in range(4):
        lengths = rng.uniform(0.1, 1.2, 4)
        masses, _ = mm.masses(lengths, reduced=True)
        active += int(np.sum(masses == 0))
        got = mm.reduced_jacobian(lengths)
        h = 1e-7 * lengths
        cols = []
        for i in range(4):
            up, dn = lengths.copy(), lengths.copy()
            up[i] += h[i]
            dn[i] -= h[i]
            diff = mm.masses(up, reduced=True)[1] - mm.masses(dn, reduced=True)[1]
            cols.append(diff / (2 * h[i]))
        expect = np.column_stack(cols)
        np.testing.assert_allclose(got, expect, rtol=0, atol=1e-5 * np.abs(expect).max())
    if seed == 0:
        # Random torques: the non-negative masses are at their bound for some lengths.
        assert active > 0


def test_closed_form_does_not_apply_beyond_serial_revolute_chains():
    samples = random_samples(5, 10, 0)
    # A prismatic joint.
    kinds = [pin.JointModelRZ(), pin.JointModelPX(), pin.JointModelRY()]
    prismatic, _, _ = skewed_chain(kinds=kinds)
    assert revolute_axes(prismatic) is None
    # An unaligned axis that is not a unit vector (Pinocchio does not normalise a vector).
    kinds = [pin.JointModelRZ(), pin.JointModelRevoluteUnaligned(np.array([1.0, 2.0, 2.0]))]
    assert revolute_axes(skewed_chain(kinds=kinds)[0]) is None
    # A tree: the last joint hangs from the first body.
    tree, _, _ = skewed_chain(branch=True)
    assert revolute_axes(tree) is None
    assert PointMassColumns.of(tree, PointMassChain(tree, axis=LINK_AXIS), samples) is None
    # Bodies outside the chain keep their inertia: the full dynamics is needed.
    arm4 = load_robot("arm4")
    sub = PointMassChain(arm4, bodies=["joint3", "joint4"])
    assert revolute_axes(arm4.model) is not None
    assert PointMassColumns.of(arm4.model, sub, random_samples(4, 10, 0)) is None


def exact_samples(model, theta_masses, theta_lengths, param, k=150, seed=0):
    samples = random_samples(model.nv, k, seed)
    truth = model.copy()
    param.apply(truth, np.concatenate([theta_masses, theta_lengths]))
    data = truth.createData()
    tau = np.array(
        [pin.rnea(truth, data, *s) for s in zip(samples.q, samples.dq, samples.ddq, strict=True)]
    )
    return Samples(samples.q, samples.dq, samples.ddq, tau, samples.segment, samples.t)


class _Robot:
    def __init__(self, model):
        self.model = model


def test_fast_and_fallback_fits_recover_exact_parameters(monkeypatch):
    model, masses, lengths = skewed_chain(seed=2)
    param = PointMassChain(model, bodies=["j3", "j1", "j5", "j2", "j4"], axis=LINK_AXIS)
    order = [2, 0, 4, 1, 3]
    truth = np.concatenate([masses[order], lengths[order]])
    samples = exact_samples(model, truth[:5], truth[5:], param)
    start = 1.2 * truth
    fast = identify_nonlinear(_Robot(model), samples, param, start)
    np.testing.assert_allclose(fast.theta, truth, rtol=1e-7)
    # The same fit through Pinocchio's regressor (the length polynomial).
    monkeypatch.setattr(PointMassColumns, "of", classmethod(lambda cls, *args: None))
    slow = identify_nonlinear(_Robot(model), samples, param, start)
    np.testing.assert_allclose(slow.theta, truth, rtol=1e-7)
    np.testing.assert_allclose(fast.std, slow.std, rtol=1e-4, atol=1e-12)


def test_sub_chain_fit_falls_back_to_pinocchio_and_recovers_the_masses():
    robot = load_robot("arm4")
    param = PointMassChain(robot, bodies=["joint3", "joint4"])
    truth = param.from_model(robot.model)  # [15, 5, 0.6, 0.2]
    samples = exact_samples(robot.model, truth[:2], truth[2:], param, k=120, seed=3)
    mm = nonlinear._MassLengthModel(robot, samples, param, truth)
    assert mm._chain is None
    fit = identify_nonlinear(robot, samples, param, 1.2 * truth)
    np.testing.assert_allclose(fit.theta, truth, rtol=1e-7)


def test_blocks_of_samples_give_the_same_basis(monkeypatch):
    from dynid.identification import chain

    model, _, _ = skewed_chain(seed=4)
    param = PointMassChain(model, axis=LINK_AXIS)
    samples = random_samples(model.nv, 50, 9)
    whole = PointMassColumns.of(model, param, samples).basis
    monkeypatch.setattr(chain, "_BLOCK_SAMPLES", 7)
    blocked = PointMassColumns.of(model, param, samples).basis
    np.testing.assert_allclose(blocked, whole, rtol=0, atol=1e-13 * np.abs(whole).max())
