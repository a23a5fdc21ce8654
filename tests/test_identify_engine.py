"""The identification engine end to end: issue 4's "Done when" checks.

References: exact derivatives must recover the simulated parameters (the inverse-model method of the
paper's section "Identification", eq. (25), is exact when eq. (26) holds exactly); the point-mass
chain θ is the paper's [50, 25, 15, 5, 0.4, 0.8, 0.6, 0.2].
"""

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

from dynid import load_robot
from dynid.exceptions import (
    FilterConfigError,
    IdentifiabilityWarning,
    InputError,
    JointMismatchError,
    ModelError,
    SignalError,
)
from dynid.filters import RegressionFilter
from dynid.filters.spec import parse_filter
from dynid.identification.engine import identify, predict_torques
from dynid.identification.fitting import FitOptions
from dynid.identification.samples import filter_logs
from dynid.model.parametrization import PointMassChain, StandardInertial
from dynid.paper.run import excitation_spec
from dynid.paper.run import setpoint as paper_setpoint
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate

#: The logs' ground truth instead of filtering.
EXACT = FitOptions(truth=True)

THETA = np.array([50, 25, 15, 5, 0.4, 0.8, 0.6, 0.2])


def rich_fourier(robot, duration):
    """The band-limited Fourier set-point of `dynid paper` (stronger than the default)."""
    spec = dataclasses.replace(excitation_spec("fourier"), duration=duration)
    return paper_setpoint(robot, spec)


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


@pytest.fixture(scope="module")
def arm4_exact(arm4):
    sp = default_setpoint(arm4, "fourier", 10.0, seed=0)
    return simulate(arm4, sp, 10.0, measurement=Measurement.exact())


@pytest.fixture(scope="module")
def arm4_noisy(arm4):
    return simulate(arm4, rich_fourier(arm4, 30.0), 30.0, measurement=Measurement(16, noise=1.0))


@pytest.mark.parametrize("factor", [1.3, 0.7])
def test_exact_derivatives_recover_point_mass_parameters(arm4, arm4_exact, factor):
    result = identify(
        arm4,
        arm4_exact,
        parametrization=PointMassChain(arm4),
        options=FitOptions(truth=True, start=factor * THETA),
    )
    np.testing.assert_allclose(result.theta, THETA, rtol=1e-6)
    assert result.method == "nls"
    assert result.rank == 8


@pytest.mark.slow
def test_exact_derivatives_recover_ur5_base_parameters():
    robot = load_robot("ur5")
    log = simulate(
        robot,
        default_setpoint(robot, "fourier", 6.0, seed=1),
        6.0,
        measurement=Measurement.exact(),
    )
    truth = StandardInertial(robot).from_model(robot.model)
    ols = identify(robot, log, options=EXACT, method="ols")
    base = ols.base
    np.testing.assert_allclose(ols.beta, base.from_standard(truth), rtol=1e-6, atol=1e-9)
    assert ols.rank == 36 and ols.relative_rms < 1e-9
    # The consistent estimate starting from a perturbed URDF: physical, same torques.
    rng = np.random.default_rng(0)
    prior = truth * (1 + 0.3 * rng.uniform(-1, 1, truth.size))
    cons = identify(robot, log, options=EXACT, prior=prior)
    assert cons.is_physically_consistent()
    assert cons.relative_rms < 1e-4


def test_friction_and_armature_are_recovered_from_exact_derivatives(arm4):
    robot = load_robot("arm4")
    model = robot.model
    model.armature = np.array([0.5, 0.4, 0.3, 0.1])
    model.damping = np.array([2.0, 1.5, 1.0, 0.5])
    model.friction = np.array([3.0, 2.0, 1.0, 0.5])
    log = simulate(
        robot, default_setpoint(robot, "fourier", 8.0), 8.0, measurement=Measurement.exact()
    )
    param = StandardInertial(robot, armature=True, friction="viscous+coulomb")
    truth = param.from_model(model)
    robot.model.armature[:] = 0.0
    robot.model.damping[:] = 0.0
    robot.model.friction[:] = 0.0
    result = identify(robot, log, parametrization=param, options=EXACT, method="ols")
    idx = [param.names.index(f"joint{j}.{k}") for k in ("fv", "fc") for j in (1, 2, 3, 4)]
    np.testing.assert_allclose(result.theta[idx], truth[idx], rtol=1e-6)
    arm = [param.names.index(f"joint{j}.armature") for j in (1, 2, 3, 4)]
    # joint4's armature is not separable from link4's Iyy (same column): compare base values.
    base = result.base
    np.testing.assert_allclose(result.beta, base.from_standard(truth), rtol=1e-6, atol=1e-9)
    assert len(arm) == 4


def test_regressive_filter_identifies_noisy_arm4_within_one_percent(arm4, arm4_noisy):
    # 16-bit A/D + 1 LSB noise (the paper's section "Identification and Measurement Noise").
    result = identify(
        arm4,
        arm4_noisy,
        parametrization=PointMassChain(arm4),
        filter=RegressionFilter(160, 4, dt=arm4_noisy.dt),
        options=FitOptions(start=1.3 * THETA),
    )
    assert np.max(np.abs(result.theta / THETA - 1)) < 0.01
    assert np.all(np.isfinite(result.std)) and np.all(result.std > 0)


