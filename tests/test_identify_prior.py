"""The input model as a prior: silent directions stay at the input, determined ones follow the data.

References: the distance is the local form of the log-det divergence of the pseudo-inertias (Lee,
Wensing & Park 2020): checked against the divergence itself for small changes and for its
invariance to the link frame; the estimate is checked on a simulated UR5 (its first axis is
vertical, so link 1's mass moves no torque: the regressor's null space) identified from a URDF
30 % off.
"""

import numpy as np
import pinocchio as pin
import pytest

from dynid import identify, load_robot
from dynid.identification.prior import MASS_SCALE, SHAPE_SCALE, body_metric, data_share
from dynid.model.parametrization import StandardInertial, perturb_bodies
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate


def _pseudo(pi):
    return np.asarray(pin.PseudoInertia.FromDynamicParameters(pi).toMatrix())


def _logdet_divergence(p, p0):
    """D(P‖P0) = log det P0 − log det P + tr(P0⁻¹P) − 4 (Lee, Wensing & Park, eq. 11)."""
    _, ld0 = np.linalg.slogdet(p0)
    _, ld = np.linalg.slogdet(p)
    return ld0 - ld + np.trace(np.linalg.solve(p0, p)) - 4.0


def test_the_distance_is_the_local_log_det_divergence_with_the_mass_weighted():
    body = pin.Inertia(2.0, np.array([0.1, -0.05, 0.2]), np.diag([0.02, 0.03, 0.015]))
    pi0 = np.asarray(body.toDynamicParameters())
    rng = np.random.default_rng(0)
    g = body_metric(pi0, shape=1.0, mass=1.0)  # no extra weight: the plain metric
    for _ in range(5):
        step = 1e-7 * rng.normal(size=10) * np.abs(pi0).max()
        # D ≈ ½‖P0^-½ ΔP P0^-½‖²_F for small changes.
        divergence = _logdet_divergence(_pseudo(pi0 + step), _pseudo(pi0))
        np.testing.assert_allclose(0.5 * np.sum((g @ step) ** 2), divergence, rtol=1e-3)
    # The weights: the mass entry counts 1/MASS_SCALE, the rest 1/SHAPE_SCALE.
    dm = np.zeros(10)
    dm[0] = 0.01 * pi0[0]
    shift = np.asarray(pin.Inertia(2.0 * 1.01, body.lever, body.inertia).toDynamicParameters())
    weighted = body_metric(pi0)
    plain = np.linalg.norm(body_metric(pi0, shape=1.0, mass=1.0) @ (shift - pi0))
    assert np.linalg.norm(weighted @ (shift - pi0)) == pytest.approx(0.01 / MASS_SCALE, rel=1e-9)
    assert plain == pytest.approx(0.01, rel=1e-9)
    assert SHAPE_SCALE > 1.0 > MASS_SCALE


def test_the_distance_does_not_depend_on_the_link_frame():
    body = pin.Inertia(1.5, np.array([0.05, 0.1, -0.02]), np.diag([0.01, 0.02, 0.025]))
    moved = pin.Inertia(1.8, np.array([0.07, 0.08, 0.0]), np.diag([0.012, 0.018, 0.03]))
    frame = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.7, 1.1), np.array([0.2, -0.4, 0.5]))
    before = np.linalg.norm(
        body_metric(body.toDynamicParameters())
        @ (moved.toDynamicParameters() - body.toDynamicParameters())
    )
    a, b = frame.act(body), frame.act(moved)
    after = np.linalg.norm(
        body_metric(a.toDynamicParameters()) @ (b.toDynamicParameters() - a.toDynamicParameters())
    )
    assert after == pytest.approx(before, rel=1e-9)


def test_data_share_is_one_where_the_data_decide_and_zero_in_their_null_space():
    data = np.array([[1e3, 0.0], [0.0, 0.0]])  # the data see parameter 0 only
    share = data_share(data, np.eye(2))
    assert share[0] > 0.999 and share[1] == pytest.approx(0.0, abs=1e-12)


@pytest.fixture(scope="module")
def ur5_case():
    truth = load_robot("ur5")
    log = simulate(
        truth,
        default_setpoint(truth, "fourier", 20.0, seed=1),
        20.0,
        measurement=Measurement(bits=18, noise=0.02),
        seed=1,
    )
    start = load_robot("ur5")
    bodies = perturb_bodies(start.model, seed=3, mass=0.3)
    param = StandardInertial(start)
    pi_start = param.from_model(start.model)
    pi_start[: bodies.size] = bodies.ravel()
    param.apply(start.model, pi_start)
    result = identify(start, log, filter="harris:60:4", method="consistent")
    return truth, start, result


@pytest.mark.slow
def test_link_1_mass_stays_at_the_input_and_is_marked_as_kept(ur5_case):
    _, start, result = ur5_case
    names = list(result.names)
    m1 = names.index("shoulder_link.m")
    assert result.theta[m1] == pytest.approx(start.model.inertias[1].mass, rel=0.02)
    assert result.data_share[m1] < 0.5
    d = result.to_dict()["parameters"][m1]
    assert d["source"] == "input model"
    # Every mass stays near the input's (each within the data's and consistency's needs).
    masses = result.theta[[names.index(f"{b}.m") for b in result.parametrization.body_names]]
    inputs = np.array([start.model.inertias[j].mass for j in range(1, start.model.njoints)])
    assert np.all(np.abs(masses / inputs - 1.0) < 0.1)


@pytest.mark.slow
def test_what_the_data_determine_reaches_the_truth_from_a_start_30_percent_off(ur5_case):
    truth, start, result = ur5_case
    base = result.base
    exact = base.from_standard(StandardInertial(truth).from_model(truth.model))
    wrong = base.from_standard(StandardInertial(start).from_model(start.model))
    # Base parameters the data determine well (small relative std): at the truth, not the start.
    good = np.flatnonzero(result.beta_std < 0.01 * np.maximum(np.abs(exact), 1e-6))
    assert good.size >= 10
    err = np.abs(result.beta[good] - exact[good]) / np.abs(exact[good])
    off = np.abs(wrong[good] - exact[good]) / np.abs(exact[good])
    assert np.median(err) < 0.01 < np.median(off)
    assert result.relative_rms < 0.01
