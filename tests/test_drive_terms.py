"""Joint terms (dynid.dynamics.terms) and their choice from the data (dynid.identification.select).

The columns are checked against the torques the module documents and Pinocchio's RNEA; the
selection on arm4 logs whose torques are RNEA plus known drive terms (on the simulator's true
motion), plus noise: it must give each joint the terms it has, recover their values, and leave
a frictionless log with the rigid body alone.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from dynid.dynamics.terms import TERMS, JointTerms, coulomb_sign
from dynid.filters.regression import RegressionFilter
from dynid.identification import identify
from dynid.identification.regressor import joint_torque_regressor
from dynid.model.parametrization import StandardInertial
from dynid.model.robot import load_robot
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate

JOINTS = ("joint1", "joint2", "joint3", "joint4")
#: The drive of each arm4 joint in the synthetic logs: term -> value.
DRIVE = {
    "joint1": {"viscous": 2.0, "coulomb": 1.5},
    "joint2": {"coulomb": 1.0, "load_motoring": 0.08},
    "joint3": {"viscous": 0.8, "offset": 0.3},
    "joint4": {},
}


def _terms_and_values(drive, reference):
    terms = JointTerms.per_joint(JOINTS, {j: list(t) for j, t in drive.items()})
    if terms.needs_load:
        terms = terms.with_load_reference(reference)
    values = np.array([drive[JOINTS[j]][t] for j, t in terms.columns_of])
    return terms, values


@pytest.fixture(scope="module")
def motion():
    robot = load_robot("arm4")
    setpoint = default_setpoint(robot, "fourier", 24.0, seed=3)
    return robot, simulate(robot, setpoint, 24.0, measurement=Measurement.exact())


def _log_with(robot, log, drive, noise=0.01, seed=0):
    """The log with torques = RNEA + the drive's terms along the true motion, plus noise."""
    model, data = robot.model, robot.model.createData()
    rigid_params = StandardInertial(robot).from_model(model)
    y = joint_torque_regressor(model, data, log.q, log.dq, log.ddq)
    terms, values = _terms_and_values(drive, rigid_params)
    tau = y @ rigid_params + terms.columns(log.dq, log.ddq, y) @ values
    rng = np.random.default_rng(seed)
    noisy = tau + noise * np.std(tau, axis=0) * rng.standard_normal(tau.shape)
    return replace(log, tau=noisy, tau_true=tau)


def test_columns_are_the_documented_torques():
    rng = np.random.default_rng(1)
    k, n = 300, 2
    dq = rng.uniform(-0.3, 0.3, (k, n))
    ddq = rng.uniform(-2, 2, (k, n))
    rigid = rng.standard_normal((k, n, 20))
    reference = rng.standard_normal(20)
    terms = JointTerms.uniform(("a", "b"), TERMS, eps=0.02, stribeck_velocity=0.07)
    cols = terms.with_load_reference(reference).columns(dq, ddq, rigid)
    s = np.tanh(dq / 0.02)
    load = rigid @ reference
    motoring = load * dq > 0
    expected = {
        "armature": ddq,
        "viscous": dq,
        "coulomb": s,
        "offset": np.ones_like(dq),
        "coulomb_dir": np.abs(s),
        "stribeck": s * np.exp(-((dq / 0.07) ** 2)),
        "load_motoring": np.where(motoring, s * np.abs(load), 0.0),
        "load_braking": np.where(~motoring, s * np.abs(load), 0.0),
    }
    for c, (j, term) in enumerate(terms.columns_of):
        np.testing.assert_allclose(cols[:, j, c], expected[term][:, j], rtol=1e-12, atol=1e-15)
        other = 1 - j
        assert np.all(cols[:, other, c] == 0.0)  # a joint's term acts on that joint only
    names = terms.names
    bounds = dict(zip(names, terms.lower, strict=True))
    assert bounds["a.fv"] == 0.0 and bounds["a.armature"] == 0.0 and bounds["a.fc"] == 0.0
    assert bounds["a.offset"] == -np.inf


def test_regressor_with_terms_is_rnea_plus_the_drive(motion):
    robot, log = motion
    model = robot.model.copy()
    data = model.createData()
    rng = np.random.default_rng(2)
    arm, fv, fc = rng.uniform(0.1, 0.5, (3, model.nv))
    terms = JointTerms.uniform(JOINTS, ("armature", "viscous", "coulomb"))
    theta = np.concatenate([StandardInertial(robot).from_model(model), arm, fv, fc])
    q, dq, ddq = log.q[::97], log.dq[::97], log.ddq[::97]
    y = joint_torque_regressor(model, data, q, dq, ddq, terms=terms)
    model.armature = arm
    expected = np.array(
        [pin.rnea(model, data, a, b, c) for a, b, c in zip(q, dq, ddq, strict=True)]
    )
    expected += fv * dq + fc * coulomb_sign(dq)
    np.testing.assert_allclose(y @ theta, expected, rtol=1e-10, atol=1e-10)