@pytest.mark.slow
def test_automatic_filter_choice_beats_finite_differences(arm4, arm4_noisy):
    param = PointMassChain(arm4)
    auto = identify(
        arm4,
        arm4_noisy,
        parametrization=param,
        filter="auto",
        options=FitOptions(start=1.3 * THETA),
    )
    sel = auto.filter_selection
    assert sel is not None and sel.chosen == auto.filter_name
    assert len(sel.candidates) == len(sel.scores) >= 10
    assert np.max(np.abs(auto.theta / THETA - 1)) < 0.01
    with pytest.warns(IdentifiabilityWarning, match="poorly identified"):
        fd = identify(
            arm4,
            arm4_noisy,
            parametrization=param,
            filter="finite",
            options=FitOptions(start=1.3 * THETA),
        )
    assert np.max(np.abs(fd.theta / THETA - 1)) > 0.5  # the paper: differences fail under noise


def test_predicted_torques_match_rnea_of_identified_model(arm4, arm4_exact):
    result = identify(arm4, arm4_exact, filter="harris:20:4", method="ols")
    samples = filter_logs([arm4_exact], result.filter, stride=50)
    model = arm4.model.copy()
    result.parametrization.apply(model, result.theta)
    data = model.createData()
    expect = np.array(
        [
            pin.rnea(model, data, a, b, c)
            for a, b, c in zip(samples.q, samples.dq, samples.ddq, strict=True)
        ]
    )
    np.testing.assert_allclose(predict_torques(arm4, result, samples), expect, atol=1e-8)


def test_result_serialises_and_summarises(arm4, arm4_exact):
    result = identify(arm4, arm4_exact, filter="harris:20:4", method="wls")
    d = json.loads(json.dumps(result.to_dict()))
    assert d["method"] == "wls" and d["rank"] == result.rank
    assert len(d["base_parameters"]) == result.rank
    assert {j["name"] for j in d["joints"]} == set(arm4.joint_names)
    text = result.summary()
    assert "base parameter" in text and "joint4" in text


def test_joint_that_never_moves_is_a_warning_and_the_rest_is_identified():
    robot = load_robot("ur5")
    sp = default_setpoint(robot, "fourier", 6.0, seed=2)
    log = simulate(robot, sp, 6.0, measurement=Measurement.exact())
    still = log.q.copy()
    still[:, 5] = log.q[0, 5]
    dq, ddq = log.dq.copy(), log.ddq.copy()
    dq[:, 5] = 0.0
    ddq[:, 5] = 0.0
    from dataclasses import replace

    from dynid.dynamics.rigid import inverse_dynamics

    tau = inverse_dynamics(robot.model, robot.model.createData(), still, dq, ddq)
    frozen = replace(log, q=still, q_true=still, dq=dq, ddq=ddq, tau=tau, tau_true=tau)
    with pytest.warns(IdentifiabilityWarning, match="wrist_3_joint barely moves"):
        result = identify(robot, frozen, options=EXACT, method="ols")
    assert any("wrist_3_joint barely moves" in w for w in result.warnings)
    assert np.all(np.isfinite(result.theta))
    # The other joints' torques are still explained exactly.
    assert result.relative_rms < 1e-6


def test_bad_inputs_raise_input_errors(arm4, arm4_exact):
    with pytest.raises(JointMismatchError, match="joint4"):
        identify(arm4, arm4_exact.select(["joint1", "joint2", "joint3"]), options=EXACT)
    with pytest.raises(SignalError, match="too short"):
        identify(arm4, arm4_exact.slice(0, 50), filter="harris:100:4")
    with pytest.raises(InputError, match="method must be one of"):
        identify(arm4, arm4_exact, options=EXACT, method="magic")
    with pytest.raises(InputError, match="no logs"):
        identify(arm4, [], options=EXACT)
    with pytest.raises(ModelError):
        PointMassChain(load_robot("ur5"))


@pytest.mark.parametrize(
    ("spec", "kind", "order"),
    [
        ("harris:80:4", RegressionFilter, 4),
        ("rectangular:20:3", RegressionFilter, 3),
        ("finite", None, 2),
        ("savgol:30:3", None, 3),
        ("butterworth:8", None, 2),
    ],
)
def test_filter_specs(spec, kind, order):
    est = parse_filter(spec, dt=1e-3)
    assert est.order == order and est.dt == 1e-3
    if kind is not None:
        assert isinstance(est, kind)


@pytest.mark.parametrize("spec", ["harris:80", "harris:x:4", "wavelet:3:3", "butterworth:fast"])
def test_bad_filter_specs(spec):
    with pytest.raises(FilterConfigError, match="filter"):
        parse_filter(spec, dt=1e-3)


def test_decimated_filtering_equals_full_rate_filtering(arm4, arm4_noisy):
    # The kept samples are computed by direct correlation with the interior taps when the
    # stride is large; they must equal the full-rate filter's outputs at those samples.
    est = RegressionFilter(60, 4, dt=arm4_noisy.dt)
    fast = filter_logs([arm4_noisy], est, stride=20)
    full = est.apply(arm4_noisy.q)[:, 60:-60:20]
    np.testing.assert_allclose(fast.ddq, full[2], rtol=1e-9, atol=1e-9 * np.abs(full[2]).max())
    tau = est.apply(arm4_noisy.tau)[0][60:-60:20]
    np.testing.assert_allclose(fast.tau, tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())
