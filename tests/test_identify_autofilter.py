"""The automatic filter choice at any sample rate (dynid.identification.autofilter).

Candidates are defined in seconds and must be valid filters at every rate from 50 Hz to 10 kHz;
the identification with the defaults must work at controller rates (100-500 Hz) as well as at
1 and 8 kHz. Reference: the true UR5 model (example-robot-data) simulated under PD control; the
identified model's torques along a held-out motion against that motion's noise-free torques.
"""

from dataclasses import replace

import numpy as np
import pytest

from dynid import load_robot
from dynid.dynamics.rigid import inverse_dynamics
from dynid.exceptions import SignalError
from dynid.filters import RegressionFilter
from dynid.identification import identify
from dynid.identification.autofilter import (
    candidate_filters,
    excerpt,
    smallest_half_width,
    surrogate,
    window_bound,
)
from dynid.logs import Log
from dynid.model.parametrization import StandardInertial, perturb_bodies
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate


@pytest.mark.parametrize("rate", [50, 100, 125, 333, 500, 1000, 8000, 10000])
def test_candidates_are_valid_filters_spanning_about_10_to_300_ms(rate):
    dt = 1.0 / rate
    cands = candidate_filters(dt, 10**9)
    assert cands, rate
    for c in cands:
        # Constructing it again checks it (truncated edges need order + 1 non-zero weights).
        RegressionFilter(c.half_width, c.order, dt=dt)
        assert c.half_width >= smallest_half_width(c.order)
    widest = max(c.half_width for c in cands) * dt
    assert widest == pytest.approx(0.3, rel=0.05)
    narrowest = min(c.half_width for c in cands) * dt
    assert narrowest <= max(0.0105, smallest_half_width(4) * dt * 1.0001)


def test_smallest_half_width_is_the_first_valid_one():
    for order in (2, 4, 6):
        m = smallest_half_width(order)
        RegressionFilter(m, order)
        with pytest.raises(ValueError):
            RegressionFilter(m - 1, order)


def test_surrogate_at_a_controller_rate_follows_the_motion():
    dt = 1 / 94.0
    t = np.arange(0.0, 20.0, dt)
    q = np.column_stack([np.sin(1.3 * t), 0.5 * np.cos(0.7 * t)])
    log = Log(t=t, joint_names=("a", "b"), q=q, tau=np.zeros_like(q))
    s, ds, dds = surrogate(log, 1)
    inner = slice(20, -20)
    assert np.max(np.abs(s - q)[inner]) < 1e-4
    assert np.max(np.abs(ds[inner, 0] - 1.3 * np.cos(1.3 * t[inner]))) < 1e-3
    assert np.max(np.abs(dds[inner, 0] + 1.69 * np.sin(1.3 * t[inner]))) < 1e-2


def _log(n, name="x"):
    t = np.arange(n) * 1e-3
    return Log(t=t, joint_names=("a",), q=t[:, None], tau=t[:, None], source=name)


def test_window_bound_ignores_a_few_short_pieces():
    logs = [_log(10000), _log(8000), _log(40), _log(60)]
    assert window_bound(logs) == 8000  # the 40- and 60-sample pieces hold < 20 % of the samples
    assert window_bound([_log(500)]) == 500


def test_excerpt_is_bounded_and_spread_over_the_logs():
    logs = [_log(300_000, "a"), _log(100_000, "b")]
    parts = excerpt(logs, 120_000, 8, 2000)
    assert sum(p.n_samples for p in parts) <= 120_000
    assert len(parts) == 8
    assert {p.source for p in parts} == {"a", "b"}
    assert excerpt([_log(5000)], 120_000, 8, 2000)[0].n_samples == 5000


def test_too_short_for_any_candidate_is_a_clear_error():
    robot = load_robot("arm4")
    log = simulate(robot, default_setpoint(robot, "fourier", 2.0), 2.0).slice(0, 30)
    with pytest.raises(SignalError, match=r"too short for the automatic filter choice.*--filter"):
        identify(robot, log)


@pytest.fixture(scope="module")
def ur5_case():
    truth = load_robot("ur5")
    meas = Measurement(bits=18, noise=0.0, position_noise=0.0, torque_noise=0.05)
    logs = {}
    for name, seed in (("train", 1), ("held", 2)):
        sp = default_setpoint(truth, "fourier", 20.0, seed=seed)
        logs[name] = simulate(truth, sp, 20.0, measurement=meas, seed=seed)
    start = load_robot("ur5")
    param = StandardInertial(start)
    theta = param.from_model(start.model)
    theta[: 10 * 6] = perturb_bodies(start.model, seed=5).reshape(-1)
    param.apply(start.model, theta)
    return truth, start, logs, meas


def _decimate(log, k):
    sl = slice(0, None, k)
    fields = ("q", "tau", "dq", "ddq", "q_true", "tau_true")
    return replace(log, t=log.t[sl], **{f: getattr(log, f)[sl] for f in fields})


def _model_error(robot, theta, param, held):
    model = robot.model.copy()
    param.apply(model, theta)
    tau = inverse_dynamics(model, model.createData(), held.q_true, held.dq, held.ddq)
    err = np.sqrt(np.mean((tau - held.tau_true) ** 2, axis=0))
    ref = np.sqrt(np.mean(held.tau_true**2, axis=0))
    return float(np.sqrt(np.sum(err**2) / np.sum(ref**2))), float(np.max(err / ref))


@pytest.mark.slow
@pytest.mark.parametrize("rate", [100, 125, 500, 1000])
def test_defaults_identify_ur5_at_controller_rates(ur5_case, rate):
    _truth, start, logs, _ = ur5_case
    log = _decimate(logs["train"], 1000 // rate)
    result = identify(start, log)
    overall, worst = _model_error(start, result.theta, result.parametrization, logs["held"])
    prior = _model_error(start, result.prior, result.parametrization, logs["held"])[0]
    print(f"{rate} Hz: {result.filter_name}: {100 * overall:.4f} % (worst {100 * worst:.2f} %)")
    assert overall <= 0.0005 and worst <= 0.15  # the goals: 0.05 % and 15 %
    assert prior > 0.05


@pytest.mark.slow
def test_defaults_identify_ur5_at_8_khz():
    truth = load_robot("ur5")
    meas = Measurement(bits=18, noise=0.0, position_noise=0.0, torque_noise=0.05)
    sp = default_setpoint(truth, "fourier", 8.0, seed=1)
    log = simulate(truth, sp, 8.0, dt=1 / 8000, measurement=meas, seed=1)
    start = load_robot("ur5")
    param = StandardInertial(start)
    theta = param.from_model(start.model)
    theta[:60] = perturb_bodies(start.model, seed=5).reshape(-1)
    param.apply(start.model, theta)
    result = identify(start, log)
    assert result.filter is not None and result.filter.dt == pytest.approx(1 / 8000)
    overall, _ = _model_error(start, result.theta, result.parametrization, log)
    assert overall < 0.005