@pytest.mark.slow
def test_selection_gives_each_joint_its_terms_and_recovers_them(motion):
    robot, log = motion
    noisy = _log_with(robot, log, DRIVE)
    result = identify(robot, noisy, terms="auto", filter=RegressionFilter(60, 4, dt=log.dt))
    chosen = result.term_selection.terms.describe()
    for joint, drive in DRIVE.items():
        assert set(drive) <= set(chosen[joint]), (joint, chosen[joint])
    # The frictionless joint gets no friction.
    assert not {"viscous", "coulomb"} & set(chosen["joint4"])
    # Joints 1 and 3: each term's value, within 5 % or 3 standard errors.
    for joint in ("joint1", "joint3"):
        for term, value in DRIVE[joint].items():
            suffix = {"viscous": "fv", "coulomb": "fc", "offset": "offset"}[term]
            i = result.names.index(f"{joint}.{suffix}")
            tolerance = max(0.05 * value, 3 * result.std[i])
            assert abs(result.theta[i] - value) < tolerance, (joint, term, result.theta[i])
            # The standard errors count the residuals' sample-to-sample correlation: over 8
            # noise draws of this motion they were 0.8-4x the estimates' spread, and they
            # cover the filter's bias on joint 3's offset (4.7 %), which the draws' spread
            # (3 %) does not.
            assert result.std[i] < 0.15 * value
    # Every joint: the identified model's torque along the true motion, against the noise-free
    # torque. (Joint 2's load-dependent friction is, where the drive is motoring, a multiple of
    # its rigid-body torque: how the torque splits between the two is not determined, the sum
    # is.)
    model, data = robot.model, robot.model.createData()
    y = joint_torque_regressor(
        model, data, log.q, log.dq, log.ddq, terms=result.parametrization.terms
    )
    found = y @ result.theta
    for j, joint in enumerate(JOINTS):
        err = np.sqrt(np.mean((found[:, j] - noisy.tau_true[:, j]) ** 2))
        assert err < 0.01 * np.sqrt(np.mean(noisy.tau_true[:, j] ** 2)), joint
    # Every step is reported with its reason.
    steps = result.term_selection.steps
    assert all(after < before for _, _, before, after in steps)
    assert result.term_selection.lines()[0].startswith("joint terms chosen from the data")


def test_a_frictionless_log_keeps_the_rigid_body(motion):
    robot, log = motion
    clean = _log_with(robot, log, {j: {} for j in JOINTS})
    result = identify(robot, clean, terms="auto", filter=RegressionFilter(60, 4, dt=log.dt))
    assert result.term_selection.terms.width == 0, result.term_selection.terms.describe()
    assert result.relative_rms < 0.02


def test_forced_friction_stays_physical(motion):
    robot, log = motion
    clean = _log_with(robot, log, {j: {} for j in JOINTS}, noise=0.05)
    terms = JointTerms.uniform(JOINTS, ("armature", "viscous", "coulomb"))
    result = identify(robot, clean, terms=terms, filter=RegressionFilter(60, 4, dt=log.dt))
    nb10 = 10 * result.parametrization.nbodies
    assert np.all(result.theta[nb10:] >= 0.0)
    assert result.is_physically_consistent()


@pytest.mark.slow
def test_defaults_match_the_forced_friction_model_on_a_ur5_with_friction(tmp_path):
    """Every UR5 joint with viscous 0.8 and Coulomb 1.5 (wrist 3 mostly sticks under the default
    gains): the automatic terms predict a held-out log as well as `--friction viscous+coulomb`
    (measured 0.558 % and 0.557 %; a candidate term fitted to wrist 3's creep once made the
    defaults 3.2 %)."""
    from dynid.logs import write_log
    from dynid.workflow.identify import identify_robot

    robot = load_robot("ur5")
    robot.model.damping[:] = 0.8
    robot.model.friction[:] = 1.5
    for seed in (1, 2):
        log = simulate(robot, default_setpoint(robot, "fourier", 20.0, seed=seed), 20.0, seed=seed)
        write_log(log, tmp_path / f"l{seed}.csv")
    runs = {
        friction: identify_robot(
            "ur5", [tmp_path / "l1.csv"], validate=[tmp_path / "l2.csv"], terms=friction
        ).validation_total.relative_rms
        for friction in ("auto", "viscous+coulomb")
    }
    assert runs["auto"] <= 1.15 * runs["viscous+coulomb"], runs
    assert runs["viscous+coulomb"] < 0.01
