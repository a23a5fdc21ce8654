"""dynid.excite.information: figures that do not depend on which base parameters are chosen.

The hidden worry of issue 14: the condition number of dynid's base regressor is 2.64 where
another valid base gives 56 for the same trajectory. Here every figure is computed three ways —
dynid's base columns, another base (pivoted QR of a different random regressor, columns taken in
another order) and the orthonormal basis of the row space — and must give the same ratios.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import dynid.excite as ex
from dynid import load_robot
from dynid.excite.basis import period_grid
from dynid.excite.conditioning import base_parameters_for
from dynid.excite.information import InformationReference, identifiable_basis, working_states
from dynid.identification.base import structural_regressor
from dynid.identification.regressor import joint_torque_regressor


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


def _other_base(robot, rank):
    """r independent standard columns chosen by column-pivoted QR of another random regressor."""
    y = structural_regressor(robot.model, seed=99, n_samples=150)
    norms = np.linalg.norm(y, axis=0)
    scaled = y / np.where(norms > 1e-9 * norms.max(), norms, np.inf)
    _, _, piv = scipy.linalg.qr(scaled[:, ::-1], pivoting=True, mode="economic")
    return np.sort((y.shape[1] - 1 - piv)[:rank])


def _figures_in(cols, y, yt, w):
    """det(M)^(1/r) and mean prediction variance with the base columns ``cols``, by numpy."""
    yb = (y[..., cols] * w[:, None]).reshape(-1, cols.size)
    m = yb.T @ yb / y.shape[0]
    ytb = (yt[..., cols] * w[:, None]).reshape(-1, cols.size)
    var = np.trace(ytb @ np.linalg.solve(m, ytb.T)) / ytb.shape[0]
    return np.linalg.slogdet(m)[1] / cols.size, var


def test_ratios_do_not_depend_on_the_base(ur5):
    base = base_parameters_for(ur5)
    r = base.rank
    other = _other_base(ur5, r)
    assert not np.array_equal(other, base.independent)  # really another base
    # Both are bases: the same rank as the whole regressor.
    ys = structural_regressor(ur5.model, seed=5, n_samples=100)
    assert np.linalg.matrix_rank(ys[:, other] / np.linalg.norm(ys[:, other], axis=0)) == r
    w = np.array([20.0, 20.0, 20.0, 10.0, 10.0, 10.0])
    lo, hi = -np.full(6, 2.0), np.full(6, 2.0)
    vel = np.full(6, 2.0)
    q, dq, ddq = working_states(lo, hi, vel, 3 * vel, count=60, seed=3)
    yt = joint_torque_regressor(ur5.model, ur5.data, q, dq, ddq)
    ref = InformationReference.build(ur5, r, w, (lo, hi, vel, 3 * vel), count=60, seed=3)
    like = ex.random_fourier(
        _like(ur5), np.full(6, 2.0), np.zeros(6), count=2, seed=4, points=64, rest=True
    )
    t = period_grid(10.0, 64)
    figures = []
    for sp in like:
        y = joint_torque_regressor(
            ur5.model, ur5.data, sp.position(t), sp.velocity(t), sp.acceleration(t)
        )
        dyn = _figures_in(base.independent, y, yt, w)
        oth = _figures_in(other, y, yt, w)
        info, var = ref.figures(y)
        figures.append((dyn, oth, (np.log(info), var)))
        # The prediction variance is the same number in every base.
        assert oth[1] == pytest.approx(dyn[1], rel=1e-6)
        assert var == pytest.approx(dyn[1], rel=1e-6)
    # det^(1/r) differs between bases by a constant factor: ratios agree.
    (a_dyn, a_oth, a_ref), (b_dyn, b_oth, b_ref) = figures
    ratio_dyn = a_dyn[0] - b_dyn[0]
    assert a_oth[0] - b_oth[0] == pytest.approx(ratio_dyn, abs=1e-6)
    assert a_ref[0] - b_ref[0] == pytest.approx(ratio_dyn, abs=1e-6)
    # The condition number, by contrast, depends on the base (issue 14's observation).
    y = joint_torque_regressor(
        ur5.model, ur5.data, like[0].position(t), like[0].velocity(t), like[0].acceleration(t)
    ).reshape(-1, ys.shape[1])
    conds = [
        np.linalg.cond(y[:, c] / np.linalg.norm(y[:, c], axis=0)) for c in (base.independent, other)
    ]
    assert conds[0] != pytest.approx(conds[1], rel=1e-3)


def _like(robot):
    from dynid.simulation.setpoints import FourierSetpoint

    return FourierSetpoint(
        np.zeros(robot.nq), np.zeros((robot.nq, 3)), np.zeros((robot.nq, 3)), 2 * np.pi * 0.1,
        joint_names=robot.joint_names,
    )  # fmt: skip


def test_identifiable_basis_spans_the_row_space(ur5):
    y = structural_regressor(ur5.model, seed=1, n_samples=100)
    base = base_parameters_for(ur5)
    v = identifiable_basis(y, base.rank)
    np.testing.assert_allclose(v.T @ v, np.eye(base.rank), atol=1e-10)
    # Every regressor row lies in span(V): projecting onto it changes nothing.
    other = structural_regressor(ur5.model, seed=2, n_samples=20)
    np.testing.assert_allclose(other @ v @ v.T, other, atol=1e-8 * np.abs(other).max())
